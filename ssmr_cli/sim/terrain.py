"""Terrain presets for the vehicle-level simulator: slip s_v and undesired skid sigma_v as
seeded random processes that depend on speed, acceleration and turning (issue: first version).

The force-based wheel-terrain model is a separate, swappable vehicle model; this one imposes
the two vehicle-level quantities of Eq. 16 directly, which is what a controller study needs.

Process (per 10 ms step, OU = Ornstein-Uhlenbeck noise with time constant tau):
  s_v     = base + k_turn |w_I| + k_acc LP(|dv_I/dt|) + k_slow * exp(-|v_I| / v_slow) + OU_s
  sigma_v = k_skid * w_I * |v_I| / v_ref + OU_sigma + bursts  (m/s)
clamped to [-0.2, 0.95] and [-0.15, 0.15] m/s. Values are chosen so that grass shows the
magnitudes the paper reports on its field (s_v ~ 20 % cruising, higher when accelerating and
turning slowly on the spot; sigma_v of the order of 1-3 cm/s with bursts while turning);
asphalt is practically slip-free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssmr_cli.sim.sensors import NoiseSource


@dataclass(frozen=True, slots=True, kw_only=True)
class TerrainPreset:
    """The parameters of the slip and skid processes of one terrain (see the module docstring;
    keyword-only, so a preset reads as what each number is)."""

    name: str
    slip_base: float
    slip_turn_per_radps: float
    slip_acc_per_mps2: float
    slip_slow: float
    slip_noise: float
    slip_tau_s: float
    skid_turn: float
    skid_noise_mps: float
    skid_tau_s: float
    burst_rate_hz: float
    burst_mps: float
    roughness_rad: float
    slope_rad: float


PRESETS: dict[str, TerrainPreset] = {
    p.name: p
    for p in (
        TerrainPreset(name="asphalt", slip_base=0.0, slip_turn_per_radps=0.0,
            slip_acc_per_mps2=0.0, slip_slow=0.0, slip_noise=0.0, slip_tau_s=1.0, skid_turn=0.0,
            skid_noise_mps=0.0, skid_tau_s=1.0, burst_rate_hz=0.0, burst_mps=0.0,
            roughness_rad=0.0, slope_rad=0.0),
        TerrainPreset(name="grass", slip_base=0.15, slip_turn_per_radps=0.15,
            slip_acc_per_mps2=0.2, slip_slow=0.5, slip_noise=0.04, slip_tau_s=1.5, skid_turn=0.03,
            skid_noise_mps=0.005, skid_tau_s=1.0, burst_rate_hz=0.05, burst_mps=0.016,
            roughness_rad=0.02, slope_rad=0.03),
        TerrainPreset(name="gravel", slip_base=0.12, slip_turn_per_radps=0.2,
            slip_acc_per_mps2=0.4, slip_slow=0.3, slip_noise=0.05, slip_tau_s=0.8, skid_turn=0.05,
            skid_noise_mps=0.015, skid_tau_s=0.5, burst_rate_hz=0.08, burst_mps=0.03,
            roughness_rad=0.03, slope_rad=0.02),
        TerrainPreset(name="sand", slip_base=0.3, slip_turn_per_radps=0.3, slip_acc_per_mps2=0.8,
            slip_slow=0.6, slip_noise=0.07, slip_tau_s=2.0, skid_turn=0.08, skid_noise_mps=0.015,
            skid_tau_s=1.5, burst_rate_hz=0.05, burst_mps=0.04, roughness_rad=0.015,
            slope_rad=0.04),
        TerrainPreset(name="clay", slip_base=0.22, slip_turn_per_radps=0.25,
            slip_acc_per_mps2=0.7, slip_slow=0.5, slip_noise=0.06, slip_tau_s=1.5, skid_turn=0.07,
            skid_noise_mps=0.012, skid_tau_s=1.0, burst_rate_hz=0.06, burst_mps=0.03,
            roughness_rad=0.02, slope_rad=0.03),
    )
}


#: time constant of the acceleration term of the slip process, s
ACC_TAU_S = 0.5


class SlipProcess:
    """Seeded (s_v, sigma_v) generator; call ``step`` every dt with the no-slip motion."""

    def __init__(self, preset: TerrainPreset, rng: np.random.Generator, dt_s: float) -> None:
        self.p = preset
        self.dt = dt_s
        #: the process's own normals (its draws never shift the sensors' noise)
        self.noise = NoiseSource(rng, block=4096)
        self._ou_s = 0.0
        self._ou_k = 0.0
        self._burst = 0.0
        self._burst_left = 0.0
        self._a_s = math.exp(-dt_s / preset.slip_tau_s)
        self._a_k = math.exp(-dt_s / preset.skid_tau_s)
        self._q_s = preset.slip_noise * math.sqrt(1 - self._a_s**2)
        self._q_k = preset.skid_noise_mps * math.sqrt(1 - self._a_k**2)
        self._v_prev = 0.0
        self._acc_f = 0.0
        self._a_acc = 1.0 - math.exp(-dt_s / ACC_TAU_S)

    def _normal(self) -> float:
        return self.noise()

    def _uniform(self) -> float:
        return 0.5 * (1.0 + math.erf(self._normal() / math.sqrt(2.0)))

    def step(self, v_i: float, w_i: float) -> tuple[float, float]:
        p = self.p
        acc = (v_i - self._v_prev) / self.dt
        self._v_prev = v_i
        # slip builds up with the traction demand over the soil's response time, not with
        # each 10 ms wiggle of the wheel speed: |dv/dt| low-passed over ACC_TAU_S
        self._acc_f += self._a_acc * (min(abs(acc), 1.0) - self._acc_f)
        if p.slip_noise == 0.0 and p.slip_base == 0.0 and p.skid_noise_mps == 0.0:
            return 0.0, 0.0
        self._ou_s = self._a_s * self._ou_s + self._q_s * self._normal()
        self._ou_k = self._a_k * self._ou_k + self._q_k * self._normal()
        speed = abs(v_i)
        s = (
            p.slip_base
            + p.slip_turn_per_radps * abs(w_i)
            + p.slip_acc_per_mps2 * self._acc_f
            + p.slip_slow * math.exp(-speed / 0.05) * min(abs(w_i) / 0.1, 1.0)
            + self._ou_s
        )
        # Bursts of undesired skid while turning (Figs. 7, 11, 15 show such jumps).
        if self._burst_left > 0.0:
            self._burst_left -= self.dt
        else:
            self._burst = 0.0
            if self._uniform() < p.burst_rate_hz * self.dt * min(abs(w_i) / 0.1 + 0.2, 1.5):
                self._burst = p.burst_mps * (1.0 if self._normal() > 0 else -1.0)
                self._burst_left = 1.0 + 2.0 * self._uniform()
        sigma = p.skid_turn * w_i * min(speed / 0.2, 1.0) + self._ou_k + self._burst
        return min(max(s, -0.2), 0.95), min(max(sigma, -0.15), 0.15)
