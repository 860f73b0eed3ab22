"""SMC-SS's GPS slip check in the logs (issue 17; ssmr_cli.control.gps_check): per terrain and
manoeuvre, the residual of the slip estimates against the slip the GPS shows (log column
``gps_slip_residual``, logged by SMC-SS runs with the fallback on), over the cycles that have
one: its mean, the 99th percentile of its magnitude, the share of the time it is beyond the
band's two ends (``--band``, the default's [0.10, 0.20]) and the mean trust weight it gives.

The band against the logs: on training seeds (``configs/campaign/approach-training.yaml``, the
shipped checkpoint) the straight lines' and circles' |residual| ends about where the band
starts, so the check leaves the estimates alone where they are right; on the terrain the
leave-one-out model never saw, it is beyond it most of the time::

    python benchmarks/gps_slip_residual.py runs/approach-training \
        --only v_max_mps_0.7-decel_mps2_0.15
    python benchmarks/gps_slip_residual.py runs/loto-asphalt runs/terrains-heldout \
        --only fallback_true
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

TERRAINS = ("grass", "gravel", "sand", "clay", "asphalt")
MANOEUVRES = ("straight", "circular", "bow")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaigns", type=Path, nargs="+", help="campaign output folders")
    ap.add_argument("--only", default="", help="only run folders whose name ends with this")
    ap.add_argument("--band", type=float, nargs=2, default=(0.10, 0.20),
                    metavar=("FROM", "TO"), help="the fallback's gps_band (default 0.10 0.20)")
    args = ap.parse_args()
    lo, hi = args.band
    for folder in args.campaigns:
        for t in TERRAINS:
            for m in MANOEUVRES:
                logs = [p / "log.csv" for p in sorted(folder.glob(f"{m}-smc-ss-*-{t}-s*"))
                        if p.name.endswith(args.only) and (p / "log.csv").is_file()]
                if not logs:
                    continue
                r = pd.concat([pd.read_csv(f, usecols=["gps_slip_residual"]).gps_slip_residual
                               for f in logs]).dropna().to_numpy()
                if not len(r):
                    print(f"{folder.name} {t} {m}: {len(logs)} runs, no residual logged")
                    continue
                a = np.abs(r)
                weight = np.clip((hi - a) / (hi - lo), 0.0, 1.0)
                print(f"{folder.name} {t} {m}: {len(logs)} runs, residual mean "
                      f"{100 * r.mean():+.1f} pp, |residual| 99th percentile "
                      f"{100 * np.percentile(a, 99):.1f} pp, beyond {100 * lo:.0f} pp "
                      f"{100 * (a > lo).mean():.1f} %, beyond {100 * hi:.0f} pp "
                      f"{100 * (a > hi).mean():.1f} % of the time, mean weight {weight.mean():.3f}")


if __name__ == "__main__":
    main()
