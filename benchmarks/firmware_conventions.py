"""Tracking against ``ssmr sim`` with other firmware conventions (issue 12): the shipped
``configs/sim/drive-odometry.yaml`` (straight line, SMC, odometry pose) against
``configs/sim/mobilesim.yaml``'s server with the default firmware and with a MobileSim-like one
(whole-degree heading, one extra cycle of command latency, no RotVel, effective half-track
294 mm), each server on an ephemeral port (``tcp: 127.0.0.1:0``), in real time.

    python benchmarks/firmware_conventions.py [--duration 30]

Prints the mean and final dis of each run and their ratio (the README quotes them).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.loop import drive

ROOT = Path(__file__).resolve().parent.parent
#: the firmware options of the issue's "Done means"
MOBILESIM_LIKE = {
    "heading_resolution_deg": 1.0, "extra_latency_cycles": 1, "rot_vel": False,
    "half_track_m": 0.294,
}  # fmt: skip


def drive_against(firmware: dict[str, Any], duration_s: float, out: Path) -> pd.DataFrame:
    """Start ``ssmr sim`` (mobilesim.yaml, robot on 127.0.0.1:0, ``firmware``), drive, stop."""
    sim_cfg = yaml.safe_load((ROOT / "configs/sim/mobilesim.yaml").read_text())
    sim_cfg["robot"] = {"tcp": "127.0.0.1:0"}
    sim_cfg.update(firmware=firmware, exit_on_close=True, verbose=False)
    path = out / f"sim-{len(list(out.iterdir()))}.yaml"
    path.write_text(yaml.safe_dump(sim_cfg), encoding="utf-8")
    proc = subprocess.Popen([sys.executable, "-m", "ssmr_cli.cli.main", "sim", str(path)],
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout is not None
    url = ""
    for line in proc.stdout:
        if line.startswith("robot tcp "):
            url = line.split()[2]
        if line.strip() == "ready":
            break
    try:
        cfg = load_config(ROOT / "configs/sim/drive-odometry.yaml", DriveConfig, {
            "robot.url": url, "output_dir": str(out), "manoeuvre.duration_s": duration_s})
        res = drive(cfg)
        assert res.ended == "completed", res.message
    finally:
        proc.wait(timeout=10)
    return pd.read_csv(res.path / "log.csv")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="s (the config's: 30)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        res = {name: drive_against(fw, args.duration, out)
               for name, fw in (("default", {}), ("mobilesim-like", MOBILESIM_LIKE))}
    for name, log in res.items():
        print(f"{name:15s} mean dis {100 * log.dis_m.mean():.2f} cm, "
              f"final {100 * log.dis_m.iloc[-1]:.2f} cm")
    ratio = res["mobilesim-like"].dis_m.mean() / res["default"].dis_m.mean()
    print(f"ratio {ratio:.3f}")


if __name__ == "__main__":
    main()
