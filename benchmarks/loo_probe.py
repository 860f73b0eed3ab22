"""Do the measured wheel speeds carry the slip? A cheap probe with the non-deep predictors.

The leave-one-run-out folds of ``configs/train/warthog-grass-cv.yaml`` (the six real DRIVE
Warthog grass runs; the same windows, label filters, validation tails and training-window
sample, built by the package's own per-fold code: ``ssmr_cli.estimation.train.window_sets``)
scored for the boosted trees (L1) and ridge, on three input sets:

- ``paper``: Section V's inputs (commands, attitude, angular rates, specific forces; the
  skid model also the change of yaw), as ``ssmr train`` uses them by default;
- ``paper+wheels``: the same plus the no-slip body velocity measured by the wheel encoders
  in each cycle (``v_wheel_mps``, ``w_wheel_radps``: Eqs. 11 and 15 from the measured wheel
  speeds), ``inputs: paper+wheels`` of a training config;
- ``paper+wheels+errors``: ``paper+wheels`` windows whose summaries also hold the command
  minus the measured velocity (``v_cmd - v_wheel``, ``w_cmd - w_wheel``) row by row, for the
  trees, which split on one input at a time (a network gets the difference from the two
  inputs by one weight; no training config has this set);
- ``paper+wheels, 1.1 s late``: ``paper+wheels`` with each window's wheel inputs those of
  11 rows (1.1 s) earlier. The importer interpolates a DRIVE log's wheel speeds linearly
  between their refresh points (0.25 s apart at the median, up to 1.05 s where a wheel held
  its value), so a row's wheel value can lean on a reading up to 1.05 s later, which a live
  robot would not have yet; 1.1 s late, every wheel value is one the robot had: what is left
  of the gain is not look-ahead;
- ``paper+motor currents``: the paper's inputs plus each side's motor current (A), which
  the DRIVE CSVs log (``left_wheel_current``, ``right_wheel_current``; refreshed about once
  a second) and the importer does not carry into the log (no input set has them): read from
  the CSV, each row takes the last value logged at or before its time (what a live robot
  would have); a current is the side's drive torque, which the ground's resistance shapes;
- ``paper+motor currents+voltages``: the same plus each side's motor voltage (V).

Each predictor sees the window summaries ``ssmr train``'s baselines see (last value, mean of
the last second, window mean and standard deviation per input). Prints, per input set,
predictor and model (slip in pp, skid in mm/s), the test MAE of each fold's left-out run,
their mean, and the validation MAE (the last 20 % of each training run: what a choice may
look at). Run from the repository root (a few minutes: 48 tree fits)::

    python benchmarks/loo_probe.py [--csv runs/models/warthog-grass-loo-probe.csv]

The runs are imported first if their folders are missing (as ``ssmr train`` does).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from ssmr_cli.config.train import TrainConfig
from ssmr_cli.estimation.baselines import constant_predictions, fit_baseline, window_summary
from ssmr_cli.estimation.dataset import RunRows, WindowSet, map_windows, split_run_rows
from ssmr_cli.estimation.features import skid_features, slip_features
from ssmr_cli.estimation.train import _load, assign_runs, load_train_config, window_sets
from ssmr_cli.interchange.warthog import run_imports
from ssmr_cli.runs.reader import run_labels

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "train" / "warthog-grass-cv.yaml"
#: (probe name, training config inputs, with the command-minus-measured summaries, rows the
#: wheel inputs are delayed by)
VARIANTS = (("paper", "paper", False, 0), ("paper+wheels", "paper+wheels", False, 0),
            ("paper+wheels+errors", "paper+wheels", True, 0),
            ("paper+wheels, 1.1 s late", "paper+wheels", False, 11),
            ("paper+motor currents", "paper", False, 0),
            ("paper+motor currents+voltages", "paper", False, 0))
#: the DRIVE CSV columns a probe reads besides the run folders (by probe name)
CSV_INPUTS = {
    "paper+motor currents": ("left_wheel_current", "right_wheel_current"),
    "paper+motor currents+voltages": ("left_wheel_current", "right_wheel_current",
                                      "left_wheel_voltage", "right_wheel_voltage"),
}
WHEEL_INPUTS = ("v_wheel_mps", "w_wheel_radps")
SCALE = {"slip": 100.0, "skid": 1000.0}


def summaries(ws: WindowSet, rate_hz: float, errors: bool, names: tuple[str, ...],
              lag: int = 0) -> npt.NDArray[np.float64]:
    """The baselines' window summaries, with (``errors``) those of the command minus the
    measured no-slip velocity appended; ``lag``: the wheel inputs of each row replaced by
    those ``lag`` rows earlier (the window's first rows repeat its first value)."""
    def one(x: npt.NDArray[np.float32]) -> npt.NDArray[np.float64]:
        if lag:
            x = x.copy()
            for c in (names.index(n) for n in WHEEL_INPUTS):
                x[:, lag:, c] = x[:, :-lag, c].copy()
                x[:, :lag, c] = x[:, :1, c]
        if errors:
            v, w = (x[:, :, names.index(a)] - x[:, :, names.index(b)]
                    for a, b in (("v_cmd_mps", "v_wheel_mps"), ("w_cmd_radps", "w_wheel_radps")))
            x = np.concatenate([x, np.stack([v, w], axis=2)], axis=2)
        return window_summary(x, rate_hz)
    return map_windows(ws, one)


def last_logged(t_csv: npt.NDArray[np.float64], value: npt.NDArray[np.float64],
                t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """A CSV column (repeating its sensor's last value between refreshes) at times ``t``:
    the value logged at or before each time (NaN before the first row)."""
    i = np.searchsorted(t_csv, t, side="right") - 1
    return np.where(i >= 0, value[np.clip(i, 0, None)], np.nan)


def with_csv_inputs(rows: list[RunRows], csvs: list[Path],
                    columns: tuple[str, ...]) -> list[RunRows]:
    """Each run's rows with ``columns`` of its DRIVE CSV inserted after the slip inputs (before
    the skid model's change of yaw, so the slip model's inputs stay the first columns)."""
    out = []
    for r, csv in zip(rows, csvs, strict=True):
        raw = pd.read_csv(csv, usecols=["t_s", *columns])
        t_csv = raw["t_s"].to_numpy(float)
        t = r.t_s + t_csv[0]  # the importer's log times start at the CSV's first row
        extra = np.column_stack([last_logged(t_csv, raw[c].to_numpy(float), t) for c in columns])
        out.append(dataclasses.replace(
            r, features=np.concatenate([r.features[:, :-1], extra, r.features[:, -1:]], axis=1)))
    return out


def cv_rows(overrides: dict[str, object]) -> tuple[TrainConfig, list[Path], list[RunRows]]:
    """``CONFIG`` with ``overrides``, its runs (imported first if their folders are missing,
    as ``ssmr train`` does) and their rows, as its cross-validation loads them."""
    cfg = load_train_config(CONFIG, overrides)
    if not all(Path(imp.out).is_dir() for imp in cfg.data.imports):
        run_imports(cfg.data.imports, cfg.profile, cfg.rate_hz)
    runs, _, _ = assign_runs(cfg.data)
    return cfg, runs, _load(runs, cfg, dict(zip(runs, run_labels(runs), strict=True)))


def probe(variant: str, inputs: str, errors: bool, lag: int, seed: int,
          window: int | None = None) -> pd.DataFrame:
    over: dict[str, object] = {"inputs": inputs, "seed": seed}
    if window is not None:
        over["window"] = window
    cfg, runs, rows = cv_rows(over)
    names = {"slip": slip_features(cfg.inputs), "skid": skid_features(cfg.inputs)}
    n_features = None
    if variant in CSV_INPUTS:
        extra = CSV_INPUTS[variant]
        csv_of = {Path(imp.out).resolve(): Path(imp.csv) for imp in cfg.data.imports}
        rows = with_csv_inputs(rows, [csv_of[Path(f).resolve()] for f in runs], extra)
        names = {"slip": (*names["slip"], *extra),
                 "skid": (*names["skid"][:-1], *extra, names["skid"][-1])}
        n_features = (len(names["slip"]), len(names["skid"]))
    out = []
    for k, held_out in enumerate(rows):
        pieces = [split_run_rows(r, cfg.data.val_tail_fraction)
                  for j, r in enumerate(rows) if j != k]
        sets = window_sets(cfg, [p[0] for p in pieces], [p[1] for p in pieces], [held_out],
                           n_features=n_features)
        for model, s in sets.items():
            y_train = s["train"].y.astype(np.float64)
            x_train = summaries(s["train"], cfg.rate_hz, errors, names[model], lag)
            fitted = {kind: fit_baseline(kind, x_train, y_train, cfg.seed)
                      for kind in ("ridge", "gbm-l1")}
            for split in ("val", "test"):
                ws = s[split]
                y = ws.y.astype(np.float64)
                x = summaries(ws, cfg.rate_hz, errors, names[model], lag)
                est = {kind: f.predict(x) for kind, f in fitted.items()}
                est["train-mean"] = constant_predictions(y_train, y)["train-mean"]
                for predictor, y_hat in est.items():
                    out.append({"inputs": variant, "fold": held_out.name, "model": model,
                                "split": split, "predictor": predictor, "n_windows": len(y),
                                "mae": SCALE[model] * float(np.mean(np.abs(y_hat - y)))})
        print(f"  {variant}: fold {k + 1}/{len(rows)} ({held_out.name}) done", flush=True)
    return pd.DataFrame(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", type=Path, help="write every (input set, fold, model, split, "
                    "predictor) MAE here")
    ap.add_argument("--seed", type=int, default=0, help="the training seed (window sample, "
                    "trees)")
    ap.add_argument("--window", type=int, help="window length in samples (default: the "
                    "config's, 50 at 10 Hz)")
    ap.add_argument("--variants", nargs="+", default=[v[0] for v in VARIANTS],
                    choices=[v[0] for v in VARIANTS])
    args = ap.parse_args()
    t0 = time.perf_counter()
    frames = [probe(v, i, e, lag, args.seed, args.window) for v, i, e, lag in VARIANTS
              if v in args.variants]
    res = pd.concat(frames, ignore_index=True)
    if args.csv:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        res.to_csv(args.csv, index=False, float_format="%.4f")
    test = res[res["split"] == "test"]
    folds = list(dict.fromkeys(test["fold"]))
    for model, unit in (("slip", "pp"), ("skid", "mm/s")):
        print(f"\n{model} MAE ({unit}), test run of each fold; val: mean validation MAE")
        print("| inputs | predictor | " + " | ".join(f.split("_", 2)[-1] for f in folds)
              + " | mean | val |")
        print("|---" * (len(folds) + 4) + "|")
        for (variant, predictor), g in test[test["model"] == model].groupby(
                ["inputs", "predictor"], sort=False):
            maes = g.set_index("fold").loc[folds, "mae"]
            val = res[(res["split"] == "val") & (res["model"] == model)
                      & (res["inputs"] == variant) & (res["predictor"] == predictor)]["mae"]
            print(f"| {variant} | {predictor} | " + " | ".join(f"{v:.2f}" for v in maes)
                  + f" | {maes.mean():.2f} | {val.mean():.2f} |")
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
