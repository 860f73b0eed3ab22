"""A campaign: many drives from one grid (manoeuvres x controllers x terrains x seeds), each
an ordinary run folder, plus ``campaign.csv`` indexing them."""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ssmr_cli.config.campaign import CampaignConfig
from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.loop import RunResult, drive


@dataclass(frozen=True)
class CampaignItem:
    manoeuvre: str
    controller: str
    terrain: str
    seed: int
    trial: int


def items(cfg: CampaignConfig) -> Iterator[CampaignItem]:
    for terrain in cfg.terrains:
        for manoeuvre in cfg.manoeuvres:
            for trial, seed in enumerate(cfg.seeds, start=1):
                for controller in cfg.controllers:
                    yield CampaignItem(manoeuvre, controller, terrain, seed, trial)


def drive_config(cfg: CampaignConfig, base: Path, item: CampaignItem) -> DriveConfig:
    url = f"sim://{item.terrain}?seed={item.seed}"
    if cfg.model:
        url += f"&model={cfg.model}"
    over: dict[str, Any] = {
        "controller.kind": item.controller,
        "controller.estimator.kind": cfg.estimator,
        "controller.estimator.checkpoint": cfg.checkpoint,
        "robot.url": url,
        "robot.pose_source": cfg.pose_source,
        "seed": item.seed,
        "trial": item.trial,
        "output_dir": cfg.output_dir,
    }
    path = base / cfg.drive_configs[item.manoeuvre]
    return load_config(path, DriveConfig, over)


def run_campaign(
    cfg: CampaignConfig, base: Path, on_run: Callable[[CampaignItem, RunResult], None] | None = None
) -> Path:
    """Drive every item in turn; returns the path of campaign.csv (appended as runs finish).

    Configs are all validated before the first drive, so a bad grid writes nothing."""
    plan = [(it, drive_config(cfg, base, it)) for it in items(cfg)]
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    index = out / "campaign.csv"
    new = not index.exists()
    with open(index, "a", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        if new:
            w.writerow(["run", "manoeuvre", "controller", "terrain", "seed", "trial", "ended"])
        for it, dcfg in plan:
            res = drive(dcfg)
            w.writerow([res.path.name, it.manoeuvre, it.controller, it.terrain, it.seed,
                        it.trial, res.ended])  # fmt: skip
            fh.flush()
            if on_run is not None:
                on_run(it, res)
            if res.ended == "interrupted":
                break
    return index
