"""The ``ssmr evaluate`` configuration (YAML): which runs or per-run metrics, the window,
convergence and estimator classes of the metrics, and a paper's printed values to check."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field, model_validator

from ssmr_cli.config.loader import StrictModel
from ssmr_cli.config.paths import ConfigPath

if TYPE_CHECKING:  # the analysis stack (pandas, scipy) loads when the command runs
    from ssmr_cli.analysis.evaluation import EvaluationSettings


class WindowConfig(StrictModel):
    """Rows used for the error metrics, in s since each log's first row."""

    start_s: float = Field(0.0, ge=0.0)
    end_s: float | None = Field(None, gt=0.0)

    @model_validator(mode="after")
    def _ordered(self) -> WindowConfig:
        if self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError("end_s must be greater than start_s")
        return self


class ConvergenceConfig(StrictModel):
    """Converged: dis <= band_cm for hold_s seconds (null: to the end of the log)."""

    band_cm: float = Field(10.0, gt=0.0)
    hold_s: float | None = Field(5.0, ge=0.0)


class EstimatorConfig(StrictModel):
    """Classes for F1 (slip: s_v >= slip_threshold) and accuracy (skid direction)."""

    slip_threshold: float = 0.2
    skid_deadband_mps: float = Field(0.0, ge=0.0)


class PrintedConfig(StrictModel):
    """Values printed in a paper to check (table, manoeuvre, controller, metric, quantity,
    printed); improvements are allowed the rounding of averages to average_decimals."""

    csv: ConfigPath
    average_decimals: int = Field(2, ge=0, le=10)


class EvaluateConfig(StrictModel):
    #: the result folder (relative to this file); --output wins; unset: runs/evaluate-<name>
    output: ConfigPath | None = None
    runs: list[ConfigPath] = Field(default_factory=list)
    metrics_csv: list[ConfigPath] = Field(default_factory=list)
    manoeuvre: str | None = None
    baseline: str | None = "smc"
    include_incomplete: bool = False
    #: two runs of one (manoeuvre, controller, trial): error (name them) | newest (keep it)
    duplicates: Literal["error", "newest"] = "error"
    strict: bool = False
    window: WindowConfig = Field(default_factory=WindowConfig)
    convergence: ConvergenceConfig = Field(default_factory=ConvergenceConfig)
    estimator: EstimatorConfig = Field(default_factory=EstimatorConfig)
    printed: PrintedConfig | None = None
    #: drive-config fields (dotted) whose values join the controller label: a sweep's
    #: variants become the controllers compared ("smc gamma1=0.5")
    group_by: list[str] = Field(default_factory=list)

    @model_validator(mode="after")
    def _has_input(self) -> EvaluateConfig:
        if not self.runs and not self.metrics_csv:
            raise ValueError("give run folders (runs) or per-run metrics CSVs (metrics_csv)")
        return self

    def settings(self) -> EvaluationSettings:
        from ssmr_cli.analysis.evaluation import EvaluationSettings
        from ssmr_cli.analysis.metrics import Convergence, EstimatorSpec, TimeWindow

        return EvaluationSettings(
            window=TimeWindow(self.window.start_s, self.window.end_s),
            convergence=Convergence(self.convergence.band_cm / 100.0, self.convergence.hold_s),
            estimator=EstimatorSpec(self.estimator.slip_threshold,
                                    self.estimator.skid_deadband_mps),
            manoeuvre=self.manoeuvre,
            include_incomplete=self.include_incomplete,
            duplicates=self.duplicates,
            group_by=tuple(self.group_by),
        )
