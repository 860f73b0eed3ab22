"""The ``ssmr stats`` configuration (YAML): per-run metrics CSVs, which metrics, blocks,
controllers and manoeuvres, and the post hoc procedures."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ssmr_cli.config.loader import StrictModel
from ssmr_cli.config.paths import ConfigPath

#: statsmodels' p-value adjustments for Conover, by full name; the same list as
#: ssmr_cli.analysis.stats.CONOVER_P_ADJUST (a test keeps them equal), spelled out here so
#: reading the config does not load the analysis stack, and a typo is rejected before the
#: tests run rather than as a statsmodels traceback.
ConoverPAdjust = Literal[
    "bonferroni", "sidak", "holm-sidak", "holm", "simes-hochberg", "hommel",
    "fdr_bh", "fdr_by", "fdr_tsbh", "fdr_tsbky", "fdr_gbs",
]


class StatsConfig(StrictModel):
    #: the result folder (relative to this file); --output wins; unset: runs/stats-<name>
    output: ConfigPath | None = None
    metrics_csv: list[ConfigPath] = Field(min_length=1)
    metrics: list[str] = Field(default_factory=lambda: ["mean_dis_cm", "rms_dis_cm"],
                               min_length=1)
    blocks: Literal["trial", "manoeuvre", "all"] = "manoeuvre"
    controllers: list[str] | None = None
    manoeuvres: list[str] | None = None
    control: str | None = None
    alpha: float = Field(0.05, gt=0.0, lt=1.0)
    posthoc: list[Literal["nemenyi", "conover"]] = Field(default_factory=list)
    conover_p_adjust: ConoverPAdjust | None = None
