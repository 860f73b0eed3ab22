"""Benchmark (not a test): ``ssmr evaluate`` on 100 logs of 110 s (1100 rows of 100 ms each).

    python benchmarks/bench_evaluate.py [--runs 100] [--repeats 3]

Writes synthetic run folders (every schema column, truth columns, estimates in the SMC-SS
runs, a run.yaml with a drive-sized resolved config) into a temporary folder, then times:

- the command as a user runs it: ``python -m ssmr_cli.cli.main evaluate CONFIG`` in a fresh
  process, wall clock, interpreter start-up and imports included (the figure for the README);
- the evaluation itself in this process (find runs, read, compute, write the CSVs), without
  start-up and imports.

Median of --repeats. The target is 5 s for 100 logs.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from machine import cpu_name
from typer.testing import CliRunner

from ssmr_cli.analysis.synthetic import run_meta, synthetic_log, write_run
from ssmr_cli.cli import evaluate

REPO = Path(__file__).resolve().parents[1]
MANOEUVRES = ("straight", "circular", "bow")

#: About the size and shape of the resolved config a drive run records in run.yaml.
DRIVE_CONFIG: dict[str, Any] = {
    "manoeuvre": {"kind": "bow", "duration_s": 110.0, "v0_mps": 0.0, "w0_radps": 0.0,
                  "va_mps": 0.2, "wa_radps": 0.2, "freq_radps": 0.1},
    "initial_error": {"e_x_m": 0.3, "e_y_m": 0.1, "e_theta_rad": 0.0},
    "controller": {
        "kind": "smc-ss",
        "gains": {k: None for k in ("lambda1", "lambda2", "k1", "k2", "gamma1", "gamma2",
                                    "x0_min_m", "x0_max_m", "delta_m", "band")},
        "limits": {"v_max_mps": 0.5, "w_max_radps": 0.3, "v_cmd_max_mps": 0.7,
                   "w_cmd_max_radps": 0.6},
        "compensation": {"x0_m": None, "s_v_min": -0.5, "s_v_max": 0.8, "sigma_max_mps": 0.2},
        "estimator": {"kind": "learned", "checkpoint": None},
    },
    "robot": {"url": "sim://grass?seed=1", "baudrate": 9600, "profile": "pioneer-3at",
              "pose_source": "truth", "imu": None, "gps": None},
    "trial": 1, "seed": 0, "output_dir": "runs", "realtime": False,
}


def make_runs(root: Path, n: int) -> None:
    for i in range(n):
        manoeuvre = MANOEUVRES[i % 3]
        controller = "smc-ss" if (i // 3) % 2 else "smc"
        trial = i // 6 + 1
        log = synthetic_log(manoeuvre, seed=i, duration_s=109.9,
                            estimates=controller == "smc-ss")
        name = f"{manoeuvre}-{controller}-{trial}"
        write_run(root / name, log, run_meta(name, manoeuvre, controller, trial, len(log),
                                             config=DRIVE_CONFIG))


def time_subprocess(config: Path, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ssmr_cli.cli.main", "evaluate", str(config), "-o",
                    str(out)], check=True, capture_output=True, cwd=REPO)
    return time.perf_counter() - t0


def time_in_process(config: Path, out: Path) -> float:
    import typer

    app = typer.Typer()
    evaluate.register(app)
    t0 = time.perf_counter()
    result = CliRunner().invoke(app, [str(config), "-o", str(out)])
    elapsed = time.perf_counter() - t0
    if result.exit_code != 0:
        raise SystemExit(result.output)
    return elapsed




def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        make_runs(root / "runs", a.runs)
        config = root / "evaluate.yaml"
        config.write_text("runs: ['runs/*']\nbaseline: smc\n", encoding="utf-8")
        size_mb = sum(p.stat().st_size for p in (root / "runs").rglob("*")) / 1e6
        cold = [time_subprocess(config, root / f"cli-{i}") for i in range(a.repeats)]
        warm = [time_in_process(config, root / f"lib-{i}") for i in range(a.repeats)]
        rows = sum(1 for _ in (root / "cli-0" / "per_run.csv").open()) - 1
    print(f"machine: {cpu_name()}, {os.cpu_count()} CPUs (nproc), Python "
          f"{platform.python_version()}")
    print(f"input: {a.runs} runs x 1100 rows ({size_mb:.0f} MB of logs); {rows} runs evaluated")
    print(f"ssmr evaluate, fresh process (start-up included): median {statistics.median(cold):.2f}"
          f" s (of {', '.join(f'{t:.2f}' for t in cold)})")
    print(f"evaluation in-process (no start-up): median {statistics.median(warm):.2f} s "
          f"(of {', '.join(f'{t:.2f}' for t in warm)})")


if __name__ == "__main__":
    main()
