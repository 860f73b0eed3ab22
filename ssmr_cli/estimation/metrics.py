"""Estimator metrics as in Tables 9-10: MAE, SMAPE, F1 (slip) and direction accuracy (skid).

- MAE = mean |y_hat - y|, reported in % of slip ratio (slip) and mm/s (skid) as the paper does.
- SMAPE = 100/N * sum 2|y_hat - y| / (|y| + |y_hat|), in % (0..200); a term with
  |y| + |y_hat| = 0 (both exactly zero) counts as 0.
- F1 (slip): the positive class is "high slip", s_v >= threshold (default 0.2, i.e. 20 %: the
  Pioneer's steady slip on grass in Sec. VI-A is about 20 %, so the threshold splits its runs
  into the moments that slip more and less than usual); F1 = 2PR/(P+R) in %, NaN when there
  is no positive in either the labels or the estimates.
- Accuracy (skid): the share of windows whose estimated direction is the actual one, the
  direction being sigma >= 0 or sigma < 0 (as in :mod:`ssmr_cli.analysis.metrics`), in %.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

#: Default slip threshold of the F1 classes (s_v >= threshold is "high slip").
SLIP_F1_THRESHOLD = 0.2


def mae(y: npt.ArrayLike, y_hat: npt.ArrayLike) -> float:
    a, b = np.asarray(y, float), np.asarray(y_hat, float)
    return float(np.mean(np.abs(b - a))) if a.size else math.nan


def smape_pct(y: npt.ArrayLike, y_hat: npt.ArrayLike) -> float:
    a, b = np.asarray(y, float), np.asarray(y_hat, float)
    if a.size == 0:
        return math.nan
    den = np.abs(a) + np.abs(b)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(den > 0, 2.0 * np.abs(b - a) / den, 0.0)
    return float(100.0 * terms.mean())


def f1_pct(y: npt.ArrayLike, y_hat: npt.ArrayLike, threshold: float = SLIP_F1_THRESHOLD) -> float:
    a, b = np.asarray(y, float) >= threshold, np.asarray(y_hat, float) >= threshold
    tp = int(np.sum(a & b))
    fp = int(np.sum(~a & b))
    fn = int(np.sum(a & ~b))
    if tp + fp + fn == 0:
        return math.nan
    return 100.0 * 2 * tp / (2 * tp + fp + fn)


def sign_accuracy_pct(y: npt.ArrayLike, y_hat: npt.ArrayLike) -> float:
    a, b = np.asarray(y, float), np.asarray(y_hat, float)
    return float(100.0 * np.mean((a >= 0) == (b >= 0))) if a.size else math.nan


def slip_metrics(y: npt.ArrayLike, y_hat: npt.ArrayLike,
                 threshold: float = SLIP_F1_THRESHOLD) -> dict[str, float]:
    """Table 9's columns: MAE (%), SMAPE (%), F1 (%)."""
    return {"mae": 100.0 * mae(y, y_hat), "smape_pct": smape_pct(y, y_hat),
            "f1_pct": f1_pct(y, y_hat, threshold)}


def skid_metrics(y: npt.ArrayLike, y_hat: npt.ArrayLike) -> dict[str, float]:
    """Table 10's columns: MAE (mm/s), SMAPE (%), direction accuracy (%)."""
    return {"mae": 1000.0 * mae(y, y_hat), "smape_pct": smape_pct(y, y_hat),
            "accuracy_pct": sign_accuracy_pct(y, y_hat)}
