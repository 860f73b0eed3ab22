"""The run-log schema: column names (SI units in the names) and run.yaml keys, in one place.

A run folder ``runs/<name>/`` holds ``log.csv`` (one row per control cycle) and ``run.yaml``
(what was run and how it ended). Everything downstream (training, evaluation, plots) reads these.
"""

from __future__ import annotations

LOG_FILE = "log.csv"
META_FILE = "run.yaml"

#: Columns every run log has, in this order.
BASE_COLUMNS: tuple[str, ...] = (
    "t_s",
    # pose used by the controller (from the run's pose source)
    "x_m", "y_m", "theta_rad",
    # desired trajectory (ideal virtual robot, Eq. 18)
    "x_d_m", "y_d_m", "theta_d_rad", "v_d_mps", "w_d_radps",
    # tracking errors, Eq. 23 (heading wrapped to (-pi, pi]) and Eq. 58
    "e_x_m", "e_y_m", "e_theta_rad", "dis_m",
    # SMC output (Eqs. 35-36, after the controller's own limits)
    "v_r_mps", "w_r_radps",
    # command sent to the robot (after compensation, Eqs. 53-54, and command limits)
    "v_cmd_mps", "w_cmd_radps",
    # estimates used for compensation (empty for SMC) and a flag for skipped compensation
    "s_v_hat", "sigma_v_hat_mps", "comp_skipped",
    # actual vehicle slip and undesired skid, Eqs. 10-15 (empty where no velocity reference)
    "s_v", "sigma_v_mps",
    # measured wheel angular velocities (encoders)
    "wheel_l_radps", "wheel_r_radps",
    # IMU: orientation, angular rate (body frame), specific force incl. gravity (body frame)
    "roll_rad", "pitch_rad", "yaw_rad",
    "gyro_x_radps", "gyro_y_radps", "gyro_z_radps",
    "acc_x_mps2", "acc_y_mps2", "acc_z_mps2",
)

#: Extra columns of simulated runs: the simulator's true state of the robot's reference point.
TRUTH_COLUMNS: tuple[str, ...] = (
    "x_true_m", "y_true_m", "theta_true_rad", "vx_true_mps", "vy_true_mps", "w_true_radps",
)

#: Columns evaluate needs to compute tracking metrics.
TRACKING_COLUMNS: tuple[str, ...] = ("t_s", "e_x_m", "e_y_m", "e_theta_rad", "dis_m")

#: run.yaml keys written by ``ssmr drive`` (see ssmr_cli.runs.writer).
META_KEYS: tuple[str, ...] = (
    "name", "manoeuvre", "controller", "trial", "seed", "terrain", "robot_url",
    "pose_source", "estimator", "package_version", "start_time", "end_time", "ended",
    "exit_code", "message", "rows", "config", "link_stats",
)

#: How a run can end (run.yaml ``ended``).
END_STATES: tuple[str, ...] = ("running", "completed", "interrupted", "link_lost", "error")


def log_columns(with_truth: bool) -> tuple[str, ...]:
    """The columns of a log: the base columns, plus the truth columns for simulated runs."""
    return BASE_COLUMNS + TRUTH_COLUMNS if with_truth else BASE_COLUMNS
