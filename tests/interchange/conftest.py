"""Drives of the built-in simulator to record as bags (module scope: a drive takes ~0.2 s)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive import loop

from ..conftest import TRAJECTORIES


def sim_drive(out: Path, manoeuvre: str = "straight", duration_s: float = 20.0,
              seed: int = 1, **over: Any) -> Path:
    """A drive of the simulated Pioneer on grass; returns the run folder."""
    cfg = load_config(TRAJECTORIES / f"{manoeuvre}.yaml", DriveConfig, {
        "output_dir": str(out), "manoeuvre.duration_s": duration_s, "robot.url": "sim://grass",
        "seed": seed, **over})
    res = loop.drive(cfg)
    assert res.ended == "completed", res.message
    return res.path


@pytest.fixture(scope="module")
def drive_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sim_drive(tmp_path_factory.mktemp("drive"))


@pytest.fixture(scope="module")
def drive_log(drive_run: Path) -> pd.DataFrame:
    return pd.read_csv(drive_run / "log.csv")
