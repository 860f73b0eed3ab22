"""Feature rows (Section V) and labels (Eqs. 10-15) against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from ssmr_cli.errors import DataError
from ssmr_cli.estimation.features import (
    SKID_FEATURES,
    SLIP_FEATURES,
    log_features,
    log_labels,
    moving_mask,
)
from ssmr_cli.model.geometry import PIONEER_3AT, WARTHOG

from .synth import synth_log


def test_feature_lists() -> None:
    assert len(SLIP_FEATURES) == 10
    assert (*SLIP_FEATURES, "dyaw_rad") == SKID_FEATURES


def test_command_feature_is_the_previous_rows_command_and_dyaw_is_wrapped() -> None:
    log = synth_log(5)
    log["yaw_rad"] = [3.1, -3.1, -3.0, -3.0, 3.0]
    f = log_features(log)
    assert np.isnan(f[0]).all()
    np.testing.assert_array_equal(f[1:, 0], log["v_cmd_mps"].to_numpy()[:-1])
    np.testing.assert_array_equal(f[1:, 1], log["w_cmd_radps"].to_numpy()[:-1])
    np.testing.assert_array_equal(f[1:, 3], log["pitch_rad"].to_numpy()[1:])
    np.testing.assert_array_equal(f[1:, 9], log["acc_z_mps2"].to_numpy()[1:])
    # -3.1 - 3.1 = -6.2 wraps to 2*pi - 6.2; -3.0 - 3.0... the last step 3.0 - (-3.0) = 6.0
    np.testing.assert_allclose(f[1:, 10], [2 * math.pi - 6.2, 0.1, 0.0, 6.0 - 2 * math.pi],
                               atol=1e-12)


def test_labels_from_wheels_and_true_velocity_by_hand() -> None:
    # Pioneer: r = 0.111 m, 2c = 0.394 m, x0 from the profile. Wheels 2 and 4 rad/s:
    # v_Ix = 0.111 * 3 = 0.333 m/s (Eq. 11), omega_I = 0.111 * 2 / 0.394 rad/s (Eq. 15).
    # v_x = 0.3 -> s_v = (0.333 - 0.3) / 0.333 (Eq. 10); v_y = 0.01 ->
    # sigma_v = -x0 * omega_I - v_y (Eqs. 13-14, sign of ssmr_cli.model.kinematics).
    log = synth_log(3, labels=False)
    log["wheel_l_radps"], log["wheel_r_radps"] = 2.0, 4.0
    log["vx_true_mps"], log["vy_true_mps"] = 0.3, 0.01
    s_v, sigma, source = log_labels(log, PIONEER_3AT)
    assert source == "computed"
    np.testing.assert_allclose(s_v, 0.033 / 0.333, rtol=1e-12)
    np.testing.assert_allclose(sigma, -PIONEER_3AT.x0_m * 0.222 / 0.394 - 0.01, rtol=1e-12)


def test_labels_from_the_log_win_over_computing_them() -> None:
    log = synth_log(10)
    log["s_v"] = 0.42
    s_v, _, source = log_labels(log, PIONEER_3AT)
    assert source == "log"
    np.testing.assert_array_equal(s_v, 0.42)


def test_log_without_labels_or_velocity_is_an_error() -> None:
    log = synth_log(10, labels=False).drop(columns=["vx_true_mps", "vy_true_mps"])
    with pytest.raises(DataError, match="log has no labels: it needs values in s_v"):
        log_labels(log, PIONEER_3AT)


def test_log_without_an_input_column_is_an_error() -> None:
    log = synth_log(10).drop(columns=["pitch_rad", "gyro_y_radps"])
    with pytest.raises(DataError, match="lacks the estimator input columns: pitch_rad, gyro_y"):
        log_features(log)


def test_moving_mask_uses_the_rim_speed() -> None:
    log = pd.DataFrame({"wheel_l_radps": [0.0, 0.1, -0.2], "wheel_r_radps": [0.0, 0.0, 0.1]})
    # Warthog r = 0.3 m: rim speeds 0, 0.03, 0.06 m/s
    np.testing.assert_array_equal(moving_mask(log, WARTHOG, 0.05), [False, False, True])
    with pytest.raises(DataError, match="lacks the wheel speed columns: wheel_r_radps"):
        moving_mask(log.drop(columns=["wheel_r_radps"]), WARTHOG, 0.05)
