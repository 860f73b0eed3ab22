"""Velocity-level dynamic model of the robot with its low-level controller (Eq. 30).

dv/dt = (c3/c1) w^2 - (c4/c1) v + v_r / c1
dw/dt = -(c5/c2) v w - (c6/c2) w + w_r / c2

(De La Cruz & Carelli 2008; Martins et al. 2008.) The paper gives no values for the Pioneer 3-AT;
the nominal set is the Pioneer 3-DX-with-laser identification that the authors use as defaults
(the pioneer-3at-dynamics fact sheet), with a +/-25 % band for the uncertainty.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class DynamicParams:
    """theta_1..theta_6 of Eq. 30 (c1, c2 in s, c4, c6 dimensionless, c3 in s*m, c5 in s/m)."""

    c1: float = 0.26038
    c2: float = 0.25095
    c3: float = -0.00049969
    c4: float = 0.99646
    c5: float = 0.002629
    c6: float = 1.0768

    def as_array(self) -> np.ndarray:
        return np.array([self.c1, self.c2, self.c3, self.c4, self.c5, self.c6])

    def scaled(self, factors: np.ndarray | list[float]) -> DynamicParams:
        """A parameter set with each c_i multiplied by ``factors[i]``."""
        f = np.asarray(factors, dtype=float)
        if f.shape != (6,):
            raise ValueError("factors must have 6 entries")
        return DynamicParams(*(float(v) for v in self.as_array() * f))

    def drawn(self, rng: np.random.Generator, band: float = 0.25) -> DynamicParams:
        """A "true" parameter set drawn uniformly within +/-band of this (nominal) set."""
        return self.scaled(rng.uniform(1.0 - band, 1.0 + band, size=6))


NOMINAL = DynamicParams()

def mu_dot(
    v_mps: float, w_radps: float, v_r: float, w_r: float, p: DynamicParams
) -> tuple[float, float]:
    """Eq. 30: time derivative of (v, w) for commanded (v_r, w_r)."""
    dv = (p.c3 / p.c1) * w_radps * w_radps - (p.c4 / p.c1) * v_mps + v_r / p.c1
    dw = -(p.c5 / p.c2) * v_mps * w_radps - (p.c6 / p.c2) * w_radps + w_r / p.c2
    return dv, dw
