"""``ssmr campaign`` configuration: a grid of drives (manoeuvres x controllers x seeds)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from ssmr_cli.config.loader import StrictModel


class CampaignConfig(StrictModel):
    """Each drive is ``trajectories/<manoeuvre>.yaml`` (or the given files) with the
    controller, estimator, robot URL ``sim://<terrain>?seed=<seed>[&model=...]`` and trial
    number (its index among the seeds, from 1) set; run folders go to ``output_dir``."""

    drive_configs: dict[str, str] = Field(
        default_factory=lambda: {
            m: f"../../trajectories/{m}.yaml" for m in ("straight", "circular", "bow")
        },
        description="manoeuvre name -> drive config path (relative to this file)",
    )
    manoeuvres: list[Literal["straight", "circular", "bow"]] = Field(min_length=1)
    controllers: list[Literal["smc", "smc-ss"]] = Field(min_length=1)
    estimator: Literal["oracle", "learned"] = "learned"
    checkpoint: str | None = None
    terrains: list[str] = Field(default_factory=lambda: ["grass"], min_length=1)
    model: str | None = None
    seeds: list[int] = Field(min_length=1)
    pose_source: Literal["truth", "fusion", "odometry"] | None = None
    output_dir: str = "runs/campaign"

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v: list[int]) -> list[int]:
        if any(s < 0 for s in v):
            raise ValueError("seeds must be >= 0")
        if len(set(v)) != len(v):
            raise ValueError("seeds must be distinct")
        return v
