"""``ssmr sim`` as a ROS robot, seen by ROS's own tools: ``rostopic`` finds RosAria's topics
with their types, and the real ``rosbag record`` of a ``ros://`` drive imports with
``ssmr import`` into a run whose slip and skid labels follow the simulator's truth.

Skipped without ROS, failed instead with SSMR_REQUIRE_ROS=1.
"""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from rosbags.highlevel import AnyReader

from ssmr_cli.config.interchange import ImportConfig
from ssmr_cli.interchange.bag_import import time_origin_ns
from ssmr_cli.links.ros.topics import stamp_ns
from ssmr_cli.model.geometry import PIONEER_3AT
from ssmr_cli.model.kinematics import slip_labels
from tests.links.ros.rosgraph import (
    Child,
    RosCore,
    RosSim,
    drive_config,
    run_yaml,
    running_graph,
    ssmr,
    stop_recorder,
    wait_until,
)

TOPICS = {"/RosAria/cmd_vel": "geometry_msgs/Twist", "/RosAria/pose": "nav_msgs/Odometry",
          "/imu/data": "sensor_msgs/Imu", "/gps/fix": "sensor_msgs/NavSatFix",
          "/joint_states": "sensor_msgs/JointState", "/rtk/odom": "nav_msgs/Odometry"}


@pytest.fixture(scope="module")
def graph(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[RosCore, RosSim]]:
    tmp = tmp_path_factory.mktemp("ros-sim")
    with running_graph(tmp) as (core, sim):
        yield core, sim


def test_rostopic_sees_rosaria_topics_with_their_types(graph: tuple[RosCore, RosSim]) -> None:
    core, sim = graph
    assert sim.url == f"ros://127.0.0.1:{core.port}?ns=/RosAria"
    for topic, msgtype in TOPICS.items():
        out = subprocess.run(["rostopic", "type", topic], env=core.env, capture_output=True,
                             text=True, timeout=60)
        assert out.stdout.strip() == msgtype, (topic, out.stdout, out.stderr)
    one = subprocess.run(["rostopic", "echo", "-n", "1", "/RosAria/pose"], env=core.env,
                         capture_output=True, text=True, timeout=60)
    doc = yaml.safe_load(one.stdout.split("---")[0])
    assert doc["header"]["frame_id"] == "odom" and doc["child_frame_id"] == "base_link"
    assert doc["header"]["stamp"]["secs"] > 1_000_000_000  # wall-clock ROS time


def test_the_robot_stops_without_a_twist_for_cmd_vel_timeout(
    graph: tuple[RosCore, RosSim]
) -> None:
    """One Twist from ``rostopic pub``, then none: RosAria's cmd_vel_timeout (0.6 s) stops the
    motors; the odometry's twist shows it."""
    core, _ = graph
    pose = Child(["rostopic", "echo", "-p", "/RosAria/pose/twist/twist/linear/x"], core.env,
                 core.home / "pose-v.csv")
    try:
        wait_until(lambda: len(pose.text().splitlines()) > 3, 60.0, "the pose's speed")
        subprocess.run(["rostopic", "pub", "-1", "/RosAria/cmd_vel", "geometry_msgs/Twist",
                        "{linear: {x: 0.3}}"], env=core.env, capture_output=True, timeout=60)

        def speeds() -> list[float]:
            return [float(r.split(",")[1]) for r in pose.text().splitlines()
                    if r and r[0].isdigit()]

        wait_until(lambda: max(speeds()) > 0.05, 30.0, "the robot to move")
        wait_until(lambda: max(speeds()[-5:]) == 0.0, 30.0, "the robot to stop again")
    finally:
        pose.stop()


def record_drive(core: RosCore, sim: RosSim, tmp: Path, name: str, duration_s: float,
                 **extra: object) -> Path:
    """``rosbag record`` of the topic map's topics around one ``ssmr drive`` over ros://;
    returns the bag."""
    bag = tmp / f"{name}.bag"
    rec = Child(["rosbag", "record", "-O", str(bag), *TOPICS], core.env, tmp / "record.out")
    try:
        # the recorder subscribes before the drive starts
        wait_until(lambda: (tmp / f"{name}.bag.active").exists(), 60.0, "rosbag record")
        cfg = drive_config(tmp, sim.url, name, duration_s, **extra)
        child = Child(ssmr("drive", str(cfg)), core.env, tmp / f"{name}.out")
        assert child.wait(300) == 0, child.text()
        child.stop()
    finally:
        stop_recorder(rec, bag)
    return bag


def test_rosbag_record_of_a_drive_imports_with_labels_following_the_truth(
    graph: tuple[RosCore, RosSim], tmp_path: Path
) -> None:
    core, sim = graph
    bag = record_drive(core, sim, tmp_path, "ros-rec", 15.0)
    assert run_yaml(tmp_path, "ros-rec")["ended"] == "completed"
    imp = {"bag": bag.name, "out": "runs/imported/ros-rec", "cycle": "rate", "rate_hz": 10.0,
           "run": {"terrain": "grass", "manoeuvre": "circular", "controller": "smc"}}
    cfg_path = tmp_path / "import.yaml"
    cfg_path.write_text(yaml.safe_dump(imp), encoding="utf-8")
    out = subprocess.run(ssmr("import", str(cfg_path)), capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    run = tmp_path / "runs" / "imported" / "ros-rec"
    log = pd.read_csv(run / "log.csv")
    meta = yaml.safe_load((run / "run.yaml").read_text(encoding="utf-8"))
    assert meta["config"]["topics"]["wheel_speeds"] == "/joint_states"
    assert meta["pose_source"] == "ground_truth:/rtk/odom"
    assert len(log) >= 150  # 15 s (and the settle before it) at 10 Hz

    # the truth: the simulator's true body velocity on /rtk/odom (twist: vx, vy, w) with the
    # encoders' wheel speeds, Eqs. 10-15 at each imported cycle
    origin_ns = time_origin_ns(bag, ImportConfig(bag=str(bag), out="x"), PIONEER_3AT)
    t_ns, vx, vy = [], [], []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/rtk/odom"]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            t_ns.append(stamp_ns(msg.header.stamp))  # type: ignore[attr-defined]
            vx.append(msg.twist.twist.linear.x)  # type: ignore[attr-defined]
            vy.append(msg.twist.twist.linear.y)  # type: ignore[attr-defined]
    t_truth = (np.array(t_ns) - origin_ns) / 1e9
    t = log["t_s"].to_numpy()
    p = PIONEER_3AT
    s_true, sig_true = slip_labels(
        log["wheel_l_radps"].to_numpy(), log["wheel_r_radps"].to_numpy(),
        np.interp(t, t_truth, vx), np.interp(t, t_truth, vy), p.wheel_radius_m, p.track_m, p.x0_m)
    v_ix = p.wheel_radius_m * (log["wheel_l_radps"] + log["wheel_r_radps"]).to_numpy() / 2
    moving = (np.abs(v_ix) > 0.1) & np.isfinite(log["s_v"].to_numpy()) & np.isfinite(s_true)
    assert moving.sum() >= 80
    ds = log["s_v"].to_numpy()[moving] - s_true[moving]
    dsig = log["sigma_v_mps"].to_numpy()[moving] - sig_true[moving]
    print(f"s_v: true mean {s_true[moving].mean():.4f}, |diff| median {np.median(abs(ds)):.4f};"
          f" sigma_v: true mean {sig_true[moving].mean():.4f}, |diff| median "
          f"{np.median(abs(dsig)):.4f}")
    assert np.median(np.abs(ds)) < 0.03
    assert np.median(np.abs(dsig)) < 0.01


def test_a_ros_sim_config_refuses_byte_links_beside_it() -> None:
    from ssmr_cli.config.sim import SimConfig

    with pytest.raises(ValueError, match=r"ros: the robot is served on ROS; remove robot "):
        SimConfig.model_validate({"ros": {}, "robot": {"tcp": "127.0.0.1:0"}})
    with pytest.raises(ValueError, match=r"ros.master\n.*is not HOST:PORT"):
        SimConfig.model_validate({"ros": {"master": "localhost"}})
    assert SimConfig.model_validate({"ros": {"master": "127.0.0.1:11411"}}).ros is not None
