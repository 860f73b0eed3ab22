"""The DRIVE CSV importer: resampling sensors refreshing at their own rates, labels, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from ssmr_cli.errors import DataError
from ssmr_cli.estimation.importers import (
    import_drive_csv,
    quat_to_euler,
    refresh_points,
    resample_drive,
)
from ssmr_cli.model.geometry import WARTHOG
from ssmr_cli.runs.reader import load_run
from ssmr_cli.runs.schema import BASE_COLUMNS


def drive_frame(seconds: float = 20.0, slip: float = 0.1, yaw0: float = 0.7) -> pd.DataFrame:
    """A Warthog driving straight at constant wheel speed with slip ``slip``, heading yaw0:
    rows at 20 Hz, ICP pose refreshed every 2nd row, wheels every 8th row (left) and every 8th
    row shifted by 4 (right), values repeated in between as in the DRIVE files."""
    t = np.arange(0.0, seconds, 0.05)
    n = len(t)
    wheel = 3.0  # rad/s -> v_Ix = 0.9 m/s
    v = 0.3 * wheel * (1 - slip)
    icp_rows = (np.arange(n) // 2) * 2
    left_rows, right_rows = (np.arange(n) // 8) * 8, np.maximum((np.arange(n) - 4) // 8 * 8 + 4, 0)
    x = v * t[icp_rows] * math.cos(yaw0)
    y = v * t[icp_rows] * math.sin(yaw0)
    return pd.DataFrame({
        "t_s": t, "icp_index": np.arange(n) // 2, "calib_state": "calib", "calib_step": 1,
        "meas_left_vel": np.full(n, wheel)[left_rows],
        "meas_right_vel": np.full(n, wheel)[right_rows],
        "cmd_vel_x": 0.9, "cmd_vel_omega": 0.0,
        "icp_pos_x": x, "icp_pos_y": y, "icp_pos_z": 0.0,
        "icp_quat_x": 0.0, "icp_quat_y": 0.0, "icp_quat_z": math.sin(yaw0 / 2),
        "icp_quat_w": math.cos(yaw0 / 2),
        "imu_x": 0.0, "imu_y": 0.0, "imu_z": np.arange(n) % 2 * 0.02,
        "imu_acceleration_x": 0.0, "imu_acceleration_y": 0.0, "imu_acceleration_z": 9.8,
    })


def test_constant_drive_gives_the_slip_it_was_built_with() -> None:
    log = resample_drive(drive_frame(slip=0.1), WARTHOG, 10.0)
    assert list(log.columns) == list(BASE_COLUMNS)
    np.testing.assert_allclose(np.diff(log["t_s"]), 0.1, atol=1e-9)
    inner = log.iloc[5:-5]
    np.testing.assert_allclose(inner["s_v"], 0.1, atol=1e-6)
    # straight, no lateral velocity: sigma_v = -x0 * omega_I - v_y = 0
    np.testing.assert_allclose(inner["sigma_v_mps"], 0.0, atol=1e-6)
    np.testing.assert_allclose(inner["yaw_rad"], 0.7, atol=1e-9)
    # the IMU is averaged over each 0.1 s cycle (two 20 Hz rows: 0 and 0.02)
    np.testing.assert_allclose(inner["gyro_z_radps"], 0.01, atol=1e-12)
    assert inner["e_x_m"].isna().all()  # no controller: tracking columns stay empty


def test_refresh_points_of_a_repeating_signal() -> None:
    t = 0.05 * np.arange(12)
    v = np.array([0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 2, 2], dtype=float)
    # changes at rows 0, 8, 10; while constant a point every 0.2 s (rows 4)
    np.testing.assert_array_equal(refresh_points(t, v, 0.2), [0, 4, 8, 10])


def test_quaternion_to_euler() -> None:
    r, p, y = quat_to_euler(*(np.array([v]) for v in (0.0, 0.0, math.sin(0.4), math.cos(0.4))))
    np.testing.assert_allclose([r[0], p[0], y[0]], [0.0, 0.0, 0.8], atol=1e-12)


def test_import_writes_a_run_folder_the_reader_loads(tmp_path: Path) -> None:
    csv = tmp_path / "drive.csv"
    drive_frame().to_csv(csv, index=False)
    folder = import_drive_csv(csv, tmp_path / "run", WARTHOG)
    run = load_run(folder, required=("t_s", "v_cmd_mps", "wheel_l_radps", "acc_z_mps2"))
    assert run.meta["pose_source"] == "icp" and run.meta["rows"] == len(run.log)
    assert len(run.meta["config"]["source_sha256"]) == 64
    assert yaml.safe_load((folder / "run.yaml").read_text())["controller"] == "none"


def test_csv_without_needed_columns_is_a_data_error(tmp_path: Path) -> None:
    csv = tmp_path / "x.csv"
    drive_frame().drop(columns=["icp_quat_w", "imu_z"]).to_csv(csv, index=False)
    with pytest.raises(DataError, match=r"x\.csv: not a DRIVE CSV, missing columns: icp_quat_w, "
                                        "imu_z"):
        import_drive_csv(csv, tmp_path / "run", WARTHOG)
    with pytest.raises(DataError, match="no such CSV file"):
        import_drive_csv(tmp_path / "none.csv", tmp_path / "run", WARTHOG)
    with pytest.raises(DataError, match="too short to resample"):
        resample_drive(drive_frame(seconds=0.2), WARTHOG, 10.0)


def test_real_warthog_run_has_the_documented_slip(shared: Path, tmp_path: Path) -> None:
    # shared/data/drive-warthog-grass/README.md: "the median ratio v_x/v_Ix on these runs is
    # about 0.955"
    csv = shared / "data" / "drive-warthog-grass" / "grass_2024-08-08_15h56.csv"
    if not csv.is_file():
        pytest.skip(f"{csv} not found")
    log = pd.read_csv(import_drive_csv(csv, tmp_path / "w", WARTHOG) / "log.csv")
    v_ix = 0.3 * (log["wheel_l_radps"] + log["wheel_r_radps"]) / 2
    moving = log["s_v"].notna() & (v_ix.abs() > 0.3)
    assert np.median(1 - log.loc[moving, "s_v"]) == pytest.approx(0.955, abs=0.01)


def test_import_never_overwrites_a_run_or_another_import(tmp_path: Path) -> None:
    csv = tmp_path / "drive.csv"
    drive_frame().to_csv(csv, index=False)
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "run.yaml").write_text("name: victim\nmanoeuvre: straight\ncontroller: smc\n")
    (victim / "log.csv").write_text("t_s\n0\n")
    with pytest.raises(DataError, match=r"victim: holds something other than an import"):
        import_drive_csv(csv, victim, WARTHOG)
    assert (victim / "log.csv").read_text() == "t_s\n0\n"
    first = import_drive_csv(csv, tmp_path / "imp", WARTHOG)
    assert import_drive_csv(csv, first, WARTHOG) == first  # re-importing the same CSV is fine
    other = tmp_path / "other.csv"
    drive_frame(slip=0.2).to_csv(other, index=False)
    with pytest.raises(DataError, match=r"imp: holds the import of .*drive\.csv, not of"):
        import_drive_csv(other, first, WARTHOG)


def test_bad_cells_and_short_files_are_located_errors(tmp_path: Path) -> None:
    frame = drive_frame().astype(object)
    frame.loc[7, "imu_x"] = "bad"
    csv = tmp_path / "x.csv"
    frame.to_csv(csv, index=False)
    with pytest.raises(DataError, match=r"x\.csv: column imu_x: non-numeric value 'bad' on "
                                        r"line 9"):
        import_drive_csv(csv, tmp_path / "run", WARTHOG)
    with pytest.raises(DataError, match=r"too short to resample: the label velocity needs"):
        resample_drive(drive_frame(seconds=0.9), WARTHOG, 10.0)
