"""Windows of feature rows with their labels, built per run, and the scaler stored with a model.

A window is ``window`` consecutive feature rows of one run at the model's sample rate, with no
gap inside; its label is the slip (or skid) at its last row. Windows are built from each run
(or each piece of a run, see :func:`split_run_rows`) on its own, so a window never mixes two
runs and never crosses a train/validation cut.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ssmr_cli.errors import DataError, ModelError
from ssmr_cli.estimation.features import (
    FEATURE_SOURCE_COLUMNS,
    TRAINING_COLUMNS,
    WHEEL_COLUMNS,
    InputSet,
    log_features,
    log_labels,
    moving_mask,
    rest_row,
)
from ssmr_cli.model.geometry import RobotProfile
from ssmr_cli.model.kinematics import no_slip_velocity
from ssmr_cli.runs.schema import META_FILE

if TYPE_CHECKING:  # pandas (~0.4 CPU s) with the run reader, when runs are read: a drive
    # that uses the learned estimator (its scaler, GAP_FACTOR) imports neither
    import pandas as pd

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: A time step longer than this many sample periods is a gap (windows do not cross it).
GAP_FACTOR = 1.5
#: The log's median time step may differ from 1/rate_hz by this fraction.
RATE_TOLERANCE = 0.05


@dataclass
class RunRows:
    """The per-row features and labels of one run (or one piece of a run)."""

    name: str
    t_s: FloatArray
    features: FloatArray  # (n, F), skid_features(inputs) order; NaN rows have no features
    s_v: FloatArray  # NaN: no slip label for the row
    sigma_v_mps: FloatArray  # NaN: no skid label for the row
    label_source: str = "log"
    meta: dict[str, Any] = field(default_factory=dict)
    #: the estimator input set the feature columns are (features.skid_features)
    inputs: InputSet = "paper"

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


def rows_from_log(
    log: pd.DataFrame, name: str, profile: RobotProfile, rate_hz: float,
    min_wheel_speed_mps: float, max_abs_slip: float, slip_min_speed_mps: float = 0.0,
    inputs: InputSet = "paper",
) -> RunRows:
    """Features (of the input set ``inputs``) and labels of a log; checks its sample rate
    against ``rate_hz``.

    Rows where the robot is at rest (:func:`~ssmr_cli.estimation.features.moving_mask`) get no
    labels; slip labels where the no-slip speed |v_Ix| (Eq. 11) is below ``slip_min_speed_mps``
    (turning on the spot, where Eq. 10 divides by almost nothing) or with
    ``|s_v| > max_abs_slip`` are dropped; the number dropped is kept in ``meta``.
    """
    missing = [c for c in (*FEATURE_SOURCE_COLUMNS, *WHEEL_COLUMNS) if c not in log.columns]
    if missing:
        raise DataError(f"{name}: log lacks columns the estimators need: {', '.join(missing)}")
    t = log["t_s"].to_numpy(dtype=float)
    if len(t) >= 2:
        dt = float(np.median(np.diff(t)))
        if not abs(dt * rate_hz - 1.0) <= RATE_TOLERANCE:
            raise DataError(
                f"{name}: log is sampled every {dt:.4g} s ({1 / dt if dt > 0 else float('inf'):.4g}"
                f" Hz) but the model's rate_hz is {rate_hz:g}: resample the log or set rate_hz"
            )
    feats = log_features(log, inputs, profile)
    s_v, sigma_v, source = log_labels(log, profile)
    moving = moving_mask(log, profile, min_wheel_speed_mps)
    s_v = np.where(moving, s_v, np.nan)
    sigma_v = np.where(moving, sigma_v, np.nan)
    v_ix, _ = no_slip_velocity(log["wheel_l_radps"].to_numpy(dtype=float),
                               log["wheel_r_radps"].to_numpy(dtype=float),
                               profile.wheel_radius_m, profile.track_m)
    s_v = np.where(np.abs(v_ix) < slip_min_speed_mps, np.nan, s_v)
    too_big = np.abs(s_v) > max_abs_slip
    s_v = np.where(too_big, np.nan, s_v)
    return RunRows(name, t, feats, s_v, sigma_v, source,
                   {"rows": len(t), "slip_dropped_over_max": int(too_big.sum())}, inputs)


def load_run_rows(
    folder: Path, profile: RobotProfile, rate_hz: float, min_wheel_speed_mps: float,
    max_abs_slip: float, slip_min_speed_mps: float = 0.0, name: str | None = None,
    inputs: InputSet = "paper",
) -> RunRows:
    """Read a run folder's log (only the columns training needs) into :class:`RunRows`,
    named ``name`` (default: the folder's name; training passes
    :func:`~ssmr_cli.runs.reader.run_labels`, which checkpoints and metrics record, so they
    hold no path of this machine; errors name the whole folder).

    Time, commands and wheel speeds must have a value in every row; IMU fields may be empty
    (a cycle without an IMU sample, e.g. the first one of a simulated run): such rows have no
    features, as the online estimator has none for an Observation without IMU."""
    from ssmr_cli.runs.reader import load_run

    run = load_run(folder, required=("t_s", "v_cmd_mps", "w_cmd_radps", *WHEEL_COLUMNS),
                   columns=TRAINING_COLUMNS)
    if run.robot is not None and run.robot != profile.name:
        raise DataError(
            f"{folder}: {META_FILE}: the run was made with robot {run.robot!r}, but the "
            f"models are being trained for robot {profile.name!r} (the training config's "
            "robot): its wheel radius and track would give wrong labels"
        )
    rows = rows_from_log(run.log, str(folder), profile, rate_hz, min_wheel_speed_mps,
                         max_abs_slip, slip_min_speed_mps, inputs)
    return dataclasses.replace(rows, name=Path(folder).name if name is None else name)


def pad_start(rows: RunRows, window: int, rate_hz: float) -> RunRows:
    """Prepend ``window - 1`` rest rows (:func:`~ssmr_cli.estimation.features.rest_row`)
    before the run's first row with features, without labels, so windows can end from that
    row on, as the online estimator's first windows do."""
    valid = np.isfinite(rows.features).all(axis=1)
    if not valid.any() or window < 2:
        return rows
    first = int(np.argmax(valid))
    n_pad = window - 1
    pad = np.repeat(rest_row(rows.features[first], rows.inputs)[None, :], n_pad, axis=0)
    dt = 1.0 / rate_hz
    t_pad = rows.t_s[first] - dt * np.arange(n_pad, 0, -1)
    nan = np.full(n_pad, np.nan)
    return RunRows(
        rows.name, np.concatenate([t_pad, rows.t_s[first:]]),
        np.concatenate([pad, rows.features[first:]]),
        np.concatenate([nan, rows.s_v[first:]]), np.concatenate([nan, rows.sigma_v_mps[first:]]),
        rows.label_source, {**rows.meta, "padded_rows": n_pad}, rows.inputs,
    )


def run_rows_piece(rows: RunRows, sl: slice, suffix: str) -> RunRows:
    """The rows ``sl`` of a run, named ``name + suffix``. Windows are built on each piece
    separately, so none crosses a cut."""
    return RunRows(f"{rows.name}{suffix}", rows.t_s[sl], rows.features[sl], rows.s_v[sl],
                   rows.sigma_v_mps[sl], rows.label_source, dict(rows.meta), rows.inputs)


def split_run_rows(rows: RunRows, tail_fraction: float) -> tuple[RunRows, RunRows]:
    """Cut a run in time: the first ``1 - tail_fraction`` of its rows and the rest."""
    n = len(rows)
    cut = round(n * (1.0 - tail_fraction))
    return (run_rows_piece(rows, slice(0, cut), "[head]"),
            run_rows_piece(rows, slice(cut, n), "[tail]"))


def window_ends(t_s: FloatArray, valid: npt.NDArray[np.bool_], window: int, rate_hz: float,
                stride: int = 1) -> IntArray:
    """Row indices where a window of ``window`` rows ends: all its rows ``valid`` and no time
    step longer than GAP_FACTOR sample periods inside. With ``stride`` > 1 only every
    ``stride``-th end of each unbroken stretch is kept (as the online estimator emits them)."""
    n = t_s.shape[0]
    if n < window:
        return np.zeros(0, dtype=np.int64)
    ok = valid.copy()
    if n >= 2:
        gap = np.diff(t_s) > GAP_FACTOR / rate_hz
        # a gap before row i breaks the stretch: row i starts a new one
        breaks = np.concatenate([[True], gap])
    else:
        breaks = np.array([True])
    # length of the current stretch of valid, unbroken rows ending at each row: a stretch
    # starts at a break or after an invalid row (vectorised: a Python loop over a million
    # rows takes a second, for each model and split)
    starts = breaks.copy()
    starts[1:] |= ~ok[:-1]
    rows = np.arange(n, dtype=np.int64)
    last_start = np.maximum.accumulate(np.where(starts, rows, 0))
    run_len = np.where(ok, rows - last_start + 1, 0)
    ends = np.flatnonzero(run_len >= window)
    if stride > 1:
        ends = ends[(run_len[ends] - window) % stride == 0]
    return ends.astype(np.int64)


#: windows assembled at a time where a pass streams over all of them (~18 MB of float64 at
#: 50 x 11)
CHUNK_WINDOWS = 4096


@dataclass(frozen=True)
class WindowSet:
    """Windows of ``window`` consecutive feature rows with their labels, held by reference:
    the feature rows of every run piece, one piece after another (``rows``, (R, F) float32),
    and per window the index in ``rows`` of its last row (``last``). A window's rows are
    assembled only when asked for (:meth:`windows`, :meth:`chunks`), a batch at a time, so
    what a set holds grows with the rows (R x F) and the windows (N), never with
    N x ``window`` x F: 1e6 rows of 11 features are 44 MB here, their 50-row windows 2.2 GB
    if stored whole. Subsets (:meth:`subset`) share ``rows``.

    ``y``: the label of each window, ``end_row``: its last row within its piece,
    ``piece``: the index of its piece in ``names`` (the pieces' run names)."""

    rows: npt.NDArray[np.float32]
    last: IntArray
    y: npt.NDArray[np.float32]
    names: tuple[str, ...]
    piece: IntArray
    end_row: IntArray
    window: int

    def __len__(self) -> int:
        return int(self.y.shape[0])

    @property
    def n_features(self) -> int:
        return int(self.rows.shape[1])

    @property
    def run(self) -> list[str]:
        """The run (piece) name of each window."""
        return [self.names[i] for i in self.piece]

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays the set holds (shared ``rows`` counted in full)."""
        return int(sum(a.nbytes for a in (self.rows, self.last, self.y, self.piece,
                                          self.end_row)))

    def windows(self, idx: npt.NDArray[np.integer] | slice | None = None,
                ) -> npt.NDArray[np.float32]:
        """The windows ``idx`` (indices or a slice; None: all), (k, window, F) float32, in
        that order: the values a stored (N, window, F) array would give for ``x[idx]``."""
        last = self.last if idx is None else self.last[idx]
        offsets = np.arange(-self.window + 1, 1, dtype=np.int64)
        return self.rows[np.asarray(last, dtype=np.int64)[:, None] + offsets[None, :]]

    @property
    def x(self) -> npt.NDArray[np.float32]:
        """All windows at once, (N, window, F): for small sets (a test, one run's windows);
        training streams them (:meth:`chunks`) instead."""
        return self.windows()

    def chunks(self, size: int = CHUNK_WINDOWS) -> Iterator[npt.NDArray[np.float32]]:
        """The windows in order, ``size`` at a time."""
        for i in range(0, len(self), size):
            yield self.windows(slice(i, i + size))

    def subset(self, idx: npt.ArrayLike) -> WindowSet:
        """The windows ``idx``, in that order (sharing ``rows``)."""
        sel = np.asarray(idx, dtype=np.int64)
        return WindowSet(self.rows, self.last[sel], self.y[sel], self.names, self.piece[sel],
                         self.end_row[sel], self.window)

    def join(self, other: WindowSet) -> WindowSet:
        """This set's windows, then ``other``'s (same window and features): their rows one
        after the other, ``other``'s pieces renumbered after this set's (joint training:
        the real runs' windows and those of the extra runs)."""
        if other.window != self.window or other.n_features != self.n_features:
            raise ValueError(f"cannot join windows of {other.window} x {other.n_features} to "
                             f"windows of {self.window} x {self.n_features}")
        return WindowSet(np.concatenate([self.rows, other.rows]),
                         np.concatenate([self.last, other.last + len(self.rows)]),
                         np.concatenate([self.y, other.y]), self.names + other.names,
                         np.concatenate([self.piece, other.piece + len(self.names)]),
                         np.concatenate([self.end_row, other.end_row]), self.window)

    @classmethod
    def from_windows(cls, x: npt.ArrayLike, y: npt.ArrayLike, run: list[str] | None = None,
                     end_row: npt.ArrayLike | None = None) -> WindowSet:
        """A set of windows given whole, (N, window, F) (e.g. a benchmark's random ones):
        their rows side by side, each window its own piece of rows."""
        xs = np.asarray(x, dtype=np.float32)
        if xs.ndim != 3:
            raise ValueError(f"windows must be (N, window, features), got shape {xs.shape}")
        n, window, f = xs.shape
        run = run if run is not None else [""] * n
        names = tuple(dict.fromkeys(run))
        index = {name: i for i, name in enumerate(names)}
        return cls(np.ascontiguousarray(xs.reshape(n * window, f)),
                   np.arange(n, dtype=np.int64) * window + window - 1,
                   np.asarray(y, dtype=np.float32).reshape(n), names,
                   np.array([index[r] for r in run], dtype=np.int64).reshape(n),
                   (np.full(n, window - 1, np.int64) if end_row is None
                    else np.asarray(end_row, dtype=np.int64).reshape(n)), window)


def map_windows(ws: WindowSet, fn: Callable[[npt.NDArray[np.float32]], npt.NDArray[Any]],
                size: int = CHUNK_WINDOWS) -> npt.NDArray[Any]:
    """``fn`` of the windows, a chunk at a time, concatenated: for an ``fn`` whose rows are
    per window (a summary of each window, an estimate), what ``fn(ws.x)`` gives, without
    all of ``ws.x`` at once."""
    parts = [fn(xs) for xs in ws.chunks(size)]
    if parts:
        return np.concatenate(parts)
    return np.asarray(fn(np.zeros((0, ws.window, ws.n_features), np.float32)))


def build_windows(
    pieces: list[RunRows], target: str, n_features: int, window: int, rate_hz: float,
    stride: int = 1,
) -> WindowSet:
    """Windows of the first ``n_features`` feature columns labelled with ``target``
    (``"s_v"`` or ``"sigma_v_mps"``), each run piece on its own. Holds the pieces' rows
    (float32) and the windows' indices, not the windows (:class:`WindowSet`)."""
    rows: list[npt.NDArray[np.float32]] = []
    lasts: list[IntArray] = []
    ys: list[npt.NDArray[np.float32]] = []
    names: list[str] = []
    piece: list[IntArray] = []
    ends_all: list[IntArray] = []
    offset = 0
    for p in pieces:
        feats = p.features[:, :n_features]
        valid = np.asarray(np.isfinite(feats).all(axis=1), dtype=bool)
        ends = window_ends(p.t_s, valid, window, rate_hz, stride)
        labels = getattr(p, target)
        ends = ends[np.isfinite(labels[ends])]
        if ends.size == 0:
            continue
        # only the rows some window covers: from the first window's first row to the last
        # window's last (float32 per value, as a stored window's were)
        lo, hi = int(ends[0]) - window + 1, int(ends[-1]) + 1
        rows.append(feats[lo:hi].astype(np.float32))
        lasts.append(ends - lo + offset)
        offset += hi - lo
        ys.append(labels[ends].astype(np.float32))
        piece.append(np.full(ends.size, len(names), dtype=np.int64))
        names.append(p.name)
        ends_all.append(ends)
    if not rows:
        empty = np.zeros(0, np.int64)
        return WindowSet(np.zeros((0, n_features), np.float32), empty, np.zeros(0, np.float32),
                         (), empty, empty, window)
    return WindowSet(np.concatenate(rows), np.concatenate(lasts), np.concatenate(ys),
                     tuple(names), np.concatenate(piece), np.concatenate(ends_all), window)


class DegenerateInputWarning(UserWarning):
    """Training data with a column that never varies: the model can learn nothing from it
    (its scale is set to 1), which usually means a sensor that was not logged."""


def window_moments(windows: WindowSet) -> tuple[FloatArray, FloatArray]:
    """Mean and standard deviation per feature over every row of every window (a row in k
    windows counts k times), in float64: the floats of ``x.reshape(-1, F).mean(axis=0)``
    and ``.std(axis=0)`` of the windows stored whole, streamed a chunk at a time. numpy
    sums such a column reduction row after row (no pairwise summation across rows), so
    each chunk continues the running sum from the previous chunk's (as the chunk's first
    row), which keeps the order, and the result, of the one sum over all rows."""
    f = windows.n_features
    m = len(windows) * windows.window

    def running_sum(values: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]],
                    ) -> FloatArray:
        total: FloatArray | None = None
        for xs in windows.chunks():
            flat = values(xs.reshape(-1, f).astype(np.float64))
            total = (flat.sum(axis=0) if total is None
                     else np.concatenate([total[None, :], flat]).sum(axis=0))
        assert total is not None
        return total

    mean = running_sum(lambda flat: flat) / m

    def squared_deviation(flat: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        d = flat - mean
        return np.multiply(d, d, out=d)

    return mean, np.sqrt(running_sum(squared_deviation) / m)


def constant_columns(windows: WindowSet, names: tuple[str, ...]) -> list[str]:
    """The input features (by ``names``, in the windows' last axis) that do not vary over the
    windows, as :meth:`Scaler.fit` judges it (std below 1e-6), and ``label`` if the labels
    do not (std below 1e-9)."""
    if len(windows) == 0:
        return []
    _, std = window_moments(windows)
    out = [n for n, sd in zip(names, std, strict=True) if sd < 1e-6]
    if float(windows.y.astype(np.float64).std()) < 1e-9:
        out.append("label")
    return out


@dataclass(frozen=True)
class Scaler:
    """Standardisation of the model inputs (per feature) and of the label, stored with the
    model. A feature that does not vary in the training data gets std 1 (it is then only
    centred), so that it cannot blow up at run time."""

    x_mean: tuple[float, ...]
    x_std: tuple[float, ...]
    y_mean: float
    y_std: float

    @classmethod
    def fit(cls, windows: WindowSet) -> Scaler:
        if len(windows) == 0:
            raise DataError("no training windows to fit the scaler on")
        mean, std = window_moments(windows)
        std = np.where(std < 1e-6, 1.0, std)
        y = windows.y.astype(np.float64)
        y_std = float(y.std()) if float(y.std()) >= 1e-9 else 1.0
        return cls(tuple(map(float, mean)), tuple(map(float, std)), float(y.mean()), y_std)

    def transform_x(self, x: npt.NDArray[Any]) -> npt.NDArray[np.float32]:
        mean = np.asarray(self.x_mean, dtype=np.float32)
        std = np.asarray(self.x_std, dtype=np.float32)
        if x.shape[-1] != mean.shape[0]:
            raise ModelError(f"scaler expects {mean.shape[0]} features, got {x.shape[-1]}")
        return ((x - mean) / std).astype(np.float32)

    def transform_y(self, y: npt.NDArray[Any]) -> npt.NDArray[np.float32]:
        return ((y - self.y_mean) / self.y_std).astype(np.float32)

    def inverse_y(self, y: npt.NDArray[Any]) -> FloatArray:
        return np.asarray(y, dtype=np.float64) * self.y_std + self.y_mean

    def as_dict(self) -> dict[str, Any]:
        return {"x_mean": [float(v) for v in self.x_mean],
                "x_std": [float(v) for v in self.x_std],
                "y_mean": float(self.y_mean), "y_std": float(self.y_std)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scaler:
        try:
            return cls(tuple(float(v) for v in d["x_mean"]), tuple(float(v) for v in d["x_std"]),
                       float(d["y_mean"]), float(d["y_std"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"checkpoint scaler is malformed: {exc}") from None
