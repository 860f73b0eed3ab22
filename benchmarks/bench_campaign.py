"""Benchmark (not a test): ``ssmr campaign`` wall time with 1 and N local workers.

    python benchmarks/bench_campaign.py [--workers 2] [--part training|sweep|both]

``training``: the 96-drive ``configs/campaign/training-grass.yaml`` with ``--workers 1`` and
``--workers N`` (each into a fresh temporary folder), the speed-up, and whether the two give
the same run folders (log.csv byte for byte, run.yaml apart from time stamps).
``sweep``: a 1,000-drive sweep of short straight drives (5 s of simulated time, SMC on grass,
10 seeds x 100 values of controller.gains.gamma1) with 1 and N workers: drives per second in
all and per worker. Each campaign is run as a user runs it (``ssmr campaign`` in a
subprocess), start-up included. The load average is printed before each timing: other work
on the machine slows the parallel runs more than the single-process one.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml
from machine import machine_line

REPO = Path(__file__).resolve().parents[1]


def timed_campaign(config: Path, out: Path, workers: int) -> float:
    print(f"  load average {os.getloadavg()[0]:.2f}; --workers {workers} ...", flush=True)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ssmr_cli.cli.main", "campaign", str(config),
                    "--output", str(out), "--workers", str(workers)],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def same_runs(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.iterdir() if p.is_dir() and not p.name.startswith("."))
    other = sorted(p.name for p in b.iterdir() if p.is_dir() and not p.name.startswith("."))
    if names != other:
        return False
    for name in names:
        if (a / name / "log.csv").read_bytes() != (b / name / "log.csv").read_bytes():
            return False
        ma, mb = (yaml.safe_load((f / name / "run.yaml").read_text()) for f in (a, b))
        for m in (ma, mb):
            for k in ("start_time", "end_time"):
                m.pop(k)
            m["config"].pop("output_dir")
        if ma != mb:
            return False
    return True


def training(workers: int, tmp: Path) -> None:
    config = REPO / "configs" / "campaign" / "training-grass.yaml"
    one = timed_campaign(config, tmp / "w1", 1)
    many = timed_campaign(config, tmp / f"w{workers}", workers)
    n = sum(1 for p in (tmp / "w1").iterdir() if p.is_dir() and not p.name.startswith("."))
    print(f"training-grass.yaml ({n} drives): --workers 1 {one:.1f} s, --workers {workers} "
          f"{many:.1f} s, speed-up {one / many:.2f}x; same run folders: "
          f"{same_runs(tmp / 'w1', tmp / f'w{workers}')}")


def sweep_config(tmp: Path) -> Path:
    drive = yaml.safe_load((REPO / "trajectories" / "straight.yaml").read_text())
    drive["manoeuvre"]["duration_s"] = 5
    (tmp / "short-straight.yaml").write_text(yaml.safe_dump(drive, sort_keys=False))
    cfg = {
        "drive_configs": {"straight": "short-straight.yaml"}, "manoeuvres": ["straight"],
        "controllers": ["smc"], "terrains": ["grass"], "seeds": list(range(10)),
        "sweep": {"controller.gains.gamma1": [round(0.05 + 0.01 * i, 2) for i in range(100)]},
        "output_dir": "out",
    }  # fmt: skip
    path = tmp / "sweep-1000.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def sweep(workers: int, tmp: Path) -> None:
    config = sweep_config(tmp)
    for w in (1, workers):
        wall = timed_campaign(config, tmp / f"sweep-w{w}", w)
        n = sum(1 for p in (tmp / f"sweep-w{w}").iterdir()
                if p.is_dir() and not p.name.startswith("."))
        print(f"sweep of {n} short straight drives (5 s each), --workers {w}: {wall:.1f} s, "
              f"{n / wall:.1f} drives/s, {n / wall / w:.1f} drives/s per worker")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--part", choices=("training", "sweep", "both"), default="both")
    args = ap.parse_args()
    print(machine_line())
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        if args.part in ("training", "both"):
            training(args.workers, Path(tmp))
        if args.part in ("sweep", "both"):
            sweep(args.workers, Path(tmp))


if __name__ == "__main__":
    main()
