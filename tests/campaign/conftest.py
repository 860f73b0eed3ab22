"""Small campaigns: short drives (a few seconds of simulated time) into ``tmp_path/out``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ..conftest import TRAJECTORIES


def short_drive(folder: Path, manoeuvre: str = "straight", duration_s: float = 3,
                **over: Any) -> Path:
    """``trajectories/<manoeuvre>.yaml`` cut to ``duration_s``, written into ``folder``."""
    cfg = yaml.safe_load((TRAJECTORIES / f"{manoeuvre}.yaml").read_text())
    cfg["manoeuvre"]["duration_s"] = duration_s
    cfg.update(over)
    p = folder / f"short-{manoeuvre}.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return p


def campaign_yaml(folder: Path, name: str = "c.yaml", duration_s: float = 3,
                  drive: dict[str, Any] | None = None, **over: Any) -> Path:
    """A campaign of short straight drives (SMC and oracle SMC-SS on grass, seeds 0 and 1)
    into ``folder/out``; ``over`` replaces its keys, ``drive`` keys of the drive config."""
    short = short_drive(folder, duration_s=duration_s, **(drive or {}))
    cfg: dict[str, Any] = {
        "drive_configs": {"straight": short.name}, "manoeuvres": ["straight"],
        "controllers": ["smc", "smc-ss"], "estimator": "oracle", "terrains": ["grass"],
        "seeds": [0, 1], "output_dir": "out",
    }  # fmt: skip
    cfg.update(over)
    path = folder / name
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def run_folders(out: Path) -> list[Path]:
    """The run folders of a campaign's output (hidden folders are not results)."""
    return sorted(p for p in out.iterdir() if p.is_dir() and not p.name.startswith("."))


#: run.yaml keys that differ between two drives of the same config
VOLATILE = ("start_time", "end_time")


def comparable(folder: Path) -> tuple[bytes, dict[str, Any]]:
    """A run folder as log.csv's bytes and run.yaml without its time stamps and output_dir
    (where the campaign wrote it)."""
    meta = yaml.safe_load((folder / "run.yaml").read_text())
    for k in VOLATILE:
        meta.pop(k)
    meta["config"].pop("output_dir")
    return (folder / "log.csv").read_bytes(), meta
