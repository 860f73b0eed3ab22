"""The leave-one-run-out table of the real Warthog grass runs, per fold, with the noise floor.

After (from the repository root)::

    ssmr train configs/train/warthog-grass-cv.yaml                 # networks from random weights
    ssmr campaign configs/campaign/training-warthog-grass.yaml     # simulated drives
    ssmr train configs/train/warthog-sim-grass.yaml                # pretrained on them
    ssmr train configs/train/warthog-grass-cv-twin.yaml            # fine-tuned per fold
    ssmr campaign configs/campaign/training-warthog-twin.yaml      # drives on the calibrated twin
    ssmr train configs/train/warthog-twin-grass.yaml               # pretrained on them
    ssmr train configs/train/warthog-grass-cv-calibrated.yaml      # fine-tuned per fold
    ssmr train configs/train/warthog-grass-cv-calibrated.yaml --seed 1 \
        --metrics-csv runs/models/warthog-grass-cv-calibrated-s1.csv  # another training seed
    ssmr train configs/train/warthog-grass-cv-twin.yaml --seed 1 \
        --metrics-csv runs/models/warthog-grass-cv-twin-s1.csv
    ssmr train configs/train/warthog-grass-cv-twin-ensemble.yaml   # deep ensembles (3 members)
    ssmr train configs/train/warthog-grass-cv-calibrated-ensemble.yaml
    ssmr train configs/train/warthog-grass-cv-diverse-ensemble.yaml  # 4 pretrained starts
    ssmr train configs/train/warthog-grass-cv-joint.yaml           # simulated and real together
    ssmr train configs/train/warthog-grass-cv-joint-share20.yaml
    ssmr train configs/train/warthog-grass-cv-joint-share20.yaml --members 3 \
        --metrics-csv runs/models/warthog-grass-cv-joint-share20-ensemble.csv
    python benchmarks/loo_label_noise.py --csv runs/models/warthog-grass-label-noise.csv

run ``python benchmarks/loo_table.py`` to print, for slip (pp) and skid (mm/s), one Markdown
row per predictor: its test MAE on each fold (the run left out), the mean ± sample standard
deviation over the folds, on how many folds it is below every baseline (constants, ridge,
boosted trees) and its distance to the label noise floor (mean MAE minus the mean floor);
then the floor's row, and whether each network meets the target (below every baseline on at
least 5 of the 6 folds, mean at least 20 % below the training-mean constant).

``--inputs paper+wheels`` prints the table of the inputs beyond the paper's instead, after::

    ssmr train configs/train/warthog-sim-grass-inputs-wheels.yaml
    ssmr train configs/train/warthog-grass-cv-inputs-wheels.yaml
    ssmr train configs/train/warthog-grass-cv-inputs-wheels.yaml --seed 1 \
        --metrics-csv runs/models/warthog-grass-cv-inputs-wheels-s1.csv

its deep rows with those inputs and the stand-in's with the paper's, the baselines of both
input sets (the same predictors given the wheel inputs, and the paper's), and "below every
baseline" counted against the lowest of all of them on each fold.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

MODELS = Path(__file__).resolve().parents[1] / "runs" / "models"
#: (label, metrics CSV of ssmr train's cross-validation) of the deep rows
STAND_IN = "deep model, pretrained on the stand-in (preset grass)"
TWIN = "deep model, pretrained on the calibrated twin"
JOINT = "joint training with the calibrated twin's drives (pretrained on them)"
NETWORKS = (("deep model, random start", "warthog-grass-cv.csv"),
            (STAND_IN, "warthog-grass-cv-twin.csv"),
            (f"{STAND_IN}, training seed 1", "warthog-grass-cv-twin-s1.csv"),
            (TWIN, "warthog-grass-cv-calibrated.csv"),
            (f"{TWIN}, training seed 1", "warthog-grass-cv-calibrated-s1.csv"),
            # deep ensembles (members: 3): the mean of three networks' estimates
            (f"{STAND_IN}, ensemble of 3", "warthog-grass-cv-twin-ensemble.csv"),
            (f"{TWIN}, ensemble of 3", "warthog-grass-cv-calibrated-ensemble.csv"),
            (f"{STAND_IN}, ensemble of 5", "warthog-grass-cv-twin-ensemble5.csv"),
            # members from different pretrained starts (a list of init_checkpoint entries)
            ("deep model, ensemble of 4 from the twin's and the stand-in's pretrainings "
             "(seeds 0 and 1)", "warthog-grass-cv-diverse-ensemble.csv"),
            # joint training: the twin's drives as a share of every fold's training windows
            (f"{JOINT}, half the windows simulated", "warthog-grass-cv-joint.csv"),
            (f"{JOINT}, a fifth simulated", "warthog-grass-cv-joint-share20.csv"),
            (f"{JOINT}, a fifth simulated, ensemble of 3",
             "warthog-grass-cv-joint-share20-ensemble.csv"))
#: (label, labels of NETWORKS): a row of the per-fold mean of those rows' MAE (the expected
#: MAE of one training over the seeds; not an ensemble, which averages the estimates)
SEED_MEANS = tuple((f"{src}, mean of seeds 0 and 1", (src, f"{src}, training seed 1"))
                   for src in (STAND_IN, TWIN))
#: --inputs paper+wheels: the deep rows with the wheel inputs (and the stand-in's with the
#: paper's, for reference), and (label suffix, CSV) of each input set's baselines
WHEELS = "deep model, inputs paper+wheels, pretrained on the stand-in"
WHEELS_NETWORKS = ((WHEELS, "warthog-grass-cv-inputs-wheels.csv"),
                   (f"{WHEELS}, training seed 1", "warthog-grass-cv-inputs-wheels-s1.csv"),
                   *NETWORKS[1:3])
WHEELS_SEED_MEANS = ((f"{WHEELS}, mean of seeds 0 and 1", (WHEELS, f"{WHEELS}, training seed 1")),
                     SEED_MEANS[0])
WHEELS_BASELINES = ((", inputs paper+wheels", "warthog-grass-cv-inputs-wheels.csv"),
                    (", the paper's inputs", "warthog-grass-cv-twin.csv"))
PROBE = "warthog-grass-loo-probe.csv"  # python benchmarks/loo_probe.py --csv MODELS/PROBE
BASELINES = {"gbm-l1": "boosted trees (L1)", "ridge": "ridge",
             "train-mean": "constant: training mean",
             "train-median": "constant: training median",
             "test-mean": "constant: test run's mean"}
UNITS = {"slip": "pp", "skid": "mm/s"}


def test_maes(path: Path, model: str) -> pd.DataFrame:
    """fold x predictor test MAE of one cross-validation's metrics CSV."""
    m = pd.read_csv(path)
    t = m[(m["split"] == "test") & (m["model"] == model) & (m["run"] == m["fold"])]
    return t.pivot_table(index="fold", columns="predictor", values="mae", sort=False)


def val_maes(path: Path, model: str) -> pd.Series:
    """fold -> the network's MAE on that fold's validation windows (the last part of each
    training run, where early stopping looked): the only numbers a choice between the deep
    rows may be made on, the test runs never."""
    m = pd.read_csv(path)
    v = m[(m["split"] == "val") & (m["model"] == model) & (m["predictor"] == "network")
          & (m["run"] == "all")]
    return v.set_index("fold")["mae"]


def wheels_baselines(models: Path, model: str) -> list[tuple[str, pd.DataFrame]]:
    """(label suffix, fold x predictor test MAE) of the baselines of each input set: from
    the wheel inputs' cross-validation, and from the paper's (its CSV, or where none was
    run here benchmarks/loo_probe.py's rows of the paper's inputs: the same predictors on
    the same windows, by the same per-fold code)."""
    out: list[tuple[str, pd.DataFrame]] = []
    for suffix, name in WHEELS_BASELINES:
        t = test_maes(models / name, model) if (models / name).is_file() else None
        if t is not None and (not out or len(t) >= len(out[0][1])):  # all its folds
            out.append((suffix, t))
            continue
        probe = models / PROBE
        if suffix == WHEELS_BASELINES[1][0] and probe.is_file():
            p = pd.read_csv(probe)
            p = p[(p["inputs"] == "paper") & (p["split"] == "test") & (p["model"] == model)]
            out.append((suffix, p.pivot_table(index="fold", columns="predictor",
                                              values="mae", sort=False)))
    return out


def short(fold: str) -> str:
    return fold.removeprefix("grass_2024_")


def row(label: str, maes: pd.Series, folds: list[str], best_baseline: pd.Series | None,
        floor_by_run: pd.Series | None) -> str:
    """One Markdown row: per-fold MAE, mean ± sd, folds below ``best_baseline`` (the lowest
    baseline MAE of each fold; None: not counted) and the mean's distance to the floor."""
    v = maes.loc[folds].to_numpy(float)
    cells = " | ".join(f"{x:.2f}" for x in v)
    below = ("" if best_baseline is None else
             f"{int((v < best_baseline.loc[folds].to_numpy()).sum())}/{len(v)}")
    gap = "" if floor_by_run is None else f"{v.mean() - floor_by_run.loc[folds].mean():+.2f}"
    return f"| {label} | {cells} | {v.mean():.2f} ± {v.std(ddof=1):.2f} | {below} | {gap} |"


def arguments(description: str) -> argparse.ArgumentParser:
    """The options every leave-one-run-out table takes: the CSVs' folder and the floor's CSV."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--models", type=Path, default=MODELS, help="folder of the CSVs")
    ap.add_argument("--floor", type=Path, default=None,
                    help="benchmarks/loo_label_noise.py's CSV (default: "
                         "MODELS/warthog-grass-label-noise.csv)")
    return ap


def read_floor(args: argparse.Namespace) -> pd.DataFrame | None:
    """The label noise floor's CSV (``--floor``, or the one in ``--models``), None if absent."""
    path = args.floor or args.models / "warthog-grass-label-noise.csv"
    return pd.read_csv(path) if path.is_file() else None


def floor_of(floor: pd.DataFrame | None, model: str) -> pd.Series | None:
    """The floor's MAE of ``model`` by run (None without a floor CSV)."""
    return floor[floor["model"] == model].set_index("run")["floor_mae"] if floor is not None \
        else None


def print_header(model: str, unit: str, folds: list[str]) -> None:
    print(f"\n{model} MAE ({unit}), test run of each fold; mean ± sd over the folds")
    print("| predictor | " + " | ".join(short(f) for f in folds)
          + " | mean ± sd | folds below every baseline | above the floor |")
    print("|---" * (len(folds) + 4) + "|")


def print_floor(floor_by_run: pd.Series | None, folds: list[str]) -> None:
    if floor_by_run is not None:
        v = floor_by_run.loc[folds].to_numpy(float)
        print(f"| label noise floor | {' | '.join(f'{x:.2f}' for x in v)} | "
              f"{v.mean():.2f} ± {v.std(ddof=1):.2f} | | 0 |")


def print_verdicts(predictors: list[tuple[str, pd.Series]], folds: list[str],
                   best_baseline: pd.Series, mean_tm: float) -> None:
    """Whether each predictor meets the target: below every baseline on at least 5 folds and
    its mean at least 20 % below the training mean's (``mean_tm``)."""
    for label, maes in predictors:
        v = maes.loc[folds].to_numpy(float)
        n_below = int((v < best_baseline.loc[folds].to_numpy()).sum())
        cut = 100.0 * (1.0 - v.mean() / mean_tm)
        ok = n_below >= 5 and cut >= 20.0
        print(f"{label}: below every baseline on {n_below}/{len(v)} folds, mean "
              f"{cut:.1f} % below the training mean ({v.mean():.2f} vs {mean_tm:.2f}; the "
              f"target needs <= {0.8 * mean_tm:.2f}): {'met' if ok else 'not met'}")


def main() -> None:
    ap = arguments(__doc__.splitlines()[0])
    ap.add_argument("--inputs", choices=["paper", "paper+wheels"], default="paper",
                    help="the table of the paper's inputs (default) or of the wheel inputs")
    args = ap.parse_args()
    wheels = args.inputs == "paper+wheels"
    networks = WHEELS_NETWORKS if wheels else NETWORKS
    seed_means = WHEELS_SEED_MEANS if wheels else SEED_MEANS
    floor = read_floor(args)
    for model, unit in UNITS.items():
        nets, vals, base = {}, {}, None
        for label, name in networks:
            path = args.models / name
            if not path.is_file():
                print(f"(missing {path}: run its config first)")
                continue
            t = test_maes(path, model)
            nets[label] = t["network"]
            vals[label] = val_maes(path, model)
            # the baselines of the CSV with the most folds (a run still going has fewer)
            base = t if base is None or len(t) > len(base) else base
        if base is None:
            continue
        for label in list(nets):
            if len(nets[label]) < len(base):  # a cross-validation stopped or still running
                print(f"({label}: {len(nets[label])} of {len(base)} folds so far; left out)")
                del nets[label], vals[label]
        for label, members in seed_means:
            if all(m in nets for m in members):
                nets[label] = pd.concat([nets[m] for m in members], axis=1).mean(axis=1)
                vals[label] = pd.concat([vals[m] for m in members], axis=1).mean(axis=1)
        folds = list(base.index)
        floor_by_run = floor_of(floor, model)
        # (row label, per-fold MAE) of every baseline row
        baselines = [(label, base[key]) for key, label in BASELINES.items() if key in base]
        if wheels:  # the trees and ridge of each input set, the constants once
            baselines = [(BASELINES[key] + suffix, maes[key])
                         for suffix, maes in wheels_baselines(args.models, model)
                         for key in ("gbm-l1", "ridge")] + [
                             (label, m) for label, m in baselines
                             if label not in (BASELINES["gbm-l1"], BASELINES["ridge"])]
        best_baseline = pd.concat([b for _, b in baselines], axis=1).min(axis=1)
        print_header(model, unit, folds)

        for label, maes in nets.items():
            print(row(label, maes, folds, best_baseline, floor_by_run))
        for label, maes in baselines:
            print(row(label, maes, folds, None, floor_by_run))
        print_floor(floor_by_run, folds)
        mean_tm = base["train-mean"].loc[folds].mean()
        print_verdicts(list(nets.items()), folds, best_baseline, mean_tm)
        for label, v in vals.items():
            print(f"{label}: validation MAE (training runs' tails) {v.loc[folds].mean():.2f} "
                  f"{unit}, mean over the folds")
        if floor_by_run is not None:
            print(f"(a predictor at the floor would be "
                  f"{100.0 * (1.0 - np.mean(floor_by_run.loc[folds]) / mean_tm):.0f} % below "
                  "the training mean)")


if __name__ == "__main__":
    main()
