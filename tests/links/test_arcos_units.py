"""ARCOS units per subclass and ARIA's 15-bit position unwrapping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssmr_cli.links.arcos.codec import Sip, decode_robot_packet
from ssmr_cli.links.arcos.units import (
    P3AT,
    P3AT_SH,
    UNITS_BY_SUBCLASS,
    ArcosUnits,
    PositionUnwrapper,
    make_sip,
    sip_state,
)


def test_subclass_table_matches_the_aria_parameter_files() -> None:
    # arcos fact sheet, "Pioneer 3-AT parameters"
    assert UNITS_BY_SUBCLASS["p3at-sh"].dist_conv_mm == 1.0
    assert UNITS_BY_SUBCLASS["p3at"].dist_conv_mm == 0.465
    for units in (P3AT, P3AT_SH):
        assert (units.angle_conv_rad, units.vel2_divisor_mmps) == (0.001534, 20.0)
        assert (units.diff_conv_per_mm, units.gyro_scaler) == (0.0034, 1.626)


@pytest.mark.parametrize("units", [P3AT_SH, P3AT], ids=lambda u: u.subclass)
def test_old_p2os_counts_are_smaller_units(units: ArcosUnits) -> None:
    assert units.distance_m(1000) == pytest.approx(units.dist_conv_mm)
    assert units.distance_counts(units.distance_m(12345)) == 12345


def test_heading_is_wrapped_to_plus_minus_pi() -> None:
    np.testing.assert_allclose(P3AT_SH.heading_rad(2048), -math.pi, atol=2e-4)
    np.testing.assert_allclose(P3AT_SH.heading_rad(1024), math.pi / 2, atol=1e-3)
    assert P3AT_SH.heading_counts(-math.pi / 2) == -1024


def test_vel2_counts_round_and_clip() -> None:
    assert P3AT_SH.vel2_counts(-0.1) == -5
    assert P3AT_SH.vel2_counts(0.2) == 10
    assert P3AT_SH.vel2_counts(5.0) == 127
    assert P3AT_SH.vel2_counts(-5.0) == -128
    assert P3AT_SH.vel2_mps(-5) == pytest.approx(-0.1)


def test_unwrapper_follows_steps_across_the_15_bit_wrap() -> None:
    unwrap = PositionUnwrapper()
    assert unwrap.update(0x7FF6, 5) == (-10, 5)  # first SIP: sign-extended from 15 bits
    assert unwrap.update(0x0005, 5) == (5, 5)  # +15 counts across the wrap
    assert unwrap.update(0x7000, 0x0FFF) == (5 - 0x1005, 5 + 0xFFA)  # -0x1005: wrap; +0xFFA: not
    assert unwrap.update(0xF000, 0x0FFF) == (5 - 0x1005, 5 + 0xFFA)  # bit 15 is ignored


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.integers(-0x1000, 0x1000), min_size=1, max_size=100), st.integers(-0x3FFF, 0x3FFF)
)
def test_unwrapper_reconstructs_any_path_with_steps_within_0x1000(
    steps: list[int], start: int
) -> None:
    unwrap = PositionUnwrapper()
    true = start
    assert unwrap.update(true & 0xFFFF, (-true) & 0xFFFF) == (true, -true)
    for step in steps:
        true += step
        # the robot sends 16 bits; ARIA (and the unwrapper) keep 15
        assert unwrap.update(true & 0xFFFF, (-true) & 0xFFFF) == (true, -true)


def test_unwrapper_reset_reseeds_from_the_next_sip() -> None:
    unwrap = PositionUnwrapper()
    unwrap.update(100, 100)
    unwrap.update(200, 200)
    unwrap.reset()
    assert unwrap.update(7, 8) == (7, 8)


@pytest.mark.parametrize("units", [P3AT_SH, P3AT], ids=lambda u: u.subclass)
@pytest.mark.parametrize("rot_vel", [None, -0.7])
def test_make_sip_then_decode_gives_the_state_back(
    units: ArcosUnits, rot_vel: float | None
) -> None:
    sip = make_sip(units, x_m=-3.2, y_m=5.5, theta_rad=2.5, left_mps=0.31, right_mps=-0.42,
                   battery_v=12.6, rot_vel_radps=rot_vel)  # fmt: skip
    decoded = decode_robot_packet(sip.encode())
    assert isinstance(decoded, Sip)
    counts = PositionUnwrapper().update(decoded.x, decoded.y)
    state = sip_state(decoded, counts, units, t_s=1.5)
    res = units.dist_conv_mm / 1000.0
    np.testing.assert_allclose([state.x_m, state.y_m], [-3.2, 5.5], atol=res / 2 + 1e-12)
    np.testing.assert_allclose(state.theta_rad, 2.5, atol=units.angle_conv_rad / 2 + 1e-12)
    np.testing.assert_allclose([state.left_mps, state.right_mps], [0.31, -0.42], atol=5e-4)
    np.testing.assert_allclose(state.battery_v, 12.6, atol=1e-9)
    expected_w = units.diff_rot_vel_radps(310, -420) if rot_vel is None else rot_vel
    np.testing.assert_allclose(state.rot_vel_radps, expected_w, atol=math.radians(0.05))
    assert state.moving and state.motors_enabled and not state.estop
    assert state.t_s == 1.5 and state.sip == decoded


def test_make_sip_without_rot_vel_is_an_early_ending_sip() -> None:
    sip = make_sip(P3AT_SH, x_m=0, y_m=0, theta_rad=0, left_mps=0, right_mps=0)
    assert sip.grip_state is None and not sip.moving
    assert len(sip.to_packet().data) == 19
    tailed = make_sip(P3AT_SH, x_m=0, y_m=0, theta_rad=0, left_mps=0, right_mps=0,
                      rot_vel_radps=0.0, estop=True)  # fmt: skip
    assert tailed.rot_vel_x10 == 0 and tailed.fault_flags is None and tailed.estop
