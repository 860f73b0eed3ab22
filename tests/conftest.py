"""Shared fixtures: repository paths and small drive configs."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TRAJECTORIES = REPO / "trajectories"


@pytest.fixture
def repo() -> Path:
    return REPO
