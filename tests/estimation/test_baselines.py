"""The non-deep baselines the estimators are compared with."""

from __future__ import annotations

import numpy as np
import pytest

from ssmr_cli.estimation.baselines import (
    constant_predictions,
    fit_baseline,
    fit_ridge,
    window_summary,
)


def test_window_summary_columns() -> None:
    x = np.arange(2 * 20 * 3, dtype=float).reshape(2, 20, 3)
    s = window_summary(x, rate_hz=10.0)
    assert s.shape == (2, 12)
    np.testing.assert_allclose(s[0, :3], x[0, -1])
    np.testing.assert_allclose(s[0, 3:6], x[0, -10:].mean(axis=0))  # the last second
    np.testing.assert_allclose(s[0, 6:9], x[0].mean(axis=0))
    np.testing.assert_allclose(s[0, 9:], x[0].std(axis=0))
    with pytest.raises(ValueError, match="windows must be"):
        window_summary(x[0], 10.0)


def test_ridge_recovers_a_linear_law_and_l1_ignores_outliers() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(500, 3))
    y = 0.05 + 0.02 * x[:, 0] - 0.01 * x[:, 2]
    np.testing.assert_allclose(fit_ridge(x, y, alpha=1e-6).predict(x), y, atol=1e-6)
    dirty = y.copy()
    dirty[::10] += 1.0  # 10 % of the labels far off, as real slip labels can be
    l2 = fit_baseline("ridge", x, dirty)
    l1 = fit_baseline("ridge-l1", x, dirty)
    clean = np.arange(500) % 10 != 0
    err_l1 = np.abs(l1.predict(x)[clean] - y[clean]).mean()
    err_l2 = np.abs(l2.predict(x)[clean] - y[clean]).mean()
    assert err_l1 < 0.005 < err_l2


def test_boosted_trees_learn_a_step_and_are_seeded() -> None:
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, size=(2000, 2))
    y = np.where(x[:, 0] > 0, 0.3, 0.05)
    a = fit_baseline("gbm-l1", x, y, seed=3).predict(x)
    b = fit_baseline("gbm-l1", x, y, seed=3).predict(x)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - y).mean() < 0.01
    with pytest.raises(ValueError, match="unknown baseline 'svm'"):
        fit_baseline("svm", x, y)  # type: ignore[arg-type]


def test_constants() -> None:
    c = constant_predictions(np.array([0.0, 0.1, 0.5]), np.array([0.2, 0.4]))
    np.testing.assert_allclose(c["train-mean"], 0.2)
    np.testing.assert_allclose(c["train-median"], 0.1)
    np.testing.assert_allclose(c["test-mean"], 0.3)
