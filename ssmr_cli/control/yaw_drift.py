"""SMC-YD (beyond the paper): the SMC output compensated for a yaw-rate deficit and for lateral
drift separately, where Eq. 54 reads every undesired skid as a yaw-rate deficit.

Why (README, "Why SMC-SS loses heading on the simulated grass"): by Eqs. 13-16 the undesired
skid of the tracked point (ICR offset x0) is

    sigma_v = -x0 (omega_I - omega) - d,     d = v_y + x0 omega,

with omega_I the wheels' rotation by the physical track (Eq. 15), omega the body's yaw rate and
d the lateral drift of the tracked point that no rotation about the ICR explains (a side slope,
a slide outwards in a turn). Eq. 54 turns all of sigma_v into a turn command,
omega_c = omega_r + (omega_I - omega) - d / x0. Two parts of that do not belong there:

* the firmware already turns the wheels by its calibration c_fw (DiffConvFactor), not by the
  physical half-track c, so on the floor it was calibrated on omega_I - omega = (c_fw / c - 1)
  omega (0.49 omega on the p3at) with no deficit at all: Eq. 54 feeds the yaw rate back
  positively with that gain;
* a lateral drift d cannot be cancelled by turning at d / |x0| rad/s; it needs the heading
  that makes the tracked point's velocity follow the path (a crab angle).

SMC-YD therefore (1) measures the body's turn efficiency relative to the firmware directly,
rho = omega_gyro / omega_fw, with omega_fw = (R - L) / (2 c_fw) the rotation the firmware
intended (ARIA's getRotVel() rule) and omega_gyro the IMU's yaw rate, and commands
omega_c = omega_r / rho (the yaw-rate deficit, which turning does cancel; rho = 1 on the
calibration floor); (2) takes the drift as what remains of the learned sigma_v once the
gyro-measured yaw part is removed,

    d_hat = -x0 (omega_I - omega_gyro) - sigma_v_hat,

low-pass filtered, and gives the SMC the tracked point's lateral velocity
v_y = -x0 omega + d_hat (Eq. 25's v_y: the rotation about the ICR, by the pose source's yaw
rate, the gyro's with the fusion pose, plus the drift), whose equivalent control then turns the
robot to the heading that cancels the drift (a crab-angle feed-forward inside the SMC, with the
SMC's own feedback on top); (3) compensates the slip on the reference speed only,
v_c = v_r + v_d s_v / (1 - s_v) (Eq. 53 applied to the feed-forward part, so the SMC's own
correction of an error is not amplified). With a pose source that measures v_y itself (the
simulator's truth) the SMC takes that, and (2) adds nothing.

The gyro (``Observation.imu.gyro_z_radps``) and the wheel speeds are on the Observation stream of
the simulator and of the robot alike; sigma_v_hat and s_v_hat are the same two estimators as
SMC-SS's (learned or oracle).

The estimate of rho is an exponentially weighted least-squares fit of omega_gyro = rho omega_fw
on the two rates low-pass filtered first (time constant ``rho_lowpass_s``: a command that
switches sign from cycle to cycle, as the SMC's does in its boundary layer, moves the wheels
more than the body's inertia lets it turn, which is lag, not a deficit), with a prior weight at
rho = 1, so it stays at 1 while the robot hardly turns (where the ratio is noise), clamped to
[rho_min, rho_max]. All pure functions of (state, inputs, settings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ssmr_cli.control.compensation import Compensated, CompensationSettings
from ssmr_cli.model.kinematics import body_from_sides

#: SMC-SS's defaults (frozen, so one instance serves every settings object)
_SMC_SS_GUARDS = CompensationSettings()


@dataclass(frozen=True, slots=True)
class YawDriftSettings:
    """Constants of SMC-YD (SI units). ``x0_m``: the robot's ICR offset of its tracked point
    (the profile's; negative: the tracked point is ahead of the turning centre);
    ``half_track_m``: the physical half-track c of Eq. 15; ``firmware_half_track_m``: the
    firmware's calibration c_fw (1 / DiffConvFactor)."""

    x0_m: float
    half_track_m: float
    firmware_half_track_m: float
    #: forgetting time of the turn-efficiency fit, s (slower than the SMC's own turning
    #: transients: 10 s beat 3 s on the development seeds 0-2 and 200-207)
    rho_tau_s: float = 10.0
    #: low-pass time constant of both rates before the fit, s
    rho_lowpass_s: float = 1.0
    #: prior weight of rho = 1, as the squared turn rate it equals (rad/s): below about this
    #: rate the fit stays near 1
    rho_prior_radps: float = 0.05
    rho_min: float = 0.6
    rho_max: float = 1.6
    #: low-pass time constant of the drift estimate, s
    drift_tau_s: float = 1.0
    drift_max_mps: float = 0.1
    #: Eq. 53's guards (the s_v clamps, the slip cut-off speed): SMC-SS's own settings
    guards: CompensationSettings = _SMC_SS_GUARDS


@dataclass(frozen=True, slots=True)
class YawDriftState:
    """The filters' state: the weighted sums of the rho fit (rad^2/s^2), the drift estimate
    d_hat (m/s) and the low-passed rates the fit uses."""

    s_fg: float = 0.0
    s_ff: float = 0.0
    drift_mps: float = 0.0
    #: the low-passed firmware and gyro rates, rad/s
    lp_fw_radps: float = 0.0
    lp_gyro_radps: float = 0.0

    def rho(self, cfg: YawDriftSettings) -> float:
        """The body's turn efficiency relative to the firmware, omega_gyro / omega_fw."""
        p = cfg.rho_prior_radps * cfg.rho_prior_radps
        r = (self.s_fg + p) / (self.s_ff + p)
        return min(max(r, cfg.rho_min), cfg.rho_max)


def observe(
    state: YawDriftState,
    gyro_z_radps: float,
    wheel_l_mps: float,
    wheel_r_mps: float,
    sigma_v_hat_mps: float,
    dt_s: float,
    cfg: YawDriftSettings,
) -> YawDriftState:
    """Advance the filters by one cycle of ``dt_s``: the gyro's yaw rate (rad/s), the wheel
    (track) speeds (m/s) and the estimated undesired skid (m/s; NaN: the drift estimate holds).
    A non-finite gyro or wheel reading leaves the state as it is."""
    if not (math.isfinite(gyro_z_radps) and math.isfinite(wheel_l_mps)
            and math.isfinite(wheel_r_mps)) or dt_s <= 0.0:
        return state
    # the rotation the firmware intended, and Eq. 15's (as the sigma_v labels use it)
    w_fw = body_from_sides(wheel_l_mps, wheel_r_mps, 2.0 * cfg.firmware_half_track_m)[1]
    w_i = body_from_sides(wheel_l_mps, wheel_r_mps, 2.0 * cfg.half_track_m)[1]
    lp = math.exp(-dt_s / cfg.rho_lowpass_s)
    f = lp * state.lp_fw_radps + (1.0 - lp) * w_fw
    g = lp * state.lp_gyro_radps + (1.0 - lp) * gyro_z_radps
    a = math.exp(-dt_s / cfg.rho_tau_s)
    s_fg = a * state.s_fg + (1.0 - a) * f * g
    s_ff = a * state.s_ff + (1.0 - a) * f * f
    drift = state.drift_mps
    if math.isfinite(sigma_v_hat_mps):
        d = -cfg.x0_m * (w_i - gyro_z_radps) - sigma_v_hat_mps
        d = min(max(d, -cfg.drift_max_mps), cfg.drift_max_mps)
        b = math.exp(-dt_s / cfg.drift_tau_s)
        drift = b * drift + (1.0 - b) * d
    return YawDriftState(s_fg, s_ff, drift, f, g)


def command(
    v_r_mps: float, w_r_radps: float, v_d_mps: float, s_v_hat: float, state: YawDriftState,
    cfg: YawDriftSettings,
) -> Compensated:
    """The compensated command: v_c = v_r + v_d s_v / (1 - s_v), the wheel speed the
    reference speed ``v_d_mps`` needs beyond itself at the slip ``s_v_hat`` (Eq. 53 applied to
    the feed-forward part only, so the SMC's own correction of an error, e.g. the approach
    from Eq. 60's initial error, is not amplified; ``s_v_hat`` clamped; not below
    ``slip_min_speed_mps`` of v_d; NaN: not compensated), and omega_c = omega_r / rho."""
    skipped = not math.isfinite(s_v_hat)
    v_c = v_r_mps
    g = cfg.guards
    if not skipped and abs(v_d_mps) >= g.slip_min_speed_mps:
        s = min(max(s_v_hat, g.s_v_min), g.s_v_max)
        v_c = v_r_mps + v_d_mps * s / (1.0 - s)
    return Compensated(v_c, w_r_radps / state.rho(cfg), skipped)
