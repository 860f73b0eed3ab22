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


def test_a_rerun_drives_nothing_and_says_so(tmp_path: Path) -> None:
    cfg = _campaign(tmp_path, seeds=[0, 1])
    r = CliRunner().invoke(app, ["campaign", str(cfg), "--workers", "2"])
    assert r.exit_code == 0, r.output
    assert "2 drive(s): 2 completed, 0 failed" in r.output
    again = CliRunner().invoke(app, ["campaign", str(cfg)])
    assert again.exit_code == 0, again.output
    assert "nothing to drive: all 2 drives of the grid are done" in again.output
    assert len(pd.read_csv(tmp_path / "out" / "campaign.csv")) == 2


def test_exit_code_counts_only_this_invocations_drives(tmp_path: Path) -> None:
    cfg = _campaign(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "campaign.csv").write_text(  # an index of an earlier version, without keys
        "run,manoeuvre,controller,terrain,seed,trial,ended\n"
        "old-run,straight,smc,asphalt,0,1,interrupted\n"
    )
    r = CliRunner().invoke(app, ["campaign", str(cfg)])
    assert r.exit_code == 0, r.output
    table = pd.read_csv(out / "campaign.csv")
    assert list(table.ended) == ["completed"]


def test_output_dir_naming_a_file_is_one_line(tmp_path: Path) -> None:
    cfg = _campaign(tmp_path)
    (tmp_path / "out").write_text("")
    r = CliRunner().invoke(app, ["campaign", str(cfg)])
    assert r.exit_code == 2
    out = tmp_path / "out"
    assert r.output.strip() == f"error: {cfg}: output_dir: {out} is a file, not a folder"


def test_a_bad_cluster_address_on_the_command_line_is_a_config_error(tmp_path: Path) -> None:
    r = CliRunner().invoke(app, ["campaign", str(_campaign(tmp_path)), "--cluster", "8786"])
    assert r.exit_code == 2
    assert "error: --cluster: '8786': expected a scheduler address such as tcp://HOST:8786" \
        in r.output
    assert not (tmp_path / "out").exists()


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


@pytest.mark.parametrize("workers", ["1", "2"])
def test_ctrl_c_cancels_the_rest_keeps_what_finished_and_exits_130(
    tmp_path: Path, workers: str
) -> None:
    cfg = _campaign(tmp_path, duration_s=20, seeds=[0, 1, 2, 3])
    drive = yaml.safe_load((tmp_path / "short.yaml").read_text())
    drive["realtime"] = True  # so that there is time to press Ctrl-C during the first drives
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(drive))
    p = subprocess.Popen([*CMD, "campaign", str(cfg), "--workers", workers],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out = tmp_path / "out"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        logs = list(out.glob(".incoming/*/*/log.csv"))
        if logs and len(logs[0].read_text().splitlines()) > 10:
            break
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    stdout, err = p.communicate(timeout=60)
    assert p.returncode == 130, stdout + err
    assert "Traceback" not in err and "interrupted by the user (Ctrl-C)" in err
    assert "run the campaign again to drive the rest" in err
    # nothing finished, nothing indexed; the cut drives set aside, none half-written in out
    assert [d.name for d in out.iterdir() if d.is_dir() and not d.name.startswith(".")] == []
    assert not (out / "campaign.csv").exists()
    aside = sorted((out / ".attempts").iterdir())
    assert 1 <= len(aside) <= int(workers)
    for run in aside:
        assert yaml.safe_load((run / "run.yaml").read_text())["ended"] == "interrupted"


def test_a_sweep_evaluated_by_its_values_and_compared_by_stats(tmp_path: Path) -> None:
    cfg = _campaign(tmp_path, seeds=[0, 1, 2],
                    sweep={"controller.gains.gamma1": [0.25, 1.0],
                           "controller.gains.k1": [5.5]})  # fmt: skip
    r = CliRunner().invoke(app, ["campaign", str(cfg), "--workers", "1"])
    assert r.exit_code == 0, r.output
    run = tmp_path / "out" / "straight-smc-asphalt-s0-t1-gamma1_0.25-k1_5.5"
    meta = yaml.safe_load((run / "run.yaml").read_text())
    assert meta["sweep"] == {"controller.gains.gamma1": 0.25, "controller.gains.k1": 5.5}
    assert meta["gains"]["gamma1"] == 0.25
    (tmp_path / "ev.yaml").write_text(
        "runs: [out/*]\ngroup_by: [controller.gains.gamma1, controller.gains.k1, "
        "robot.pose_source]\nbaseline: smc gamma1=0.25 k1=5.5 pose_source=truth\n")
    r = CliRunner().invoke(app, ["evaluate", str(tmp_path / "ev.yaml"), "-o",
                                 str(tmp_path / "ev")])
    assert r.exit_code == 0, r.output
    per_run = pd.read_csv(tmp_path / "ev" / "per_run.csv")
    variants = ["smc gamma1=0.25 k1=5.5 pose_source=truth",
                "smc gamma1=1.0 k1=5.5 pose_source=truth"]
    assert sorted(per_run.controller.unique()) == variants
    assert (per_run.controller.value_counts() == 3).all()
    assert set(pd.read_csv(tmp_path / "ev" / "improvements.csv").controller) == {variants[1]}
    (tmp_path / "st.yaml").write_text("metrics_csv: [ev/per_run.csv]\nmetrics: [mean_dis_cm]\n"
                                      "blocks: trial\n")
    r = CliRunner().invoke(app, ["stats", str(tmp_path / "st.yaml"), "-o", str(tmp_path / "st")])
    assert r.exit_code == 0, r.output
    assert list(pd.read_csv(tmp_path / "st" / "blocks.csv").columns[-2:]) == variants


def test_group_by_a_field_a_run_does_not_have_leaves_it_out(tmp_path: Path) -> None:
    cfg = _campaign(tmp_path)
    assert CliRunner().invoke(app, ["campaign", str(cfg), "--workers", "1"]).exit_code == 0
    (tmp_path / "ev.yaml").write_text("runs: [out/*]\ngroup_by: [controller.gains.nope]\n")
    r = CliRunner().invoke(app, ["evaluate", str(tmp_path / "ev.yaml"), "-o",
                                 str(tmp_path / "ev")])
    assert r.exit_code == 3
    assert "run.yaml has no value for group_by field 'controller.gains.nope'" in r.output


def test_ctrl_c_then_a_rerun_equals_an_uninterrupted_campaign(tmp_path: Path) -> None:
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    seeds = list(range(8))
    whole, cut = (_campaign(tmp_path / d, duration_s=30, seeds=seeds) for d in ("a", "b"))
    assert CliRunner().invoke(app, ["campaign", str(whole), "--workers", "1"]).exit_code == 0
    p = subprocess.Popen([*CMD, "campaign", str(cut), "--workers", "2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    index = tmp_path / "b" / "out" / "campaign.csv"
    deadline = time.monotonic() + 60
    while not index.exists() and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)  # after the first drive was indexed
    _, err = p.communicate(timeout=60)
    assert p.returncode in (0, 130), err  # 0: it had finished before the signal
    r = CliRunner().invoke(app, ["campaign", str(cut), "--workers", "2"])
    assert r.exit_code == 0, r.output
    assert index.read_bytes() == (tmp_path / "a" / "out" / "campaign.csv").read_bytes()
    for run in pd.read_csv(index).run:
        a, b = (tmp_path / d / "out" / run for d in ("a", "b"))
        assert (a / "log.csv").read_bytes() == (b / "log.csv").read_bytes()
