"""The one robot interface the drive loop uses; backends: in-process simulator, serial links.

The drive loop and the estimators never know whether the bytes came from a Pioneer or the
simulator: they see :class:`Observation` objects, one per robot cycle (a SIP cycle, 100 ms on a
Pioneer), and send body-velocity commands.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from ssmr_cli.model.geometry import RobotProfile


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
    cycle). ``odom_*`` is the robot's own wheel odometry. ``truth`` is set by simulators only.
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


@runtime_checkable
class Robot(Protocol):
    """A robot backend. ``open`` connects (handshake, enable motors) and returns the first
    observation; ``step`` waits for (or, in a simulator, computes) the next cycle; ``command``
    sets the body velocity to hold until the next command; ``stop`` commands zero velocity
    and must be safe to call at any time, repeatedly; ``close`` disables motors and releases
    the links, and is idempotent."""

    profile: RobotProfile
    cycle_s: float

    def open(self) -> Observation: ...

    def step(self) -> Observation: ...

    def command(self, v_mps: float, w_radps: float) -> None: ...

    def stop(self) -> None: ...

    def close(self) -> None: ...

    def stats(self) -> dict[str, Any]:
        """Counters for run.yaml (packets received/dropped, resyncs, ...)."""
        ...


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
