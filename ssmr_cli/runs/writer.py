"""Run folders: created exclusively (a run never overwrites another), log written row by row
and flushed, run.yaml written at the start and replaced atomically at the end."""

from __future__ import annotations

import csv
import io
import math
import operator
import os
import re
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

import yaml

from ssmr_cli.errors import ConfigError, DataError
from ssmr_cli.runs.schema import END_STATES, LOG_FILE, META_FILE, TRUTH_COLUMNS, LogRecord


def now_iso() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def fresh_folder(requested: Path, attempts: int = 10000) -> Path:
    """Create ``requested``, or if it exists the first free ``requested-2``, ``-3``...; each
    folder is created atomically (mkdir), so two commands started together cannot share one,
    and an existing folder is never reused."""
    requested.parent.mkdir(parents=True, exist_ok=True)
    for i in range(1, attempts + 1):
        candidate = requested if i == 1 else requested.with_name(f"{requested.name}-{i}")
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        return candidate
    raise DataError(f"{requested}: no free folder name after {attempts} tries")


def create_run_dir(root: Path, base: str) -> Path:
    """A fresh run folder ``root/base`` (or ``base-2``, ...)."""
    try:
        return fresh_folder(root / base)
    except OSError as exc:
        raise ConfigError(f"output_dir: cannot create {root / base}: {exc}") from None


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        return repr(v)
    return str(v)


#: what the list repr of floats, ints, bools and None can contain, once the four words are
#: replaced: digits, sign, point, exponent, "inf", separators
_PLAIN_ROW = re.compile(r"[-+.,0-9eEinf]*")


def format_row(values: list[Any]) -> str:
    """One CSV line (with its newline) of a log row: floats as ``repr`` (shortest round trip),
    NaN and None empty, bools 1/0, other values ``str`` (csv-quoted if needed).

    The common row (floats, ints, bools, None) is formatted by one C-level ``repr`` of the
    whole list and four replacements -- no Python call per value; a ``repr`` of a float inside
    a list is the float's own ``repr``, and the four words cannot occur inside a number. Any
    other value (a string, a numpy scalar: its repr has quotes or parentheses) sends the row
    the per-value way, with the same result."""
    text = repr(values)[1:-1].replace(", ", ",")
    text = text.replace("nan", "").replace("None", "").replace("True", "1").replace("False", "0")
    if len(values) > 1 and _PLAIN_ROW.fullmatch(text):  # (csv writes a lone empty field "")
        return text + "\n"
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_fmt(v) for v in values])
    return buf.getvalue()


class RunWriter:
    """Writes ``log.csv`` incrementally and keeps ``run.yaml`` up to date."""

    def __init__(self, path: Path, columns: tuple[str, ...], meta: dict[str, Any]) -> None:
        self.path = path
        self.columns = columns
        unknown = [c for c in columns if c not in LogRecord.__dataclass_fields__]
        if unknown:
            raise ValueError(f"{path / LOG_FILE}: columns {unknown} are not LogRecord fields")
        self._with_truth = any(c in TRUTH_COLUMNS for c in columns)
        #: a record's values in column order, in one C-level call (not one getattr per column)
        self._values = operator.attrgetter(*columns)
        self.meta = dict(meta)
        self.meta.setdefault("start_time", now_iso())
        self.meta["ended"] = "running"
        self.rows = 0
        self._write_meta()
        self._fh: TextIO | None = open(path / LOG_FILE, "w", newline="", encoding="utf-8")  # noqa: SIM115
        self._csv = csv.writer(self._fh, lineterminator="\n")
        self._csv.writerow(columns)
        self._fh.flush()

    def write(self, record: LogRecord) -> None:
        """Append one cycle's record; a record of another shape than this log's columns (a
        simulated run's record without truth, a real robot's with truth, not a LogRecord at
        all) is a ValueError, and nothing is written."""
        if not isinstance(record, LogRecord):
            raise ValueError(f"{self.path / LOG_FILE}: expected a LogRecord, got "
                             f"{type(record).__name__}")
        if record.has_truth != self._with_truth:
            raise ValueError(
                f"{self.path / LOG_FILE}: the log has {len(self.columns)} columns "
                f"({'with' if self._with_truth else 'without'} the truth columns) but the "
                f"record {'lacks' if self._with_truth else 'has'} the truth values"
            )
        values = self._values(record)
        self.write_row(list(values) if len(self.columns) > 1 else [values])

    def write_row(self, values: list[Any]) -> None:
        """Append one row of values in column order (:meth:`write` builds them from a
        record); a row of another length than the header is a ValueError."""
        assert self._fh is not None, "writer is closed"
        if len(values) != len(self.columns):
            raise ValueError(f"{self.path / LOG_FILE}: a row of {len(values)} values for "
                             f"{len(self.columns)} columns")
        self._fh.write(format_row(values))
        self._fh.flush()
        self.rows += 1

    def _write_meta(self) -> None:
        tmp = self.path / (META_FILE + ".tmp")
        with open(tmp, "w", encoding="utf-8") as fh:
            yaml.safe_dump(self.meta, fh, sort_keys=False)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path / META_FILE)

    def close(self, ended: str, exit_code: int, message: str = "", **extra: Any) -> None:
        if ended not in END_STATES:
            raise ValueError(f"unknown end state {ended!r}; expected one of {END_STATES}")
        if self._fh is not None:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None
        self.meta.update(
            ended=ended, exit_code=exit_code, message=message, rows=self.rows, end_time=now_iso()
        )
        self.meta.update(extra)
        self._write_meta()
