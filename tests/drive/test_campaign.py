from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml

from ssmr_cli.config.campaign import CampaignConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive import campaign
from ssmr_cli.drive.campaign import CampaignItem, drive_config, run_campaign
from ssmr_cli.drive.loop import RunResult
from ssmr_cli.errors import ConfigError
from ssmr_cli.estimation.online import SHIPPED_CHECKPOINTS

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
    index = run_campaign(load_config(c, CampaignConfig), tmp_path).index
    table = pd.read_csv(index)
    assert len(table) == 4 and (table.ended == "completed").all()
    assert sorted(zip(table.seed, table.trial, strict=True)) == [(7, 1), (7, 1), (9, 2), (9, 2)]
    for run in table.run:
        meta = yaml.safe_load((tmp_path / "out" / run / "run.yaml").read_text())
        assert meta["robot_url"] == f"sim://grass?seed={meta['seed']}"


def test_campaign_rejects_a_bad_grid_before_driving(tmp_path: Path) -> None:
    c = tmp_path / "c.yaml"
    c.write_text("manoeuvres: [circular]\ncontrollers: [smc]\nseeds: [1, 1]\n")
    with pytest.raises(ConfigError, match=r"seeds: (Value error, )?seeds must be distinct"):
        load_config(c, CampaignConfig)


def _campaign(tmp_path: Path, **over: Any) -> Path:
    c = tmp_path / "c.yaml"
    cfg = {"drive_configs": {"circular": str(_short_drive(tmp_path))}, "manoeuvres": ["circular"],
           "controllers": ["smc"], "terrains": ["asphalt"], "seeds": [0, 1],
           "output_dir": str(tmp_path / "out")}  # fmt: skip
    c.write_text(yaml.safe_dump({**cfg, **over}))
    return c


@pytest.mark.parametrize(
    ("over", "match"),
    [
        (
            {"terrains": ["asphalt", "nowhere"]},
            r"c\.yaml: terrains\[1\]: unknown terrain 'nowhere'",
        ),
        ({"model": "bogus"}, r"c\.yaml: model: unknown model 'bogus'; expected one of \['physics'"),
        (
            {"manoeuvres": ["circular", "zigzag"]},
            r"c\.yaml: manoeuvres\[1\]: Input should be 'straight', 'circular' or 'bow'",
        ),
    ],
)
def test_grid_values_are_checked_when_the_config_is_read(
    tmp_path: Path, over: dict[str, Any], match: str
) -> None:
    with pytest.raises(ConfigError, match=match):
        load_config(_campaign(tmp_path, **over), CampaignConfig)


def test_missing_files_fail_before_anything_is_written(tmp_path: Path) -> None:
    c = _campaign(tmp_path, drive_configs={"circular": "nope.yaml"}, controllers=["smc", "smc-ss"],
                  checkpoint="models/none.pt")  # fmt: skip
    cfg = load_config(c, CampaignConfig)
    with pytest.raises(ConfigError) as err:
        run_campaign(cfg, tmp_path, source="c.yaml")
    assert str(err.value).splitlines() == [
        f"c.yaml: drive_configs.circular: file not found: {tmp_path / 'nope.yaml'}",
        f"c.yaml: checkpoint: checkpoint not found: {tmp_path / 'models' / 'none.pt'}",
    ]
    assert not (tmp_path / "out").exists()


def test_the_checkpoint_is_taken_from_the_config_files_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "models").mkdir()
    ckpt = tmp_path / "models" / "p.pt"
    ckpt.write_bytes((SHIPPED_CHECKPOINTS / "pioneer-3at.pt").read_bytes())
    cfg = load_config(_campaign(tmp_path, controllers=["smc-ss"], checkpoint="models/p.pt"),
                      CampaignConfig)  # fmt: skip
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    campaign.plan_campaign(cfg, tmp_path)  # found, although not under the working directory
    dcfg = drive_config(cfg, tmp_path, CampaignItem("circular", "smc-ss", "asphalt", 0, 1))
    assert dcfg.controller.estimator.checkpoint == str(ckpt)  # absolute, as run.yaml records


def _fake_drive(tmp_path: Path, ends: list[str]) -> Any:
    """drive() ending each call as the next of ``ends``; ``KeyboardInterrupt`` raises it, as
    a Ctrl-C before the drive loop's own handler is in place would."""
    calls = iter(ends)

    def fake(dcfg: Any, progress: Any = None) -> RunResult:
        ended = next(calls)
        if ended == "KeyboardInterrupt":
            raise KeyboardInterrupt
        path = tmp_path / "out" / f"run-{dcfg.seed}"
        return RunResult(path, ended, 130 if ended == "interrupted" else 0, "", 1)

    return fake


def test_the_result_holds_only_this_calls_drives(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = load_config(_campaign(tmp_path), CampaignConfig)
    monkeypatch.setattr(campaign, "drive", _fake_drive(tmp_path, ["error", "error"]))
    run_campaign(cfg, tmp_path)
    monkeypatch.setattr(campaign, "drive", _fake_drive(tmp_path, ["completed", "completed"]))
    result = run_campaign(cfg, tmp_path)
    assert len(pd.read_csv(result.index)) == 4  # the index keeps the earlier campaign's rows
    assert len(result.runs) == 2 and not result.failed and not result.interrupted


@pytest.mark.parametrize("second", ["interrupted", "KeyboardInterrupt"])
def test_ctrl_c_stops_the_campaign_and_keeps_the_index_complete(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, second: str
) -> None:
    cfg = load_config(_campaign(tmp_path, seeds=[0, 1, 2]), CampaignConfig)
    monkeypatch.setattr(campaign, "drive", _fake_drive(tmp_path, ["completed", second, "x"]))
    try:
        result = run_campaign(cfg, tmp_path)
    except KeyboardInterrupt:  # caught here, or pytest would take it as its own Ctrl-C
        pytest.fail("Ctrl-C escaped run_campaign")
    assert result.interrupted
    ended = ["completed", "interrupted"] if second == "interrupted" else ["completed"]
    assert list(pd.read_csv(result.index).ended) == ended
    assert [res.ended for _, res in result.runs] == ended
