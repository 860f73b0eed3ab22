"""The data every layer exchanges: one robot cycle's observation, IMU samples, GPS fixes, the
simulator's truth, and a link's counters. Plain frozen dataclasses, no behaviour beyond
arithmetic on themselves; every package may import this module (it imports nothing of ssmr).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True, slots=True)
class ImuSample:
    """IMU reading: Euler angles (rad, ENU, Z-Y'-X''), body angular rate (rad/s) and body
    specific force including gravity (m/s^2, z ~ +9.81 at rest)."""

    t_s: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    gyro_x_radps: float
    gyro_y_radps: float
    gyro_z_radps: float
    acc_x_mps2: float
    acc_y_mps2: float
    acc_z_mps2: float


@dataclass(frozen=True, slots=True)
class GpsFix:
    """A GPS position in the local east-north frame around the first fix (m), at the antenna."""

    t_s: float
    east_m: float
    north_m: float
    rtk: str = "fixed"  # "none" | "float" | "fixed"
    h_acc_m: float = 0.02


@dataclass(frozen=True, slots=True)
class TruthState:
    """The simulator's true state of the robot's reference point (COM), world frame."""

    x_m: float
    y_m: float
    theta_rad: float
    vx_mps: float  # body-frame longitudinal velocity
    vy_mps: float  # body-frame lateral velocity
    w_radps: float


@dataclass(frozen=True, slots=True)
class Observation:
    """Everything the robot reported for one cycle.

    ``imu`` holds the newest orientation with angular rates and accelerations averaged over
    the cycle's samples; ``gps`` is the newest fix (``gps_new`` says whether it arrived in this
    cycle). ``odom_*`` is the robot's own wheel odometry. ``rot_vel_radps`` is the body rotation
    the robot reports (ARIA's ``getRotVel()``: the SIP's RotVel, else (R - L) / 2 x
    DiffConvFactor; None: not reported, see ``ssmr_cli.drive.pose``). ``truth`` is set by
    simulators only.
    """

    t_s: float
    wheel_l_radps: float
    wheel_r_radps: float
    odom_x_m: float
    odom_y_m: float
    odom_theta_rad: float
    imu: ImuSample | None = None
    gps: GpsFix | None = None
    gps_new: bool = False
    truth: TruthState | None = None
    rot_vel_radps: float | None = None


@dataclass
class LinkStats:
    """Counters a link keeps for run.yaml."""

    packets_ok: int = 0
    packets_dropped: int = 0
    bytes_skipped: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "packets_ok": self.packets_ok,
            "packets_dropped": self.packets_dropped,
            "bytes_skipped": self.bytes_skipped,
            **self.extra,
        }


def average_imu(samples: list[ImuSample]) -> ImuSample | None:
    """Angles from the newest sample; rates and accelerations averaged over the cycle."""
    if not samples:
        return None
    last = samples[-1]
    k = 1.0 / len(samples)
    return ImuSample(
        last.t_s,
        last.roll_rad,
        last.pitch_rad,
        last.yaw_rad,
        k * sum(s.gyro_x_radps for s in samples),
        k * sum(s.gyro_y_radps for s in samples),
        k * sum(s.gyro_z_radps for s in samples),
        k * sum(s.acc_x_mps2 for s in samples),
        k * sum(s.acc_y_mps2 for s in samples),
        k * sum(s.acc_z_mps2 for s in samples),
    )
