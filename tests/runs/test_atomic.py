"""``runs.atomic.atomic_folder``: a folder written whole under its name, or not at all."""

from __future__ import annotations

from pathlib import Path

import pytest

from ssmr_cli.errors import OutputError
from ssmr_cli.runs.atomic import atomic_folder


def test_a_folder_appears_only_when_its_writer_finishes(tmp_path: Path) -> None:
    target = tmp_path / "bag"
    with atomic_folder(target) as tmp:
        tmp.mkdir()
        (tmp / "a.mcap").write_bytes(b"x")
        assert not target.exists()
    assert (target / "a.mcap").read_bytes() == b"x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


def test_a_failed_writer_leaves_nothing(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="half way"), atomic_folder(tmp_path / "bag") as tmp:
        tmp.mkdir()
        (tmp / "a.mcap").write_bytes(b"x")
        raise RuntimeError("half way")
    assert list(tmp_path.iterdir()) == []


def test_a_folder_that_appeared_meanwhile_is_never_replaced(tmp_path: Path) -> None:
    target = tmp_path / "bag"
    with pytest.raises(OutputError, match=r"bag: cannot write: it exists \(never overwritten\)"), \
            atomic_folder(target) as tmp:
        tmp.mkdir()
        target.mkdir()
        (target / "theirs").write_text("kept")
    assert (target / "theirs").read_text() == "kept"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]
