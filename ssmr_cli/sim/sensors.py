"""Sensor models shared by the simulator's vehicle models: IMU (100 Hz), RTK-GPS (5 Hz) and
wheel encoders. Noise levels are those of the paper's sensors: an Xsens MTi-3 (roll/pitch
~0.5 deg, gyro noise density ~0.007 deg/s/sqrt(Hz) plus a bias, accelerometer ~60 ug/sqrt(Hz))
and a u-blox C94-M8P in RTK-fixed mode (~1-2 cm horizontal)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssmr_cli.model.kinematics import wrap_angle
from ssmr_cli.types import GpsFix, ImuSample

GRAVITY_MPS2 = 9.81


@dataclass(frozen=True, slots=True)
class SensorNoise:
    angle_rad: float = 0.005
    yaw_rad: float = 0.01
    gyro_radps: float = 0.004
    gyro_bias_radps: float = 0.002
    acc_mps2: float = 0.05
    gps_m: float = 0.015
    encoder_radps: float = 0.02
    imu_rate_hz: float = 100.0
    gps_rate_hz: float = 5.0
    #: a fix reaches the host this long after its measurement (C94-M8P RTK: ~100 ms)
    gps_latency_s: float = 0.1


class NoiseSource:
    """Standard normals from a numpy Generator, drawn ``block`` at a time (deterministic).

    The values are read in order from ``stream[pos:]``: Python code calls the source, the
    compiled kernels (ssmr_cli.sim.physics_kernels) read the array and hand back the new
    position, so both consume one sequence. Each block is used last value first (the order of
    the list this class used to pop from), so the sequence for a seed is unchanged."""

    def __init__(self, rng: np.random.Generator, block: int = 8192) -> None:
        self._rng = rng
        self._block = block
        self.stream = np.empty(0)
        self.pos = 0

    def reserve(self, n: int) -> None:
        """Make at least ``n`` values available from ``pos`` (drawing further blocks)."""
        have = len(self.stream) - self.pos
        if have >= n:
            return
        parts = [self.stream[self.pos:]]
        while have < n:
            parts.append(self._rng.standard_normal(self._block)[::-1])
            have += self._block
        self.stream = np.concatenate(parts)
        self.pos = 0

    def __call__(self) -> float:
        if self.pos >= len(self.stream):
            self.reserve(1)
        self.pos += 1
        return float(self.stream[self.pos - 1])

    def pair(self) -> tuple[float, float]:
        """The next two values (two calls' worth, in one read)."""
        if self.pos + 2 > len(self.stream):
            self.reserve(2)
        a, b = self.stream[self.pos:self.pos + 2].tolist()
        self.pos += 2
        return a, b


def specific_force(
    ax_body: float, ay_body: float, roll: float, pitch: float
) -> tuple[float, float, float]:
    """Accelerometer reading: body acceleration minus gravity, in the body frame (z up, so a
    level robot at rest reads +9.81 on z)."""
    cp = math.cos(pitch)
    return (
        ax_body - GRAVITY_MPS2 * math.sin(pitch),
        ay_body + GRAVITY_MPS2 * math.sin(roll) * cp,
        GRAVITY_MPS2 * math.cos(roll) * cp,
    )


class ImuModel:
    def __init__(self, noise: SensorNoise, n: NoiseSource) -> None:
        self.noise = noise
        self._n = n
        self.bias = tuple(noise.gyro_bias_radps * n() for _ in range(3))

    def sample(
        self,
        t: float,
        roll: float,
        pitch: float,
        yaw: float,
        rates: tuple[float, float, float],
        acc_body: tuple[float, float, float],
    ) -> ImuSample:
        nz, n = self.noise, self._n
        return ImuSample(
            t,
            roll + nz.angle_rad * n(),
            pitch + nz.angle_rad * n(),
            wrap_angle(yaw + nz.yaw_rad * n()),
            rates[0] + self.bias[0] + nz.gyro_radps * n(),
            rates[1] + self.bias[1] + nz.gyro_radps * n(),
            rates[2] + self.bias[2] + nz.gyro_radps * n(),
            acc_body[0] + nz.acc_mps2 * n(),
            acc_body[1] + nz.acc_mps2 * n(),
            acc_body[2] + nz.acc_mps2 * n(),
        )


class GpsModel:
    """RTK-fixed position of an antenna at ``lever_m`` ahead of the reference point."""

    def __init__(self, noise: SensorNoise, n: NoiseSource, lever_m: float) -> None:
        self.noise = noise
        self._n = n
        self.lever_m = lever_m

    def fix(self, t: float, x: float, y: float, theta: float) -> GpsFix:
        s = self.noise.gps_m
        return GpsFix(
            t,
            x + self.lever_m * math.cos(theta) + s * self._n(),
            y + self.lever_m * math.sin(theta) + s * self._n(),
            "fixed",
            s,
        )
