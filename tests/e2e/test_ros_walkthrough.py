"""The ROS walkthrough (docs/guide/ros.md) end to end with the shipped files of examples/ros:
``ssmr sim`` on ROS, ``rosbag record`` around an SMC drive over ros://, ``ssmr import``,
``ssmr train`` (one epoch on the tiny run), and SMC-SS with the new checkpoint over ros://.
The files are used as they ship (copied to a scratch folder, the master given by
ROS_MASTER_URI as the guide does).

Skipped without ROS, failed instead with SSMR_REQUIRE_ROS=1.
"""

from __future__ import annotations

import math
import shutil
import signal
import subprocess
from pathlib import Path

import pandas as pd
import yaml

from tests.conftest import REPO
from tests.links.ros.rosgraph import (
    Child,
    RosCore,
    RosSim,
    require_ros,
    ssmr,
    stop_recorder,
    wait_until,
)

TOPICS = ["/RosAria/cmd_vel", "/RosAria/pose", "/imu/data", "/gps/fix", "/joint_states",
          "/rtk/odom"]


def _run(args: list[str], env: dict[str, str], cwd: Path, timeout_s: float = 600) -> str:
    out = subprocess.run(args, env=env, cwd=cwd, capture_output=True, text=True,
                         timeout=timeout_s)
    assert out.returncode == 0, (args, out.stdout, out.stderr)
    return out.stdout


def test_record_import_train_and_drive_smc_ss_over_ros(tmp_path: Path) -> None:
    require_ros()
    work = tmp_path / "ros-walk"
    shutil.copytree(REPO / "examples" / "ros", work)
    core = RosCore(tmp_path)
    sim = rec = None
    try:
        # the guide's ssmr sim sim.yaml, its master from ROS_MASTER_URI
        cfg = yaml.safe_load((work / "sim.yaml").read_text(encoding="utf-8"))
        assert cfg["ros"]["master"] is None
        sim = RosSim(core, tmp_path, **cfg["ros"])
        assert sim.url == f"ros://127.0.0.1:{core.port}?ns=/RosAria"
        rec = Child(["rosbag", "record", "-O", "drive.bag", *TOPICS], core.env,
                    tmp_path / "record.out", cwd=work)
        wait_until(lambda: (work / "drive.bag.active").exists(), 60.0, "rosbag record")
        _run(ssmr("drive", "drive-record.yaml"), core.env, work)
        stop_recorder(rec, work / "drive.bag")
        rec = None

        _run(ssmr("import", "import.yaml"), core.env, work)
        imported = pd.read_csv(work / "runs" / "imported" / "ros-circle" / "log.csv")
        assert len(imported) >= 200 and imported["s_v"].notna().sum() > 100

        out = _run(ssmr("train", "train.yaml", "-q"), core.env, work)
        assert "checkpoint:" in out
        assert (work / "models" / "ros-circle.pt").is_file()

        _run(ssmr("drive", "drive-smc-ss.yaml"), core.env, work)
        meta = yaml.safe_load((work / "runs" / "ros-circle-smc-ss" / "run.yaml").read_text())
        assert meta["ended"] == "completed"
        assert meta["controller"] == "smc-ss"
        assert meta["estimator"]["kind"] == "learned"
        assert Path(meta["estimator"]["checkpoint"]).name == "ros-circle.pt"
        assert meta["link_stats"]["backend"] == "ros"
        log = pd.read_csv(work / "runs" / "ros-circle-smc-ss" / "log.csv")
        assert len(log) == 101
        est = log["s_v_hat"].dropna()
        assert len(est) > 50 and all(math.isfinite(v) for v in est)
    finally:
        if rec is not None:
            rec.stop(signal.SIGINT, 60.0)
        if sim is not None:
            sim.stop()
        core.stop()
