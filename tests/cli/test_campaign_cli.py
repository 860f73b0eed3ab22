"""``ssmr campaign`` as a user runs it: exit codes, a bad grid rejected before anything is
written, Ctrl-C, and the help's example config."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from ssmr_cli.cli.main import app

from ..conftest import TRAJECTORIES

CMD = [sys.executable, "-m", "ssmr_cli.cli.main"]


def _campaign(tmp_path: Path, duration_s: float = 2, **over: Any) -> Path:
    """A one-drive campaign (SMC, straight, asphalt, seed 0) into ``tmp_path/out``; ``over``
    replaces its keys."""
    drive = yaml.safe_load((TRAJECTORIES / "straight.yaml").read_text())
    drive["manoeuvre"]["duration_s"] = duration_s
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(drive))
    cfg: dict[str, Any] = {
        "drive_configs": {"straight": "short.yaml"}, "manoeuvres": ["straight"],
        "controllers": ["smc"], "terrains": ["asphalt"], "seeds": [0], "output_dir": "out",
    }  # fmt: skip
    cfg.update(over)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_help_shows_the_example_config_as_written() -> None:
    r = CliRunner().invoke(app, ["campaign", "--help"], terminal_width=100)
    assert r.exit_code == 0
    assert "manoeuvres: [straight, circular, bow]" in r.output
    assert "controllers: [smc, smc-ss]" in r.output and "terrains: [grass]" in r.output


def test_a_copied_config_finds_the_shipped_manoeuvres(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    # no drive_configs: the manoeuvre is the shipped straight.yaml, found by name; output_dir
    # is relative to the config file, not to the working directory (another folder here)
    (tmp_path / "copied").mkdir()
    cfg = tmp_path / "copied" / "c.yaml"
    cfg.write_text(yaml.safe_dump({"manoeuvres": ["straight"], "controllers": ["smc"],
                                   "terrains": ["asphalt"], "seeds": [0], "output_dir": "out"}))
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    r = CliRunner().invoke(app, ["campaign", "../copied/c.yaml"])
    assert r.exit_code == 0, r.output
    (run,) = pd.read_csv(tmp_path / "copied" / "out" / "campaign.csv")["run"]
    meta = yaml.safe_load((tmp_path / "copied" / "out" / run / "run.yaml").read_text())
    assert meta["config"]["manoeuvre"]["duration_s"] == 45  # the shipped straight line
    assert not list((tmp_path / "elsewhere").iterdir())


def test_exit_code_counts_only_this_invocations_drives(tmp_path: Path) -> None:
    cfg = _campaign(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "campaign.csv").write_text(  # an earlier campaign, interrupted
        "run,manoeuvre,controller,terrain,seed,trial,ended\n"
        "old-run,straight,smc,asphalt,0,1,interrupted\n"
    )
    r = CliRunner().invoke(app, ["campaign", str(cfg)])
    assert r.exit_code == 0, r.output
    table = pd.read_csv(out / "campaign.csv")
    assert list(table.ended) == ["interrupted", "completed"]


@pytest.mark.parametrize(
    ("over", "line"),
    [
        ({"terrains": ["asphalt", "nowhere"]}, "terrains[1]: unknown terrain 'nowhere'"),
        ({"model": "bogus"}, "model: unknown model 'bogus'"),
        ({"manoeuvres": ["zigzag"]}, "manoeuvres[0]: Input should be 'straight'"),
        ({"drive_configs": {"straight": "nope.yaml"}}, "drive_configs.straight: file not found"),
        (
            {"controllers": ["smc", "smc-ss"], "estimator": "learned", "checkpoint": "no.pt"},
            "checkpoint: checkpoint not found",
        ),
    ],
)
def test_a_bad_grid_fails_before_anything_is_written(
    tmp_path: Path, over: dict[str, Any], line: str
) -> None:
    cfg = _campaign(tmp_path, **over)
    r = CliRunner().invoke(app, ["campaign", str(cfg)])
    assert r.exit_code == 2, r.output
    assert f"error: {cfg}: {line}" in r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)
    assert not (tmp_path / "out").exists()


def test_all_problems_of_a_grid_are_reported_one_a_line(tmp_path: Path) -> None:
    cfg = _campaign(tmp_path, terrains=["mud", "asphalt", "nowhere"], model="bogus")
    r = CliRunner().invoke(app, ["campaign", str(cfg)])
    assert r.exit_code == 2
    lines = r.output.strip().removeprefix("error: ").splitlines()
    assert [ln.split(": ")[:2] for ln in lines] == [
        [str(cfg), "terrains[0]"], [str(cfg), "terrains[2]"], [str(cfg), "model"],
    ]  # fmt: skip


def test_ctrl_c_stops_after_the_interrupted_drive_and_exits_130(tmp_path: Path) -> None:
    cfg = _campaign(tmp_path, duration_s=20, seeds=[0, 1])
    drive = yaml.safe_load((tmp_path / "short.yaml").read_text())
    drive["realtime"] = True  # so that there is time to press Ctrl-C during the first drive
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(drive))
    p = subprocess.Popen(
        [*CMD, "campaign", str(cfg)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    out = tmp_path / "out"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        logs = list(out.glob("*/log.csv"))
        if logs and len(logs[0].read_text().splitlines()) > 10:
            break
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    stdout, err = p.communicate(timeout=30)
    assert p.returncode == 130, stdout + err
    assert "Traceback" not in err and "interrupted" in err
    table = pd.read_csv(out / "campaign.csv")
    assert list(table.ended) == ["interrupted"]  # the second drive never started
    (run,) = [d for d in out.iterdir() if d.is_dir()]
    assert table.run[0] == run.name
    assert yaml.safe_load((run / "run.yaml").read_text())["ended"] == "interrupted"
