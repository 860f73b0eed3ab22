"""Seeded smooth ground for the physics model: height field and friction patchiness.

Height h(X, Y) (m) = planar slope + a few random sinusoidal undulations; its gradient sets the
robot's roll and pitch. Friction patchiness mu(X, Y) / mu0 = 1 + a sum of two sinusoids, so
the left and right wheels can stand on different grip (the paper's explanation of undesired
skid on the straight line, Sec. VI-A). All draws happen once, in the constructor; evaluation is
pure-Python floats so it is cheap inside the 10 ms step.
"""

from __future__ import annotations

import math

import numpy as np


class GroundField:
    """h(X, Y), its gradient, and the relative friction factor at a point (world frame, m)."""

    def __init__(
        self,
        rng: np.random.Generator,
        slope_rad: float,
        bump_m: float,
        patch_rel: float,
        n_waves: int = 4,
        wavelength_m: tuple[float, float] = (1.5, 6.0),
        patch_wavelength_m: tuple[float, float] = (0.6, 2.5),
        slope_dir_rad: float | None = None,
    ) -> None:
        drawn = float(rng.uniform(-math.pi, math.pi))  # drawn always: same stream either way
        #: uphill direction of the planar slope, world frame
        self.slope_dir_rad = drawn if slope_dir_rad is None else slope_dir_rad
        s = math.tan(slope_rad)
        self._gx0 = s * math.cos(self.slope_dir_rad)
        self._gy0 = s * math.sin(self.slope_dir_rad)
        waves: list[tuple[float, float, float, float]] = []
        for _ in range(n_waves):
            lam = float(rng.uniform(*wavelength_m))
            ang = float(rng.uniform(-math.pi, math.pi))
            k = 2.0 * math.pi / lam
            # amplitude shrinks with wavelength so the slope contribution stays bounded
            amp = bump_m * float(rng.uniform(0.5, 1.0)) * lam / wavelength_m[1]
            waves.append((amp, k * math.cos(ang), k * math.sin(ang), float(rng.uniform(0, 6.3))))
        self._waves = waves
        patches: list[tuple[float, float, float, float]] = []
        for _ in range(2):
            lam = float(rng.uniform(*patch_wavelength_m))
            ang = float(rng.uniform(-math.pi, math.pi))
            k = 2.0 * math.pi / lam
            patches.append(
                (0.5 * patch_rel, k * math.cos(ang), k * math.sin(ang), float(rng.uniform(0, 6.3)))
            )
        self._patches = patches

    def height(self, x: float, y: float) -> float:
        h = self._gx0 * x + self._gy0 * y
        for a, kx, ky, ph in self._waves:
            h += a * math.sin(kx * x + ky * y + ph)
        return h

    def gradient(self, x: float, y: float) -> tuple[float, float]:
        """(dh/dX, dh/dY), dimensionless."""
        gx, gy = self._gx0, self._gy0
        for a, kx, ky, ph in self._waves:
            c = a * math.cos(kx * x + ky * y + ph)
            gx += c * kx
            gy += c * ky
        return gx, gy

    def friction_factor(self, x: float, y: float) -> float:
        """mu / mu0 at a point, within 1 +/- patch_rel."""
        f = 1.0
        for a, kx, ky, ph in self._patches:
            f += a * math.sin(kx * x + ky * y + ph)
        return f

    def attitude(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """(roll, pitch) of a robot at (x, y) heading ``yaw`` on the local tangent plane, rad
        (ENU, Z-Y'-X'': positive pitch is nose down, positive roll is left side up)."""
        gx, gy = self.gradient(x, y)
        c, s = math.cos(yaw), math.sin(yaw)
        g_fwd = gx * c + gy * s
        g_left = -gx * s + gy * c
        pitch = -math.atan(g_fwd)
        roll = math.atan(g_left * math.cos(pitch))
        return roll, pitch
