"""Estimator metrics as in Tables 9-10: MAE, SMAPE, F1 (slip) and direction accuracy (skid).

The formulas live once, in :mod:`ssmr_cli.analysis.metrics` (the tallies ``ssmr evaluate``
uses); these are the array-level views training uses.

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

import numpy as np
import numpy.typing as npt

from ssmr_cli.analysis.metrics import confusion_tally, regression_tally
from ssmr_cli.model.kinematics import SLIP_F1_THRESHOLD

FloatArray = npt.NDArray[np.float64]



def _arrays(y: npt.ArrayLike, y_hat: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    return np.asarray(y, float), np.asarray(y_hat, float)


def mae(y: npt.ArrayLike, y_hat: npt.ArrayLike) -> float:
    return regression_tally(*_arrays(y, y_hat)).mae


def smape_pct(y: npt.ArrayLike, y_hat: npt.ArrayLike) -> float:
    return regression_tally(*_arrays(y, y_hat)).smape_pct


def f1_pct(y: npt.ArrayLike, y_hat: npt.ArrayLike, threshold: float = SLIP_F1_THRESHOLD) -> float:
    a, b = _arrays(y, y_hat)
    return confusion_tally(a >= threshold, b >= threshold).f1_pct


def sign_accuracy_pct(y: npt.ArrayLike, y_hat: npt.ArrayLike) -> float:
    a, b = _arrays(y, y_hat)
    return confusion_tally(a >= 0, b >= 0).accuracy_pct


def slip_metrics(y: npt.ArrayLike, y_hat: npt.ArrayLike,
                 threshold: float = SLIP_F1_THRESHOLD) -> dict[str, float]:
    """Table 9's columns: MAE (%), SMAPE (%), F1 (%)."""
    a, b = _arrays(y, y_hat)
    t = regression_tally(a, b) + confusion_tally(a >= threshold, b >= threshold)
    return {"mae": 100.0 * t.mae, "smape_pct": t.smape_pct, "f1_pct": t.f1_pct}


def skid_metrics(y: npt.ArrayLike, y_hat: npt.ArrayLike) -> dict[str, float]:
    """Table 10's columns: MAE (mm/s), SMAPE (%), direction accuracy (%)."""
    a, b = _arrays(y, y_hat)
    t = regression_tally(a, b) + confusion_tally(a >= 0, b >= 0)
    return {"mae": 1000.0 * t.mae, "smape_pct": t.smape_pct, "accuracy_pct": t.accuracy_pct}
