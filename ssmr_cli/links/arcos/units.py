"""Raw ARCOS units ↔ SI, per robot subclass, and ARIA's position unwrapping.

The subclass string of the SYNC2 reply decides the units (ARIA parameter files
``p3at-sh.p`` for ARCOS, ``p3at.p`` for the old P2OS; values in
the arcos fact sheet). The simulator side builds SIPs from SI values with
:func:`make_sip`; the client side turns a decoded SIP into a :class:`SipState`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ssmr_cli.links.arcos.codec import Sip


def wrap_angle(theta_rad: float) -> float:
    """A SIP heading in the firmware's range [-π, π) (its TH field, 4096 units a turn): the
    protocol's own range, not the project's angle convention (``ssmr_cli.model.kinematics.
    wrap_angle``, (-π, π]); the robot backend unwraps it into a continuous heading."""
    return (theta_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class ArcosUnits:
    """Conversion factors of one robot subclass (ARIA parameter names in the comments)."""

    subclass: str
    dist_conv_mm: float  # DistConvFactor: mm per X/Y unit
    angle_conv_rad: float = 0.001534  # AngleConvFactor: rad per TH unit (≈ 2π/4096)
    vel_conv_mmps: float = 1.0  # VelConvFactor: mm/s per wheel-velocity unit
    range_conv_mm: float = 1.0  # RangeConvFactor: mm per sonar range unit
    diff_conv_per_mm: float = 0.0034  # DiffConvFactor: rad/s per mm/s of (R - L) / 2
    vel2_divisor_mmps: float = 20.0  # Vel2Divisor: mm/s per VEL2 wheel unit
    gyro_scaler: float = 1.626  # GyroScaler
    max_velocity_mmps: float = 1200.0  # MaxVelocity
    max_rot_velocity_degps: float = 300.0  # MaxRVelocity

    def distance_m(self, counts: int) -> float:
        return counts * self.dist_conv_mm / 1000.0

    def distance_counts(self, distance_m: float) -> int:
        return round(distance_m * 1000.0 / self.dist_conv_mm)

    def heading_rad(self, th: int) -> float:
        return wrap_angle(th * self.angle_conv_rad)

    def heading_counts(self, theta_rad: float) -> int:
        """TH for a heading, normalised to about ±2048."""
        return round(wrap_angle(theta_rad) / self.angle_conv_rad)

    def velocity_mps(self, raw: int) -> float:
        return raw * self.vel_conv_mmps / 1000.0

    def velocity_counts(self, velocity_mps: float) -> int:
        return round(velocity_mps * 1000.0 / self.vel_conv_mmps)

    def range_m(self, raw: int) -> float:
        return raw * self.range_conv_mm / 1000.0

    def vel2_counts(self, velocity_mps: float) -> int:
        """VEL2 wheel value for a wheel velocity, clipped to the signed byte range (a wrapped
        value would reverse the wheel)."""
        counts = round(velocity_mps * 1000.0 / self.vel2_divisor_mmps)
        return max(-128, min(127, counts))

    def vel2_mps(self, counts: int) -> float:
        return counts * self.vel2_divisor_mmps / 1000.0

    def diff_rot_vel_radps(self, vel_l: int, vel_r: int) -> float:
        """ARIA's rotational velocity when the SIP has none: (R − L)/2 × DiffConvFactor."""
        return (self.vel_conv_mmps * (vel_r - vel_l)) / 2.0 * self.diff_conv_per_mm


P3AT_SH = ArcosUnits("p3at-sh", dist_conv_mm=1.0)
P3AT = ArcosUnits("p3at", dist_conv_mm=0.465)
UNITS_BY_SUBCLASS: dict[str, ArcosUnits] = {u.subclass: u for u in (P3AT_SH, P3AT)}


def _sign_extend_15(value: int) -> int:
    return value - 0x8000 if value >= 0x4000 else value


class PositionUnwrapper:
    """Turns the 15-bit X/Y words of successive SIPs into unbounded counts, as ARIA does:
    keep ``& 0x7fff`` and treat a step larger than ±0x1000 as a wrap. The first SIP seeds
    the position (sign-extended from 15 bits, so the controller's own odometry frame is
    kept, which needs the first position within ±0x4000 counts: ±16.4 m on a p3at-sh);
    call :meth:`reset` when the robot's odometry is reset (SETO)."""

    def __init__(self) -> None:
        self._last: tuple[int, int] | None = None
        self._x = 0
        self._y = 0

    def reset(self) -> None:
        self._last = None

    def update(self, x_raw: int, y_raw: int) -> tuple[int, int]:
        x15, y15 = x_raw & 0x7FFF, y_raw & 0x7FFF
        if self._last is None:
            self._x, self._y = _sign_extend_15(x15), _sign_extend_15(y15)
        else:
            self._x += self._step(x15 - self._last[0])
            self._y += self._step(y15 - self._last[1])
        self._last = (x15, y15)
        return self._x, self._y

    @staticmethod
    def _step(delta: int) -> int:
        if delta > 0x1000:
            return delta - 0x8000
        if delta < -0x1000:
            return delta + 0x8000
        return delta


@dataclass(frozen=True, slots=True)
class SipState:
    """One SIP in SI units: the robot's odometry pose (m, rad in [-π, π)), wheel velocities
    (m/s), rotational velocity (rad/s; from the SIP when it carries one, else ARIA's
    DiffConvFactor estimate), battery (V) and flags. ``t_s`` is the host receive time."""

    t_s: float
    x_m: float
    y_m: float
    theta_rad: float
    left_mps: float
    right_mps: float
    rot_vel_radps: float
    battery_v: float
    moving: bool
    motors_enabled: bool
    estop: bool
    stall_left: bool
    stall_right: bool
    sip: Sip


def sip_state(
    sip: Sip, position_counts: tuple[int, int], units: ArcosUnits, t_s: float
) -> SipState:
    """Convert a decoded SIP, with its unwrapped X/Y counts, to SI units."""
    if sip.rot_vel_x10 is not None:
        rot_vel = math.radians(sip.rot_vel_x10 / 10.0)
    else:
        rot_vel = units.diff_rot_vel_radps(sip.vel_l, sip.vel_r)
    battery = sip.battery_x10 / 10.0 if sip.battery_x10 is not None else sip.battery / 10.0
    return SipState(
        t_s=t_s,
        x_m=units.distance_m(position_counts[0]),
        y_m=units.distance_m(position_counts[1]),
        theta_rad=units.heading_rad(sip.th),
        left_mps=units.velocity_mps(sip.vel_l),
        right_mps=units.velocity_mps(sip.vel_r),
        rot_vel_radps=rot_vel,
        battery_v=battery,
        moving=sip.moving,
        motors_enabled=sip.motors_enabled,
        estop=sip.estop,
        stall_left=sip.stall_left,
        stall_right=sip.stall_right,
        sip=sip,
    )


def make_sip(
    units: ArcosUnits,
    *,
    x_m: float,
    y_m: float,
    theta_rad: float,
    left_mps: float,
    right_mps: float,
    battery_v: float = 13.0,
    motors_enabled: bool = True,
    estop: bool = False,
    rot_vel_radps: float | None = None,
) -> Sip:
    """A SIP for the robot state given in SI units (the simulator side).

    X/Y are sent as 15-bit words, as ARIA reads them. Without ``rot_vel_radps`` the SIP ends
    after the (empty) sonar readings, like an old P2OS; with it, the tail is filled through
    the rotational velocity (BATTERYx10 included)."""
    vel_l, vel_r = units.velocity_counts(left_mps), units.velocity_counts(right_mps)
    tail: dict[str, Any] = {}
    if rot_vel_radps is not None:
        tail = dict.fromkeys(("grip_state", "anport", "analog", "digin", "digout"), 0)
        tail["battery_x10"] = round(battery_v * 10.0)
        tail["charge_state"] = 0
        tail["rot_vel_x10"] = round(math.degrees(rot_vel_radps) * 10.0)
    return Sip(
        moving=vel_l != 0 or vel_r != 0,
        x=units.distance_counts(x_m) & 0x7FFF,
        y=units.distance_counts(y_m) & 0x7FFF,
        th=units.heading_counts(theta_rad),
        vel_l=vel_l,
        vel_r=vel_r,
        battery=max(0, min(255, round(battery_v * 10.0))),
        flags=(0x0001 if motors_enabled else 0) | (0x0020 if estop else 0),
        **tail,
    )
