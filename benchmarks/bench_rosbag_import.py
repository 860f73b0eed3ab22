"""Benchmark (not a test): ``ssmr import`` of a 10-minute RosAria-shaped bag with a 100 Hz IMU.

    python benchmarks/bench_rosbag_import.py [--minutes 10] [--repeats 3]

Drives the simulated Pioneer (``sim://grass``, circular manoeuvre) for --minutes, records the
drive as a RosAria-shaped bag in each storage (ROS 1 .bag, ROS 2 sqlite3, ROS 2 MCAP) with the
tests' bag writer (tests/interchange/bags.py: /RosAria/cmd_vel, /RosAria/pose, /rtk/fix at
10 Hz, /imu/data at 100 Hz, /ssmr/desired), then times:

- the command as a user runs it: ``python -m ssmr_cli.cli.main import CONFIG`` in a fresh
  process, wall clock, start-up and imports included (the figure for the README);
- the import itself in this process (read the bag, resample, labels, write the run folder).

Median of --repeats.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import pandas as pd
import yaml
from machine import machine_line

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.interchange import ImportConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive import loop
from ssmr_cli.interchange.bag_import import import_bag

REPO = Path(__file__).resolve().parents[1]


def _bag_writer() -> ModuleType:
    """tests/interchange/bags.py, loaded by path (the benchmark records bags as the tests do)."""
    path = REPO / "tests" / "interchange" / "bags.py"
    spec = importlib.util.spec_from_file_location("ssmr_bench_bags", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    bags = _bag_writer()
    print(machine_line())
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        cfg = load_config(REPO / "trajectories" / "circular.yaml", DriveConfig, {
            "output_dir": str(tmp / "drives"), "manoeuvre.duration_s": args.minutes * 60,
            "robot.url": "sim://grass", "seed": 0})
        t = time.perf_counter()
        res = loop.drive(cfg)
        log = pd.read_csv(res.path / "log.csv")
        print(f"drive: {len(log)} cycles ({log['t_s'].iloc[-1]:.0f} s) in "
              f"{time.perf_counter() - t:.1f} s")
        for storage in ("ros1", "sqlite3", "mcap"):
            name = "p3at.bag" if storage == "ros1" else f"p3at-{storage}"
            t = time.perf_counter()
            bag = bags.write_rosaria_bag(log, tmp / name, storage)
            size = sum(p.stat().st_size for p in ([bag] if bag.is_file() else bag.rglob("*")))
            print(f"{storage}: wrote {name} ({size / 1e6:.1f} MB) in "
                  f"{time.perf_counter() - t:.1f} s")
            topics = {"ground_truth": {"topic": "/rtk/fix"}}
            inproc, cli = [], []
            for i in range(args.repeats):
                t = time.perf_counter()
                import_bag(ImportConfig(bag=str(bag), out=str(tmp / f"in-{storage}-{i}"),
                                        topics=topics))  # type: ignore[arg-type]
                inproc.append(time.perf_counter() - t)
                config = tmp / f"import-{storage}-{i}.yaml"
                config.write_text(yaml.safe_dump({"bag": str(bag), "topics": topics,
                                                  "out": str(tmp / f"cli-{storage}-{i}")}))
                t = time.perf_counter()
                subprocess.run([sys.executable, "-m", "ssmr_cli.cli.main", "import", str(config)],
                               check=True, capture_output=True)
                cli.append(time.perf_counter() - t)
            rows = len(pd.read_csv(tmp / f"in-{storage}-0" / "log.csv"))
            print(f"{storage}: import {rows} cycles: in process {statistics.median(inproc):.2f} s,"
                  f" command {statistics.median(cli):.2f} s (median of {args.repeats})")


if __name__ == "__main__":
    main()
