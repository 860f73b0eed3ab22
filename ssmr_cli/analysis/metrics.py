"""Metrics of one run: tracking errors (Eqs. 58-59), convergence time, estimator accuracy.

Inputs are log columns in SI units (``dis_m``, ``e_theta_rad``, ``s_v``, ``sigma_v_mps``...);
outputs carry the paper's units in their names (cm, deg, %, mm/s), as in Tables 3-10.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt
import pandas as pd

from ssmr_cli.model.kinematics import wrap_angles as wrap_angle  # (-pi, pi], the one convention

FloatArray = npt.NDArray[np.float64]

#: Per-run tracking metrics, in the order of the per-run CSV.
TRACKING_METRICS: tuple[str, ...] = (
    "mean_dis_cm", "rms_dis_cm", "mean_abs_e_theta_deg", "rms_e_theta_deg",
    "rms_e_x_cm", "rms_e_y_cm", "convergence_time_s",
)

#: Per-run estimator metrics (empty when the log has no estimates or no actual values).
ESTIMATOR_METRICS: tuple[str, ...] = (
    "slip_n", "slip_mae_pct", "slip_smape_pct", "slip_f1_pct",
    "skid_n", "skid_mae_mmps", "skid_smape_pct", "skid_acc_pct",
)

#: Log columns holding (actual, estimate) of the two estimated quantities.
SLIP_COLUMNS = ("s_v", "s_v_hat")
SKID_COLUMNS = ("sigma_v_mps", "sigma_v_hat_mps")


def rms(values: npt.ArrayLike) -> float:
    """Root mean square, Eq. 59: sqrt(sum(e^2) / N)."""
    v = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(v * v))) if v.size else math.nan


@dataclass(frozen=True)
class TimeWindow:
    """Rows with ``start_s <= t - t_first <= end_s`` (``end_s=None``: to the end of the log).

    Times are since the log's first row, so a window means the same for every run.
    """

    start_s: float = 0.0
    end_s: float | None = None

    def mask(self, t_s: FloatArray) -> npt.NDArray[np.bool_]:
        elapsed = t_s - t_s[0]
        keep = elapsed >= self.start_s - 1e-9
        if self.end_s is not None:
            keep &= elapsed <= self.end_s + 1e-9
        return keep

    def describe(self) -> str:
        end = "end" if self.end_s is None else f"{self.end_s:g} s"
        return f"{self.start_s:g} s to {end} after the first row"


@dataclass(frozen=True)
class Convergence:
    """Convergence time: the earliest time after the log's first row at which the distance
    error ``dis`` (Eq. 58) enters the band ``dis <= band_m`` and stays in it for ``hold_s``
    seconds (``hold_s=None``: until the end of the log). A hold that the log ends before
    completing does not count. A run that never converges has NaN; one that starts inside the
    band has 0.
    """

    band_m: float = 0.10
    hold_s: float | None = 5.0

    def describe(self) -> str:
        hold = "to the end of the log" if self.hold_s is None else f"for {self.hold_s:g} s"
        return f"dis <= {self.band_m * 100:g} cm {hold}"


def convergence_time(t_s: npt.ArrayLike, dis_m: npt.ArrayLike, spec: Convergence) -> float:
    """Convergence time in s (see :class:`Convergence`); ``t_s`` increasing."""
    t = np.asarray(t_s, dtype=float)
    inside = np.asarray(dis_m, dtype=float) <= spec.band_m
    if t.size == 0 or not inside.any():
        return math.nan
    # Stretches of consecutive in-band samples: starts[i] .. ends[i] (exclusive).
    edges = np.diff(np.concatenate(([0], inside.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    last = t.size
    for start, end in zip(starts, ends, strict=True):
        if spec.hold_s is None:
            ok = end == last
        elif end == last:  # in band to the end: the hold must fit in the log
            ok = t[-1] - t[start] >= spec.hold_s - 1e-9
        else:  # the first sample out of band must come after the hold
            ok = t[end] - t[start] > spec.hold_s + 1e-9
        if ok:
            return float(t[start] - t[0])
    return math.nan


def tracking_metrics(
    log: pd.DataFrame, window: TimeWindow | None = None, convergence: Convergence | None = None
) -> dict[str, float]:
    """The tracking metrics of one log (columns ``t_s``, ``e_x_m``, ``e_y_m``,
    ``e_theta_rad``, ``dis_m``).

    Mean and RMS (Eq. 59) of the distance error ``dis_m`` (Eq. 58, as logged) in cm; of
    ``|e_theta|`` and ``e_theta`` in degrees, after wrapping to (-pi, pi]; RMS of ``e_x`` and
    ``e_y`` in cm. These use the rows inside ``window``; the convergence time describes the
    transient, so it is measured on the whole log. Raises ValueError if the window is empty.
    """
    window = window or TimeWindow()
    convergence = convergence or Convergence()
    t = log["t_s"].to_numpy(dtype=float)
    dis = log["dis_m"].to_numpy(dtype=float)
    keep = window.mask(t)
    if not keep.any():
        raise ValueError(
            f"the window ({window.describe()}) holds no rows; the log spans "
            f"{t[-1] - t[0]:g} s"
        )
    d = dis[keep]
    e_theta = wrap_angle(log["e_theta_rad"].to_numpy(dtype=float)[keep])
    return {
        "mean_dis_cm": float(np.mean(d)) * 100.0,
        "rms_dis_cm": rms(d) * 100.0,
        "mean_abs_e_theta_deg": math.degrees(float(np.mean(np.abs(e_theta)))),
        "rms_e_theta_deg": math.degrees(rms(e_theta)),
        "rms_e_x_cm": rms(log["e_x_m"].to_numpy(dtype=float)[keep]) * 100.0,
        "rms_e_y_cm": rms(log["e_y_m"].to_numpy(dtype=float)[keep]) * 100.0,
        "convergence_time_s": convergence_time(t, dis, convergence),
    }


# --- estimator accuracy ---------------------------------------------------------------------


@dataclass(frozen=True)
class Tally:
    """Sums from which the estimator metrics follow; tallies of several runs add up, so pooled
    metrics (Tables 9-10: all rows of all runs together) need no second pass over the logs.

    Regression: ``n`` pairs, sum of |F - A| and of the SMAPE terms. Classification: confusion
    counts of the positive class (see :func:`slip_tally`, :func:`skid_tally`) over ``n_cls``
    pairs.
    """

    n: int = 0
    abs_err: float = 0.0
    smape: float = 0.0
    tp: int = 0
    fp: int = 0
    fn: int = 0
    tn: int = 0

    def __add__(self, other: Tally) -> Tally:
        return Tally(**{f.name: getattr(self, f.name) + getattr(other, f.name)
                        for f in fields(self)})

    @property
    def n_cls(self) -> int:
        return self.tp + self.fp + self.fn + self.tn

    @property
    def mae(self) -> float:
        """Mean absolute error, in the unit of the inputs."""
        return self.abs_err / self.n if self.n else math.nan

    @property
    def smape_pct(self) -> float:
        """SMAPE in %: 100/N * sum |F - A| / ((|A| + |F|) / 2), a term with A = F = 0 being 0.
        Range 0-200 %."""
        return 100.0 * self.smape / self.n if self.n else math.nan

    @property
    def f1_pct(self) -> float:
        """F1 of the positive class in %: 2TP / (2TP + FP + FN); NaN if neither the actual nor
        the estimated values ever fall in the positive class."""
        denom = 2 * self.tp + self.fp + self.fn
        return 100.0 * 2 * self.tp / denom if denom else math.nan

    @property
    def accuracy_pct(self) -> float:
        """Share of pairs in the same class, in %."""
        return 100.0 * (self.tp + self.tn) / self.n_cls if self.n_cls else math.nan


def _pairs(log: pd.DataFrame, columns: tuple[str, str]) -> tuple[FloatArray, FloatArray]:
    actual_col, estimate_col = columns
    if actual_col not in log or estimate_col not in log:
        empty = np.empty(0)
        return empty, empty
    a = pd.to_numeric(log[actual_col], errors="coerce").to_numpy(dtype=float)
    f = pd.to_numeric(log[estimate_col], errors="coerce").to_numpy(dtype=float)
    ok = np.isfinite(a) & np.isfinite(f)
    return a[ok], f[ok]


def regression_tally(actual: FloatArray, estimate: FloatArray) -> Tally:
    """MAE and SMAPE sums of paired values (rows where both are finite)."""
    err = np.abs(estimate - actual)
    denom = (np.abs(actual) + np.abs(estimate)) / 2.0
    terms = np.divide(err, denom, out=np.zeros_like(err), where=denom > 0)
    return Tally(n=int(err.size), abs_err=float(err.sum()), smape=float(terms.sum()))


def confusion_tally(actual: npt.NDArray[np.bool_], estimate: npt.NDArray[np.bool_]) -> Tally:
    """Confusion counts, True being the positive class."""
    return Tally(
        tp=int(np.sum(actual & estimate)), fp=int(np.sum(~actual & estimate)),
        fn=int(np.sum(actual & ~estimate)), tn=int(np.sum(~actual & ~estimate)),
    )


@dataclass(frozen=True)
class EstimatorSpec:
    """Class definitions for the classification metrics of Tables 9-10 (the paper does not
    state its own).

    Slip (F1): the positive class is "high slip", ``s_v >= slip_threshold`` (a ratio; 0.2 by
    default, as in :mod:`ssmr_cli.estimation`: the Pioneer's steady slip on grass is about 20 %
    (Sec. VI-A), so the classes are the moments that slip more and less than usual).

    Undesired skid (accuracy): the class is the skid direction, ``sigma_v >= 0`` or ``< 0``;
    rows whose actual ``|sigma_v|`` is below ``skid_deadband_mps`` have no meaningful direction
    and are left out of the accuracy (not out of MAE/SMAPE). Default 0: none left out.
    """

    slip_threshold: float = 0.2
    skid_deadband_mps: float = 0.0


def slip_tally(log: pd.DataFrame, spec: EstimatorSpec) -> Tally:
    """Tally of the slip estimator (``s_v`` vs ``s_v_hat``), as ratios."""
    a, f = _pairs(log, SLIP_COLUMNS)
    return regression_tally(a, f) + confusion_tally(
        a >= spec.slip_threshold, f >= spec.slip_threshold
    )


def skid_tally(log: pd.DataFrame, spec: EstimatorSpec) -> Tally:
    """Tally of the undesired-skid estimator (``sigma_v_mps`` vs ``sigma_v_hat_mps``), m/s."""
    a, f = _pairs(log, SKID_COLUMNS)
    directed = np.abs(a) >= spec.skid_deadband_mps
    return regression_tally(a, f) + confusion_tally(a[directed] >= 0.0, f[directed] >= 0.0)


def estimator_metrics(slip: Tally, skid: Tally) -> dict[str, float]:
    """Table 9-10 metrics from tallies: slip MAE in percentage points (s_v x 100), SMAPE and
    F1 in %; skid MAE in mm/s, SMAPE and direction accuracy in %. NaN where nothing was logged.
    """
    return {
        "slip_n": slip.n,
        "slip_mae_pct": slip.mae * 100.0,
        "slip_smape_pct": slip.smape_pct,
        "slip_f1_pct": slip.f1_pct,
        "skid_n": skid.n,
        "skid_mae_mmps": skid.mae * 1000.0,
        "skid_smape_pct": skid.smape_pct,
        "skid_acc_pct": skid.accuracy_pct,
    }


def pooled_estimator_metrics(tallies: Mapping[str, tuple[Tally, Tally]]) -> dict[str, float]:
    """Estimator metrics over all rows of several runs (``run -> (slip, skid)`` tallies)."""
    slip, skid = Tally(), Tally()
    for run_slip, run_skid in tallies.values():
        slip += run_slip
        skid += run_skid
    return estimator_metrics(slip, skid)
