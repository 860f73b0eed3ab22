"""Real-time factor of the physics vehicle model (issue #3).

  python benchmarks/bench_physics.py [--terrain grass] [--seed 0] [--runs 3]

Prints, for the 110 s bow manoeuvre: the bare model (open-loop bow command, no controller)
and the full drive loop with the SMC (``ssmr_cli.drive.loop.drive`` in-process, so the CLI's
import time is not counted), each as simulated seconds per wall-clock second, best of --runs.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.loop import drive
from ssmr_cli.sim.physics import PhysicsSim
from ssmr_cli.sim.terrain import PRESETS

BOW = Path(__file__).resolve().parents[1] / "trajectories" / "bow.yaml"


def bare_model(terrain: str, seed: int, duration_s: float = 110.0) -> float:
    """Simulated s per wall s of the model alone, commanded with the bow's desired velocity."""
    sim = PhysicsSim(PRESETS[terrain], seed)
    n = round(duration_s / 0.1)
    t0 = time.perf_counter()
    for k in range(n):
        t = 0.1 * k
        sim.command(0.2 * math.sin(0.1 * t), 0.2 * math.cos(0.1 * t))
        sim.advance(0.1)
        sim.drain_imu()
        sim.drain_gps()
    return sim.t_s / (time.perf_counter() - t0)


def drive_loop(terrain: str, seed: int) -> float:
    """Simulated s per wall s of the full SMC drive loop with its CSV log."""
    with tempfile.TemporaryDirectory() as out:
        cfg = load_config(
            BOW,
            DriveConfig,
            {"robot.url": f"sim://{terrain}?model=physics&seed={seed}", "output_dir": out},
        )
        t0 = time.perf_counter()
        drive(cfg)
        return cfg.manoeuvre.duration_s / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", default="grass", choices=sorted(PRESETS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    bare = max(bare_model(a.terrain, a.seed) for _ in range(a.runs))
    loop = max(drive_loop(a.terrain, a.seed) for _ in range(a.runs))
    print(f"physics model, bow 110 s on {a.terrain}, seed {a.seed}")
    print(f"  bare model       : {bare:7.1f} x real time")
    print(f"  SMC drive loop   : {loop:7.1f} x real time")


if __name__ == "__main__":
    main()
