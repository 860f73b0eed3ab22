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
    ssmr train configs/train/warthog-twin-grass.yaml --seed 1 \
        --checkpoint runs/models/warthog-twin-grass-s1.pt \
        --metrics-csv runs/models/warthog-twin-grass-s1-metrics.csv
    ssmr train configs/train/warthog-sim-grass.yaml --seed 1 \
        --checkpoint runs/models/warthog-sim-grass-s1.pt \
        --metrics-csv runs/models/warthog-sim-grass-s1-metrics.csv
    ssmr train configs/train/warthog-grass-cv-diverse-ensemble.yaml  # 4 members, 4 starts
    python benchmarks/loo_label_noise.py --csv runs/models/warthog-grass-label-noise.csv

run ``python benchmarks/loo_ensemble.py`` to print, for slip (pp) and skid (mm/s), one
Markdown row per predictor in the format of ``benchmarks/loo_table.py`` (per-fold test MAE,
mean ± sd over the folds, folds below every baseline, distance to the noise floor): each
ensemble (the mean of its members' estimates, ``predictor`` network of the metrics CSV), each
of its members alone (``network-member-<i>``, trained in the same run: member i is what a
single network with training seed i gives, from the pretrained start it had) and the
per-fold mean of the members' MAE (the expected MAE of one network); then the baselines,
the floor, whether each ensemble meets the target, and by how much the ensemble's MAE is
below its members' mean on each fold.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))  # loo_table, beside this file

from loo_table import (
    BASELINES,
    UNITS,
    arguments,
    floor_of,
    print_floor,
    print_header,
    print_verdicts,
    read_floor,
    row,
    test_maes,
)

from ssmr_cli.estimation.train import MEMBER_PREFIX

#: (label, metrics CSV) of the ensembles' cross-validations
ENSEMBLES = (("ensemble of 3, pretrained on the stand-in", "warthog-grass-cv-twin-ensemble.csv"),
             ("ensemble of 3, pretrained on the calibrated twin",
              "warthog-grass-cv-calibrated-ensemble.csv"),
             ("ensemble of 5, pretrained on the stand-in",
              "warthog-grass-cv-twin-ensemble5.csv"),
             ("ensemble of 4 from different pretrained starts",
              "warthog-grass-cv-diverse-ensemble.csv"))
#: metrics CSV -> where each member started, when the members' starts differ (a list of
#: init_checkpoint entries); the others' members all start from one pretrained network
MEMBER_STARTS = {"warthog-grass-cv-diverse-ensemble.csv": (
    "the twin's pretraining seed 0", "the stand-in's pretraining seed 0",
    "the twin's pretraining seed 1", "the stand-in's pretraining seed 1")}


def main() -> None:
    args = arguments(__doc__.splitlines()[0]).parse_args()
    floor = read_floor(args)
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
        floor_by_run = floor_of(floor, model)
        best_baseline = base[[c for c in BASELINES if c in base]].min(axis=1)
        print_header(model, unit, folds)
        gains = []
        names = dict(ENSEMBLES)
        for label, t in tables.items():
            starts = MEMBER_STARTS.get(names[label], ())
            members = sorted((c for c in t.columns if c.startswith(MEMBER_PREFIX)),
                             key=lambda c: int(c.removeprefix(MEMBER_PREFIX)))
            print(row(f"{label}: the mean of the members' estimates", t["network"], folds,
                      best_baseline, floor_by_run))
            for c in members:
                i = c.removeprefix(MEMBER_PREFIX)
                start = f", from {starts[int(i)]}" if int(i) < len(starts) else ""
                print(row(f"{label}: member {i} alone (training seed {i}{start})", t[c], folds,
                          best_baseline, floor_by_run))
            if members:
                mean_member = t[members].mean(axis=1)
                print(row(f"{label}: mean of the members' MAE", mean_member, folds,
                          best_baseline, floor_by_run))
                gains.append((label, t["network"] - mean_member))
        for key, label in BASELINES.items():
            if key in base:
                print(row(label, base[key], folds, None, floor_by_run))
        print_floor(floor_by_run, folds)
        mean_tm = base["train-mean"].loc[folds].mean()
        print_verdicts([(label, t["network"]) for label, t in tables.items()], folds,
                       best_baseline, mean_tm)
        for label, g in gains:
            cells = ", ".join(f"{x:+.2f}" for x in g.loc[folds])
            print(f"{label}: ensemble minus its members' mean MAE per fold {cells} "
                  f"(mean {g.loc[folds].mean():+.2f} {unit})")


if __name__ == "__main__":
    main()
