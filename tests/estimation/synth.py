"""Synthetic run logs for the estimator tests: a robot whose slip and skid are known functions of
its pitch and roll, so that the models can learn them from the features."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ssmr_cli.analysis import synthetic
from ssmr_cli.model.geometry import PIONEER_3AT, RobotProfile
from ssmr_cli.model.kinematics import no_slip_velocity, wheel_speeds
from ssmr_cli.runs.schema import log_columns


def synth_log(n: int = 300, seed: int = 0, profile: RobotProfile = PIONEER_3AT,
              rate_hz: float = 10.0, labels: bool = True) -> pd.DataFrame:
    """A log at ``rate_hz`` with truth columns; ``labels=False`` leaves s_v/sigma_v empty."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate_hz
    t = np.arange(n) * dt
    steps = np.arange(n) // 20
    v_cmd = rng.uniform(0.15, 0.5, size=steps.max() + 1)[steps]
    w_cmd = rng.uniform(-0.3, 0.3, size=steps.max() + 1)[steps]
    v_prev = np.concatenate([[0.0], v_cmd[:-1]])  # the command in force in each cycle
    w_prev = np.concatenate([[0.0], w_cmd[:-1]])
    pitch = 0.1 * np.sin(t / 5.0 + seed)
    roll = 0.05 * np.cos(t / 7.0 + 2 * seed)
    wl, wr = wheel_speeds(v_prev, w_prev, profile.wheel_radius_m, profile.track_m)
    v_ix, w_i = no_slip_velocity(wl, wr, profile.wheel_radius_m, profile.track_m)
    s_true = 0.1 + 1.5 * pitch
    sigma_true = 0.4 * roll
    vx = v_ix * (1.0 - s_true)
    vy = -profile.x0_m * w_i - sigma_true  # Eq. 13 with v_Iy = -x0 * omega_I
    w = w_i + sigma_true / profile.x0_m  # Eq. 16
    yaw = np.cumsum(w) * dt
    log = pd.DataFrame({c: np.zeros(n) for c in log_columns(with_truth=True)})
    log["t_s"] = t
    log["v_cmd_mps"], log["w_cmd_radps"] = v_cmd, w_cmd
    log["wheel_l_radps"], log["wheel_r_radps"] = wl, wr
    log["roll_rad"], log["pitch_rad"], log["yaw_rad"] = roll, pitch, np.angle(np.exp(1j * yaw))
    log["gyro_x_radps"] = rng.normal(0, 0.01, n)
    log["gyro_y_radps"] = np.gradient(pitch, dt)
    log["gyro_z_radps"] = w + rng.normal(0, 0.01, n)
    log["acc_x_mps2"] = -9.81 * np.sin(pitch) + rng.normal(0, 0.05, n)
    log["acc_y_mps2"] = 9.81 * np.sin(roll) + rng.normal(0, 0.05, n)
    log["acc_z_mps2"] = 9.81 * np.cos(pitch) * np.cos(roll)
    log["vx_true_mps"], log["vy_true_mps"], log["w_true_radps"] = vx, vy, w
    log["s_v"] = s_true if labels else np.nan
    log["sigma_v_mps"] = sigma_true if labels else np.nan
    for c in ("s_v_hat", "sigma_v_hat_mps"):
        log[c] = np.nan
    return log


def write_run(folder: Path, log: pd.DataFrame, **meta: object) -> Path:
    """A run folder with this log (the one synthetic-run writer, ssmr_cli.analysis.synthetic)."""
    return synthetic.write_run(folder, log, {"name": folder.name, "manoeuvre": "synthetic",
                                             "controller": "smc", "trial": 1, **meta})
