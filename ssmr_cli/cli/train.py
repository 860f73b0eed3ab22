"""``ssmr train CONFIG.yaml``: train the slip and undesired-skid estimators from run folders."""

from __future__ import annotations

import contextlib
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
)

from ssmr_cli.cli.common import cli_errors
from ssmr_cli.config.paths import cli_path, find_config

if TYPE_CHECKING:  # torch is imported only when the command runs (start-up time)
    import pandas as pd

    from ssmr_cli.estimation.train import FoldDone, ProgressEvent

HELP = """Train the slip (CNN-LSTM-AE) and undesired-skid (CNN-LSTM) estimators from run folders.

Reads the runs the config names (split by run into train, validation and test), trains \
both models with early stopping and fixed seeds, and writes a checkpoint (weights, \
features, scaler, window, rate, package version, hash of the training data) and a metrics \
CSV (MAE, SMAPE, F1 for slip, direction accuracy for skid).

With `cross_validation: leave-one-run-out` it trains one model pair per run instead, each \
tested on the run it left out, and writes the metrics per fold and their mean and spread \
(no checkpoint); each fold's rows are in the metrics CSV, and a line with its MAE printed, as \
soon as it finishes, so a stopped run keeps its finished folds. `baselines:` adds \
constants, ridge and boosted trees on the same windows.

With `seeds: [0, 1, 2]` it trains one model pair per training seed on the same windows: the \
checkpoint and metrics CSV are the first seed's, and a per-seed metrics CSV and a summary \
(mean and sample standard deviation over the seeds of every metric) go beside them \
(<metrics>-seeds.csv, <metrics>-seeds-summary.csv).

Paths in the config are relative to it; --checkpoint and --metrics-csv to the working \
directory.

Examples (from the repository root): the real Warthog runs (grass, tested on asphalt), and the \
simulated Pioneer's training campaign on five terrains (after ssmr campaign \
configs/campaign/training-terrains.yaml):

  ssmr train configs/train/warthog.yaml

  ssmr train configs/train/pioneer-sim.yaml
"""


def register(app: typer.Typer) -> None:
    @app.command("train", help=HELP)
    def train(
        config: Annotated[Path, typer.Argument(help="Training config (YAML), e.g. "
                                               "configs/train/warthog.yaml.")],
        epochs: Annotated[int | None, typer.Option(help="Override the config's epochs.")] = None,
        seed: Annotated[int | None, typer.Option(
            min=0, help="Train with this seed alone (overrides seed and seeds; e.g. with "
            "--checkpoint and --metrics-csv).")] = None,
        members: Annotated[int | None, typer.Option(
            min=1, help="Override members: a deep ensemble of this many networks per model "
            "(seeds seed, seed + 1, ...), its estimate their mean.")] = None,
        checkpoint: Annotated[Path | None, typer.Option(
            help="Override out.checkpoint (where the .pt file goes).")] = None,
        metrics_csv: Annotated[Path | None, typer.Option(
            help="Override out.metrics_csv.")] = None,
        overwrite: Annotated[bool, typer.Option(
            "--overwrite", help="Replace an existing checkpoint and metrics CSV "
            "(out.overwrite).")] = False,
        allow_package_write: Annotated[bool, typer.Option(
            "--allow-package-write", help="Allow outputs inside the package's own folder "
            "(its shipped checkpoints: out.allow_package_write).")] = False,
        quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    ) -> None:
        with cli_errors(), _said_warnings():
            from ssmr_cli.estimation.train import (
                load_train_config,
                run_cross_validation,
                run_training,
            )
            from ssmr_cli.interchange.warthog import run_imports

            config = find_config(config, "train")
            cfg = load_train_config(config, {
                "epochs": epochs,
                "seed": seed,
                "seeds": [] if seed is not None else None,
                "members": members,
                "out.checkpoint": cli_path(checkpoint),
                "out.metrics_csv": cli_path(metrics_csv),
                "out.overwrite": True if overwrite else None,
                "out.allow_package_write": True if allow_package_write else None,
            })
            run_imports(cfg.data.imports, cfg.profile, cfg.rate_hz)
            if cfg.cross_validation != "none":
                with _blame_config(config):
                    cv = run_cross_validation(cfg, None if quiet else _dots, _fold_line)
                typer.echo("")
                typer.echo(_summary_text(cv.summary))
                typer.echo(f"metrics per fold: {cv.metrics_path}")
                typer.echo(f"summary: {cv.summary_path}")
                return
            if quiet:
                with _blame_config(config):
                    result = run_training(cfg)
            else:
                with Progress(TextColumn("{task.description}"), BarColumn(),
                              MofNCompleteColumn(), TextColumn("{task.fields[loss]}"),
                              TimeElapsedColumn()) as bar:
                    tasks: dict[tuple[str, int | None, int | None], TaskID] = {}

                    def on_progress(ev: ProgressEvent) -> None:
                        name = ev.model if ev.seed is None else f"{ev.model} seed {ev.seed}"
                        if ev.member is not None:
                            name += f" member {ev.member}"
                        key = (ev.model, ev.seed, ev.member)
                        if key not in tasks:
                            tasks[key] = bar.add_task(
                                f"{name} epoch 1/{ev.epochs}", total=ev.batches, loss="")
                        task = tasks[key]
                        loss = f"train {ev.train_loss:.4f}"
                        if ev.val_loss is not None:
                            loss += f" val {ev.val_loss:.4f}"
                        bar.update(task, completed=ev.batch, loss=loss,
                                   description=f"{name} epoch {ev.epoch}/{ev.epochs}")

                    with _blame_config(config):
                        result = run_training(cfg, on_progress)
            fits = result.checkpoint.extra.get("members_fit")  # a deep ensemble: each member
            for i, fit in enumerate(fits or [result.checkpoint.extra["fit"]]):
                for name, rep in fit.items():
                    typer.echo(f"{name}{f' member {i}' if fits else ''}: {rep['epochs_run']} "
                               f"epochs, best {rep['best_epoch']} (val loss "
                               f"{rep['best_val_loss']:.4f}), {rep['seconds_per_epoch']:.2f} "
                               "s/epoch")
            typer.echo(result.metrics.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
            if result.summary is not None:
                typer.echo(_summary_text(result.summary))
                typer.echo(f"summary over the test runs: {result.summary_path}")
            if result.seeds_summary is not None:
                typer.echo(_seeds_text(result.seeds_summary))
                typer.echo(f"metrics per seed: {result.seeds_path}")
                typer.echo(f"spread over the seeds: {result.seeds_summary_path}")
            typer.echo(f"checkpoint: {result.checkpoint_path} "
                       f"(sha256 {result.checkpoint.file_sha256})")
            typer.echo(f"metrics: {result.metrics_path}")


@contextlib.contextmanager
def _blame_config(config: Path) -> Iterator[None]:
    """A run-time error about a field of the config's data (``data.train: ...``,
    ``data.extra_train: ...``: a glob that finds no run) or its starting checkpoints
    (``init_checkpoint[k]: ...``: missing, or not for this robot) names the config file, as
    the errors of loading it do."""
    from ssmr_cli.errors import ConfigError, DataError

    try:
        yield
    except (ConfigError, DataError) as exc:
        if not str(exc).startswith(("data.", "init_checkpoint")):
            raise
        raise type(exc)(f"{config}: {exc}") from None


@contextlib.contextmanager
def _said_warnings() -> Iterator[None]:
    """Degenerate training data (a column that never varies) as ``warning: ...`` lines on
    stderr, as they are found (training goes on)."""
    from ssmr_cli.estimation.dataset import DegenerateInputWarning

    def show(message: Warning | str, category: type[Warning], *args: object,
             **kwargs: object) -> None:
        if issubclass(category, DegenerateInputWarning):
            print(f"warning: {message}", file=sys.stderr, flush=True)
        else:
            old(message, category, *args, **kwargs)  # type: ignore[arg-type]

    with warnings.catch_warnings():
        warnings.simplefilter("always", DegenerateInputWarning)
        old = warnings.showwarning
        warnings.showwarning = show
        yield


def _dots(ev: ProgressEvent) -> None:
    """Cross-validation progress: one line per model per epoch (folds train many models)."""
    if ev.val_loss is not None:
        name = ev.model if ev.member is None else f"{ev.model} member {ev.member}"
        typer.echo(f"{name} epoch {ev.epoch}/{ev.epochs}: train {ev.train_loss:.4f} "
                   f"val {ev.val_loss:.4f}")


def _fold_line(done: FoldDone) -> None:
    """One line per finished fold (also with --quiet): the test MAE of the networks and of
    the best baseline on the run it left out; its rows are already in the metrics CSV."""
    from ssmr_cli.estimation.train import MEMBER_PREFIX  # loaded already: the fold trained

    test = done.metrics[done.metrics["split"] == "test"]
    parts = []
    for model, g in test.groupby("model", sort=False):
        by = g.groupby("predictor")["mae"].mean()
        unit = "pp" if g["mae_unit"].iloc[0] == "pct" else str(g["mae_unit"].iloc[0])
        members = by[by.index.str.startswith(MEMBER_PREFIX)]  # an ensemble's, each alone
        others = by.drop(["network", *members.index], errors="ignore")
        notes = ([f"its {len(members)} members alone {members.min():.2f} to "
                  f"{members.max():.2f}"] if not members.empty else [])
        if not others.empty:
            notes.append(f"best baseline {others.idxmin()} {others.min():.2f}")
        parts.append(f"{model} {by.get('network', float('nan')):.2f} {unit}"
                     + (f" ({'; '.join(notes)})" if notes else ""))
    typer.echo(f"fold {done.fold}/{done.folds} ({done.run}): " + ", ".join(parts))


def _summary_text(summary: pd.DataFrame) -> str:
    cols = [c for c in ("model", "predictor", "folds", "runs", "mae_mean", "mae_std", "mae_unit",
                        "mae_below_train_mean", "f1_pct_mean", "accuracy_pct_mean")
            if c in summary.columns]
    return str(summary[cols].to_string(index=False, float_format=lambda v: f"{v:.2f}"))


def _seeds_text(summary: pd.DataFrame) -> str:
    """The networks' test metrics over the training seeds, mean ± sd."""
    rows = summary[(summary["split"] == "test") & (summary["predictor"] == "network")]
    if rows.empty:
        rows = summary[summary["predictor"] == "network"]
    cols = ["split", "model", "run", "seeds", "mae_mean", "mae_std", "mae_unit", "f1_pct_mean",
            "accuracy_pct_mean"]
    return "over the training seeds:\n" + str(
        rows[cols].to_string(index=False, float_format=lambda v: f"{v:.2f}"))
