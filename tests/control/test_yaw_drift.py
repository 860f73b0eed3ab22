"""SMC-YD's filters and command (ssmr_cli.control.yaw_drift; README, "SMC-YD"): the turn
efficiency fit, the drift left after the gyro-measured yaw part, the slip feed-forward, and the
point of it all: on the floor the firmware was calibrated on, SMC-YD adds nothing where Eq. 54
feeds the yaw rate back with the gain c_fw / c - 1."""

from __future__ import annotations

import math

import pytest

from ssmr_cli.config.drive import ControllerConfig, YawDriftConfig
from ssmr_cli.control.compensation import CompensationSettings, compensate
from ssmr_cli.control.yaw_drift import YawDriftSettings, YawDriftState, command, observe
from ssmr_cli.model.geometry import PIONEER_3AT

P = PIONEER_3AT
CFG = YawDriftSettings(P.x0_m, P.track_m / 2.0, P.firmware_half_track_m)
DT = 0.1


def _wheels(w_fw: float, v: float = 0.2) -> tuple[float, float]:
    """Track speeds (m/s) whose firmware rotation is ``w_fw`` (rad/s)."""
    c = P.firmware_half_track_m
    return v - c * w_fw, v + c * w_fw


def _sigma(w_fw: float, gyro: float, drift: float) -> float:
    """sigma_v (Eqs. 13-15, physical track) of a body turning at ``gyro`` with wheels set for
    ``w_fw`` and the tracked point drifting sideways by ``drift`` (m/s)."""
    w_i = w_fw * P.firmware_half_track_m / (P.track_m / 2.0)
    v_y = -P.x0_m * gyro + drift
    return -P.x0_m * w_i - v_y


def _run(state: YawDriftState, n: int, w_fw: float, gyro: float, sigma: float) -> YawDriftState:
    left, right = _wheels(w_fw)
    for _ in range(n):
        state = observe(state, gyro, left, right, sigma, DT, CFG)
    return state


def test_rho_stays_one_without_turning() -> None:
    state = _run(YawDriftState(), 100, 0.0, 0.003, 0.0)  # a gyro bias, no turn
    assert state.rho(CFG) == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("ratio", [0.7, 1.0, 1.2])
def test_rho_converges_to_the_body_over_firmware_rate(ratio: float) -> None:
    w_fw = 0.3
    state = _run(YawDriftState(), 1000, w_fw, ratio * w_fw, _sigma(w_fw, ratio * w_fw, 0.0))
    # the prior weight (0.05 rad/s)^2 against (0.3 rad/s)^2 pulls it 3 % of the way to 1
    assert state.rho(CFG) == pytest.approx(ratio + (1.0 - ratio) * 0.0025 / 0.0925, abs=1e-3)
    out = command(0.2, 0.2, 0.2, math.nan, state, CFG)
    assert out.w_radps == pytest.approx(0.2 / state.rho(CFG), rel=1e-12)


def test_rho_is_clamped() -> None:
    state = _run(YawDriftState(), 1000, 0.3, 0.03, 0.0)  # the body hardly turns: rho 0.1
    assert state.rho(CFG) == CFG.rho_min


@pytest.mark.parametrize("drift", [-0.04, 0.0, 0.03])
def test_drift_is_what_the_gyro_leaves_of_sigma(drift: float) -> None:
    w_fw, gyro = 0.25, 0.2
    state = _run(YawDriftState(), 100, w_fw, gyro, _sigma(w_fw, gyro, drift))
    assert state.drift_mps == pytest.approx(drift, abs=1e-5)


def test_drift_is_clamped_and_holds_without_an_estimate() -> None:
    state = _run(YawDriftState(), 100, 0.0, 0.0, -0.5)  # sigma -0.5 m/s: drift +0.5
    assert state.drift_mps == pytest.approx(CFG.drift_max_mps, abs=1e-5)
    held = _run(state, 10, 0.0, 0.0, math.nan)
    assert held.drift_mps == state.drift_mps


def test_non_finite_readings_leave_the_state() -> None:
    state = _run(YawDriftState(), 20, 0.2, 0.18, 0.01)
    assert observe(state, math.nan, 0.1, 0.2, 0.0, DT, CFG) is state
    assert observe(state, 0.1, math.inf, 0.2, 0.0, DT, CFG) is state


def test_on_the_calibration_floor_smc_yd_adds_nothing_where_eq54_feeds_back() -> None:
    """The body turns as the firmware intended and nothing drifts: sigma_v is the calibration
    part alone, which Eq. 54 turns into +0.49 omega of extra turn; SMC-YD's rho is 1 and its
    drift 0, so it commands the SMC's omega_r."""
    w_fw = 0.3
    sigma = _sigma(w_fw, w_fw, 0.0)
    assert sigma == pytest.approx(-P.x0_m * w_fw * (P.firmware_half_track_m / 0.197 - 1.0))
    state = _run(YawDriftState(), 300, w_fw, w_fw, sigma)
    assert state.rho(CFG) == pytest.approx(1.0, abs=1e-9)
    assert state.drift_mps == pytest.approx(0.0, abs=1e-9)
    assert command(0.2, w_fw, 0.2, 0.0, state, CFG).w_radps == pytest.approx(w_fw, rel=1e-9)
    eq54 = compensate(0.2, w_fw, 0.0, sigma, CompensationSettings(x0_m=P.x0_m))
    gain = P.firmware_half_track_m / (P.track_m / 2.0) - 1.0
    assert eq54.w_radps == pytest.approx(w_fw * (1.0 + gain), rel=1e-9)
    assert gain == pytest.approx(0.49, abs=0.01)


@pytest.mark.parametrize(("s_v", "used"), [(0.95, 0.8), (0.3, 0.3), (-0.9, -0.5)])
def test_slip_feed_forward_on_the_reference_speed(s_v: float, used: float) -> None:
    """v_c = v_r + v_d s/(1-s): Eq. 53 on the reference's speed, not on the SMC's correction."""
    out = command(0.45, 0.1, 0.2, s_v, YawDriftState(), CFG)
    assert out.v_mps == pytest.approx(0.45 + 0.2 * used / (1.0 - used), rel=1e-12)
    assert not out.skipped


def test_no_slip_compensation_at_low_reference_speed_or_without_an_estimate() -> None:
    assert command(0.3, 0.1, 0.01, 0.4, YawDriftState(), CFG).v_mps == 0.3
    out = command(0.3, 0.1, 0.2, math.nan, YawDriftState(), CFG)
    assert out.v_mps == 0.3 and out.w_radps == 0.1 and out.skipped


def test_config_builds_the_settings_and_rejects_bad_values() -> None:
    c = ControllerConfig(kind="smc-yd", yaw_drift={"rho_tau_s": 5.0})  # type: ignore[arg-type]
    s = c.yaw_drift.build(c.compensation.build(P.x0_m), P.x0_m, 0.197, 0.294)
    assert s.rho_tau_s == 5.0 and s.x0_m == P.x0_m and s.guards.s_v_max == 0.8
    with pytest.raises(ValueError, match="rho_min"):
        YawDriftConfig(rho_min=1.5)
    with pytest.raises(ValueError, match="rho_tau_s"):
        YawDriftConfig(rho_tau_s=0.0)
    with pytest.raises(ValueError, match="kind"):
        ControllerConfig(kind="smc-xx")  # type: ignore[arg-type]


def test_a_chattering_command_is_lag_not_a_deficit() -> None:
    """The SMC's turn command switching sign every cycle: the body (a first-order lag of
    0.15 s behind the wheels here) turns less than the wheels intend, yet nothing is lost over
    time; rho, fitted on the low-passed rates, stays near 1 (without the low-pass it falls to
    its 0.6 clamp)."""
    state, gyro, left_right = YawDriftState(), 0.0, (_wheels(0.3), _wheels(-0.3))
    for k in range(600):
        left, right = left_right[k % 2]
        w_fw = (right - left) / (2.0 * P.firmware_half_track_m)
        gyro += (DT / 0.15) * (w_fw - gyro) * 0.9
        state = observe(state, gyro, left, right, math.nan, DT, CFG)
    assert state.rho(CFG) == pytest.approx(1.0, abs=0.05)
