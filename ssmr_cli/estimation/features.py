"""Estimator inputs (Section V) and training labels (Eqs. 10-15), shared by training and online use.

One feature row per robot cycle (one log row, one :class:`~ssmr_cli.robot.base.Observation`):

- slip (10 features): the command in force during the cycle (linear, angular), roll, pitch,
  the three body angular rates and the three body specific forces;
- undesired skid (11 features): the same plus the change of yaw since the previous cycle.

Those are the paper's inputs (``inputs: paper``, the default). Beyond the paper,
``inputs: paper+wheels`` gives both models the no-slip body velocity measured by the wheel
encoders in the cycle, ``v_wheel_mps`` and ``w_wheel_radps`` (Eqs. 11 and 15 from the measured
wheel speeds and the robot's geometry), after the slip inputs and before the change of yaw:
the labels (Eqs. 10-15) compare the body velocity with exactly these, and every skid-steer
reports its wheel speeds. In every input set the slip model's inputs are the first columns of
the skid model's (the skid model adds the change of yaw, last), so one feature row feeds both.

"The command in force during the cycle" is the command sent in the *previous* cycle: that is
what the drive loop hands the estimator (``SlipSkidEstimator.update``), so in a log, whose row k
holds the command computed in cycle k, row k's command feature is row k-1's command. The
change of yaw needs the previous cycle as well, so the first cycle of a log (or of a stretch
after a gap) has no feature row (NaN). :func:`feature_rows` is the single place both paths
compute features.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, get_args

import numpy as np
import numpy.typing as npt

from ssmr_cli.errors import DataError
from ssmr_cli.model.architectures import InputSet
from ssmr_cli.model.geometry import RobotProfile
from ssmr_cli.model.kinematics import no_slip_velocity, slip_labels, wrap_angles

if TYPE_CHECKING:  # only in annotations: a drive computes its feature rows without pandas
    import pandas as pd

FloatArray = npt.NDArray[np.float64]

#: Inputs of the slip model (CNN-LSTM-AE), in the order of the model's input channels.
SLIP_FEATURES: tuple[str, ...] = (
    "v_cmd_mps", "w_cmd_radps", "roll_rad", "pitch_rad",
    "gyro_x_radps", "gyro_y_radps", "gyro_z_radps",
    "acc_x_mps2", "acc_y_mps2", "acc_z_mps2",
)
#: Inputs of the undesired-skid model (CNN-LSTM): the slip inputs plus the change of yaw.
SKID_FEATURES: tuple[str, ...] = (*SLIP_FEATURES, "dyaw_rad")

#: The estimators' input sets (InputSet, defined with the architectures, which configs read).
INPUT_SETS: tuple[InputSet, ...] = get_args(InputSet)
#: The inputs ``paper+wheels`` adds: v_Ix (Eq. 11) and omega_I (Eq. 15) of the cycle's
#: measured wheel speeds.
WHEEL_FEATURES: tuple[str, ...] = ("v_wheel_mps", "w_wheel_radps")
_EXTRA: dict[str, tuple[str, ...]] = {"paper": (), "paper+wheels": WHEEL_FEATURES}


def slip_features(inputs: InputSet = "paper") -> tuple[str, ...]:
    """The slip model's inputs, in the order of its input channels."""
    try:
        return (*SLIP_FEATURES, *_EXTRA[inputs])
    except KeyError:
        raise DataError(f"unknown estimator input set {inputs!r}; known: "
                        f"{', '.join(INPUT_SETS)}") from None


def skid_features(inputs: InputSet = "paper") -> tuple[str, ...]:
    """The skid model's inputs: the slip model's, then the change of yaw. The columns of
    :func:`feature_rows` and :func:`log_features` for ``inputs``."""
    return (*slip_features(inputs), "dyaw_rad")


def input_set_of(slip_names: tuple[str, ...], skid_names: tuple[str, ...]) -> InputSet | None:
    """The input set whose feature names these are (a checkpoint's), None if none is."""
    for inputs in INPUT_SETS:
        if (tuple(slip_names) == slip_features(inputs)
                and tuple(skid_names) == skid_features(inputs)):
            return inputs
    return None


def needs_wheels(inputs: InputSet) -> bool:
    """Whether the input set reads the measured wheel speeds."""
    return bool(_EXTRA[inputs])


#: Log columns the features are computed from (all required, no empty field).
FEATURE_SOURCE_COLUMNS: tuple[str, ...] = (
    "t_s", "v_cmd_mps", "w_cmd_radps", "roll_rad", "pitch_rad", "yaw_rad",
    "gyro_x_radps", "gyro_y_radps", "gyro_z_radps",
    "acc_x_mps2", "acc_y_mps2", "acc_z_mps2",
)
#: Log columns the labels need besides the features: wheel speeds (always) ...
WHEEL_COLUMNS: tuple[str, ...] = ("wheel_l_radps", "wheel_r_radps")
#: ... and either the actual slip and skid (simulator, importers) ...
LABEL_COLUMNS: tuple[str, ...] = ("s_v", "sigma_v_mps")
#: ... or a true body velocity to compute them from (Eqs. 10-15).
VELOCITY_COLUMNS: tuple[str, ...] = ("vx_true_mps", "vy_true_mps")

#: Every log column training reads (the rest of a log is not needed).
TRAINING_COLUMNS: tuple[str, ...] = (
    *FEATURE_SOURCE_COLUMNS, *WHEEL_COLUMNS, *LABEL_COLUMNS, *VELOCITY_COLUMNS,
)


def feature_rows(
    v_cmd_mps: npt.ArrayLike,
    w_cmd_radps: npt.ArrayLike,
    roll_rad: npt.ArrayLike,
    pitch_rad: npt.ArrayLike,
    gyro_radps: npt.ArrayLike,
    acc_mps2: npt.ArrayLike,
    yaw_rad: npt.ArrayLike,
    yaw_before_rad: npt.ArrayLike,
    inputs: InputSet = "paper",
    wheel_l_radps: npt.ArrayLike | None = None,
    wheel_r_radps: npt.ArrayLike | None = None,
    profile: RobotProfile | None = None,
) -> FloatArray:
    """Feature rows in :func:`skid_features` order of ``inputs`` (the slip model uses the
    first ``len(slip_features(inputs))`` columns; with the paper's inputs, SKID_FEATURES).

    Every argument holds one value per cycle (``gyro_radps`` and ``acc_mps2``: shape (n, 3));
    ``v_cmd_mps``/``w_cmd_radps`` are the command in force during the cycle and
    ``yaw_before_rad`` the yaw of the cycle before. The change of yaw is wrapped to (-pi, pi].
    ``paper+wheels`` needs the cycle's measured wheel speeds and the robot ``profile`` (its
    wheel radius and track turn them into the no-slip velocity).
    """
    v = np.atleast_1d(np.asarray(v_cmd_mps, dtype=float))
    names = skid_features(inputs)
    out = np.empty((v.shape[0], len(names)))
    out[:, 0] = v
    out[:, 1] = np.asarray(w_cmd_radps, dtype=float)
    out[:, 2] = np.asarray(roll_rad, dtype=float)
    out[:, 3] = np.asarray(pitch_rad, dtype=float)
    out[:, 4:7] = np.asarray(gyro_radps, dtype=float).reshape(-1, 3)
    out[:, 7:10] = np.asarray(acc_mps2, dtype=float).reshape(-1, 3)
    if needs_wheels(inputs):
        if wheel_l_radps is None or wheel_r_radps is None or profile is None:
            raise DataError(f"estimator inputs {inputs!r} need the measured wheel speeds "
                            "and the robot profile")
        v_ix, w_i = no_slip_velocity(np.asarray(wheel_l_radps, dtype=float),
                                     np.asarray(wheel_r_radps, dtype=float),
                                     profile.wheel_radius_m, profile.track_m)
        out[:, 10] = v_ix
        out[:, 11] = w_i
    out[:, -1] = wrap_angles(np.asarray(yaw_rad, dtype=float) - np.asarray(yaw_before_rad))
    return out


def log_features(log: pd.DataFrame, inputs: InputSet = "paper",
                 profile: RobotProfile | None = None) -> FloatArray:
    """Feature rows of a log (one per row, :func:`skid_features` order); row 0 is NaN
    because it has neither a previous command nor a previous yaw. A row's wheel inputs are
    its own wheel speeds (measured in that cycle, as its IMU values)."""
    wheels = WHEEL_COLUMNS if needs_wheels(inputs) else ()
    missing = [c for c in (*FEATURE_SOURCE_COLUMNS, *wheels) if c not in log.columns]
    if missing:
        raise DataError(f"log lacks the estimator input columns: {', '.join(missing)}")
    n = len(log)
    out = np.full((n, len(skid_features(inputs))), np.nan)
    if n < 2:
        return out
    col = {c: log[c].to_numpy(dtype=float) for c in (*FEATURE_SOURCE_COLUMNS, *wheels)}
    out[1:] = feature_rows(
        col["v_cmd_mps"][:-1],
        col["w_cmd_radps"][:-1],
        col["roll_rad"][1:],
        col["pitch_rad"][1:],
        np.column_stack([col["gyro_x_radps"], col["gyro_y_radps"], col["gyro_z_radps"]])[1:],
        np.column_stack([col["acc_x_mps2"], col["acc_y_mps2"], col["acc_z_mps2"]])[1:],
        col["yaw_rad"][1:],
        col["yaw_rad"][:-1],
        inputs,
        col["wheel_l_radps"][1:] if wheels else None,
        col["wheel_r_radps"][1:] if wheels else None,
        profile,
    )
    return out


def _has_values(log: pd.DataFrame, columns: tuple[str, ...]) -> bool:
    return all(c in log.columns and bool(np.isfinite(log[c].to_numpy(float)).any())
               for c in columns)


def log_labels(log: pd.DataFrame, profile: RobotProfile) -> tuple[FloatArray, FloatArray, str]:
    """Per-row labels (s_v, sigma_v in m/s) and where they came from (``"log"``/``"computed"``).

    The log's own ``s_v``/``sigma_v_mps`` are used when they hold values (the simulator writes
    the actual slip; importers write the slip of a real robot). Otherwise they are computed by
    Eqs. 10-15 (:func:`~ssmr_cli.model.kinematics.slip_labels`) from the wheel speeds and the
    true body velocity ``vx_true_mps``/``vy_true_mps`` with the profile's geometry. NaN marks
    rows without a label (e.g. s_v below the minimum no-slip speed).
    """
    if _has_values(log, LABEL_COLUMNS):
        return (log["s_v"].to_numpy(dtype=float), log["sigma_v_mps"].to_numpy(dtype=float), "log")
    if _has_values(log, VELOCITY_COLUMNS) and all(c in log.columns for c in WHEEL_COLUMNS):
        s_v, sigma_v = slip_labels(
            log["wheel_l_radps"].to_numpy(dtype=float),
            log["wheel_r_radps"].to_numpy(dtype=float),
            log["vx_true_mps"].to_numpy(dtype=float),
            log["vy_true_mps"].to_numpy(dtype=float),
            profile.wheel_radius_m,
            profile.track_m,
            profile.x0_m,
        )
        return s_v, sigma_v, "computed"
    raise DataError(
        "log has no labels: it needs values in s_v and sigma_v_mps, or a true body velocity "
        "(vx_true_mps, vy_true_mps) with wheel_l_radps and wheel_r_radps to compute them "
        "(Eqs. 10-15)"
    )


def moving_mask(
    log: pd.DataFrame, profile: RobotProfile, min_wheel_speed_mps: float
) -> npt.NDArray[np.bool_]:
    """True where the faster wheel's rim speed r*|omega| reaches ``min_wheel_speed_mps``: at rest
    the slip ratio is undefined and the skid label is sensor noise, so such rows get no label."""
    missing = [c for c in WHEEL_COLUMNS if c not in log.columns]
    if missing:
        raise DataError(f"log lacks the wheel speed columns: {', '.join(missing)}")
    rim = profile.wheel_radius_m * np.maximum(
        np.abs(log["wheel_l_radps"].to_numpy(dtype=float)),
        np.abs(log["wheel_r_radps"].to_numpy(dtype=float)),
    )
    return rim >= min_wheel_speed_mps



def rest_row(first_row: FloatArray, inputs: InputSet = "paper") -> FloatArray:
    """The feature row of the robot standing still before a run starts: the first measured
    row (attitude, gyro bias, gravity) with zero command, zero change of yaw and (with the
    wheel inputs) wheels at rest; ``first_row`` has the columns of ``inputs``
    (:func:`skid_features`).

    A run starts at rest, so its history before t = 0 is known: padding the first window with
    copies of this row lets the estimators answer from the first cycles, in the start-up
    transient where slip is highest (Sec. VI-A), instead of after a full window. Training pads
    each run the same way (``pad_start``), so the models have seen such windows."""
    row = np.array(first_row, dtype=float, copy=True)
    names = skid_features(inputs)
    if row.shape[-1] != len(names):
        raise ValueError(f"a feature row of {row.shape[-1]} values for the {len(names)} "
                         f"inputs of {inputs!r}")
    for name in ("v_cmd_mps", "w_cmd_radps", *_EXTRA[inputs], "dyaw_rad"):
        row[..., names.index(name)] = 0.0
    return row
