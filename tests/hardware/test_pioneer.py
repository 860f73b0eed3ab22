"""A real Pioneer 3-AT: set ``SSMR_ROBOT_URL`` (e.g. /dev/ttyUSB0 or socket://host:8101,
optionally ``SSMR_ROBOT_BAUD``, default 9600) and run ``python -m pytest -m hardware``.
The robot drives forward 0.2 m (2 s at 0.1 m/s): give it room."""

from __future__ import annotations

import os

import pytest

from ssmr_cli.config.drive import RobotConfig
from ssmr_cli.model.geometry import PIONEER_3AT
from ssmr_cli.robot.links_backend import LinksRobot

URL = os.environ.get("SSMR_ROBOT_URL")

pytestmark = [
    pytest.mark.hardware,
    pytest.mark.skipif(not URL, reason="set SSMR_ROBOT_URL to the Pioneer's port to run"),
]


@pytest.fixture
def robot() -> LinksRobot:
    assert URL is not None
    baud = int(os.environ.get("SSMR_ROBOT_BAUD", "9600"))
    cfg = RobotConfig(url=URL, baudrate=baud, pose_source="odometry")
    return LinksRobot(cfg.link_settings(), PIONEER_3AT)


def test_handshake_identifies_a_pioneer(robot: LinksRobot) -> None:
    try:
        first = robot.open()
        nxt = robot.step()
    finally:
        robot.close()
    identity = robot.stats()["robot"]["identity"]
    assert "Pioneer" in identity and "p3at" in identity
    assert nxt.t_s == pytest.approx(first.t_s + robot.cycle_s)


def test_two_seconds_at_a_tenth_of_a_metre_per_second_then_stop(robot: LinksRobot) -> None:
    try:
        start = robot.open()
        obs = start
        for _ in range(round(2.0 / robot.cycle_s)):
            robot.command(0.1, 0.0)
            obs = robot.step()
        moving_mps = PIONEER_3AT.wheel_radius_m * (obs.wheel_l_radps + obs.wheel_r_radps) / 2
        robot.stop()
        for _ in range(15):  # 1.5 s to come to rest
            last = robot.step()
    finally:
        robot.stop()
        robot.close()
    travelled = obs.odom_x_m - start.odom_x_m
    assert moving_mps == pytest.approx(0.1, abs=0.05)
    assert 0.1 <= travelled <= 0.3
    resting = PIONEER_3AT.wheel_radius_m * (last.wheel_l_radps + last.wheel_r_radps) / 2
    assert abs(resting) < 0.02
    assert robot.stats()["stop"] == "sent"
