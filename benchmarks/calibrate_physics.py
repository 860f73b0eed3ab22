"""Calibration of the physics model against the paper's Section VI on grass: SMC on the three
manoeuvres, seeds 0-2, and the slip/skid statistics the README's calibration table quotes.

    python benchmarks/calibrate_physics.py                   # sim://grass (physics model)
    python benchmarks/calibrate_physics.py --robot 'sim://grass?model=vehicle'

Straight: peak s_v in the first 3 s and mean after; circular: mean s_v, mean and largest
|sigma_v|; bow: peak s_v within 3 s of each cusp (where v_d changes sign) and mean elsewhere;
each with the mean distance error and the largest ground tilt.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.loop import drive

TRAJECTORIES = Path(__file__).resolve().parent.parent / "trajectories"


def smc_log(manoeuvre: str, seed: int, url: str, out: str) -> pd.DataFrame:
    cfg = load_config(TRAJECTORIES / f"{manoeuvre}.yaml", DriveConfig,
                      {"output_dir": out, "seed": seed, "controller.kind": "smc",
                       "robot.url": url})  # fmt: skip
    return pd.read_csv(drive(cfg).path / "log.csv")


def summary(manoeuvre: str, log: pd.DataFrame) -> str:
    dis = 100.0 * log.dis_m.mean()
    tilt = float(np.degrees(np.hypot(log.roll_rad, log.pitch_rad)).max())
    tail = f"mean dis {dis:.1f} cm, tilt up to {tilt:.1f} deg"
    if manoeuvre == "straight":
        return (f"s_v peak {log.s_v[log.t_s < 3].max():.2f} in the first 3 s, then mean "
                f"{log.s_v[log.t_s >= 3].mean():.2f}; {tail}")
    if manoeuvre == "circular":
        sig = 100.0 * log.sigma_v_mps
        return (f"s_v mean {log.s_v.mean():.2f}; sigma_v mean {sig.mean():+.1f} cm/s, largest "
                f"|sigma_v| {sig.abs().max():.1f} cm/s; {tail}")
    t, vd = log.t_s.to_numpy(), log.v_d_mps.to_numpy()
    cusps = [c for c in t[1:][np.sign(vd[1:]) != np.sign(vd[:-1])] if c > 1.0]
    near = np.zeros(len(t), dtype=bool)
    peaks = []
    for c in cusps:
        w = (t > c - 3.0) & (t < c + 3.0)
        near |= w
        peaks.append(f"{log.s_v[w].max():.2f}")
    return (f"s_v peaks {' / '.join(peaks)} at the cusps (t = "
            f"{', '.join(f'{c:.1f}' for c in cusps)} s), mean {log.s_v[~near].mean():.2f} "
            f"elsewhere; {tail}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", default="sim://grass")
    ap.add_argument("--seeds", default="0,1,2")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as out:
        for m in ("straight", "circular", "bow"):
            for s in (int(x) for x in a.seeds.split(",")):
                print(f"{m:8s} seed {s}: {summary(m, smc_log(m, s, a.robot, out))}")


if __name__ == "__main__":
    main()
