"""Result folders that never overwrite an earlier result, and writing frames into them."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from ssmr_cli.runs.writer import fresh_folder

#: Parent of the default result folders (the repository's output-only ``runs/``).
RESULTS_ROOT = Path("runs")


def default_output(command: str, config: Path) -> Path:
    """``runs/<command>-<config stem>`` (just ``runs/<stem>`` if the stem starts with the
    command's name: ``evaluate-paper.yaml`` -> ``runs/evaluate-paper``)."""
    stem = config.stem
    return RESULTS_ROOT / (stem if stem.startswith(command) else f"{command}-{stem}")


def write_csvs(folder: Path, frames: Mapping[str, pd.DataFrame]) -> list[Path]:
    """Write each frame as ``<folder>/<name>.csv`` without the index; returns the paths."""
    paths = []
    for name, frame in frames.items():
        path = folder / f"{name}.csv"
        frame.to_csv(path, index=False)
        paths.append(path)
    return paths


def write_yaml(path: Path, data: Mapping[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(dict(data), sort_keys=False, allow_unicode=True),
                    encoding="utf-8")
    return path


def result_folder(output: Path | str | None, command: str,
                  config: Path) -> tuple[Path, str | None]:
    """The fresh folder for a command's results: ``output`` or :func:`default_output`, made
    by :func:`fresh_folder`; the note says so when another name had to be taken."""
    requested = Path(output) if output is not None else default_output(command, config)
    folder = fresh_folder(requested)
    note = None if folder == requested else f"{requested} exists; writing to {folder} instead"
    return folder, note
