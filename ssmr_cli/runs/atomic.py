"""Result files written whole or not at all: write a temporary file beside the target, flush it
to disk, then rename it over the target (``os.replace`` is atomic on POSIX and Windows).

Every result writer uses this one helper (run.yaml, evaluate/stats/plot CSVs, tables and
figures, checkpoints and training metrics), so a full disk, a removed folder or a Ctrl-C leaves
either the complete file or none, never a half-written one, and the failure is one
:class:`~ssmr_cli.errors.OutputError` line naming the file.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ssmr_cli.errors import OutputError


def _temp_name(path: Path) -> Path:
    # keep the suffix: writers such as matplotlib choose the format from it
    return path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")


@contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s content to; when the block ends normally
    the file is fsynced and renamed to ``path``. If the block raises (or the disk is full),
    the temporary file is removed and the target is left as it was; an OSError becomes an
    OutputError naming ``path``."""
    target = Path(path)
    tmp = _temp_name(target)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise OutputError(f"{target}: cannot write: {reason}") from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_text(path: Path | str, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` whole or not at all; returns ``path``."""
    target = Path(path)
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return target


def write_bytes(path: Path | str, data: bytes) -> Path:
    """Write ``data`` to ``path`` whole or not at all; returns ``path``."""
    target = Path(path)
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)
    return target


@contextmanager
def atomic_folder(path: Path | str) -> Iterator[Path]:
    """Yield a temporary path (not yet existing) beside ``path`` for a writer that creates a
    whole folder (a ROS 2 bag); when the block ends normally it is renamed to ``path``, which
    must not exist. If the block raises, the temporary folder is removed: no half-written
    folder is left under the target's name. An OSError becomes an OutputError naming ``path``."""
    target = Path(path)
    tmp = _temp_name(target)
    try:
        yield tmp
        if target.exists():  # appeared meanwhile: never replaced
            raise FileExistsError(errno.EEXIST, "it exists (never overwritten)", str(target))
        os.replace(tmp, target)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise OutputError(f"{target}: cannot write: {reason}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
