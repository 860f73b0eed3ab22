"""The vehicle-level model's README claims, on real drives (``sim://TERRAIN?model=vehicle``):
c1..c6 drawn within ±25 % of nominal and x0 within ±10 % of the profile's per seed, motion by
Eqs. 16 and 18 with the slip and skid it logs, deterministic for a given seed, and SMC tracking
on it as on the physics model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.loop import RunResult, drive
from ssmr_cli.model.dynamics import NOMINAL
from ssmr_cli.model.geometry import PIONEER_3AT

from ..conftest import TRAJECTORIES


def _drive(tmp_path: Path, manoeuvre: str, terrain: str, seed: int, name: str) -> RunResult:
    cfg = load_config(TRAJECTORIES / f"{manoeuvre}.yaml", DriveConfig, {
        "output_dir": str(tmp_path), "robot.url": f"sim://{terrain}?model=vehicle",
        "seed": seed, "name": name})  # fmt: skip
    res = drive(cfg)
    assert res.ended == "completed", res.message
    return res


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_true_parameters_are_drawn_within_their_bands(seed: int, tmp_path: Path) -> None:
    res = _drive(tmp_path, "straight", "grass", seed, f"v{seed}")
    stats = yaml.safe_load((res.path / "run.yaml").read_text())["link_stats"]
    assert (stats["model"], stats["terrain"], stats["seed"]) == ("vehicle", "grass", seed)
    ratio = np.array(stats["true_c"]) / NOMINAL.as_array()
    assert np.all((ratio >= 0.75) & (ratio <= 1.25)) and not np.allclose(ratio, 1.0)
    assert 0.9 <= stats["true_x0_m"] / PIONEER_3AT.x0_m <= 1.1


def test_motion_follows_eqs_16_and_18_with_the_logged_slip(tmp_path: Path) -> None:
    """v_y = -x0 w (Eq. 18) exactly; v_x = v_I (1 - s_v) (Eq. 16) up to the encoders' noise
    (0.02 rad/s per side, 2.2 mm/s at the 0.111 m wheel)."""
    res = _drive(tmp_path, "circular", "grass", 1, "eqs")
    log = pd.read_csv(res.path / "log.csv")
    x0 = yaml.safe_load((res.path / "run.yaml").read_text())["link_stats"]["true_x0_m"]
    np.testing.assert_allclose(log.vy_true_mps, -x0 * log.w_true_radps, atol=1e-12)
    v_i = PIONEER_3AT.wheel_radius_m * (log.wheel_l_radps + log.wheel_r_radps) / 2.0
    moving = v_i.abs() > 0.05
    assert moving.sum() > 300 and log.s_v[moving].abs().max() > 0.05  # slip is there
    err = (log.vx_true_mps - v_i * (1.0 - log.s_v))[moving]
    assert err.abs().max() < 0.01 and err.abs().mean() < 0.003


def test_same_seed_same_log_and_another_seed_another(tmp_path: Path) -> None:
    a = _drive(tmp_path, "bow", "grass", 3, "a")
    b = _drive(tmp_path, "bow", "grass", 3, "b")
    c = _drive(tmp_path, "bow", "grass", 4, "c")
    assert (a.path / "log.csv").read_bytes() == (b.path / "log.csv").read_bytes()
    assert (a.path / "log.csv").read_bytes() != (c.path / "log.csv").read_bytes()


@pytest.mark.parametrize("manoeuvre", ["straight", "circular", "bow"])
def test_smc_converges_on_asphalt(manoeuvre: str, tmp_path: Path) -> None:
    log = pd.read_csv(_drive(tmp_path, manoeuvre, "asphalt", 0, manoeuvre).path / "log.csv")
    assert log[log.t_s > log.t_s.max() - 10.0].dis_m.mean() < 0.01
