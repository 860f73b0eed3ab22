"""Benchmark (not a test): SMC step time and the simulator's real-time factor on a bow run.

    python benchmarks/bench_drive.py [--repeats 5]

Prints the median controller step in microseconds and the real-time factor (simulated
seconds per wall-clock second) of ``ssmr drive trajectories/bow.yaml`` with SMC on the
default simulator, log writing included.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from machine import machine_line

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.control.smc import DEFAULT_GAINS, smc_step
from ssmr_cli.drive.loop import drive

REPO = Path(__file__).resolve().parents[1]


def bench_step(n: int = 20000) -> float:
    args = (0.1, 0.2, 0.3, 0.2, 0.1, 0.3, 0.25, 0.35, 0.2, 0.2, 0.01, 0.0, DEFAULT_GAINS)
    times = []
    for _ in range(n):
        t0 = time.perf_counter_ns()
        smc_step(*args)
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) / 1000.0


def bench_bow(url: str, repeats: int) -> float:
    factors = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            cfg = load_config(
                REPO / "trajectories" / "bow.yaml",
                DriveConfig,
                {"output_dir": tmp, "name": f"b{i}", "robot.url": url},
            )
            t0 = time.perf_counter()
            drive(cfg)
            factors.append(cfg.manoeuvre.duration_s / (time.perf_counter() - t0))
    return statistics.median(factors)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--robot", default="sim://grass")
    a = ap.parse_args()
    print(machine_line())
    print(f"SMC step: median {bench_step():.2f} us")
    print(f"bow run with SMC on {a.robot}: {bench_bow(a.robot, a.repeats):.0f}x real time")


if __name__ == "__main__":
    main()
