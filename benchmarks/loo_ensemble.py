"""What averaging buys: the leave-one-run-out table of deep ensembles, per fold, beside each
of their members alone and the baselines.

After (from the repository root)::

    ssmr campaign configs/campaign/training-warthog-grass.yaml     # the stand-in's drives
    ssmr train configs/train/warthog-sim-grass.yaml                # pretrained on them
    ssmr train configs/train/warthog-grass-cv-twin-ensemble.yaml   # 3 members per fold
    ssmr campaign configs/campaign/training-warthog-twin.yaml      # drives on the twin
    ssmr train configs/train/warthog-twin-grass.yaml               # pretrained on them
    ssmr train configs/train/warthog-grass-cv-calibrated-ensemble.yaml
    ssmr train configs/train/warthog-grass-cv-twin-ensemble.yaml --members 5 \
        --metrics-csv runs/models/warthog-grass-cv-twin-ensemble5.csv
    python benchmarks/loo_label_noise.py --csv runs/models/warthog-grass-label-noise.csv

run ``python benchmarks/loo_ensemble.py`` to print, for slip (pp) and skid (mm/s), one
Markdown row per predictor in the format of ``benchmarks/loo_table.py`` (per-fold test MAE,
mean ± sd over the folds, folds below every baseline, distance to the noise floor): each
ensemble (the mean of its members' estimates, ``predictor`` network of the metrics CSV), each
of its members alone (``network-member-<i>``, trained in the same run: member i is what a
single network with training seed i gives) and the per-fold mean of the members' MAE (the
expected MAE of one network); then the baselines, the floor, whether each ensemble meets the
target, and by how much the ensemble's MAE is below its members' mean on each fold.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))  # loo_table, beside this file

from loo_table import BASELINES, MODELS, UNITS, row, short, test_maes

from ssmr_cli.estimation.train import MEMBER_PREFIX

#: (label, metrics CSV) of the ensembles' cross-validations
ENSEMBLES = (("ensemble of 3, pretrained on the stand-in", "warthog-grass-cv-twin-ensemble.csv"),
             ("ensemble of 3, pretrained on the calibrated twin",
              "warthog-grass-cv-calibrated-ensemble.csv"),
             ("ensemble of 5, pretrained on the stand-in",
              "warthog-grass-cv-twin-ensemble5.csv"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=Path, default=MODELS, help="folder of the CSVs")
    ap.add_argument("--floor", type=Path, default=None,
                    help="benchmarks/loo_label_noise.py's CSV (default: "
                         "MODELS/warthog-grass-label-noise.csv)")
    args = ap.parse_args()
    floor_path = args.floor or args.models / "warthog-grass-label-noise.csv"
    floor = pd.read_csv(floor_path) if floor_path.is_file() else None
    for model, unit in UNITS.items():
        tables: dict[str, pd.DataFrame] = {}
        for label, name in ENSEMBLES:
            path = args.models / name
            if not path.is_file():
                print(f"(missing {path}: run its config first)")
                continue
            tables[label] = test_maes(path, model)
        if not tables:
            continue
        base = max(tables.values(), key=len)
        for label in list(tables):
            if len(tables[label]) < len(base):
                print(f"({label}: {len(tables[label])} of {len(base)} folds so far; left out)")
                del tables[label]
        folds = list(base.index)
        floor_by_run = (floor[floor["model"] == model].set_index("run")["floor_mae"]
                        if floor is not None else None)
        best_baseline = base[[c for c in BASELINES if c in base]].min(axis=1)
        print(f"\n{model} MAE ({unit}), test run of each fold; mean ± sd over the folds")
        print("| predictor | " + " | ".join(short(f) for f in folds)
              + " | mean ± sd | folds below every baseline | above the floor |")
        print("|---" * (len(folds) + 4) + "|")
        gains = []
        for label, t in tables.items():
            members = sorted((c for c in t.columns if c.startswith(MEMBER_PREFIX)),
                             key=lambda c: int(c.removeprefix(MEMBER_PREFIX)))
            print(row(f"{label}: the mean of the members' estimates", t["network"], folds,
                      best_baseline, floor_by_run))
            for c in members:
                i = c.removeprefix(MEMBER_PREFIX)
                print(row(f"{label}: member {i} alone (training seed {i})", t[c], folds,
                          best_baseline, floor_by_run))
            if members:
                mean_member = t[members].mean(axis=1)
                print(row(f"{label}: mean of the members' MAE", mean_member, folds,
                          best_baseline, floor_by_run))
                gains.append((label, t["network"] - mean_member))
        for key, label in BASELINES.items():
            if key in base:
                print(row(label, base[key], folds, None, floor_by_run))
        if floor_by_run is not None:
            v = floor_by_run.loc[folds].to_numpy(float)
            print(f"| label noise floor | {' | '.join(f'{x:.2f}' for x in v)} | "
                  f"{v.mean():.2f} ± {v.std(ddof=1):.2f} | | 0 |")
        mean_tm = base["train-mean"].loc[folds].mean()
        for label, t in tables.items():
            v = t["network"].loc[folds].to_numpy(float)
            n_below = int((v < best_baseline.loc[folds].to_numpy()).sum())
            cut = 100.0 * (1.0 - v.mean() / mean_tm)
            ok = n_below >= 5 and cut >= 20.0
            print(f"{label}: below every baseline on {n_below}/{len(v)} folds, mean "
                  f"{cut:.1f} % below the training mean ({v.mean():.2f} vs {mean_tm:.2f}; the "
                  f"target needs <= {0.8 * mean_tm:.2f}): {'met' if ok else 'not met'}")
        for label, g in gains:
            cells = ", ".join(f"{x:+.2f}" for x in g.loc[folds])
            print(f"{label}: ensemble minus its members' mean MAE per fold {cells} "
                  f"(mean {g.loc[folds].mean():+.2f} {unit})")


if __name__ == "__main__":
    main()
