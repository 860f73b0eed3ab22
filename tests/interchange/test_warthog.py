"""The DRIVE CSV importer: resampling sensors refreshing at their own rates, labels, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from ssmr_cli.errors import DataError
from ssmr_cli.interchange.warthog import (
    import_drive_csv,
    pose_placeholder,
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


DATA = Path(__file__).resolve().parents[2] / "data" / "drive-warthog"


def _raw(name: str) -> pd.DataFrame:
    return pd.read_csv(DATA / f"{name}.csv.gz")


def test_real_warthog_run_has_the_documented_slip(tmp_path: Path) -> None:
    # data/drive-warthog/README.md (the DRIVE data's summary): median vehicle slip about 4-5 %
    # on grass (the v_x / v_Ix ratio of about 0.955 of its two-run predecessor)
    csv = DATA / "grass_2024_8_8_15h56s39.csv.gz"
    log = pd.read_csv(import_drive_csv(csv, tmp_path / "w", WARTHOG) / "log.csv")
    v_ix = 0.3 * (log["wheel_l_radps"] + log["wheel_r_radps"]) / 2
    moving = log["s_v"].notna() & (v_ix.abs() > 0.3)
    assert np.median(1 - log.loc[moving, "s_v"]) == pytest.approx(0.955, abs=0.01)


@pytest.mark.parametrize("name", sorted(p.name[:-len(".csv.gz")] for p in DATA.glob("*.csv.gz")))
def test_every_vendored_run_imports_at_10_hz(name: str) -> None:
    raw = _raw(name)
    log = resample_drive(raw, WARTHOG, 10.0, source=name)
    dt = np.diff(log["t_s"].to_numpy())
    assert np.median(dt) == pytest.approx(0.1, abs=1e-9)
    # every pose in the log is a real one (the placeholder before localisation is not)
    assert not ((log["x_m"] == 0) & (log["y_m"] == 0) & (log["yaw_rad"] == 0)).any()
    # labels are physical: the Warthog drives below 2 m/s, a slip label is a ratio
    v_ix = 0.3 * (log["wheel_l_radps"] + log["wheel_r_radps"]) / 2
    moving = log["s_v"].notna() & (v_ix.abs() > 0.3)
    assert moving.sum() > 100
    assert 0.0 < float(np.median(log.loc[moving, "s_v"])) < 0.1
    assert float(log["sigma_v_mps"].abs().max()) < 2.0


def test_pose_before_localisation_is_not_interpolated_from(tmp_path: Path) -> None:
    # grass 14h46s15 logs 30 rows of the placeholder pose (zero position, identity
    # quaternion) with icp_index 0, and its first real pose still has icp_index 0
    raw = _raw("grass_2024_7_29_14h46s15")
    placeholder = pose_placeholder(raw)
    first = int(np.argmax(~placeholder))
    assert first == 30 and placeholder[:30].all() and raw["icp_index"].iloc[first] == 0
    log = resample_drive(raw, WARTHOG, 10.0)
    # the log starts after the first real pose; its first position is that pose's
    assert log["t_s"].iloc[0] >= raw["t_s"].iloc[first] - raw["t_s"].iloc[0]
    np.testing.assert_allclose(log[["x_m", "y_m"]].iloc[0],
                               raw[["icp_pos_x", "icp_pos_y"]].iloc[first], atol=0.05)
    # without the placeholder rows the same log comes out (they carry no information)
    again = resample_drive(raw.iloc[first:], WARTHOG, 10.0)
    t_abs = log["t_s"].to_numpy() + raw["t_s"].iloc[0]
    t_again = again["t_s"].to_numpy() + raw["t_s"].iloc[first]
    np.testing.assert_allclose(np.interp(t_abs[5:20], t_again, again["x_m"]),
                               log["x_m"].iloc[5:20], atol=1e-4)  # grids 0.1 mm apart


def test_logging_gap_leaves_a_time_gap_no_window_crosses() -> None:
    # grass 16h19s23 has one 0.33 s step between rows
    raw = _raw("grass_2024_8_8_16h19s23")
    t = raw["t_s"].to_numpy()
    i = int(np.argmax(np.diff(t)))
    assert t[i + 1] - t[i] == pytest.approx(0.333, abs=0.01)
    log = resample_drive(raw, WARTHOG, 10.0)
    lt = log["t_s"].to_numpy() + t[0]
    assert not ((lt > t[i]) & (lt < t[i + 1])).any()
    steps = np.diff(lt)
    assert int((steps > 0.15).sum()) == 1 and 0.3 < steps.max() <= 0.5 + 1e-6
    # a shorter hiccup (0.08 s in grass 14h46s15) is interpolated over: no gap
    log2 = resample_drive(_raw("grass_2024_7_29_14h46s15"), WARTHOG, 10.0)
    assert np.diff(log2["t_s"]).max() < 0.1 + 1e-6


def test_gzip_csv_is_read_directly(tmp_path: Path) -> None:
    plain = tmp_path / "drive.csv"
    drive_frame().to_csv(plain, index=False)
    gz = tmp_path / "drive.csv.gz"
    drive_frame().to_csv(gz, index=False, compression="gzip")
    a = pd.read_csv(import_drive_csv(plain, tmp_path / "a", WARTHOG) / "log.csv")
    b = pd.read_csv(import_drive_csv(gz, tmp_path / "b", WARTHOG, terrain="asphalt") / "log.csv")
    pd.testing.assert_frame_equal(a, b)
    assert yaml.safe_load((tmp_path / "b" / "run.yaml").read_text())["terrain"] == "asphalt"
    broken = tmp_path / "broken.csv.gz"
    broken.write_bytes(gz.read_bytes()[:40])
    with pytest.raises(DataError, match=r"broken\.csv\.gz: cannot parse as CSV"):
        import_drive_csv(broken, tmp_path / "c", WARTHOG)


def test_file_without_any_pose_is_a_data_error() -> None:
    frame = drive_frame()
    for col in ("icp_pos_x", "icp_pos_y", "icp_pos_z", "icp_quat_x", "icp_quat_y", "icp_quat_z"):
        frame[col] = 0.0
    frame["icp_quat_w"] = 1.0
    with pytest.raises(DataError, match="no ICP pose in the file"):
        resample_drive(frame, WARTHOG, 10.0, source="x.csv")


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
