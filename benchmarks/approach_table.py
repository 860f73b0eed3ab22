"""The README's choice of SMC-SS's approach limit deceleration (Decisions, "Command limits"): per
terrain and manoeuvre, learned SMC-SS's improvement of mean dis over SMC (%) on training seeds
with the plain 0.5 m/s limit and with the approach limit at each deceleration, and the mean and the
lowest cell of each column::

    ssmr campaign configs/campaign/approach-training.yaml
    ssmr evaluate configs/campaign/approach-training-evaluate.yaml
    python benchmarks/approach_table.py runs/approach-training-evaluate
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

TERRAINS = ("grass", "gravel", "sand", "clay", "asphalt")
MANOEUVRES = ("straight", "circular", "bow")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("evaluation", type=Path, help="the folder ssmr evaluate wrote")
    args = ap.parse_args()
    imp = pd.read_csv(args.evaluation / "terrain_improvements.csv")
    ss = imp[imp.controller.str.startswith("smc-ss ")]
    plain = ss.controller.str.contains("v_max_mps=0.5 ")
    # the plain limit ignores the deceleration: one column of it
    cols = {"plain 0.5 m/s": ss[plain & ss.controller.str.endswith("decel_mps2=0.1")]}
    for label, g in ss[~plain].groupby("controller"):
        cols[f"a = {str(label).rsplit('=', 1)[1]} m/s²"] = g
    table = pd.DataFrame({
        name: g.set_index(["terrain", "manoeuvre"]).mean_dis_impr_pct for name, g in cols.items()
    }).reindex(pd.MultiIndex.from_product([TERRAINS, MANOEUVRES]))
    print("| terrain, manoeuvre | " + " | ".join(table.columns) + " |")
    print("|---|" + "---|" * len(table.columns))
    for (t, m), row in zip(table.index.tolist(), table.itertuples(index=False), strict=True):
        print(f"| {t}, {m} | " + " | ".join(f"{v:+.1f}" for v in row) + " |")
    print("| mean | " + " | ".join(f"{v:+.1f}" for v in table.mean()) + " |")
    print("| lowest | " + " | ".join(f"{v:+.1f}" for v in table.min()) + " |")


if __name__ == "__main__":
    main()
