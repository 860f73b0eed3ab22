"""The log writer's row formatting: ``format_row`` (the rows the compiled formatter does not
take) gives the per-value CSV, and the log stays readable after each row."""

from __future__ import annotations

import csv
import io
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ssmr_cli.runs.schema import log_columns
from ssmr_cli.runs.writer import RunWriter, _fmt, format_row


def per_value(values: list[Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_fmt(v) for v in values])
    return buf.getvalue()


def test_fast_path_equals_per_value_formatting_on_random_rows() -> None:
    rng = np.random.default_rng(0)
    pool: list[Any] = [math.nan, None, True, False, 0.0, -0.0, math.inf, -math.inf, 5e-324,
                       1.7976931348623157e308, 1e16, 1e-5, 123456789.0, 0, -7, 10**20]
    for _ in range(2000):
        n = int(rng.integers(2, 45))
        row: list[Any] = []
        for _ in range(n):
            if rng.random() < 0.3:
                row.append(pool[int(rng.integers(len(pool)))])
            else:
                row.append(float(rng.standard_normal() * 10.0 ** rng.integers(-12, 12)))
        assert format_row(row) == per_value(row), row


@pytest.mark.parametrize("odd", ["text, with comma", 'quo"te', np.float64(0.25), np.int64(3),
                                 np.bool_(True), "nan", "inf", ""])
def test_rows_with_other_values_take_the_per_value_path(odd: Any) -> None:
    row = [0.5, odd, math.nan, None, True]
    assert format_row(row) == per_value(row)
    assert format_row([odd]) == per_value([odd])


def _lines(tmp_path: Path) -> list[str]:
    return (tmp_path / "log.csv").read_text(encoding="utf-8").splitlines()[1:]


def test_each_row_is_on_disk_when_write_row_returns(tmp_path: Path) -> None:
    columns = log_columns(with_truth=False)
    w = RunWriter(tmp_path, columns, {"name": "r"}, flush_interval_s=0.0)
    n = len(columns)
    w.write_row([0.1, math.nan, True] + [None] * (n - 3))
    w.write_row([0.2, -1.5e-7, False] + [2.5] * (n - 3))
    assert _lines(tmp_path) == ["0.1,,1" + "," * (n - 3), "0.2,-1.5e-07,0" + ",2.5" * (n - 3)]
    w.close("completed", 0)


def test_quick_rows_are_flushed_in_blocks_within_the_interval(tmp_path: Path) -> None:
    columns = log_columns(with_truth=False)
    n = len(columns)
    skipped = columns.index("comp_skipped")
    w = RunWriter(tmp_path, columns, {"name": "r"}, flush_interval_s=0.2)
    rows = []
    for k in range(5):
        row: list[Any] = [0.1 * k] + [None] * (n - 1)
        row[skipped] = k % 2 == 0
        w.write_row(row)
        rows.append(per_value(row).rstrip("\n"))
    assert _lines(tmp_path) == []  # written within 0.2 s of the header: not yet flushed
    time.sleep(0.25)
    w.write_row([9.5] + [None] * (n - 1))  # the interval has passed: all six go out
    assert _lines(tmp_path) == [*rows, "9.5" + "," * (n - 1)]
    w.write_row([1.5] + [None] * (n - 1))
    w.close("completed", 0)  # close flushes the rest
    assert _lines(tmp_path)[-1] == "1.5" + "," * (n - 1) and w.rows == 7


@pytest.mark.parametrize("cut", ["after the write", "in the write"])
def test_a_flush_cut_by_ctrl_c_loses_and_doubles_no_row(tmp_path: Path, cut: str,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C arrives while a block of rows is being written (after the bytes went out, or
    half-way through them): close() still leaves every row in the log exactly once."""
    columns = log_columns(with_truth=False)
    n = len(columns)
    w = RunWriter(tmp_path, columns, {"name": "r"}, flush_interval_s=10.0)
    rows = [[0.25 * k] + [1.5] * (n - 1) for k in range(4)]
    for row in rows:
        row[columns.index("comp_skipped")] = True
    for row in rows[:3]:
        w.write_row(row)
    assert w.pending == 3
    fh = w._fh
    assert fh is not None
    real_write = fh.write

    class Raw:
        """The file with a write that is interrupted once."""

        def __getattr__(self, name: str) -> Any:
            return getattr(fh, name)

        def write(self, data: Any) -> int:
            w._fh = fh  # once
            if cut == "in the write":
                real_write(bytes(data)[:len(data) // 2])
            else:
                real_write(data)
            raise KeyboardInterrupt

    w._fh = Raw()  # type: ignore[assignment]
    with pytest.raises(KeyboardInterrupt):
        w.flush()
    w.write_row(rows[3])
    w.close("interrupted", 130)
    assert _lines(tmp_path) == [per_value(r).rstrip("\n") for r in rows] and w.rows == 4
