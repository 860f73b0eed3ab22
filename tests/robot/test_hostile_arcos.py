"""A misbehaving ARCOS server on a real pty: ``ssmr drive`` must not end ``completed`` when the
SIP timing or content is wrong, must end with the robot's own state when it is halted, and
commands the robot to stop on every path (VEL 0 / RVEL 0, ENABLE 0, CLOSE)."""

from __future__ import annotations

import dataclasses
import re
import time
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.drive import loop
from ssmr_cli.errors import HandshakeError
from ssmr_cli.links.arcos.codec import Cmd, Sip

from ..links.fakes import FakePioneer, serve


def _drive(device: FakePioneer, tmp_path: Path, duration_s: float = 2.0,
           **robot: Any) -> tuple[loop.RunResult, dict[str, Any], float]:
    with serve(device, "pty") as server:
        cfg = DriveConfig.model_validate({
            "name": "hostile",
            "manoeuvre": {"kind": "straight", "duration_s": duration_s, "v0_mps": 0.3},
            "initial_error": {"e_x_m": 0.0, "e_y_m": 0.0},
            "robot": {"url": server.url, "pose_source": "odometry", **robot},
            "output_dir": str(tmp_path),
        })
        start = time.monotonic()
        result = loop.drive(cfg)
        wall = time.monotonic() - start
        time.sleep(0.1)  # let the fake read the last commands
    meta = yaml.safe_load((result.path / "run.yaml").read_text())
    return result, meta, wall


def _stopped(device: FakePioneer) -> None:
    """The robot was told to stop, disable the motors and close, in that order."""
    numbers = [c.number for c in device.commands]
    last_vel = max(i for i, n in enumerate(numbers) if n == Cmd.VEL)
    assert device.commands[last_vel].arg == 0
    assert numbers[-2:] == [Cmd.ENABLE, Cmd.CLOSE] and device.commands[-2].arg == 0


def test_an_honest_robot_completes_with_the_host_clock(tmp_path: Path) -> None:
    device = FakePioneer(period_s=0.1, sip_cycle_ms=100)
    result, meta, wall = _drive(device, tmp_path)
    assert result.ended == "completed" and result.exit_code == 0
    assert 1.8 <= wall <= 4.0  # 2 s of 100 ms cycles took about 2 s
    assert meta["link_stats"]["sips_rejected"] == 0
    assert abs(meta["link_stats"]["clock_ahead_max_s"]) < 0.5


@pytest.mark.parametrize(
    ("period_s", "match"),
    [(0.001, r"SIPs come faster than the 100 ms SIP cycle"),
     (0.5, r"SIPs come slower than the 100 ms SIP cycle")],
)
def test_sips_too_fast_or_too_slow_end_the_run_as_bad_robot_data(
    tmp_path: Path, period_s: float, match: str
) -> None:
    device = FakePioneer(period_s=period_s)
    result, meta, _ = _drive(device, tmp_path, duration_s=5.0)
    assert result.ended == "bad_robot_data" and result.exit_code == 4
    assert meta["ended"] == "bad_robot_data"
    assert pytest.approx(meta["rows"]) == result.rows
    assert result.rows < 50  # not the 5 s of the manoeuvre
    assert len(pd.read_csv(result.path / "log.csv")) == result.rows  # whole and readable
    assert re.search(match, meta["message"]), meta["message"]
    _stopped(device)


def test_wrong_length_sips_do_not_complete(tmp_path: Path) -> None:
    def long_length(i: int, sip: Sip) -> bytes:
        data = bytearray(sip.encode())
        if i % 3:  # two SIPs in three claim 8 bytes more than they have
            data[2] += 8
        return bytes(data)

    device = FakePioneer(period_s=0.1, tamper=long_length)
    result, meta, _ = _drive(device, tmp_path, duration_s=5.0)
    assert result.ended == "bad_robot_data" and result.exit_code == 4, meta["message"]
    assert re.search(r"only \d+ of the last \d+ SIP cycles brought a valid SIP|slower",
                     meta["message"]), meta["message"]
    _stopped(device)


def test_a_config_sip_cycle_other_than_100_ms_is_a_handshake_error(tmp_path: Path) -> None:
    """A failed handshake raises (the CLI prints it, exit code 4) and leaves no run folder
    (issue 12: the robot is opened before the run folder is made)."""
    device = FakePioneer(period_s=0.05, sip_cycle_ms=50)
    with pytest.raises(HandshakeError, match="CONFIG reports a SIP cycle of 50 ms") as exc:
        _drive(device, tmp_path)
    assert exc.value.exit_code == 4
    assert not any(tmp_path.iterdir())


def _flags_from(first: int, flags: int) -> Any:
    def tamper(i: int, sip: Sip) -> bytes:
        return (dataclasses.replace(sip, flags=flags) if i >= first else sip).encode()

    return tamper


@pytest.mark.parametrize(
    ("flags", "ended", "match"),
    [(0x0021, "estop", r"emergency stop pressed"),
     (0x0000, "motors_disabled", r"motors disabled")],
)
def test_estop_and_motors_disabled_end_the_run_with_their_own_state(
    tmp_path: Path, flags: int, ended: str, match: str
) -> None:
    device = FakePioneer(period_s=0.1, tamper=_flags_from(8, flags))
    result, meta, _ = _drive(device, tmp_path)
    assert result.ended == ended and meta["ended"] == ended and result.exit_code == 8
    assert match in meta["message"]
    assert 3 <= result.rows <= 9
    _stopped(device)


def test_motors_that_never_enable_end_the_run(tmp_path: Path) -> None:
    device = FakePioneer(period_s=0.1, tamper=_flags_from(0, 0x0000))
    result, meta, _ = _drive(device, tmp_path)
    assert result.ended == "motors_disabled"
    assert "did not enable within 1.0 s" in meta["message"]


def _impossible_from(first: int, last: int, **fields: int) -> Any:
    def tamper(i: int, sip: Sip) -> bytes:
        return (dataclasses.replace(sip, **fields) if first <= i <= last else sip).encode()

    return tamper


@pytest.mark.parametrize(
    ("fields", "match"),
    [({"vel_l": 32700, "vel_r": 32700}, r"wheel speeds 32\.700 / 32\.700 m/s exceed"),
     ({"x": 30000}, r"odometry jumped")],
)
def test_impossible_sips_are_never_fed_to_the_controller(
    tmp_path: Path, fields: dict[str, int], match: str
) -> None:
    device = FakePioneer(period_s=0.1, tamper=_impossible_from(10, 10_000, **fields))
    result, meta, _ = _drive(device, tmp_path)
    assert result.ended == "bad_robot_data" and result.exit_code == 4
    assert "3 impossible SIPs in a row" in meta["message"]
    assert re.search(match, meta["message"])
    log = pd.read_csv(result.path / "log.csv")
    assert (log["wheel_l_radps"].abs() < 20).all()  # no 32.7 m/s row
    assert log["x_m"].abs().max() < 2.0  # no 30 m jump
    assert meta["link_stats"]["sips_rejected"] == 3
    _stopped(device)


def test_one_impossible_sip_is_skipped_and_counted(tmp_path: Path) -> None:
    device = FakePioneer(period_s=0.1, sip_cycle_ms=100,
                         tamper=_impossible_from(10, 10, vel_l=32700, vel_r=32700))
    result, meta, _ = _drive(device, tmp_path)
    assert result.ended == "completed"
    assert meta["link_stats"]["sips_rejected"] == 1
    log = pd.read_csv(result.path / "log.csv")
    assert (log["wheel_l_radps"].abs() < 20).all()
    assert log["t_s"].diff().dropna().max() == pytest.approx(0.2)  # the skipped cycle's gap
