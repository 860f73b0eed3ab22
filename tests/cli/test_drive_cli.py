"""``ssmr drive`` as a user runs it."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from ..conftest import TRAJECTORIES

CMD = [sys.executable, "-m", "ssmr_cli.cli.main"]


def test_help_lists_subcommands_and_examples() -> None:
    r = subprocess.run([*CMD, "--help"], capture_output=True, text=True, check=True)
    assert "drive" in r.stdout
    r = subprocess.run([*CMD, "drive", "--help"], capture_output=True, text=True, check=True)
    assert "ssmr drive circular" in r.stdout and "<bool>" not in r.stdout


def test_drive_writes_a_run(tmp_path: Path) -> None:
    r = subprocess.run(
        [
            *CMD,
            "drive",
            str(TRAJECTORIES / "circular.yaml"),
            "-o",
            str(tmp_path),
            "-q",
            "--robot",
            "sim://asphalt?seed=2",
            "--trial",
            "3",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    (run,) = list(tmp_path.iterdir())
    meta = yaml.safe_load((run / "run.yaml").read_text())
    assert meta["seed"] == 2 and meta["trial"] == 3 and meta["ended"] == "completed"
    assert len(pd.read_csv(run / "log.csv")) == 451


@pytest.mark.parametrize(("sig", "code", "message"), [
    (signal.SIGINT, 130, "interrupted by the user (Ctrl-C)"),
    (signal.SIGTERM, 143, "terminated by SIGTERM (the robot was stopped)"),
    (signal.SIGHUP, 129, "terminated by SIGHUP (the robot was stopped)"),
])  # fmt: skip
def test_ctrl_c_or_a_kill_stops_and_keeps_a_complete_log(tmp_path: Path, sig: int, code: int,
                                                         message: str) -> None:
    """Ctrl-C, a supervisor's SIGTERM and a dropped terminal's SIGHUP all stop the robot and
    close the run; a second Ctrl-C during that cleanup is ignored."""
    p = subprocess.Popen(
        [
            *CMD,
            "drive",
            str(TRAJECTORIES / "straight.yaml"),
            "-o",
            str(tmp_path),
            "-q",
            "--realtime",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        runs = list(tmp_path.iterdir())
        if (
            runs
            and (runs[0] / "log.csv").exists()
            and len((runs[0] / "log.csv").read_text().splitlines()) > 10
        ):
            break
        time.sleep(0.1)
    p.send_signal(sig)
    _, err = p.communicate(timeout=20)
    assert p.returncode == code, err
    (run,) = list(tmp_path.iterdir())
    log = pd.read_csv(run / "log.csv")
    meta = yaml.safe_load((run / "run.yaml").read_text())
    assert meta["ended"] == "interrupted" and meta["rows"] == len(log) >= 10
    assert meta["message"] == message and "Traceback" not in err
    assert log.t_s.iloc[-1] < 45.0


def test_a_bad_checkpoint_names_the_config_file_and_field(tmp_path: Path) -> None:
    cfg = tmp_path / "d.yaml"
    cfg.write_text("manoeuvre: {kind: straight, duration_s: 3}\n"
                   "controller: {kind: smc-ss, estimator: {kind: learned, "
                   "checkpoint: models/nope.pt}}\n")
    r = subprocess.run([*CMD, "drive", str(cfg), "-o", str(tmp_path / "out"), "-q"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 6, r.stderr
    assert (f"{cfg}: controller.estimator.checkpoint: {tmp_path / 'models' / 'nope.pt'}: "
            "checkpoint not found") in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "out").exists()


def test_version_alone_prints_it() -> None:
    from ssmr_cli import __version__

    r = subprocess.run([*CMD, "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == __version__
    r = subprocess.run(CMD, capture_output=True, text=True)  # no command: the help
    assert "Usage: " in r.stdout and "drive" in r.stdout


def test_the_engine_compile_is_announced_and_ctrl_c_during_it_explained(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Before an SMC-SS drive whose estimator engine is not compiled or cached, a message says
    so (instead of a silent ~5 s at t = 0); Ctrl-C before the loop starts says what happened
    and exits 130 with nothing written."""
    from typer.testing import CliRunner

    from ssmr_cli.cli.common import COMPILING, INTERRUPTED_BEFORE_START
    from ssmr_cli.cli.main import app
    from ssmr_cli.drive import loop
    from ssmr_cli.estimation import kernels

    def interrupted(*_: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(kernels, "engine_ready", lambda: False)
    monkeypatch.setattr(loop, "drive", interrupted)
    args = ["drive", "straight", "-q", "-o", str(tmp_path / "runs")]
    r = CliRunner().invoke(app, [*args, "--controller", "smc-ss"])
    assert r.exit_code == 130
    assert r.stderr.splitlines() == [COMPILING, f"error: {INTERRUPTED_BEFORE_START}"]
    assert not (tmp_path / "runs").exists()
    r = CliRunner().invoke(app, args)  # SMC: no engine, no message
    assert r.stderr.splitlines() == [f"error: {INTERRUPTED_BEFORE_START}"]
    monkeypatch.setattr(kernels, "engine_ready", lambda: True)  # compiled or cached: quiet
    r = CliRunner().invoke(app, [*args, "--controller", "smc-ss"])
    assert r.stderr.splitlines() == [f"error: {INTERRUPTED_BEFORE_START}"]


def test_engine_ready_after_the_first_engine() -> None:
    from ssmr_cli.estimation import kernels
    from ssmr_cli.estimation.checkpoint import load_checkpoint
    from ssmr_cli.estimation.fast import StreamingEngine
    from ssmr_cli.estimation.online import SHIPPED_CHECKPOINTS

    StreamingEngine(load_checkpoint(SHIPPED_CHECKPOINTS / "pioneer-3at.pt"))
    assert kernels.engine_ready()
