"""The ``ssmr plot`` configuration (YAML): figure sets of runs, estimator figures, formatted
tables from an evaluation, and the file formats."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from ssmr_cli.config.loader import StrictModel
from ssmr_cli.config.paths import ConfigPath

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
    runs: list[ConfigPath] = Field(min_length=1)
    kinds: list[FigureKind] = Field(default_factory=_all_kinds, min_length=1)
    name: str | None = Field(None, pattern=r"^[\w.-]+$")


class EstimatorFigureSet(StrictModel):
    runs: list[ConfigPath] = Field(min_length=1)
    quantities: list[Quantity] = Field(default_factory=_both_quantities, min_length=1)
    name: str = Field("estimator", pattern=r"^[\w.-]+$")


class TablesConfig(StrictModel):
    evaluation: ConfigPath
    baseline: str | None = "smc"
    decimals: int = Field(2, ge=0, le=6)
    estimator_labels: dict[str, str] = Field(default_factory=dict)
    #: Tables 3-5 with an SD row (sample standard deviation over the trials) after the
    #: Average, which the paper does not print
    spread: bool = False


class PlotConfig(StrictModel):
    #: the result folder (relative to this file); --output wins; unset: runs/plot-<name>
    output: ConfigPath | None = None
    formats: list[Format] = Field(default_factory=_png_pdf, min_length=1)
    figures: list[FigureSet] = Field(default_factory=list)
    estimator_figures: list[EstimatorFigureSet] = Field(default_factory=list)
    tables: TablesConfig | None = None

    @model_validator(mode="after")
    def _has_output(self) -> PlotConfig:
        if not (self.figures or self.estimator_figures or self.tables):
            raise ValueError("nothing to make: give figures, estimator_figures or tables")
        return self
