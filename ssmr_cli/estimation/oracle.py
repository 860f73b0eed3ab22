"""The oracle estimator: the simulator's true s_v and sigma_v (for controller studies only;
run.yaml marks such runs ``estimator.kind: oracle``)."""

from __future__ import annotations

from typing import Any, Protocol

from ssmr_cli.errors import ConfigError
from ssmr_cli.estimation.base import Estimate
from ssmr_cli.robot.base import Observation


class _HasActualSlip(Protocol):
    def actual_slip(self) -> tuple[float, float]: ...


class OracleEstimator:
    kind = "oracle"

    def __init__(self, robot: object) -> None:
        if not hasattr(robot, "actual_slip"):
            raise ConfigError(
                "controller.estimator.kind: 'oracle' needs a simulated robot (sim://...)"
            )
        self._robot: _HasActualSlip = robot  # type: ignore[assignment,unused-ignore]

    def update(self, obs: Observation, v_cmd_mps: float, w_cmd_radps: float) -> Estimate | None:
        s_v, sigma = self._robot.actual_slip()
        return Estimate(s_v, sigma)

    def catch_up(self) -> None:
        """Nothing deferred."""

    def describe(self) -> dict[str, Any]:
        return {"kind": "oracle", "source": "simulator truth (not a real estimator)"}
