"""A campaign: many drives from one grid (manoeuvres x controllers x terrains x seeds), each
an ordinary run folder, plus ``campaign.csv`` indexing them."""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ssmr_cli.config.campaign import CampaignConfig
from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.config.paths import resolve_path
from ssmr_cli.drive.loop import RunResult, drive
from ssmr_cli.errors import ConfigError


@dataclass(frozen=True)
class CampaignItem:
    manoeuvre: str
    controller: str
    terrain: str
    seed: int
    trial: int


@dataclass(frozen=True)
class CampaignResult:
    """What one ``run_campaign`` call did. ``runs`` are this call's drives only:
    ``campaign.csv`` is appended to, so it may also hold rows of earlier campaigns into the
    same folder, which must not decide this call's outcome."""

    index: Path
    runs: list[tuple[CampaignItem, RunResult]] = field(default_factory=list)
    #: stopped by Ctrl-C (during a drive, or before one had started)
    interrupted: bool = False

    @property
    def failed(self) -> list[tuple[CampaignItem, RunResult]]:
        return [(it, res) for it, res in self.runs if res.ended != "completed"]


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
    ckpt = cfg.checkpoint_path(base)
    over: dict[str, Any] = {
        "controller.kind": item.controller,
        "controller.estimator.kind": cfg.estimator,
        # absolute: the drive would take a relative path from the working directory
        "controller.estimator.checkpoint": str(ckpt) if ckpt is not None else None,
        "robot.url": url,
        "robot.pose_source": cfg.pose_source,
        "seed": item.seed,
        "trial": item.trial,
        # as the campaign read it (its file's folder, or the working directory for the
        # default), not from the drive config's folder
        "output_dir": str(resolve_path(None, cfg.output_dir)),
    }
    return load_config(cfg.drive_config_path(base, item.manoeuvre), DriveConfig, over)


def plan_campaign(
    cfg: CampaignConfig, base: Path, source: str = "campaign config"
) -> list[tuple[CampaignItem, DriveConfig]]:
    """Every drive of the grid with its config, all checked: a problem is a ConfigError with
    one ``source: field: message`` line each, raised before anything is written. ``base`` is
    the campaign config's folder, ``source`` its name for the messages."""
    problems = cfg.path_problems(base)
    if problems:
        raise ConfigError("\n".join(f"{source}: {p}" for p in problems))
    plan = [(it, drive_config(cfg, base, it)) for it in items(cfg)]
    for it, dcfg in plan:  # the checkpoints the drives will load, found as drive() finds them
        est, profile = dcfg.controller.estimator, dcfg.robot.profile
        if dcfg.controller.kind != "smc-ss" or est.kind != "learned":
            continue
        if est.checkpoint is None:
            from ssmr_cli.estimation.online import SHIPPED_CHECKPOINTS

            shipped = SHIPPED_CHECKPOINTS / f"{profile}.pt"
            if not shipped.is_file():
                problems.append(f"checkpoint: not set, and none shipped for {profile!r}: {shipped}")
            continue
        ckpt = Path(est.checkpoint)
        if not ckpt.is_file():  # set in the drive config, so from the drive config's folder
            where = f"drive_configs.{it.manoeuvre}: controller.estimator.checkpoint"
            problems.append(f"{where}: checkpoint not found: {ckpt}")
    problems = list(dict.fromkeys(problems))
    if problems:
        raise ConfigError("\n".join(f"{source}: {p}" for p in problems))
    return plan


def run_campaign(
    cfg: CampaignConfig,
    base: Path,
    on_run: Callable[[CampaignItem, RunResult], None] | None = None,
    source: str = "campaign config",
) -> CampaignResult:
    """Drive every item in turn, appending each to campaign.csv as it finishes.

    The whole grid is checked first (:func:`plan_campaign`), so a bad grid writes nothing.
    Ctrl-C ends the current drive as ``interrupted`` (the drive loop sees to that), indexes
    it and stops the campaign; the result says so, for the caller's exit code."""
    plan = plan_campaign(cfg, base, source)
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    index = out / "campaign.csv"
    new = not index.exists()
    runs: list[tuple[CampaignItem, RunResult]] = []
    interrupted = False
    with open(index, "a", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        if new:
            w.writerow(["run", "manoeuvre", "controller", "terrain", "seed", "trial", "ended"])
        for it, dcfg in plan:
            try:
                res = drive(dcfg)
            except KeyboardInterrupt:  # before its loop started (robot, estimator): no run
                interrupted = True
                break
            w.writerow([res.path.name, it.manoeuvre, it.controller, it.terrain, it.seed,
                        it.trial, res.ended])  # fmt: skip
            fh.flush()
            runs.append((it, res))
            if on_run is not None:
                on_run(it, res)
            if res.ended == "interrupted":
                interrupted = True
                break
    return CampaignResult(index, runs, interrupted)
