"""Training both estimators from run folders: config, datasets split by run, early stopping,
metrics (Tables 9-10) and the checkpoint.

From Python, with a list of run folders::

    from ssmr_cli.estimation.train import DataConfig, OutputConfig, TrainConfig, run_training
    cfg = TrainConfig(robot="pioneer-3at",
                      data=DataConfig(train=["runs/grass-*"], test=["runs/test-*"]),
                      out=OutputConfig(checkpoint="models/grass.pt",
                                       metrics_csv="models/grass-metrics.csv"))
    result = run_training(cfg)

``ssmr train CONFIG.yaml`` does the same from YAML (see configs/train/).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import itertools
import math
import random
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np
import pandas as pd
import torch
from torch import nn

from ssmr_cli.config.loader import load_config, portable_dump
from ssmr_cli.config.train import (
    DataConfig,
    TrainConfig,
)
from ssmr_cli.errors import ConfigError, DataError, ModelError
from ssmr_cli.estimation.baselines import (
    BASELINE_KINDS,
    Predictor,
    constant_predictions,
    fit_baseline,
    window_summary,
)
from ssmr_cli.estimation.checkpoint import (
    Checkpoint,
    check_compatible,
    load_checkpoint,
    robot_geometry,
)
from ssmr_cli.estimation.confidence import WindowDensity, window_summaries
from ssmr_cli.estimation.dataset import (
    DegenerateInputWarning,
    RunRows,
    Scaler,
    WindowSet,
    build_windows,
    constant_columns,
    load_run_rows,
    map_windows,
    pad_start,
    split_run_rows,
)
from ssmr_cli.estimation.features import (
    TRAINING_COLUMNS,
    input_set_of,
    skid_features,
    slip_features,
)
from ssmr_cli.estimation.metrics import skid_metrics, slip_metrics
from ssmr_cli.estimation.networks import Ensemble, SkidNet, SlipNet, trainable_parameters
from ssmr_cli.model.architectures import SkidArch, SlipArch
from ssmr_cli.runs.atomic import atomic_path
from ssmr_cli.runs.guard import check_output
from ssmr_cli.runs.reader import find_runs, run_labels
from ssmr_cli.runs.schema import LOG_FILE, META_FILE

# ----------------------------------------------------------------------------- configuration

ArchT = TypeVar("ArchT", SlipArch, SkidArch)


def load_train_config(path: Path | str, overrides: dict[str, Any] | None = None) -> TrainConfig:
    """The config at ``path``; ``overrides`` (dotted keys, e.g. ``epochs``) are validated with
    it, so a bad override is an error naming the field."""
    return load_config(path, TrainConfig, overrides)


def _check_output(path: Path, field_name: str, overwrite: bool) -> list[Path]:
    """Before training: ``path`` can be written (its folder exists or can be made, a file
    can be created in it, it is not itself a folder) and is not an earlier result (unless
    ``overwrite``), so an hour of training is not lost to a typo. Returns the folders it
    made, outermost first (removed again if training does not finish)."""
    if path.is_dir():
        raise ConfigError(f"{field_name}: {path} is a folder; give a file name")
    if path.exists() and not overwrite:
        raise ConfigError(f"{field_name}: {path} exists; give another path, or set "
                          "out.overwrite: true (--overwrite) to replace it")
    parent = path.parent
    missing: list[Path] = []
    for p in (parent, *parent.parents):
        if p.exists():
            if not p.is_dir():
                raise ConfigError(f"{field_name}: {path}: {p} is a file, not a folder")
            break
        missing.insert(0, p)
    try:
        parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        _remove_empty(missing)
        raise ConfigError(f"{field_name}: {path}: cannot write there: "
                          f"{exc.strerror or exc}") from None
    return missing


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders (innermost first) that are still empty."""
    for folder in reversed(folders):
        with contextlib.suppress(OSError):
            folder.rmdir()


# ----------------------------------------------------------------------------- progress


@dataclass(frozen=True)
class ProgressEvent:
    """Reported after each batch (``val_loss`` None) and after each epoch; ``seed``: the
    training seed, when the config trains with several (``seeds``)."""

    model: str
    epoch: int
    epochs: int
    batch: int
    batches: int
    train_loss: float
    val_loss: float | None = None
    seed: int | None = None
    #: the ensemble member (0, 1, ...), when the config trains several (``members``)
    member: int | None = None


ProgressFn = Callable[[ProgressEvent], None]


@dataclass
class FitReport:
    epochs_run: int
    best_epoch: int
    best_val_loss: float
    history: list[dict[str, float]] = field(default_factory=list)

    @property
    def seconds_per_epoch(self) -> float:
        return float(np.mean([h["seconds"] for h in self.history])) if self.history else math.nan


@dataclass
class TrainResult:
    checkpoint: Checkpoint
    checkpoint_path: Path
    metrics_path: Path
    metrics: pd.DataFrame
    reports: dict[str, FitReport]
    windows: dict[str, dict[str, int]]
    summary: pd.DataFrame | None = None
    summary_path: Path | None = None
    #: with several training seeds: every seed's metrics (column ``seed``) and their spread
    seeds_metrics: pd.DataFrame | None = None
    seeds_summary: pd.DataFrame | None = None
    seeds_path: Path | None = None
    seeds_summary_path: Path | None = None


@dataclass
class CrossValidationResult:
    metrics_path: Path
    summary_path: Path
    metrics: pd.DataFrame
    summary: pd.DataFrame


# ----------------------------------------------------------------------------- data


def _resolve_runs(patterns: list[str], what: str) -> list[Path]:
    try:
        return find_runs(patterns)
    except DataError as exc:
        raise DataError(f"data.{what}: {exc}") from None


def assign_runs(data: DataConfig) -> tuple[list[Path], list[Path], list[Path]]:
    """(train, val, test) run folders; a run in two of them is a ConfigError (leakage)."""
    train = _resolve_runs(data.train, "train")
    val = _resolve_runs(data.val, "val") if data.val else []
    test = _resolve_runs(data.test, "test") if data.test else []
    if data.split is not None:
        if val:
            raise ConfigError("data: give either data.val or data.split, not both")
        order = list(train)
        random.Random(data.split.seed).shuffle(order)
        n = len(order)
        n_val = max(1, round(n * data.split.val)) if data.split.val > 0 else 0
        n_test = max(1, round(n * data.split.test)) if data.split.test > 0 else 0
        if n - n_val - n_test < 1:
            raise ConfigError(f"data.split: {n} run(s) are too few for a train/val/test split")
        val, test_extra = order[:n_val], order[n_val:n_val + n_test]
        train = order[n_val + n_test:]
        test = test + test_extra
    keys = {name: {p.resolve() for p in runs}
            for name, runs in (("train", train), ("val", val), ("test", test))}
    for a, b in (("train", "val"), ("train", "test"), ("val", "test")):
        both = keys[a] & keys[b]
        if both:
            raise ConfigError(f"data: run(s) in both {a} and {b}: "
                              f"{', '.join(sorted(map(str, both)))}")
    return train, val, test


def assign_extra_runs(data: DataConfig, others: list[Path]) -> list[Path]:
    """The run folders of ``data.extra_train`` (joint training; none without it). A run that
    is also one of ``others`` (the training, validation and test runs, or the folds) is a
    ConfigError: its windows would be trained on where it validates or is tested."""
    if not data.extra_train:
        return []
    extra = _resolve_runs(data.extra_train, "extra_train")
    both = {p.resolve() for p in extra} & {p.resolve() for p in others}
    if both:
        raise ConfigError("data.extra_train: run(s) also in data.train, data.val or data.test "
                          "(an extra run is never a fold, never validates and is never "
                          f"tested): {', '.join(sorted(map(str, both)))}")
    return extra


def _log_sha256(path: Path) -> bytes:
    """SHA-256 of the columns of one log that training reads (TRAINING_COLUMNS, those the log
    has, as written): a column added to the schema later changes no data hash."""
    h = hashlib.sha256()
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, [])
        idx = [header.index(c) for c in TRAINING_COLUMNS if c in header]
        for cells in itertools.chain([header], reader):
            h.update((",".join(cells[i] if i < len(cells) else "" for i in idx) + "\n")
                     .encode())
    return h.digest()


def data_sha256(folders: list[Path]) -> str:
    """SHA-256 over the training logs (sorted by path), of the columns training reads:
    identifies the data a model saw."""
    h = hashlib.sha256()
    for folder in sorted(folders, key=lambda p: str(p.resolve())):
        h.update(_log_sha256(folder / LOG_FILE))
    return h.hexdigest()


def _load(folders: list[Path], cfg: TrainConfig, labels: dict[Path, str]) -> list[RunRows]:
    """The runs' rows, each named by its label in ``labels`` (:func:`run_labels`)."""
    rows = []
    for f in folders:
        r = load_run_rows(f, cfg.profile, cfg.rate_hz, cfg.min_wheel_speed_mps, cfg.max_abs_slip,
                          cfg.slip_min_speed_mps, labels[f], cfg.inputs)
        if len(r) < cfg.window + 1:
            raise DataError(
                f"{f}: {len(r)} rows, too short for one window ({cfg.window} samples plus the "
                "previous row for the command and the change of yaw)"
            )
        if not np.isfinite(r.features).all(axis=1).any():
            raise DataError(f"{f}: no row has all estimator inputs (IMU angles, rates and "
                            "accelerations, commands): is the IMU missing from this run?")
        rows.append(pad_start(r, cfg.window, cfg.rate_hz) if cfg.pad_start else r)
    return rows


# ----------------------------------------------------------------------------- fitting


def predict(model: nn.Module, scaler: Scaler, x: np.ndarray | WindowSet,
            batch: int = 1024) -> np.ndarray:
    """Estimates in label units for raw (unscaled) windows: an (N, window, F) array or a
    :class:`WindowSet`, whose windows are assembled ``batch`` at a time (the same batches,
    so the same floats)."""
    model.eval()
    out = []
    with torch.inference_mode():
        for i in range(0, len(x), batch):
            raw = x.windows(slice(i, i + batch)) if isinstance(x, WindowSet) else x[i:i + batch]
            out.append(model(torch.from_numpy(scaler.transform_x(raw))).numpy())
    if not out:
        return np.zeros(0)
    return scaler.inverse_y(np.concatenate(out))


def fit_model(
    name: str, model: nn.Module, train: WindowSet, val: WindowSet, scaler: Scaler,
    batch_size: int, epochs: int, patience: int, learning_rate: float, seed: int,
    progress: ProgressFn | None = None, loss: Literal["mse", "huber", "l1"] = "mse",
) -> FitReport:
    """Adam on the MSE (or Huber or L1 loss) of standardised labels; stops after ``patience`` epochs
    without a better validation loss and restores the best weights. Each batch's windows are
    assembled and scaled when it comes (:meth:`WindowSet.windows`): memory grows with the
    batch, not with the training set; the values are those of the whole set scaled at once
    (scaling is per value)."""
    crit: nn.Module = {"mse": nn.MSELoss(reduction="sum"), "l1": nn.L1Loss(reduction="sum"),
                       "huber": nn.HuberLoss(reduction="sum", delta=1.0)}[loss]

    def batch_x(ws: WindowSet, idx: np.ndarray | slice) -> torch.Tensor:
        return torch.from_numpy(scaler.transform_x(ws.windows(idx)))

    y = torch.from_numpy(scaler.transform_y(train.y))
    yv = torch.from_numpy(scaler.transform_y(val.y))
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=learning_rate)
    gen = torch.Generator().manual_seed(seed)
    n = len(train)
    batches = max(1, math.ceil(n / batch_size))
    best, best_epoch, bad = math.inf, 0, 0
    best_state = {k: v.clone() for k, v in model.state_dict().items()}
    report = FitReport(0, 0, math.inf)
    for epoch in range(1, epochs + 1):
        t0 = time.perf_counter()
        model.train()
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for b in range(batches):
            idx = perm[b * batch_size:(b + 1) * batch_size]
            opt.zero_grad()
            batch_loss = crit(model(batch_x(train, idx.numpy())), y[idx]) / len(idx)
            batch_loss.backward()
            opt.step()
            total += batch_loss.item() * len(idx)
            if progress is not None:
                seen = min(n, (b + 1) * batch_size)
                progress(ProgressEvent(name, epoch, epochs, b + 1, batches, total / seen))
        model.eval()
        with torch.inference_mode():
            val_loss = float(sum(
                float(crit(model(batch_x(val, slice(i, i + 1024))), yv[i:i + 1024]))
                for i in range(0, len(val), 1024)
            ) / max(1, len(val)))
        train_loss = total / n
        report.history.append({"epoch": epoch, "train_loss": train_loss, "val_loss": val_loss,
                               "seconds": time.perf_counter() - t0})
        report.epochs_run = epoch
        if progress is not None:
            progress(ProgressEvent(name, epoch, epochs, batches, batches, train_loss, val_loss))
        if val_loss < best:
            best, best_epoch, bad = val_loss, epoch, 0
            best_state = {k: v.clone() for k, v in model.state_dict().items()}
        else:
            bad += 1
            if bad >= patience:
                break
    model.load_state_dict(best_state)
    model.eval()
    report.best_epoch, report.best_val_loss = best_epoch, best
    return report


def _subsample(ws: WindowSet, limit: int | None, seed: int) -> WindowSet:
    if limit is None or len(ws) <= limit:
        return ws
    idx = np.sort(np.random.default_rng(seed).choice(len(ws), size=limit, replace=False))
    return ws.subset(idx)


def metric_row(split: str, model: str, y: np.ndarray, y_hat: np.ndarray, threshold: float,
               run: str = "all", predictor: str = "network") -> dict[str, Any]:
    """One row of the metrics CSV: ``model`` (slip or skid) estimated by ``predictor`` on the
    windows ``y`` of one split (``run``: one run's windows, or all)."""
    if model == "slip":
        s = slip_metrics(y, y_hat, threshold)
        row = {"mae": s["mae"], "mae_unit": "pct", "smape_pct": s["smape_pct"],
               "f1_pct": s["f1_pct"], "accuracy_pct": math.nan, "f1_threshold": threshold}
    else:
        k = skid_metrics(y, y_hat)
        row = {"mae": k["mae"], "mae_unit": "mm/s", "smape_pct": k["smape_pct"],
               "f1_pct": math.nan, "accuracy_pct": k["accuracy_pct"], "f1_threshold": math.nan}
    return {"split": split, "model": model, "n_windows": len(y), **row, "run": run,
            "predictor": predictor}


def metrics_rows(split: str, slip_y: np.ndarray, slip_hat: np.ndarray, skid_y: np.ndarray,
                 skid_hat: np.ndarray, threshold: float) -> list[dict[str, Any]]:
    """Two rows (slip, skid) of the metrics CSV for one split, the networks' estimates."""
    return [metric_row(split, "slip", slip_y, slip_hat, threshold),
            metric_row(split, "skid", skid_y, skid_hat, threshold)]


def _split_rows(split: str, model: str, ws: WindowSet, estimates: dict[str, np.ndarray],
                threshold: float) -> list[dict[str, Any]]:
    """Rows for every predictor's ``estimates`` of one split's windows: all windows, and each
    run's on its own when the split has several runs. The test-mean constant is each group's
    own mean. Runs are named by their labels (:func:`run_labels`)."""
    # runs in the order of their first window, each its pieces' windows (by piece index:
    # no string per window)
    pieces, first = np.unique(ws.piece, return_index=True)
    by_run: dict[str, list[int]] = {}
    for p in pieces[np.argsort(first)]:
        by_run.setdefault(ws.names[p], []).append(int(p))
    groups = [("all", np.ones(len(ws), dtype=bool))] if len(by_run) != 1 else []
    groups += [(r, np.isin(ws.piece, ps)) for r, ps in by_run.items()]
    if len(by_run) > 1 and split == "val":
        groups = groups[:1]
    out = []
    for run, sel in groups:
        y = ws.y[sel].astype(np.float64)
        for predictor, y_hat in estimates.items():
            hat = np.full(len(y), y.mean()) if predictor == "test-mean" else y_hat[sel]
            out.append(metric_row(split, model, y, hat, threshold, run, predictor))
    return out


def window_sets(cfg: TrainConfig, train_rows: list[RunRows], val_rows: list[RunRows],
                test_rows: list[RunRows], extra_rows: list[RunRows] | None = None, *,
                n_features: tuple[int, int] | None = None,
                ) -> dict[str, dict[str, WindowSet]]:
    """Each model's (slip, skid) train, val and test windows as :func:`train_estimators` fits
    and scores them (the training windows sampled down to ``max_train_windows`` by ``seed``).
    With ``extra_rows`` (``data.extra_train``'s runs) also ``extra_train``: the windows of
    those runs that join the networks' training, ``data.extra_share`` of the two together
    (:func:`_extra_windows`); the real ones are then sampled down to ``(1 - extra_share)``
    of ``max_train_windows``. ``n_features``: the slip and skid models' numbers of feature
    columns, if the rows hold more than ``cfg.inputs`` gives (a probe of inputs no input set
    has yet)."""
    stride = cfg.period_samples
    sets: dict[str, dict[str, WindowSet]] = {}
    share = cfg.data.extra_share if extra_rows else None
    limit = cfg.max_train_windows
    if share is not None and limit is not None:
        limit = max(1, round(limit * (1.0 - share)))
    n_slip, n_skid = n_features or (len(slip_features(cfg.inputs)), len(skid_features(cfg.inputs)))
    for target, model_name, n_feat in (("s_v", "slip", n_slip), ("sigma_v_mps", "skid", n_skid)):
        sets[model_name] = {
            "train": _subsample(build_windows(train_rows, target, n_feat, cfg.window, cfg.rate_hz),
                                limit, cfg.seed),
            "val": build_windows(val_rows, target, n_feat, cfg.window, cfg.rate_hz, stride),
            "test": build_windows(test_rows, target, n_feat, cfg.window, cfg.rate_hz, stride),
        }
        for split, split_rows in (("train", train_rows), ("val", val_rows)):
            if len(sets[model_name][split]) == 0:
                names = ", ".join(f"{r.name} ({len(r)} rows)" for r in split_rows)
                tail = (f"; with no data.val runs, the last {cfg.data.val_tail_fraction:g} of "
                        "each training run validates" if not cfg.data.val and not
                        cfg.data.split else "")
                raise DataError(
                    f"no {split} windows for the {model_name} model: the {split} runs ({names}) "
                    f"have no {cfg.window}-sample stretch with features and a {target} label "
                    f"(robot moving, no gap){tail}"
                )
        if extra_rows and share is not None:
            sets[model_name]["extra_train"] = _extra_windows(
                build_windows(extra_rows, target, n_feat, cfg.window, cfg.rate_hz),
                len(sets[model_name]["train"]), share, cfg.seed, model_name)
    return sets


def _extra_windows(extra: WindowSet, n_real: int, share: float, seed: int,
                   model_name: str) -> WindowSet:
    """``extra``'s windows sampled (without replacement, by ``seed``) so that they are
    ``share`` of them and the ``n_real`` real ones together; fewer than that is a DataError
    naming ``data.extra_share`` (never a smaller share than asked, silently)."""
    need = round(n_real * share / (1.0 - share))
    if len(extra) < need:
        raise DataError(f"data.extra_share: {share:g} of the {model_name} model's training "
                        f"windows beside its {n_real} real ones needs {need} windows of the "
                        f"data.extra_train runs, which have {len(extra)}: lower extra_share "
                        "or add runs")
    # a stream of its own: the real windows' sample (by seed) does not move with it
    rng = np.random.default_rng([seed, 1])
    return extra.subset(np.sort(rng.choice(len(extra), size=need, replace=False)))


def fit_confidence(skid: dict[str, WindowSet], scaler: Scaler,
                   seed: int) -> tuple[WindowDensity, dict[str, dict[str, float]]]:
    """The OOD score's fit (reference windows from the skid model's training windows, threshold
    from its validation windows) and its scores' median and 99th percentile on val and test."""

    def texture(x: np.ndarray) -> np.ndarray:
        return window_summaries(x, scaler.x_mean, scaler.x_std)

    confidence = WindowDensity.fit_summaries(map_windows(skid["train"], texture),
                                             map_windows(skid["val"], texture),
                                             scaler.x_mean, scaler.x_std, seed)
    ood = {split: {"median": float(np.median(sc)), "q99": float(np.quantile(sc, 0.99))}
           for split in ("val", "test") if len(skid[split])
           for sc in [confidence.summary_scores(map_windows(skid[split], texture))]}
    return confidence, ood


def train_estimators(
    cfg: TrainConfig,
    train_rows: list[RunRows],
    val_rows: list[RunRows],
    test_rows: list[RunRows],
    data_hash: str,
    progress: ProgressFn | None = None,
    extra_rows: list[RunRows] | None = None,
) -> tuple[Checkpoint, pd.DataFrame, dict[str, FitReport], dict[str, dict[str, int]]]:
    """Fit both models on already-loaded rows; returns the checkpoint (not yet saved), the
    metrics table, the fit reports and the window counts. ``extra_rows`` (joint training,
    ``data.extra_train``): runs whose windows join the networks' training windows only; the
    scalers, baselines, constants and the OOD fit are the real training windows'."""
    stride = cfg.period_samples
    sets = window_sets(cfg, train_rows, val_rows, test_rows, extra_rows)
    # what the networks train on: the real training windows and the extra runs' after them
    net_sets = {m: {**s, "train": s["train"].join(s["extra_train"])} if "extra_train" in s
                else s for m, s in sets.items()}
    counts = {m: {k: len(v) for k, v in s.items()} for m, s in sets.items()}
    old_threads = torch.get_num_threads()
    torch.set_num_threads(cfg.threads)
    try:
        scalers = {m: Scaler.fit(sets[m]["train"]) for m in sets}
        features: dict[str, tuple[str, ...]] = {"slip": slip_features(cfg.inputs),
                                                "skid": skid_features(cfg.inputs)}
        for m, feature_names in features.items():
            flat = constant_columns(sets[m]["train"], feature_names)
            if flat:  # trained anyway (centred only), but never silently
                warnings.warn(f"{m} model: the training data's {', '.join(flat)} never "
                              f"var{'ies' if len(flat) == 1 else 'y'} (all constant: a sensor "
                              "not logged?); the model learns nothing from "
                              f"{'it' if len(flat) == 1 else 'them'}",
                              DegenerateInputWarning, stacklevel=2)
        starts = check_member_starts(cfg)  # a bad entry refused before any member trains
        trained = [_fit_member(cfg, net_sets, scalers, i, progress)
                   for i in range(cfg.members)]
        reports = trained[0][2]
        slip: SlipNet | Ensemble = trained[0][0]
        skid: SkidNet | Ensemble = trained[0][1]
        if cfg.members > 1:
            slip, skid = Ensemble([t[0] for t in trained]), Ensemble([t[1] for t in trained])
        nets: dict[str, nn.Module] = {"slip": slip, "skid": skid}
        fitted: dict[str, dict[str, Predictor]] = {m: {} for m in sets}

        def summarise_windows(x: np.ndarray) -> np.ndarray:  # per window: chunks stream
            return window_summary(x, cfg.rate_hz)

        kinds = [kind for kind in BASELINE_KINDS if kind in cfg.baselines]
        for m in sets if kinds else ():
            summary = map_windows(sets[m]["train"], summarise_windows)
            for kind in kinds:
                fitted[m][kind] = fit_baseline(kind, summary,
                                               sets[m]["train"].y.astype(np.float64), cfg.seed)
        rows: list[dict[str, Any]] = []
        for split in ("val", "test"):
            if len(sets["slip"][split]) == 0 and len(sets["skid"][split]) == 0:
                continue
            for m in ("slip", "skid"):
                ws = sets[m][split]
                estimates = {"network": predict(nets[m], scalers[m], ws)}
                if cfg.members > 1:  # each member alone: what the averaging gains
                    for i, (member_slip, member_skid, _) in enumerate(trained):
                        member = member_slip if m == "slip" else member_skid
                        estimates[f"{MEMBER_PREFIX}{i}"] = predict(member, scalers[m], ws)
                if "constants" in cfg.baselines:
                    estimates.update(constant_predictions(
                        sets[m]["train"].y.astype(np.float64), ws.y.astype(np.float64)))
                if fitted[m]:
                    summary = map_windows(ws, summarise_windows)
                    estimates.update({k: b.predict(summary) for k, b in fitted[m].items()})
                rows += _split_rows(split, m, ws, estimates, cfg.slip_f1_threshold)
        # the OOD score: reference windows from training, threshold from validation
        confidence, ood = fit_confidence(sets["skid"], scalers["skid"], cfg.seed)
    finally:
        torch.set_num_threads(old_threads)
    metrics = pd.DataFrame(rows)
    ckpt = Checkpoint(
        slip=slip, skid=skid, slip_scaler=scalers["slip"], skid_scaler=scalers["skid"],
        robot=robot_geometry(cfg.profile), rate_hz=cfg.rate_hz, window=cfg.window,
        period_samples=stride, data_sha256=data_hash,
        slip_features=features["slip"], skid_features=features["skid"],
        extra={
            "pad_start": cfg.pad_start,
            "train_config": portable_dump(cfg),
            "windows": counts,
            "runs": {"train": [r.name for r in train_rows], "val": [r.name for r in val_rows],
                     "test": [r.name for r in test_rows],
                     **({"extra_train": [r.name for r in extra_rows]} if extra_rows else {})},
            "label_sources": sorted({r.label_source
                                     for r in train_rows + val_rows + (extra_rows or [])}),
            "trainable_parameters": {"slip": trainable_parameters(slip),
                                     "skid": trainable_parameters(skid)},
            "fit": _fit_record(reports),
            **({"members": cfg.members,
                "members_fit": [_fit_record(t[2]) for t in trained]}
               if cfg.members > 1 else {}),
            **({"member_starts": starts} if starts else {}),
            "metrics": rows,
            "ood_scores": ood,
        },
        confidence=confidence,
    )
    return ckpt, metrics, reports, counts


#: the predictor name of an ensemble member's own rows in the metrics CSV (+ its index)
MEMBER_PREFIX = "network-member-"


def _fit_record(reports: dict[str, FitReport]) -> dict[str, dict[str, float]]:
    """What a checkpoint records of each model's fit."""
    return {m: {"epochs_run": r.epochs_run, "best_epoch": r.best_epoch,
                "best_val_loss": r.best_val_loss, "seconds_per_epoch": r.seconds_per_epoch}
            for m, r in reports.items()}


def _fit_member(cfg: TrainConfig, sets: dict[str, dict[str, WindowSet]],
                scalers: dict[str, Scaler], member: int, progress: ProgressFn | None,
                ) -> tuple[SlipNet, SkidNet, dict[str, FitReport]]:
    """Member ``member`` of the ensemble (0 alone when ``cfg.members`` is 1): both networks
    trained with the seed ``cfg.seed + member`` (initial weights, unless init_checkpoint,
    and batch order) on the shared windows and scalers."""
    seed = cfg.seed + member
    tagged = progress
    if progress is not None and cfg.members > 1:
        def tagged(ev: ProgressEvent, report: ProgressFn = progress) -> None:
            report(dataclasses.replace(ev, member=member))
    torch.manual_seed(seed)
    slip = SlipNet(input_arch(SlipArch(), cfg))
    torch.manual_seed(seed + 1)
    skid = SkidNet(input_arch(SkidArch(), cfg))
    if cfg.init_checkpoint is not None:
        start_from(cfg, slip, skid, member)
    reports = {
        "slip": fit_model("slip", slip, sets["slip"]["train"], sets["slip"]["val"],
                          scalers["slip"], cfg.slip_batch_size, cfg.epochs, cfg.patience,
                          cfg.learning_rate, seed, tagged, cfg.loss),
        "skid": fit_model("skid", skid, sets["skid"]["train"], sets["skid"]["val"],
                          scalers["skid"], cfg.skid_batch_size, cfg.epochs, cfg.patience,
                          cfg.learning_rate, seed, tagged, cfg.loss),
    }
    return slip, skid, reports


def input_arch(arch: ArchT, cfg: TrainConfig) -> ArchT:
    """Table 1's architecture ``arch`` with one input channel per input of ``cfg.inputs``
    (the paper's: 10 slip, 11 skid features, Table 1 as printed)."""
    names = slip_features(cfg.inputs) if isinstance(arch, SlipArch) else skid_features(cfg.inputs)
    return dataclasses.replace(arch, n_features=len(names))


def check_member_starts(cfg: TrainConfig) -> list[dict[str, Any]]:
    """With a list of ``init_checkpoint`` entries (one per member): every entry loaded into
    networks of this config's architecture before any member trains, so a bad one is refused
    at once (naming ``init_checkpoint[k]``), not after the members before it; returns what
    the checkpoint records of each member's start (its file's name and SHA-256). Empty for a
    single path or none (that start is checked where member 0 starts, as always)."""
    if not isinstance(cfg.init_checkpoint, list):
        return []
    starts = []
    for member in range(cfg.members):
        # throwaway networks: the members' own are built after torch.manual_seed(their seed)
        ckpt = start_from(cfg, SlipNet(input_arch(SlipArch(), cfg)),
                          SkidNet(input_arch(SkidArch(), cfg)), member)
        starts.append({"member": member, "name": Path(str(ckpt.path)).name,
                       "sha256": ckpt.file_sha256})
    return starts


def start_from(cfg: TrainConfig, slip: SlipNet, skid: SkidNet, member: int = 0) -> Checkpoint:
    """Load the weights member ``member`` starts from (``cfg.init_checkpoint``, or its entry
    ``member`` when it is a list) into ``slip`` and ``skid`` (fine-tuning); returns the
    checkpoint read. A checkpoint for another robot geometry, rate, window, inputs or
    architecture is a ConfigError naming the field (and the entry)."""
    start = cfg.member_start(member)
    if start is None:
        raise ConfigError("init_checkpoint: none given, so there is no start to load")
    field_name, path = start
    where = f"{field_name}: {path}"
    try:
        ckpt = load_checkpoint(Path(path))
        check_compatible(ckpt, cfg.profile)
    except ModelError as exc:  # a ModelError names the file already
        raise ConfigError(f"{field_name}: {exc}") from None
    if ckpt.members > 1:
        raise ConfigError(f"{where}: a deep ensemble of {ckpt.members} members; fine-tuning "
                          "starts from one network per model (train it with members: 1)")
    theirs_inputs = input_set_of(ckpt.slip_features, ckpt.skid_features)
    if theirs_inputs != cfg.inputs:
        raise ConfigError(f"{where}: trained with inputs {theirs_inputs or 'of its own'} "
                          f"({len(ckpt.skid_features)} skid features), this config has inputs "
                          f"{cfg.inputs} ({len(skid_features(cfg.inputs))}): a network cannot "
                          "start from weights for other inputs; pretrain one with "
                          f"inputs: {cfg.inputs}")
    for name, mine, theirs in (("rate_hz", cfg.rate_hz, ckpt.rate_hz),
                               ("window", cfg.window, ckpt.window)):
        if not math.isclose(float(mine), float(theirs)):
            raise ConfigError(f"{where}: trained with {name} {theirs:g}, this config has "
                              f"{mine:g}")
    for name, net, src in (("slip", slip, ckpt.slip), ("skid", skid, ckpt.skid)):
        try:
            net.load_state_dict(src.state_dict())
        except RuntimeError as exc:  # another architecture: tensor names or shapes differ
            first = str(exc).strip().splitlines()[-1].strip()
            raise ConfigError(f"{where}: its {name} network is not this package's "
                              f"architecture ({first})") from None
    return ckpt


def summarise(metrics: pd.DataFrame, over: str = "run") -> pd.DataFrame:
    """Mean and spread of every metric of the test rows over the runs (in cross-validation,
    the folds): one row per (model, predictor) with ``<metric>_mean``, ``<metric>_std``
    (sample standard deviation, ddof 1), ``n`` and, where the training-mean constant was
    evaluated, ``mae_below_train_mean`` (on how many runs the predictor's MAE is lower)."""
    test = metrics[(metrics["split"] == "test") & (metrics["run"] != "all")]
    out = []
    for (model, predictor), g in test.groupby(["model", "predictor"], sort=False):
        row: dict[str, Any] = {"model": model, "predictor": predictor, over + "s": len(g),
                               "mae_unit": g["mae_unit"].iloc[0], **_mean_and_sd(g)}
        ref = test[(test["model"] == model) & (test["predictor"] == "train-mean")]
        if len(ref) == len(g):
            below = g["mae"].to_numpy() < ref.set_index("run").loc[g["run"], "mae"].to_numpy()
            row["mae_below_train_mean"] = int(below.sum())
        out.append(row)
    return pd.DataFrame(out)


#: the metrics CSV's columns that :func:`summarise` and :func:`summarise_seeds` spread
METRIC_COLUMNS: tuple[str, ...] = ("mae", "smape_pct", "f1_pct", "accuracy_pct")


def _mean_and_sd(group: pd.DataFrame) -> dict[str, float]:
    """``<metric>_mean`` and ``<metric>_std`` (sample standard deviation, ddof 1; NaN for
    one row) of every metric column over the group's rows."""
    out: dict[str, float] = {}
    for col in METRIC_COLUMNS:
        out[f"{col}_mean"] = float(group[col].mean())
        out[f"{col}_std"] = float(group[col].std(ddof=1)) if len(group) > 1 else math.nan
    return out


def summarise_seeds(per_seed: pd.DataFrame) -> pd.DataFrame:
    """Mean and spread over the training seeds: one row per (split, model, predictor, run)
    of the per-seed metrics (column ``seed``) with ``seeds`` (how many), ``n_windows`` (the
    same for every seed: the validation and test windows do not depend on it), ``mae_unit``
    and ``<metric>_mean``, ``<metric>_std`` (sample standard deviation, ddof 1)."""
    out = []
    keys = ["split", "model", "predictor", "run"]
    for key, g in per_seed.groupby(keys, sort=False):
        out.append({**dict(zip(keys, key, strict=True)), "seeds": int(g["seed"].nunique()),
                    "n_windows": int(g["n_windows"].iloc[0]),
                    "mae_unit": g["mae_unit"].iloc[0], **_mean_and_sd(g)})
    return pd.DataFrame(out)


def _write_together(frames: list[tuple[pd.DataFrame, Path]],
                    checkpoint: tuple[Checkpoint, Path] | None = None) -> None:
    """All the files or none: each written beside its target (:mod:`ssmr_cli.runs.atomic`),
    then all renamed, the checkpoint first."""
    with contextlib.ExitStack() as stack:
        for frame, path in frames:
            frame.to_csv(stack.enter_context(atomic_path(path)), index=False,
                         float_format="%.4f")
        if checkpoint is not None:
            checkpoint[0].save(stack.enter_context(atomic_path(checkpoint[1])))


def _check_outputs(cfg: TrainConfig) -> tuple[dict[str, Path], list[Path]]:
    """The output paths by field, checked (:func:`_check_output`), and the folders made."""
    paths = {"out.metrics_csv": Path(cfg.out.metrics_csv),
             "out.summary_csv": cfg.out.summary_path}
    if cfg.seeds:
        paths["out.seeds_csv"] = cfg.out.seeds_path
        paths["out.seeds_summary_csv"] = cfg.out.seeds_summary_path
    if cfg.cross_validation == "none" and cfg.out.checkpoint is not None:
        paths["out.checkpoint"] = Path(cfg.out.checkpoint)
    reads = [f for run in _runs_read(cfg) for f in (run / LOG_FILE, run / META_FILE)]
    for name, path in paths.items():
        check_output(path, name, reads, cfg.out.allow_package_write)
    seen: dict[Path, str] = {}
    for name, path in paths.items():
        if path.resolve() in seen:
            raise ConfigError(f"out: {seen[path.resolve()]} and {name} are the same file")
        seen[path.resolve()] = name
    made: list[Path] = []
    try:
        for name, path in paths.items():
            made += _check_output(path, name, cfg.out.overwrite)
    except BaseException:
        _remove_empty(made)
        raise
    return paths, made


def _runs_read(cfg: TrainConfig) -> list[Path]:
    """The run folders training reads (those the data patterns find now; a pattern that
    finds none is reported where the runs are assigned)."""
    found: list[Path] = []
    for patterns in (cfg.data.train, cfg.data.val, cfg.data.test, cfg.data.extra_train):
        with contextlib.suppress(DataError, ConfigError):
            found += find_runs(patterns) if patterns else []
    return found


@contextlib.contextmanager
def _outputs(cfg: TrainConfig) -> Iterator[dict[str, Path]]:
    """The checked output paths; if the block fails (an error, Ctrl-C), the folders made for
    them are removed again while empty."""
    paths, made = _check_outputs(cfg)
    try:
        yield paths
    except BaseException:
        _remove_empty(made)
        raise


@dataclass(frozen=True)
class FoldDone:
    """Reported after each fold of a cross-validation, once its rows are on disk: the fold's
    position (1-based) of ``folds``, the run it left out and its metrics rows."""

    fold: int
    folds: int
    run: str
    metrics: pd.DataFrame


FoldFn = Callable[[FoldDone], None]


def run_cross_validation(cfg: TrainConfig, progress: ProgressFn | None = None,
                         on_fold: FoldFn | None = None) -> CrossValidationResult:
    """Leave one run out over ``data.train``: for each run, train on the others (the last
    ``val_tail_fraction`` of each validates) and test on it. After each fold the metrics CSV
    holds every fold finished so far (column ``fold``: the run left out), so a run stopped
    part-way keeps its finished folds; at the end it is written again with the summary CSV
    (:func:`summarise`), both together. ``on_fold`` is called after each fold's rows are
    written. Keeps no model."""
    with _outputs(cfg) as paths:
        return _cross_validate(cfg, paths, progress, on_fold)


def _cross_validate(cfg: TrainConfig, paths: dict[str, Path], progress: ProgressFn | None,
                    on_fold: FoldFn | None = None) -> CrossValidationResult:
    runs, _, _ = assign_runs(cfg.data)
    if len(runs) < 2:
        raise ConfigError(f"cross_validation: leave-one-run-out needs at least 2 runs in "
                          f"data.train, got {len(runs)}")
    extra = assign_extra_runs(cfg.data, runs)  # in every fold's training, never a fold
    labels = dict(zip(runs + extra, run_labels(runs + extra), strict=True))
    rows = _load(runs, cfg, labels)
    extra_rows = _load(extra, cfg, labels) if extra else None
    frames = []
    for k, held_out in enumerate(rows):
        pieces = [split_run_rows(r, cfg.data.val_tail_fraction)
                  for j, r in enumerate(rows) if j != k]
        _, metrics, _, _ = train_estimators(
            cfg, [p[0] for p in pieces], [p[1] for p in pieces], [held_out],
            data_sha256([f for j, f in enumerate(runs) if j != k] + extra), progress,
            extra_rows)
        frames.append(metrics.assign(fold=held_out.name))
        # the folds so far on disk at once: a fold takes minutes on real runs, and an
        # interrupted cross-validation should keep what it finished
        _write_together([(pd.concat(frames, ignore_index=True), paths["out.metrics_csv"])])
        if on_fold is not None:
            on_fold(FoldDone(k + 1, len(rows), held_out.name, frames[-1]))
    metrics = pd.concat(frames, ignore_index=True)
    summary = summarise(metrics, "fold")
    _write_together([(metrics, paths["out.metrics_csv"]), (summary, paths["out.summary_csv"])])
    return CrossValidationResult(paths["out.metrics_csv"], paths["out.summary_csv"], metrics,
                                 summary)


def run_training(cfg: TrainConfig, progress: ProgressFn | None = None) -> TrainResult:
    """Load and split the runs, train, write the checkpoint and the metrics CSV (and, with
    several test runs, the summary CSV over them). With several ``seeds``, train once per
    seed on the same windows: the checkpoint and those CSVs are the first seed's, and the
    per-seed metrics and their spread (:func:`summarise_seeds`) go to ``out.seeds_csv`` and
    ``out.seeds_summary_csv``. Runs are recorded by their labels (:func:`run_labels`) and the
    config with paths relative to its file (:func:`portable_dump`): nothing written names a
    folder of this machine. The run folders must exist:
    ``data.imports`` is the caller's to run first (``ssmr train`` does, with
    :func:`ssmr_cli.interchange.warthog.run_imports`). Cross-validation configs go to
    :func:`run_cross_validation`."""
    if cfg.cross_validation != "none":
        raise ConfigError("cross_validation: this config cross-validates; use "
                          "run_cross_validation (ssmr train does)")
    with _outputs(cfg) as paths:
        return _train(cfg, paths, progress)


def load_splits(cfg: TrainConfig,
                ) -> tuple[list[RunRows], list[RunRows], list[RunRows], str, list[RunRows]]:
    """The train, val and test rows as :func:`run_training` trains on them (with no data.val
    runs, the last ``val_tail_fraction`` of each training run validates), the training
    data's hash (:func:`data_sha256`, the extra runs' included) and the rows of
    ``data.extra_train``'s runs (joint training; empty without it)."""
    train_f, val_f, test_f = assign_runs(cfg.data)
    extra_f = assign_extra_runs(cfg.data, train_f + val_f + test_f)
    every = train_f + val_f + test_f + extra_f
    labels = dict(zip(every, run_labels(every), strict=True))
    train_rows = _load(train_f, cfg, labels)
    if val_f:
        val_rows = _load(val_f, cfg, labels)
    else:
        pieces = [split_run_rows(r, cfg.data.val_tail_fraction) for r in train_rows]
        train_rows = [p[0] for p in pieces]
        val_rows = [p[1] for p in pieces]
    test_rows = _load(test_f, cfg, labels) if test_f else []
    extra_rows = _load(extra_f, cfg, labels) if extra_f else []
    return (train_rows, val_rows, test_rows, data_sha256(train_f + val_f + extra_f),
            extra_rows)


def refit_confidence(cfg: TrainConfig, ckpt: Checkpoint) -> Checkpoint:
    """``ckpt`` with the confidence fit (the OOD score, :func:`fit_confidence`) that
    :func:`run_training` with ``cfg`` stores, fitted on the same windows as its networks: the
    weights, scalers and every other field stay as they are. A checkpoint that is not what
    ``cfg`` trains (another data hash, or skid scaler moments that the windows do not give)
    is a DataError: its confidence fit would describe other data."""
    train_rows, val_rows, test_rows, data_hash, extra_rows = load_splits(cfg)
    where = str(ckpt.path) if ckpt.path else "the checkpoint"
    if data_hash != ckpt.data_sha256:
        raise DataError(f"{where}: trained on other data (data_sha256 {ckpt.data_sha256[:12]}, "
                        f"this config's runs {data_hash[:12]}): no confidence fit for it here")
    seed = cfg.training_seeds[0]
    sets = window_sets(cfg.model_copy(update={"seed": seed}), train_rows, val_rows, test_rows,
                       extra_rows or None)
    if Scaler.fit(sets["skid"]["train"]) != ckpt.skid_scaler:
        raise DataError(f"{where}: its skid scaler is not this config's training windows' "
                        "(another window, rate or max_train_windows?)")
    confidence, ood = fit_confidence(sets["skid"], ckpt.skid_scaler, seed)
    return dataclasses.replace(ckpt, confidence=confidence, path=None, file_sha256=None,
                               extra={**ckpt.extra, "ood_scores": ood})


def _train(cfg: TrainConfig, paths: dict[str, Path], progress: ProgressFn | None) -> TrainResult:
    ckpt_path, metrics_path = paths["out.checkpoint"], paths["out.metrics_csv"]
    train_rows, val_rows, test_rows, data_hash, extra_rows = load_splits(cfg)
    trained = []
    for seed in cfg.training_seeds:
        tagged = progress
        if progress is not None and cfg.seeds:
            def tagged(ev: ProgressEvent, seed: int = seed,
                       report: ProgressFn = progress) -> None:
                report(dataclasses.replace(ev, seed=seed))
        trained.append(train_estimators(cfg.model_copy(update={"seed": seed}), train_rows,
                                        val_rows, test_rows, data_hash, tagged,
                                        extra_rows or None))
    ckpt, metrics, reports, counts = trained[0]
    frames = [(metrics, metrics_path)]
    summary = summarise(metrics) if len(test_rows) > 1 else None
    if summary is not None:
        frames.append((summary, paths["out.summary_csv"]))
    per_seed = seeds_summary = None
    if cfg.seeds:
        per_seed = pd.concat([t[1].assign(seed=s) for s, t in zip(cfg.seeds, trained,
                                                                     strict=True)],
                             ignore_index=True)
        per_seed = per_seed[["seed", *(c for c in per_seed.columns if c != "seed")]]
        seeds_summary = summarise_seeds(per_seed)
        frames += [(per_seed, paths["out.seeds_csv"]),
                   (seeds_summary, paths["out.seeds_summary_csv"])]
    _write_together(frames, (ckpt, ckpt_path))
    ckpt.path = ckpt_path
    return TrainResult(ckpt, ckpt_path, metrics_path, metrics, reports, counts, summary,
                       paths["out.summary_csv"] if summary is not None else None,
                       per_seed, seeds_summary, paths.get("out.seeds_csv"),
                       paths.get("out.seeds_summary_csv"))
