"""Tables 9-10 metrics against hand-computed values."""

from __future__ import annotations

import math

import pytest

from ssmr_cli.estimation.metrics import (
    f1_pct,
    mae,
    sign_accuracy_pct,
    skid_metrics,
    slip_metrics,
    smape_pct,
)


def test_mae_and_smape_by_hand() -> None:
    y, y_hat = [0.1, 0.2, 0.0, 0.4], [0.2, 0.2, 0.0, 0.2]
    assert mae(y, y_hat) == pytest.approx((0.1 + 0 + 0 + 0.2) / 4)
    # 2|d|/(|y|+|y_hat|): 0.2/0.3, 0, (0/0 -> 0), 0.4/0.6
    assert smape_pct(y, y_hat) == pytest.approx(100 * (2 / 3 + 0 + 0 + 2 / 3) / 4)
    assert math.isnan(mae([], []))


def test_f1_at_the_threshold_by_hand() -> None:
    y = [0.1, 0.25, 0.3, 0.5, 0.05]
    y_hat = [0.3, 0.1, 0.35, 0.6, 0.0]
    # positives (>= 0.2): y -> {1,2,3}; y_hat -> {0,2,3}: tp 2, fp 1, fn 1 -> F1 = 4/6
    assert f1_pct(y, y_hat, 0.2) == pytest.approx(100 * 4 / 6)
    assert math.isnan(f1_pct([0.0], [0.1], 0.2))


def test_direction_accuracy_by_hand() -> None:
    # directions (>= 0): actual +, -, +, -; estimated +, +, + (0.0), -  -> 3 of 4
    assert sign_accuracy_pct([0.01, -0.02, 0.03, -0.01], [0.02, 0.01, 0.0, -0.5]) == 75.0


def test_units_of_the_tables() -> None:
    s = slip_metrics([0.1, 0.3], [0.2, 0.3])
    assert s["mae"] == pytest.approx(5.0)  # % of slip
    k = skid_metrics([0.01, -0.02], [0.02, -0.02])
    assert k["mae"] == pytest.approx(5.0)  # mm/s
    assert k["accuracy_pct"] == 100.0
