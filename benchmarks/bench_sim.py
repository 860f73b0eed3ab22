"""Benchmark (not a test): the simulator's real-time factor in whole drives, and the compile
time of its kernels (issue #15).

    python benchmarks/bench_sim.py [--repeats 7] [--skip-compile]

Prints the machine, the load (``os.getloadavg``: the numbers are only as good as the machine
is quiet), then:

- the kernels' compile time on first use (a fresh numba cache directory, in a subprocess) and
  the time to load them from the cache (another subprocess, the normal cache): the
  simulator's (``ssmr_cli.sim.physics_kernels``) and the drive's own (``drive.loop.warm_up``:
  the reference's grid and interpolation, the SMC law, the log's row formatter, the compiled
  SMC cycle of ``ssmr_cli.drive.fused``, the OOD score), each with numba's start-up;
- the real-time factor (simulated seconds per wall-clock second) of the 110 s bow drive, in
  this process, ``ssmr_cli.drive.loop.drive`` with its log and run.yaml written, for SMC on
  ``sim://grass`` (the physics model), SMC on ``sim://grass?model=vehicle`` and SMC-SS with
  the shipped learned estimators on ``sim://grass`` (all three run by the compiled cycle,
  ``ssmr_cli.drive.fused``; SMC-SS returns to Python for numpy's OOD product): best and
  median of ``--repeats`` runs (the first run of each kind is a warm-up and not counted), and
  the best by the process's CPU time, which a busy machine inflates less than the wall-clock
  time;
- the log writer's row formatting: the compiled formatter against ``repr`` of the row's list.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
from machine import machine_line

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.loop import drive
from ssmr_cli.runs import rowformat
from ssmr_cli.runs.schema import log_columns

REPO = Path(__file__).resolve().parents[1]
BOW = REPO / "trajectories" / "bow.yaml"
CASES = {
    "SMC, sim://grass (physics)": {"robot.url": "sim://grass"},
    "SMC, sim://grass?model=vehicle": {"robot.url": "sim://grass?model=vehicle"},
    "SMC-SS learned, sim://grass (physics)": {
        "robot.url": "sim://grass", "controller.kind": "smc-ss",
        "controller.estimator.kind": "learned"},
}
_WARM = {
    "simulator kernels": (
        "import time; t0 = time.perf_counter(); "
        "from ssmr_cli.sim import physics_kernels as K; cached = K.is_cached(); K.warm_up(); "
        "print(time.perf_counter() - t0, cached)"),
    "drive kernels (grid, reference, SMC law, row formatter, SMC cycle, OOD score)": (
        "import time; t0 = time.perf_counter(); "
        "from ssmr_cli.drive import loop; said = []; loop.warm_up(said.append); "
        "print(time.perf_counter() - t0, not said)"),
}


def compile_times(code: str) -> tuple[float, float]:
    """(seconds to compile the kernels ``code`` warms up with an empty cache, seconds to load
    them cached), each in a fresh interpreter, the import of the modules included."""

    def run(env: dict[str, str]) -> tuple[float, bool]:
        out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                             capture_output=True, text=True).stdout.split()
        return float(out[0]), out[1] == "True"

    with tempfile.TemporaryDirectory() as cache:
        first, was_cached = run({**os.environ, "NUMBA_CACHE_DIR": cache})
        assert not was_cached
        run_cached, was_cached = run({**os.environ, "NUMBA_CACHE_DIR": cache})
        assert was_cached
    return first, run_cached


def factors(
    overrides: dict[str, object], repeats: int
) -> tuple[list[float], list[float], list[float]]:
    """Real-time factors of ``repeats`` bow drives: by wall-clock time and by this process's
    CPU time (``time.process_time``: what the drive would take on a core of its own), and the
    CPU time per control cycle (us, the drive's set-up included)."""
    out, cpu, per_cycle = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats + 1):
            cfg = load_config(BOW, DriveConfig, {**overrides, "output_dir": tmp, "name": f"b{i}"})
            t0, c0 = time.perf_counter(), time.process_time()
            res = drive(cfg)
            dt, dc = time.perf_counter() - t0, time.process_time() - c0
            if res.ended != "completed":
                raise SystemExit(f"{overrides}: {res.ended}: {res.message}")
            if i:
                out.append(cfg.manoeuvre.duration_s / dt)
                cpu.append(cfg.manoeuvre.duration_s / dc)
                per_cycle.append(1e6 * dc / res.rows)
    return out, cpu, per_cycle


def row_format_times(rows: int = 200, columns: int = len(log_columns(with_truth=True))
) -> tuple[float, float]:
    """(us a row for the compiled row formatter, us a row for ``repr`` of the row's list: the
    writer's former path), on random floats, best of 5."""
    rng = np.random.default_rng(0)
    block = rng.standard_normal((rows, columns)) * 10.0 ** rng.integers(-3, 3, (rows, columns))
    kinds = np.zeros(columns, np.uint8)
    out = np.empty(rows * (columns * rowformat.CELL_BYTES + 1), np.uint8)
    lists = block.tolist()
    compiled = min(timeit.repeat(lambda: rowformat.format_rows(block, rows, kinds, out),
                                 number=20, repeat=5)) / 20 / rows
    plain = min(timeit.repeat(lambda: [repr(r) for r in lists], number=20, repeat=5)) / 20 / rows
    return 1e6 * compiled, 1e6 * plain


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--skip-compile", action="store_true")
    a = ap.parse_args()
    print(machine_line())
    print("load average (1, 5, 15 min): {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    if not a.skip_compile:
        for what, code in _WARM.items():
            first, cached = compile_times(code)
            print(f"{what}: compile on first use {first:.1f} s, from the cache {cached:.2f} s")
    for name, overrides in CASES.items():
        f, c, us = factors(overrides, a.repeats)
        print(f"bow 110 s, {name}: best {max(f):.0f}x, median {statistics.median(f):.0f}x "
              f"real time ({len(f)} runs); by CPU time best {max(c):.0f}x, median "
              f"{statistics.median(c):.0f}x ({min(us):.0f} us of CPU a cycle)")
    fast, plain = row_format_times()
    n = len(log_columns(with_truth=True))
    print(f"log row of {n} floats: {fast:.1f} us compiled (runs/rowformat.py), {plain:.1f} us "
          "by repr of the list")
    print("load average (1, 5, 15 min): {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))


if __name__ == "__main__":
    main()
