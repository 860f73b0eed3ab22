"""``ssmr plot CONFIG.yaml``: the paper's figures (Figs. 4-17) from runs and its tables
(Tables 3-7, 9-10) from an evaluation, as PNG/PDF and CSV/Markdown/LaTeX."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer
from pydantic import Field, model_validator
from rich.markup import escape

from ssmr_cli.cli.common import cli_errors
from ssmr_cli.cli.evaluate import ResultFolder
from ssmr_cli.config.loader import StrictModel, load_config

if TYPE_CHECKING:  # matplotlib and pandas load when the command runs
    from ssmr_cli.analysis.tables import Table
    from ssmr_cli.runs.reader import RunData

EXAMPLE = """
Relative paths in the config are relative to the config file.

Example config:

  formats: [png, pdf]
  figures:            # Figs. 4-15: one manoeuvre, e.g. SMC vs SMC-SS
    - runs: [../runs/straight-smc-1, ../runs/straight-smc-ss-1]
      kinds: [trajectory, states, errors, slip_skid]  # default: all
      name: straight-trial1           # default: <manoeuvre>-trial<N>
  estimator_figures:  # Figs. 16-17: runs end to end
    - runs: [../runs/straight-smc-ss-1, ../runs/bow-smc-ss-1]
      quantities: [slip, skid]
  tables:             # Tables 3-7, 9-10 from an ssmr evaluate folder
    evaluation: ../runs/evaluate-grass
    baseline: smc
    estimator_labels: {learned: CNN-LSTM}

Examples:

  ssmr plot figures.yaml

  ssmr plot figures.yaml --output runs/plots-grass
"""

FigureKind = Literal["trajectory", "states", "errors", "slip_skid"]
Quantity = Literal["slip", "skid"]
Format = Literal["png", "pdf", "svg"]


def _all_kinds() -> list[FigureKind]:
    return ["trajectory", "states", "errors", "slip_skid"]


def _both_quantities() -> list[Quantity]:
    return ["slip", "skid"]


def _png_pdf() -> list[Format]:
    return ["png", "pdf"]


class FigureSet(StrictModel):
    runs: list[str] = Field(min_length=1)
    kinds: list[FigureKind] = Field(default_factory=_all_kinds, min_length=1)
    name: str | None = Field(None, pattern=r"^[\w.-]+$")


class EstimatorFigureSet(StrictModel):
    runs: list[str] = Field(min_length=1)
    quantities: list[Quantity] = Field(default_factory=_both_quantities, min_length=1)
    name: str = Field("estimator", pattern=r"^[\w.-]+$")


class TablesConfig(StrictModel):
    evaluation: str
    baseline: str | None = "smc"
    decimals: int = Field(2, ge=0, le=6)
    estimator_labels: dict[str, str] = Field(default_factory=dict)


class PlotConfig(StrictModel):
    formats: list[Format] = Field(default_factory=_png_pdf, min_length=1)
    figures: list[FigureSet] = Field(default_factory=list)
    estimator_figures: list[EstimatorFigureSet] = Field(default_factory=list)
    tables: TablesConfig | None = None

    @model_validator(mode="after")
    def _has_output(self) -> PlotConfig:
        if not (self.figures or self.estimator_figures or self.tables):
            raise ValueError("nothing to make: give figures, estimator_figures or tables")
        return self


def _load(patterns: list[str], base: Path) -> list[RunData]:
    from ssmr_cli.runs.reader import find_runs, load_run

    return [load_run(folder) for folder in find_runs(patterns, base)]


def plot_command(
    config: Annotated[Path, typer.Argument(help="Plot config (YAML)")],
    output: ResultFolder = None,
) -> None:
    """Make the paper's figures and tables; all are made before anything is written."""
    with cli_errors():
        from ssmr_cli.analysis.output import result_folder
        from ssmr_cli.analysis.tables import write_table
        from ssmr_cli.plotting.report import (
            estimator_figures,
            evaluation_tables,
            run_figures,
            save_figures,
        )

        cfg = load_config(config, PlotConfig)
        base = config.parent
        figures = []
        for spec in cfg.figures:
            figures += run_figures(_load(spec.runs, base), spec.kinds, spec.name)
        for est in cfg.estimator_figures:
            figures += estimator_figures(_load(est.runs, base), est.quantities, est.name)
        tables: list[Table] = []
        if cfg.tables is not None:
            tables = evaluation_tables(base / cfg.tables.evaluation, cfg.tables.baseline,
                                       cfg.tables.decimals, cfg.tables.estimator_labels)
        folder, note = result_folder(output, "plot", config)
        if note:
            print(f"note: {note}")
        written = save_figures(figures, folder, cfg.formats)
        if tables:
            (folder / "tables").mkdir()
            for table in tables:
                written += write_table(table, folder / "tables")
        for path in written:
            print(path)
        print(f"{len(written)} file(s) in {folder}")


def register(app: typer.Typer) -> None:
    # escape: typer renders help as rich markup, where "[png, pdf]" would read as a tag
    app.command("plot", help=(plot_command.__doc__ or "") + "\n\n" + escape(EXAMPLE))(plot_command)
