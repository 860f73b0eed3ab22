"""The estimator interface SMC-SS uses: none, oracle (simulator truth) or learned models."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

from ssmr_cli.types import Observation


@dataclass(frozen=True, slots=True)
class Estimate:
    """Vehicle slip ratio s_v (dimensionless, Eq. 10) and undesired skid sigma_v (m/s, Eq. 13);
    ``ood_score``: how far the window is from the training data
    (:mod:`ssmr_cli.estimation.confidence`; about 1 or less in distribution), NaN when the
    estimator has no such signal (the oracle, a checkpoint without a confidence fit)."""

    s_v: float
    sigma_v_mps: float
    ood_score: float = math.nan

    @property
    def finite(self) -> bool:
        return math.isfinite(self.s_v) and math.isfinite(self.sigma_v_mps)


class SlipSkidEstimator(Protocol):
    """Called once per control cycle with the cycle's observation and the command that was
    sent in the previous cycle; returns the estimate to use now (or None: no compensation)."""

    kind: str  # "oracle" | "learned"

    def update(self, obs: Observation, v_cmd_mps: float, w_cmd_radps: float) -> Estimate | None: ...

    def catch_up(self) -> None:
        """Work of the last update that the estimate did not need (the learned estimator's
        in-flight windows): called once the cycle's command is sent, so it delays no command.
        If it is not called, the next update does it first."""
        ...

    def describe(self) -> dict[str, Any]:
        """What goes into run.yaml ``estimator`` (kind, checkpoint hash, ...)."""
        ...
