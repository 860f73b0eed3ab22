"""Result folders never overwrite an earlier result."""

from __future__ import annotations

from pathlib import Path

import pytest

from ssmr_cli.analysis.output import default_output, fresh_folder, result_folder


@pytest.mark.parametrize(("command", "config", "expected"), [
    ("evaluate", "cfg/evaluate-paper.yaml", "runs/evaluate-paper"),
    ("evaluate", "cfg/grass.yaml", "runs/evaluate-grass"),
    ("stats", "stats.yaml", "runs/stats"),
])
def test_default_output(command: str, config: str, expected: str) -> None:
    assert default_output(command, Path(config)) == Path(expected)


def test_fresh_folder_takes_the_next_free_name(tmp_path: Path) -> None:
    first = fresh_folder(tmp_path / "out" / "eval")
    (first / "per_run.csv").write_text("keep me\n")
    second = fresh_folder(tmp_path / "out" / "eval")
    third = fresh_folder(tmp_path / "out" / "eval")
    assert [p.name for p in (first, second, third)] == ["eval", "eval-2", "eval-3"]
    assert (first / "per_run.csv").read_text() == "keep me\n"
    assert all(p.is_dir() for p in (first, second, third))


def test_result_folder_says_when_it_renames(tmp_path: Path) -> None:
    folder, note = result_folder(tmp_path / "x", "evaluate", Path("c.yaml"))
    assert folder == tmp_path / "x" and note is None
    again, note = result_folder(tmp_path / "x", "evaluate", Path("c.yaml"))
    assert again == tmp_path / "x-2"
    assert note == f"{tmp_path / 'x'} exists; writing to {tmp_path / 'x-2'} instead"
