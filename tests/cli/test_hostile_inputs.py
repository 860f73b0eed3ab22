"""Bad inputs to every subcommand: one-line errors with the right field, never a traceback;
truncated logs flagged; Ctrl-C said; results whole or absent on a full disk."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from ssmr_cli.analysis.synthetic import write_synthetic_run
from ssmr_cli.cli import evaluate as evaluate_cli
from ssmr_cli.cli.main import app

runner = CliRunner()


def _deep(tmp_path: Path) -> Path:
    path = tmp_path / "deep.yaml"
    path.write_text("a: " + "[" * 50_000 + "]" * 50_000 + "\n")
    return path


#: every subcommand that reads a YAML config (``export`` takes a run folder)
YAML_COMMANDS = sorted(c.name or "" for c in app.registered_commands if c.name != "export")


def test_the_yaml_commands_are_all_there() -> None:
    assert {"drive", "campaign", "sim", "train", "evaluate", "stats", "plot", "import"} <= set(
        YAML_COMMANDS)


@pytest.mark.parametrize("command", YAML_COMMANDS)
def test_deeply_nested_yaml_is_a_one_line_error_in_every_subcommand(
    tmp_path: Path, command: str
) -> None:
    res = runner.invoke(app, [command, str(_deep(tmp_path))])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert lines == [f"error: {tmp_path / 'deep.yaml'}: not valid YAML: nested too deeply"]


def test_a_long_name_is_blamed_on_name_and_a_huge_one_makes_a_bounded_line(
    tmp_path: Path,
) -> None:
    traj = Path(__file__).resolve().parents[2] / "trajectories" / "straight.yaml"
    res = runner.invoke(app, ["drive", str(traj), "--name", "n" * 300, "-o", str(tmp_path)])
    assert res.exit_code == 2
    assert res.output.startswith("error: --name 'nnn")
    assert "': String should have at most 200 characters" in res.output
    assert "output_dir" not in res.output
    res = runner.invoke(app, ["drive", str(traj), "--name", "ä" * 1_000_000, "-o",
                              str(tmp_path)])
    assert res.exit_code == 2
    assert max(len(line) for line in res.output.splitlines()) < 700
    assert list(tmp_path.iterdir()) == []


def _runs(tmp_path: Path) -> Path:
    root = tmp_path / "runs"
    for c in ("smc", "smc-ss"):
        write_synthetic_run(root, "straight", c, 1, duration_s=12.0)
    return root


def _evaluate_config(tmp_path: Path, **extra: object) -> Path:
    path = tmp_path / "evaluate.yaml"
    path.write_text(yaml.safe_dump({"runs": ["runs/*"], **extra}))
    return path


def _cut_log(folder: Path, keep_rows: int) -> None:
    """Keep the header and ``keep_rows`` rows, then half of the next row (no newline)."""
    lines = (folder / "log.csv").read_text().splitlines(keepends=True)
    (folder / "log.csv").write_text("".join(lines[:keep_rows + 1]) + lines[keep_rows + 1][:20])


def test_a_truncated_log_is_a_problem_in_evaluate_and_refused_by_plot(tmp_path: Path) -> None:
    root = _runs(tmp_path)
    cut = sorted(root.iterdir())[0]
    _cut_log(cut, 60)
    res = runner.invoke(app, ["evaluate", str(_evaluate_config(tmp_path)), "-o",
                              str(tmp_path / "ev")])
    assert res.exit_code == 0, res.output
    problems = pd.read_csv(tmp_path / "ev" / "problems.csv")
    text = " ".join(problems["problem"])
    assert "cut off mid-way" in text and "log.csv has 60 rows, run.yaml says rows: 121" in text
    per_run = pd.read_csv(tmp_path / "ev" / "per_run.csv")
    assert cut.name not in set(per_run["run"])  # left out, not evaluated as a 6 s run
    # include_incomplete evaluates what there is, and still says so
    res = runner.invoke(app, ["evaluate", str(_evaluate_config(tmp_path,
                                                               include_incomplete=True)),
                              "-o", str(tmp_path / "ev2")])
    assert res.exit_code == 0, res.output
    assert "evaluated anyway" in " ".join(pd.read_csv(tmp_path / "ev2" / "problems.csv")
                                          ["problem"])
    plot = tmp_path / "plot.yaml"
    plot.write_text(yaml.safe_dump({"figures": [{"runs": [str(cut)], "kinds": ["trajectory"]}]}))
    res = runner.invoke(app, ["plot", str(plot), "-o", str(tmp_path / "pl")])
    assert res.exit_code == 3
    assert "cut off mid-way" in res.output and "refusing to use a log" in res.output
    assert not (tmp_path / "pl").exists()


def test_a_run_that_ended_running_is_flagged(tmp_path: Path) -> None:
    root = _runs(tmp_path)
    folder = sorted(root.iterdir())[0]
    meta = yaml.safe_load((folder / "run.yaml").read_text())
    meta["ended"] = "running"
    del meta["rows"]
    (folder / "run.yaml").write_text(yaml.safe_dump(meta))
    res = runner.invoke(app, ["evaluate", str(_evaluate_config(tmp_path)), "-o",
                              str(tmp_path / "ev")])
    assert res.exit_code == 0
    problems = " ".join(pd.read_csv(tmp_path / "ev" / "problems.csv")["problem"])
    assert "run ended 'running'" in problems


def test_ctrl_c_after_the_work_is_done_says_so(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    _runs(tmp_path)

    def interrupted(*args: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(evaluate_cli, "_print_summary", interrupted)
    res = runner.invoke(app, ["evaluate", str(_evaluate_config(tmp_path)), "-o",
                              str(tmp_path / "ev")])
    assert res.exit_code == 130
    assert "interrupted (Ctrl-C)" in res.output
    assert (tmp_path / "ev" / "per_run.csv").is_file()  # the work was done: it stays


def test_ctrl_c_while_writing_results_leaves_no_result_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _runs(tmp_path)
    from ssmr_cli.analysis import tables

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(tables, "write_table", interrupted)
    monkeypatch.setattr(evaluate_cli, "write_table", interrupted, raising=False)
    res = runner.invoke(app, ["evaluate", str(_evaluate_config(tmp_path)), "-o",
                              str(tmp_path / "ev")])
    assert res.exit_code == 130 and "interrupted (Ctrl-C)" in res.output
    assert not (tmp_path / "ev").exists()


# -- a real full disk: a 200 KB tmpfs in a private mount namespace (needs unshare) ---------

def _tmpfs_available() -> bool:
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-rm", "sh", "-c",
                            "mount -t tmpfs -o size=16k none /mnt && echo ok"],
                           capture_output=True, text=True)
    return probe.stdout.strip() == "ok"


TMPFS = pytest.mark.skipif(not _tmpfs_available(),
                           reason="needs unshare -rm and tmpfs mounts (user namespaces)")


def _on_full_disk(script: str, cwd: Path, size: str = "200k") -> subprocess.CompletedProcess[str]:
    """Run ``script`` (shell) with /mnt a fresh tmpfs of ``size``."""
    return subprocess.run(
        ["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size={size} none /mnt && {script}"],
        capture_output=True, text=True, cwd=cwd, timeout=300,
    )


@TMPFS
def test_drive_on_a_full_disk_records_how_it_ended(tmp_path: Path) -> None:
    traj = Path(__file__).resolve().parents[2] / "trajectories" / "bow.yaml"
    ssmr = f"{sys.executable} -m ssmr_cli.cli.main"
    res = _on_full_disk(
        f"{ssmr} drive {traj} -q -o /mnt/runs --name full; echo code=$?; "
        "cat /mnt/runs/full/run.yaml | grep -E '^(ended|rows|exit_code):'; "
        "tail -c 1 /mnt/runs/full/log.csv | od -c | head -1; ls -a /mnt/runs/full; "
        "echo lines=$(wc -l < /mnt/runs/full/log.csv)",
        tmp_path)
    out = res.stdout
    assert "code=7" in out, out + res.stderr
    assert "ended: error" in out and "ended: running" not in out
    # what fitted is kept (a 200 KB disk holds ~200 of the bow's 1,101 rows), and counted
    rows = int(re.search(r"^rows: (\d+)$", out, re.MULTILINE).group(1))  # type: ignore[union-attr]
    assert 100 <= rows < 1101, out
    assert f"lines={rows + 1}" in out  # the header and every row counted, no more
    assert "\\n" in out  # the log ends with a whole row
    assert ".reserve" not in out and ".tmp" not in out
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0]


@TMPFS
def test_evaluate_on_a_full_disk_leaves_no_half_written_result(tmp_path: Path) -> None:
    _runs(tmp_path)
    config = _evaluate_config(tmp_path)
    ssmr = f"{sys.executable} -m ssmr_cli.cli.main"
    res = _on_full_disk(f"{ssmr} evaluate {config} -o /mnt/ev; echo code=$?; ls /mnt",
                        tmp_path, size="8k")
    assert "code=7" in res.stdout, res.stdout + res.stderr
    assert "ev" not in res.stdout.split("code=7", 1)[1]  # the result folder was removed
    err = [line for line in res.stderr.splitlines() if line.startswith("error:")]
    assert len(err) == 1 and "No space left on device" in err[0]
    assert "Traceback" not in res.stderr


@TMPFS
def test_drive_on_a_disk_full_before_the_run_leaves_nothing(tmp_path: Path) -> None:
    traj = Path(__file__).resolve().parents[2] / "trajectories" / "bow.yaml"
    ssmr = f"{sys.executable} -m ssmr_cli.cli.main"
    res = _on_full_disk(f"{ssmr} drive {traj} -q -o /mnt/runs --name full; echo code=$?; "
                        "ls -a /mnt/runs", tmp_path, size="4k")
    assert "code=7" in res.stdout, res.stdout + res.stderr
    assert "full" not in res.stdout.split("code=7", 1)[1]  # no folder, no run.yaml.tmp
    assert res.stderr.strip() == "error: /mnt/runs/full: cannot start the run: No space left " \
        "on device"


def test_a_name_that_leaves_the_output_folder_is_blamed_on_the_name_option(
        tmp_path: Path) -> None:
    traj = Path(__file__).resolve().parents[2] / "trajectories" / "straight.yaml"
    res = runner.invoke(app, ["drive", str(traj), "--name", "../../x", "-o", str(tmp_path)])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --name '../../x': "), res.output
    assert str(traj) not in res.output
    assert list(tmp_path.iterdir()) == []
    assert not (tmp_path.parent.parent / "x").exists()


@pytest.mark.parametrize("command", YAML_COMMANDS)
def test_a_key_given_twice_is_an_error_naming_the_key_and_both_lines(
        tmp_path: Path, command: str) -> None:
    path = tmp_path / "twice.yaml"
    path.write_text("# a comment\ncontroller:\n  kind: smc\nseed: 1\ncontroller: smc-ss\n")
    res = runner.invoke(app, [command, str(path), *(["-o", str(tmp_path / "out")]
                                                     if command == "drive" else [])])
    assert res.exit_code == 2, res.output
    assert res.output.strip().splitlines() == [
        f"error: {path}: duplicate key 'controller' on lines 2 and 5"]
    assert not (tmp_path / "out").exists()


def test_a_key_given_twice_inside_a_mapping_is_found_and_merge_keys_still_work(
        tmp_path: Path) -> None:
    from ssmr_cli.config.loader import read_yaml
    from ssmr_cli.errors import ConfigError

    path = tmp_path / "nested.yaml"
    path.write_text("a:\n  b: 1\n  c: 2\n  b: 3\n")
    with pytest.raises(ConfigError, match=r"nested.yaml: duplicate key 'b' on lines 2 and 4"):
        read_yaml(path)
    path.write_text("base: &x {b: 1, c: 2}\nd:\n  <<: *x\n  b: 5\n")
    assert read_yaml(path)["d"] == {"b": 5, "c": 2}


@pytest.mark.parametrize("command", ["drive", "evaluate", "campaign"])
def test_an_output_inside_the_package_is_refused_unless_asked(tmp_path: Path,
                                                               command: str) -> None:
    from ssmr_cli.runs.guard import PACKAGE_DIR

    repo = Path(__file__).resolve().parents[2]
    inputs = {"drive": repo / "trajectories" / "straight.yaml",
              "evaluate": _evaluate_config(tmp_path),
              "campaign": repo / "configs" / "campaign" / "paper-grass.yaml"}
    _runs(tmp_path)
    target = PACKAGE_DIR / "test-scratch-refused"
    res = runner.invoke(app, [command, str(inputs[command]), "-o", str(target)])
    assert res.exit_code == 2, res.output
    (line,) = res.output.strip().splitlines()
    # drive and campaign name the option; evaluate its config key (which -o overrides)
    field = "output" if command == "evaluate" else "--output"
    assert line.startswith(f"error: {field}: {target} is inside the ssmr package")
    assert line.endswith("or pass --allow-package-write if you mean it")
    assert not target.exists()


#: the console script's start-up with a Ctrl-C (a real SIGINT) arriving while numba imports
_CTRL_C_AT_START_UP = """
import importlib.abc, os, signal, sys

class CtrlC(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == "numba":
            os.kill(os.getpid(), signal.SIGINT)
        return None

sys.meta_path.insert(0, CtrlC())
sys.argv = ["ssmr", "drive", "--help"]
from ssmr_cli.cli.entry import main
main()
"""


def test_ctrl_c_while_the_command_starts_is_one_line_and_130() -> None:
    """The ``ssmr`` script imports the commands (about a second); a Ctrl-C meanwhile printed
    a traceback through whatever module was importing."""
    from importlib.metadata import entry_points

    (script,) = [e for e in entry_points(group="console_scripts") if e.name == "ssmr"]
    assert script.value == "ssmr_cli.cli.entry:main"
    done = subprocess.run([sys.executable, "-c", _CTRL_C_AT_START_UP], capture_output=True,
                          text=True, timeout=120)
    assert (done.returncode, done.stdout, done.stderr) == (
        130, "", "interrupted (Ctrl-C) before the command started; nothing was done\n")
