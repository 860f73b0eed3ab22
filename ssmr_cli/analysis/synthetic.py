"""Synthetic run folders in the drive command's format, for tests, benchmarks and trying
``evaluate`` / ``stats`` / ``plot`` without a robot or the simulator.

The numbers are plausible, not physical: the desired path is the paper's manoeuvre (Sec. VI),
the robot's error starts at Eq. 60's (0.3 m, 0.1 m, 0) and decays with time constant
``tau_s`` under seeded noise; slip and skid are noisy constants with noisy estimates.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from ssmr_cli.runs.schema import LOG_FILE, META_FILE, log_columns


def desired_velocity(manoeuvre: str, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(v, w) of the paper's manoeuvres: straight 0.3 m/s; circular 0.2 m/s, 0.2 rad/s; bow
    0.2 sin(0.1 t) m/s, 0.2 cos(0.1 t) rad/s."""
    if manoeuvre == "straight":
        return np.full_like(t_s, 0.3), np.zeros_like(t_s)
    if manoeuvre == "circular":
        return np.full_like(t_s, 0.2), np.full_like(t_s, 0.2)
    if manoeuvre == "bow":
        return 0.2 * np.sin(0.1 * t_s), 0.2 * np.cos(0.1 * t_s)
    raise ValueError(f"unknown manoeuvre {manoeuvre!r}: use straight, circular or bow")


def synthetic_log(
    manoeuvre: str = "straight", seed: int = 0, duration_s: float = 110.0, dt_s: float = 0.1,
    tau_s: float = 8.0, noise_m: float = 0.02, estimates: bool = True, truth: bool = True,
) -> pd.DataFrame:
    """A log with every schema column; ``estimates=False`` leaves s_v_hat, sigma_v_hat empty
    (an SMC run)."""
    rng = np.random.default_rng(seed)
    n = round(duration_s / dt_s) + 1
    t = np.arange(n) * dt_s
    v_d, w_d = desired_velocity(manoeuvre, t)
    theta_d = np.concatenate(([0.0], np.cumsum(w_d[:-1] * dt_s)))
    x_d = np.concatenate(([0.0], np.cumsum(v_d[:-1] * np.cos(theta_d[:-1]) * dt_s)))
    y_d = np.concatenate(([0.0], np.cumsum(v_d[:-1] * np.sin(theta_d[:-1]) * dt_s)))
    decay = np.exp(-t / tau_s)
    e_x = 0.3 * decay + noise_m * rng.standard_normal(n)
    e_y = 0.1 * decay + noise_m * rng.standard_normal(n)
    e_theta = 0.05 * rng.standard_normal(n)
    s_v = np.clip(0.2 + 0.6 * decay + 0.05 * rng.standard_normal(n), -0.5, 0.95)
    sigma_v = 0.02 * rng.standard_normal(n)
    zeros = np.zeros(n)
    cols: dict[str, Any] = {name: zeros for name in log_columns(truth)}
    cols.update(
        t_s=t, x_m=x_d - e_x, y_m=y_d - e_y, theta_rad=theta_d - e_theta,
        x_d_m=x_d, y_d_m=y_d, theta_d_rad=theta_d, v_d_mps=v_d, w_d_radps=w_d,
        e_x_m=e_x, e_y_m=e_y, e_theta_rad=e_theta, dis_m=np.hypot(e_x, e_y),
        v_r_mps=v_d, w_r_radps=w_d, v_cmd_mps=v_d, w_cmd_radps=w_d,
        s_v=s_v, sigma_v_mps=sigma_v, acc_z_mps2=np.full(n, 9.81),
        s_v_hat=s_v + 0.05 * rng.standard_normal(n) if estimates else np.full(n, np.nan),
        sigma_v_hat_mps=sigma_v + 0.01 * rng.standard_normal(n) if estimates
        else np.full(n, np.nan),
    )
    if truth:
        cols.update(x_true_m=cols["x_m"], y_true_m=cols["y_m"], theta_true_rad=cols["theta_rad"])
    return pd.DataFrame(cols)[list(log_columns(truth))]


def run_meta(name: str, manoeuvre: str, controller: str, trial: int, rows: int,
             **extra: Any) -> dict[str, Any]:
    """A run.yaml mapping with the keys ``ssmr drive`` writes."""
    meta: dict[str, Any] = {
        "name": name, "manoeuvre": manoeuvre, "controller": controller, "trial": trial,
        "seed": trial, "terrain": "grass", "robot_url": "synthetic://", "pose_source": "truth",
        "estimator": {"kind": "learned" if controller == "smc-ss" else "none"},
        "package_version": "0.1.0", "start_time": "2024-01-01T00:00:00+00:00",
        "end_time": "2024-01-01T00:01:50+00:00", "ended": "completed", "exit_code": 0,
        "message": "", "rows": rows, "config": {}, "link_stats": {},
    }
    meta.update(extra)
    return meta


def write_run(folder: Path, log: pd.DataFrame, meta: dict[str, Any]) -> Path:
    """Write ``folder/log.csv`` (empty fields for NaN, as the drive command does) and
    ``folder/run.yaml``."""
    folder.mkdir(parents=True, exist_ok=False)
    log.to_csv(folder / LOG_FILE, index=False, na_rep="", float_format="%.17g")
    (folder / META_FILE).write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")
    return folder


def write_synthetic_run(
    root: Path, manoeuvre: str, controller: str, trial: int, **log_options: Any
) -> Path:
    """``root/<manoeuvre>-<controller>-<trial>`` with a synthetic log; SMC-SS runs get
    estimates and a slightly faster decay than SMC."""
    name = f"{manoeuvre}-{controller}-{trial}"
    seed = 1000 * ("straight", "circular", "bow").index(manoeuvre) + 10 * trial + (
        controller == "smc-ss")
    options: dict[str, Any] = {"seed": seed,
                               "estimates": controller == "smc-ss",
                               "tau_s": 6.0 if controller == "smc-ss" else 9.0}
    options.update(log_options)
    log = synthetic_log(manoeuvre, **options)
    return write_run(root / name, log, run_meta(name, manoeuvre, controller, trial, len(log)))
