"""Simple, non-deep predictors on the same windows as the networks: what the deep models add.

A window (``window`` rows x F features, raw units) is summarised per feature by four numbers
(:func:`window_summary`): its last value, its mean over the last second, its mean and its
standard deviation over the whole window. On those summaries:

- ``ridge``: least squares with an L2 penalty (closed form on standardised summaries);
- ``ridge-l1``: the same penalty on the absolute error (a median regression, by iteratively
  reweighted least squares): the MAE the tables report is minimised by a median, and real
  slip labels are heavy-tailed;
- ``gbm-l1``: gradient-boosted trees on the absolute error (scikit-learn's
  ``HistGradientBoostingRegressor``), seeded.

The constants the models are compared with (training mean, training median, the test data's
own mean) are in :func:`constant_predictions`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt
from sklearn.ensemble import HistGradientBoostingRegressor

FloatArray = npt.NDArray[np.float64]

BaselineKind = Literal["ridge", "ridge-l1", "gbm-l1"]
BASELINE_KINDS: tuple[BaselineKind, ...] = ("ridge", "ridge-l1", "gbm-l1")


def window_summary(x: npt.NDArray[np.floating], rate_hz: float) -> FloatArray:
    """(N, window, F) windows -> (N, 4F) summaries: last value, mean over the last second
    (at least one row), window mean, window standard deviation; units as the features'."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 3:
        raise ValueError(f"windows must be (N, window, features), got shape {x.shape}")
    recent = max(1, min(x.shape[1], round(rate_hz)))
    return np.concatenate([x[:, -1], x[:, -recent:].mean(axis=1), x.mean(axis=1),
                           x.std(axis=1)], axis=1)


class Predictor(Protocol):
    def predict(self, x: FloatArray) -> FloatArray: ...


@dataclass(frozen=True)
class LinearModel:
    """y = (x - mean) / std . w + b."""

    mean: FloatArray
    std: FloatArray
    w: FloatArray
    b: float

    def predict(self, x: FloatArray) -> FloatArray:
        return np.asarray(((x - self.mean) / self.std) @ self.w + self.b, dtype=np.float64)


def _standardise(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    std = np.where(std < 1e-9, 1.0, std)
    return (x - mean) / std, mean, std


def fit_ridge(x: FloatArray, y: FloatArray, alpha: float = 1.0,
              weights: FloatArray | None = None) -> LinearModel:
    """Weighted ridge regression (the intercept is not penalised)."""
    z, mean, std = _standardise(x)
    w = np.ones(len(y)) if weights is None else weights
    a = np.column_stack([z, np.ones(len(y))])
    aw = a * w[:, None]
    reg = alpha * np.eye(a.shape[1])
    reg[-1, -1] = 0.0
    coef = np.asarray(np.linalg.solve(a.T @ aw + reg, aw.T @ y), dtype=np.float64)
    return LinearModel(mean, std, coef[:-1], float(coef[-1]))


def fit_ridge_l1(x: FloatArray, y: FloatArray, alpha: float = 1.0,
                 iterations: int = 30, eps: float = 1e-4) -> LinearModel:
    """Ridge-penalised least absolute deviation by IRLS (weights 1 / max(|residual|, eps))."""
    model = fit_ridge(x, y, alpha)
    for _ in range(iterations):
        r = np.abs(y - model.predict(x))
        model = fit_ridge(x, y, alpha, 1.0 / np.maximum(r, eps))
    return model


@dataclass
class BoostedTrees:
    model: object

    def predict(self, x: FloatArray) -> FloatArray:
        return np.asarray(self.model.predict(x), dtype=np.float64)  # type: ignore[attr-defined]


def fit_baseline(kind: BaselineKind, x: FloatArray, y: FloatArray, seed: int = 0) -> Predictor:
    """Fit one of :data:`BASELINE_KINDS` on window summaries ``x`` and labels ``y``."""
    if len(y) == 0:
        raise ValueError("no training windows for the baseline")
    if kind == "ridge":
        return fit_ridge(x, y)
    if kind == "ridge-l1":
        return fit_ridge_l1(x, y)
    if kind == "gbm-l1":
        gbm = HistGradientBoostingRegressor(loss="absolute_error", max_iter=200,
                                            learning_rate=0.05, max_leaf_nodes=15,
                                            min_samples_leaf=40, random_state=seed)
        gbm.fit(x, y)
        return BoostedTrees(gbm)
    raise ValueError(f"unknown baseline {kind!r}; known: {', '.join(BASELINE_KINDS)}")


def constant_predictions(y_train: FloatArray, y_test: FloatArray) -> dict[str, FloatArray]:
    """The constant predictors on the test windows: training mean and median, test mean."""
    n = len(y_test)
    return {"train-mean": np.full(n, float(np.mean(y_train))),
            "train-median": np.full(n, float(np.median(y_train))),
            "test-mean": np.full(n, float(np.mean(y_test)) if n else np.nan)}
