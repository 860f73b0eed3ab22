"""``ssmr campaign`` configuration: a grid of drives (manoeuvres x controllers x seeds)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import AfterValidator, Field, field_validator

from ssmr_cli.config.loader import StrictModel
from ssmr_cli.config.paths import ConfigPath, resolve_path, shipped_trajectory
from ssmr_cli.sim.terrain import PRESETS

Manoeuvre = Literal["straight", "circular", "bow"]


def _terrain(v: str) -> str:
    # the names sim:// accepts (ssmr_cli.sim.urls.parse_sim_url): checked here, so a
    # bad name fails when the config is read, not when its first drive starts
    if v not in PRESETS:
        raise ValueError(f"unknown terrain {v!r}; expected one of {sorted(PRESETS)}")
    return v


def _model(v: str) -> str:
    from ssmr_cli.sim import MODELS  # the models sim://TERRAIN?model=NAME accepts

    if v not in MODELS:
        raise ValueError(f"unknown model {v!r}; expected one of {sorted(MODELS)}")
    return v


class CampaignConfig(StrictModel):
    """Each drive is the shipped ``<manoeuvre>.yaml`` (``ssmr_cli/trajectories/``, found by
    name, so a copied config works) or the file ``drive_configs`` gives, with the
    controller, estimator, robot URL ``sim://<terrain>?seed=<seed>[&model=...]`` and trial
    number (its index among the seeds, from 1) set; run folders go to ``output_dir``.

    Every value of the grid is checked when the config is read (terrain and model names,
    manoeuvre names) and by :meth:`path_problems` (the files exist), so that a
    bad grid fails before its first drive rather than in the middle of the campaign."""

    drive_configs: dict[str, ConfigPath] = Field(
        default_factory=dict,
        description="manoeuvre name -> drive config path (relative to this file); a manoeuvre "
        "not listed uses the shipped one",
    )
    manoeuvres: list[Manoeuvre] = Field(min_length=1)
    controllers: list[Literal["smc", "smc-ss"]] = Field(min_length=1)
    estimator: Literal["oracle", "learned"] = "learned"
    checkpoint: ConfigPath | None = Field(None, description="relative to this file")
    terrains: list[Annotated[str, AfterValidator(_terrain)]] = Field(
        default_factory=lambda: ["grass"], min_length=1
    )
    model: Annotated[str, AfterValidator(_model)] | None = None
    seeds: list[int] = Field(min_length=1)
    pose_source: Literal["truth", "fusion", "odometry"] | None = None
    #: relative to this file; unset: runs/campaign in the working directory
    output_dir: ConfigPath = "runs/campaign"

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v: list[int]) -> list[int]:
        if any(s < 0 for s in v):
            raise ValueError("seeds must be >= 0")
        if len(set(v)) != len(v):
            raise ValueError("seeds must be distinct")
        return v

    def uses_checkpoint(self) -> bool:
        """Whether any drive loads a learned estimator (and so needs its checkpoint)."""
        return self.estimator == "learned" and "smc-ss" in self.controllers

    def drive_config_path(self, base: Path, manoeuvre: str) -> Path:
        """The drive config of ``manoeuvre``: the one ``drive_configs`` gives, else the
        shipped one of that name."""
        given = self.drive_configs.get(manoeuvre)
        return resolve_path(base, given) if given is not None else shipped_trajectory(manoeuvre)

    def checkpoint_path(self, base: Path) -> Path | None:
        """The checkpoint, taken from the config file's folder ``base`` like the other paths
        (read from the file, it already is: :mod:`ssmr_cli.config.paths`)."""
        return resolve_path(base, self.checkpoint) if self.checkpoint else None

    def path_problems(self, base: Path) -> list[str]:
        """``field: message`` for each file the grid needs that does not exist; ``base`` is
        the config file's folder. Empty when all are there."""
        problems = [
            f"drive_configs.{m}: file not found: {self.drive_config_path(base, m)}"
            for m in dict.fromkeys(self.manoeuvres)
            if not self.drive_config_path(base, m).is_file()
        ]
        ckpt = self.checkpoint_path(base)
        if ckpt is not None and self.uses_checkpoint() and not ckpt.is_file():
            problems.append(f"checkpoint: checkpoint not found: {ckpt}")
        return problems
