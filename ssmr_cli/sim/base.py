"""What every simulated vehicle model shares: the firmware (command latency and ramps, its
calibration, odometry and SIP conventions: ssmr_cli.sim.firmware), stepping in ``dt_s`` ticks,
the IMU/GPS sample queues at their rates (GPS with its latency), the encoders, and the noise
source.

A model subclasses :class:`SimModelBase`, calls ``_init_sensors`` in its constructor, and in its
``_step`` takes the firmware's command or wheel set-points, integrates one tick, then calls
``_dead_reckon`` (the encoders' rolled distance) and ``_tick_sensors``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ssmr_cli.model.geometry import RobotProfile
from ssmr_cli.model.kinematics import side_speeds
from ssmr_cli.sim.firmware import Firmware, FirmwareParams, FirmwareReport, encoder_speed
from ssmr_cli.sim.sensors import GpsModel, ImuModel, NoiseSource, SensorNoise
from ssmr_cli.types import GpsFix, ImuSample, average_imu


class SimModelBase(ABC):
    dt_s = 0.01

    profile: RobotProfile
    t_s: float
    v_cmd: float
    w_cmd: float

    firmware: Firmware

    def _init_sensors(
        self, seed: int, noise: SensorNoise | None, firmware: FirmwareParams | None = None,
        firmware_half_track_m: float | None = None,
    ) -> None:
        """Sensors, noise and the firmware (``firmware_half_track_m``: the model's own
        calibration floor when it differs from the profile's, see :class:`Firmware`)."""
        self.firmware = Firmware(self.profile, firmware, half_track_m=firmware_half_track_m)
        nz = noise or SensorNoise()
        self._noise = NoiseSource(np.random.default_rng([seed, 1]))
        self.imu = ImuModel(nz, self._noise)
        self.gps = GpsModel(nz, self._noise, self.profile.gps_lever_m)
        self._enc_noise = nz.encoder_radps
        self._gps_every = round(1.0 / (nz.gps_rate_hz * self.dt_s))
        self._imu_every = max(1, round(1.0 / (nz.imu_rate_hz * self.dt_s)))
        self._k = 0
        self.t_s = 0.0
        self.v_cmd = 0.0
        self.w_cmd = 0.0
        #: distance each side's wheels have rolled (m, signed): what the encoders count
        self.wheel_travel = [0.0, 0.0]
        self._imu_out: list[ImuSample] = []
        self._gps_out: list[GpsFix] = []
        #: fixes measured but not yet delivered (latency), oldest first
        self._gps_pending: list[GpsFix] = []
        self._gps_latency = nz.gps_latency_s

    # --- commands ------------------------------------------------------------------------
    def command(self, v_mps: float, w_radps: float) -> None:
        """Body-velocity command (VEL/RVEL) to the firmware; ``v_cmd``, ``w_cmd`` hold the
        latest (the firmware applies it after its latency)."""
        self.v_cmd = float(v_mps)
        self.w_cmd = float(w_radps)
        self.firmware.command(self.v_cmd, self.w_cmd, self.t_s)

    def advance(self, duration_s: float) -> None:
        for _ in range(round(duration_s / self.dt_s)):
            self._step()

    @abstractmethod
    def _step(self) -> None:
        """Integrate one tick of ``dt_s`` (each model its own physics)."""

    @abstractmethod
    def wheel_speeds(self) -> tuple[float, float]:
        """Encoder-measured wheel angular speeds (rad/s; exactly 0 at rest)."""

    # --- shared per-tick bookkeeping -------------------------------------------------------
    def _dead_reckon(self, v_i: float, w_i: float) -> None:
        """The wheels' rolled distance (what the encoders count), from the no-slip body
        velocity of the wheel speeds (the firmware's odometry integrates it: ``report``)."""
        dt = self.dt_s
        v_l, v_r = side_speeds(v_i, w_i, self.profile.track_m)
        self.wheel_travel[0] += dt * v_l
        self.wheel_travel[1] += dt * v_r

    def _tick_sensors(
        self,
        x: float,
        y: float,
        theta: float,
        roll: float,
        pitch: float,
        rates: tuple[float, float, float],
        spec: tuple[float, float, float],
    ) -> None:
        """Advance the clock one tick and queue the IMU (100 Hz) and GPS (5 Hz) samples due."""
        self._k += 1
        self.t_s = self._k * self.dt_s
        if self._k % self._imu_every == 0:
            self._imu_out.append(self.imu.sample(self.t_s, roll, pitch, theta, rates, spec))
        if self._k % self._gps_every == 0:
            self._gps_pending.append(self.gps.fix(self.t_s, x, y, theta))
        # deliver fixes whose latency has passed (GpsFix.t_s stays the measurement time)
        while self._gps_pending and (
            self._gps_pending[0].t_s + self._gps_latency <= self.t_s + 1e-9
        ):
            self._gps_out.append(self._gps_pending.pop(0))

    # --- sensors -----------------------------------------------------------------------------
    def drain_imu(self) -> list[ImuSample]:
        out, self._imu_out = self._imu_out, []
        return out

    def drain_imu_average(self) -> ImuSample | None:
        """:func:`~ssmr_cli.sim.sensors.average_imu` of :meth:`drain_imu` (what one control
        cycle's observation holds); the compiled models compute it without the samples."""
        return average_imu(self.drain_imu())

    def drain_gps(self) -> list[GpsFix]:
        out, self._gps_out = self._gps_out, []
        return out

    def firmware_report(self) -> FirmwareReport:
        """Read the encoders once (each read draws encoder noise) and let the firmware
        integrate its odometry and report (:meth:`Firmware.report`)."""
        wl, wr = self.wheel_speeds()
        return self.firmware.report(wl, wr, self._travel_m())

    def _travel_m(self) -> tuple[float, float]:
        """The encoders' rolled distances (left, right, m) as floats."""
        left, right = self.wheel_travel
        return float(left), float(right)

    def _encoder(self, wl_radps: float, wr_radps: float) -> tuple[float, float]:
        """Encoder speed readings: noise on motion only, exactly 0 at rest."""
        a, b = self._noise.pair()
        nl, nr = self._enc_noise * a, self._enc_noise * b
        return encoder_speed(wl_radps, nl), encoder_speed(wr_radps, nr)
