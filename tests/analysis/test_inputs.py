"""Input checks of evaluate/stats/plot that need the data (ssmr_cli.analysis.inputs)."""

from __future__ import annotations

from pathlib import Path

import pytest

from ssmr_cli.analysis.inputs import check_baseline, metrics_csv_paths, mixed_terrains_note
from ssmr_cli.errors import DataError


def test_metrics_csvs_are_taken_from_the_configs_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ssmr_cli.config.loader import load_config
    from ssmr_cli.config.stats import StatsConfig

    (tmp_path / "a.csv").write_text("run\n")
    cfg = tmp_path / "e.yaml"
    cfg.write_text("metrics_csv: [a.csv, b.csv]\n")
    monkeypatch.chdir(tmp_path.parent)  # another working directory
    paths = load_config(cfg, StatsConfig).metrics_csv
    assert metrics_csv_paths(cfg, paths[:1]) == [tmp_path / "a.csv"]
    with pytest.raises(DataError, match=r"e\.yaml: metrics_csv\[1\]: .*b\.csv: metrics CSV "
                                        r"not found"):
        metrics_csv_paths(cfg, paths)


def test_a_baseline_needs_runs_when_the_config_sets_it(tmp_path: Path) -> None:
    cfg = tmp_path / "e.yaml"
    assert check_baseline(cfg, "baseline", "smc", True, ["smc", "smc-ss"]) is None
    assert check_baseline(cfg, "baseline", None, True, ["smc-ss"]) is None
    with pytest.raises(DataError, match=r"e\.yaml: baseline: no runs of controller 'smcc' "
                                        r"\(present: smc, smc-ss\)"):
        check_baseline(cfg, "baseline", "smcc", True, ["smc-ss", "smc"])
    note = check_baseline(cfg, "baseline", "smc", False, ["smc-ss"])
    assert note is not None and note.startswith("no runs of the default baseline 'smc'")


def test_mixed_terrains_get_a_note() -> None:
    assert mixed_terrains_note(["grass", "grass", ""]) is None
    assert mixed_terrains_note(["grass", "field", float("nan")]) == (
        "runs of 2 terrains (field, grass) are averaged together; each terrain's are in "
        "terrain_averages.csv, terrain_improvements.csv, terrain_estimators.csv and "
        "tables/<terrain>/")
