"""SMC-YD on the simulated Pioneer (issue 16; README, "SMC-YD"): with the paper's sensor set
(the fusion pose: RTK-GPS + IMU + odometry) and the oracle estimates it tracks better than SMC
on every manoeuvre, in distance and heading, where the paper's SMC-SS (Eqs. 53-54) does worse;
and its runs are named and recorded as their own controller."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive import loop

from ..conftest import TRAJECTORIES

SEEDS = (0, 1, 2)


def _drive(manoeuvre: str, tmp_path: Path, seed: int, controller: str) -> tuple[Path, pd.DataFrame]:
    over: dict[str, Any] = {"output_dir": str(tmp_path), "seed": seed,
                            "controller.kind": controller, "robot.pose_source": "fusion"}
    if controller != "smc":
        over["controller.estimator.kind"] = "oracle"
    res = loop.drive(load_config(TRAJECTORIES / f"{manoeuvre}.yaml", DriveConfig, over))
    assert res.ended == "completed", res.message
    return res.path, pd.read_csv(res.path / "log.csv")


def _errors(log: pd.DataFrame) -> tuple[float, float]:
    """Mean distance (m) and mean |heading| error (rad) of the true pose."""
    dis = np.hypot(log.x_d_m - log.x_true_m, log.y_d_m - log.y_true_m).mean()
    eth = np.abs(np.angle(np.exp(1j * (log.theta_d_rad - log.theta_true_rad)))).mean()
    return float(dis), float(eth)


@pytest.mark.parametrize("manoeuvre", ["straight", "circular", "bow"])
def test_smc_yd_beats_smc_where_smc_ss_loses(manoeuvre: str, tmp_path: Path) -> None:
    """Seeds 0-2, true-pose errors: SMC-YD's mean over the seeds below SMC's in distance and
    heading, and no seed more than 10 % worse than SMC (measured: at most 1.07x, the bow's
    heading; README, "SMC-YD"); SMC-SS's mean above SMC's (README, "Why SMC-SS loses
    heading": Eq. 54 feeds the yaw rate back; measured 1.01-1.60x in distance)."""
    err = {c: [_errors(_drive(manoeuvre, tmp_path, s, c)[1]) for s in SEEDS]
           for c in ("smc", "smc-ss", "smc-yd")}
    smc, ss, yd = (np.array(err[c]) for c in ("smc", "smc-ss", "smc-yd"))
    assert (yd.mean(axis=0) < smc.mean(axis=0)).all(), (yd, smc)
    assert (yd < 1.1 * smc).all(), (yd, smc)
    assert (ss.mean(axis=0) > smc.mean(axis=0)).all(), (ss, smc)


def test_smc_yd_run_is_its_own_controller(tmp_path: Path) -> None:
    path, log = _drive("circular", tmp_path, 0, "smc-yd")
    meta = yaml.safe_load((path / "run.yaml").read_text())
    assert meta["controller"] == "smc-yd" and meta["estimator"]["kind"] == "oracle"
    assert path.name.startswith("circular-smc-yd-oracle-grass-s0-t1")
    assert meta["config"]["controller"]["yaw_drift"]["rho_tau_s"] == 10.0
    assert log.s_v_hat.iloc[5:].notna().all() and log.comp_skipped.iloc[5:].eq(0).mean() > 0.9
