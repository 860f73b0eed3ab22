"""The oracle estimator: the simulator's true s_v and sigma_v (for controller studies only;
run.yaml marks such runs ``estimator.kind: oracle``)."""

from __future__ import annotations

from typing import Any

from ssmr_cli.errors import ConfigError
from ssmr_cli.estimation.base import Estimate
from ssmr_cli.robot.base import Robot
from ssmr_cli.types import Observation


class OracleEstimator:
    kind = "oracle"

    def __init__(self, robot: Robot) -> None:
        if robot.simulation is None:
            raise ConfigError(
                "controller.estimator.kind: 'oracle' needs a simulated robot (sim://...)"
            )
        self._robot = robot

    def update(self, obs: Observation, v_cmd_mps: float, w_cmd_radps: float) -> Estimate | None:
        slip = self._robot.actual_slip()
        if slip is None:  # a simulator always knows its slip
            raise ConfigError("controller.estimator.kind: 'oracle': the robot reports no slip")
        s_v, sigma = slip
        return Estimate(s_v, sigma)

    def catch_up(self) -> None:
        """Nothing deferred."""

    def describe(self) -> dict[str, Any]:
        return {"kind": "oracle", "source": "simulator truth (not a real estimator)"}
