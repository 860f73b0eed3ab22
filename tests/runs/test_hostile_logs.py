"""Logs that lie: repeated columns, inf values, time running backwards, cut rows, row counts
that disagree with run.yaml; and the atomic writer every result goes through."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml

from ssmr_cli.errors import DataError, OutputError
from ssmr_cli.runs.atomic import atomic_path, write_text
from ssmr_cli.runs.reader import load_run, read_log, require_whole


def _run(tmp_path: Path, text: str, meta: dict[str, object] | None = None) -> Path:
    folder = tmp_path / "r"
    folder.mkdir()
    (folder / "log.csv").write_text(text)
    (folder / "run.yaml").write_text(yaml.safe_dump(meta or {"name": "r", "ended": "completed"}))
    return folder


def test_repeated_columns_are_refused(tmp_path: Path) -> None:
    folder = _run(tmp_path, "t_s,dis_m,dis_m\n0,1,2\n")
    with pytest.raises(DataError, match=r"log\.csv: repeated column\(s\): dis_m"):
        read_log(folder)


def test_inf_values_are_refused_naming_column_and_line(tmp_path: Path) -> None:
    folder = _run(tmp_path, "t_s,dis_m\n0,1\n0.1,inf\n")
    with pytest.raises(DataError, match=r"column dis_m: non-finite value on line 3"):
        read_log(folder, required=("t_s",))


@pytest.mark.parametrize("times", ["0,0.2,0.1", "0,0.1,0.1"])
def test_time_that_does_not_increase_is_refused(tmp_path: Path, times: str) -> None:
    rows = "".join(f"{t},0\n" for t in times.split(","))
    folder = _run(tmp_path, "t_s,dis_m\n" + rows)
    with pytest.raises(DataError, match=r"t_s does not increase on line 4"):
        read_log(folder)


def test_a_cut_row_is_dropped_and_flagged_and_a_short_log_flagged(tmp_path: Path) -> None:
    folder = _run(tmp_path, "t_s,dis_m\n0,1\n0.1,2\n0.2,3", {"name": "r", "ended": "completed",
                                                           "rows": 5})
    with pytest.raises(DataError, match=r"last row is cut off"):
        read_log(folder)  # without a place to say so, it is an error
    run = load_run(folder)
    assert list(run.log["t_s"]) == [0.0, 0.1]
    assert run.issues == (
        "the last row of log.csv (line 4) is cut off mid-way; left out",
        "log.csv has 2 rows, run.yaml says rows: 5 (a truncated or edited log)",
    )
    with pytest.raises(DataError, match=r"refusing to use a log that may not be the whole run"):
        require_whole(run)


def test_a_whole_log_has_no_issues(tmp_path: Path) -> None:
    folder = _run(tmp_path, "t_s,dis_m\n0,1\n0.1,2\n", {"name": "r", "ended": "completed",
                                                        "rows": 2})
    assert require_whole(load_run(folder)).issues == ()


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path: Path) -> None:
    target = tmp_path / "per_run.csv"
    write_text(target, "old\n")

    with pytest.raises(OutputError, match=r"per_run\.csv: cannot write: No space left"):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise OSError(28, os.strerror(28))
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["per_run.csv"]

    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["per_run.csv"]
    write_text(target, "new\n")
    assert target.read_text() == "new\n"


def test_atomic_write_keeps_the_suffix_for_format_sniffing_writers(tmp_path: Path) -> None:
    with atomic_path(tmp_path / "fig.png") as tmp:
        assert tmp.suffix == ".png" and tmp.parent == tmp_path
        tmp.write_bytes(b"png")
    assert (tmp_path / "fig.png").read_bytes() == b"png"
