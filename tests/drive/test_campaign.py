from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from ssmr_cli.config.campaign import CampaignConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.campaign import run_campaign
from ssmr_cli.errors import ConfigError

from ..conftest import TRAJECTORIES


def _short_drive(tmp_path: Path) -> Path:
    cfg = yaml.safe_load((TRAJECTORIES / "circular.yaml").read_text())
    cfg["manoeuvre"]["duration_s"] = 3
    p = tmp_path / "short.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return p


def test_campaign_drives_the_grid_and_indexes_it(tmp_path: Path) -> None:
    short = _short_drive(tmp_path)
    c = tmp_path / "c.yaml"
    c.write_text(yaml.safe_dump({
        "drive_configs": {"circular": str(short)}, "manoeuvres": ["circular"],
        "controllers": ["smc", "smc-ss"], "estimator": "oracle", "seeds": [7, 9],
        "output_dir": str(tmp_path / "out"),
    }))  # fmt: skip
    index = run_campaign(load_config(c, CampaignConfig), tmp_path)
    table = pd.read_csv(index)
    assert len(table) == 4 and (table.ended == "completed").all()
    assert sorted(zip(table.seed, table.trial, strict=True)) == [(7, 1), (7, 1), (9, 2), (9, 2)]
    for run in table.run:
        meta = yaml.safe_load((tmp_path / "out" / run / "run.yaml").read_text())
        assert meta["robot_url"] == f"sim://grass?seed={meta['seed']}"


def test_campaign_rejects_a_bad_grid_before_driving(tmp_path: Path) -> None:
    c = tmp_path / "c.yaml"
    c.write_text("manoeuvres: [circular]\ncontrollers: [smc]\nseeds: [1, 1]\n")
    with pytest.raises(ConfigError, match=r"seeds: Value error, seeds must be distinct"):
        load_config(c, CampaignConfig)
