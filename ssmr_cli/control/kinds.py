"""The controllers a drive can run, by the name configs, run folders, evaluate and stats use.

* ``smc``: the sliding-mode tracker of Section IV (ssmr_cli.control.smc);
* ``smc-ss``: the paper's SMC-SS, the SMC output compensated by Eqs. 53-54
  (ssmr_cli.control.compensation), kept unchanged for reproduction;
* ``smc-yd``: beyond the paper, yaw-rate deficit and lateral drift compensated separately
  (ssmr_cli.control.yaw_drift).
"""

from __future__ import annotations

from typing import Literal

ControllerKind = Literal["smc", "smc-ss", "smc-yd"]
CONTROLLERS: tuple[str, ...] = ("smc", "smc-ss", "smc-yd")
#: the controllers that take the slip and skid estimates (learned or oracle)
ESTIMATING: frozenset[str] = frozenset({"smc-ss", "smc-yd"})


def uses_estimator(kind: str) -> bool:
    """Whether controller ``kind`` takes s_v and sigma_v estimates."""
    return kind in ESTIMATING
