"""Robot geometry profiles (wheel radius, track, ICR bounds)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class RobotProfile:
    """Geometry of a skid-steer robot.

    ``track_m`` is 2c in the paper (distance between left and right wheel contact lines);
    ``x0_m`` is the longitudinal ICR offset used to turn a lateral velocity into a yaw rate
    (labels, Eqs. 13-15, and compensation, Eq. 54) -- it must not be 0.
    """

    name: str
    wheel_radius_m: float
    track_m: float
    x0_m: float
    max_wheel_radps: float
    #: the firmware's calibration: the effective half-track c_fw, m, by which it turns a body
    #: rotation omega into a wheel-speed difference 2 c_fw omega and back (1 / DiffConvFactor;
    #: a skid-steer's wheels slide sideways while it turns, so c_fw > c on the floor it was
    #: calibrated on; ssmr_cli.sim.firmware). 0: the physical half track
    firmware_half_track_m: float = 0.0
    #: GPS antenna position ahead of the tracked reference point, m (lever arm)
    gps_lever_m: float = 0.0

    def __post_init__(self) -> None:
        if self.firmware_half_track_m == 0.0:
            object.__setattr__(self, "firmware_half_track_m", self.track_m / 2.0)

    @property
    def c_m(self) -> float:
        """Half track c (paper, Fig. 1)."""
        return self.track_m / 2.0


#: Pioneer 3-AT: wheel radius 0.111 m and track 0.394 m from the manufacturer URDF; 1.2 m/s top
#: speed -> wheel rad/s. The tracked reference point is the middle of the front axle, where the
#: paper's GPS antenna and IMU sit (Sec. V); a skid-steer turns about a point near its geometric
#: centre, 0.135 m behind the front axle (URDF axles at +0.135 / -0.134 m), so the ICR offset of
#: the reference point is x0 = -0.135 m (inside Table 2's [-0.15, 0.15] m band). The firmware's
#: calibration is ARIA's DiffConvFactor for the p3at (effective half-track 294 mm, 1.5x the
#: physical 197 mm; the simulated asphalt, ssmr_cli.sim.physics, is its calibration floor).
PIONEER_3AT = RobotProfile(
    name="pioneer-3at",
    wheel_radius_m=0.111,
    track_m=0.394,
    x0_m=-0.135,
    max_wheel_radps=1.2 / 0.111,
    firmware_half_track_m=1.0 / 3.4,  # ARIA p3at-sh DiffConvFactor 0.0034 rad/s per mm/s
    gps_lever_m=0.0,
)

#: Clearpath Warthog (DRIVE data, data/drive-warthog): radius 0.3 m, track 1.08 m.
WARTHOG = RobotProfile(
    name="warthog",
    wheel_radius_m=0.3,
    track_m=1.08,
    x0_m=-0.15,
    max_wheel_radps=18.0 / 0.3,
    gps_lever_m=0.0,
)

PROFILES: dict[str, RobotProfile] = {p.name: p for p in (PIONEER_3AT, WARTHOG)}
