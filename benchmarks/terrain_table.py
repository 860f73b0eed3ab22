"""The README's per-terrain tracking tables (issue 17: "Held-out terrains", "Leave one terrain
out") from an ``ssmr evaluate`` folder of a campaign with ``sweep: {controller.estimator.fallback:
[true, false]}``: per terrain, SMC's mean dis (straight / circular / bow, cm), the improvement of
mean dis over SMC of SMC-SS with the fallback and with the paper's law (the 10-seed means,
``terrain_improvements.csv``) with, in brackets, on how many seeds SMC-SS has the lower mean dis
(``per_run.csv``), and the pooled slip MAE, skid MAE, mean OOD score and mean GPS slip
residual (pp; logged by the fallback's runs only) (``terrain_estimators.csv``)::

    ssmr evaluate configs/campaign/terrains-heldout-evaluate.yaml
    python benchmarks/terrain_table.py runs/terrains-heldout-evaluate
"""

from __future__ import annotations

import argparse
import re
from collections import defaultdict
from pathlib import Path

import pandas as pd

TERRAINS = ("grass", "gravel", "sand", "clay", "asphalt")
MANOEUVRES = ("straight", "circular", "bow")
SMC = "smc fallback=True"
VARIANTS = ("smc-ss fallback=True", "smc-ss fallback=False")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("evaluation", type=Path, help="the ssmr evaluate output folder")
    d = ap.parse_args().evaluation
    imp = pd.read_csv(d / "terrain_improvements.csv").set_index(
        ["terrain", "manoeuvre", "controller"])["mean_dis_impr_pct"]
    est = pd.read_csv(d / "terrain_estimators.csv")
    est = est[est.manoeuvre == "all"].set_index("terrain")
    dis: dict[tuple[str, str, str], dict[str, float]] = defaultdict(dict)
    per = pd.read_csv(d / "per_run.csv")
    for run, terrain, man, ctrl, mean_dis in zip(
            per.run, per.terrain, per.manoeuvre, per.controller,
            per.mean_dis_cm.to_numpy(dtype=float), strict=True):
        seed = re.search(r"-s(\d+)-t", str(run))
        if seed is None:
            raise SystemExit(f"{d / 'per_run.csv'}: run {run!r} names no seed")
        dis[(str(terrain), str(man), str(ctrl))][seed.group(1)] = float(mean_dis)
    for t in TERRAINS:
        base = [dis[(t, m, SMC)] for m in MANOEUVRES]
        if not all(base):
            continue
        cells = []
        for c in VARIANTS:
            for m, b in zip(MANOEUVRES, base, strict=True):
                s = dis[(t, m, c)]
                wins = sum(s[k] < b[k] for k in b)
                cells.append(f"{imp[(t, m, c)]:+.1f} % ({wins}/{len(b)})")
        smc = " / ".join(f"{sum(b.values()) / len(b):.2f}" for b in base)
        e = est.loc[t]
        print(f"| {t} | {smc} | " + " | ".join(cells) + f" | {e.slip_mae_pct:.2f} | "
              f"{e.skid_mae_mmps:.2f} | {e.ood_score_mean:.2f} | "
              f"{100 * e.gps_slip_residual_mean:+.1f} |")


if __name__ == "__main__":
    main()
