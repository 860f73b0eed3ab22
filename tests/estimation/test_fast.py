"""The compiled streaming engine (ssmr_cli.estimation.fast / kernels): equal to the torch
models to 1e-5 on the shipped (trained) checkpoint over a long stream with resets, its
activation approximations, and its bookkeeping."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ssmr_cli.estimation import kernels
from ssmr_cli.estimation.checkpoint import load_checkpoint
from ssmr_cli.estimation.fast import StreamingEngine
from ssmr_cli.estimation.online import SHIPPED_CHECKPOINTS, TorchEngine

from .conftest import make_checkpoint


def test_equals_torch_on_the_shipped_checkpoint_over_a_long_stream_with_resets() -> None:
    ck = load_checkpoint(SHIPPED_CHECKPOINTS / "pioneer-3at.pt")
    rng = np.random.default_rng(5)
    mean, std = np.asarray(ck.skid_scaler.x_mean), np.asarray(ck.skid_scaler.x_std)
    rows = mean + std * rng.normal(size=(600, len(mean)))
    rows[400:470] *= 6.0  # far outside the training data: saturated gates (tanh's clamp)
    resets = {180, 181, 333}  # twice in a row, and at an odd sample (mid-period)
    ref, fast = TorchEngine(ck), StreamingEngine(ck)
    n = 0
    for i, row in enumerate(rows):
        if i in resets:
            ref.reset()
            fast.reset()
        a, b = ref.push(row), fast.push(row)
        assert (a is None) == (b is None), i
        if a is not None and b is not None:
            n += 1
            np.testing.assert_allclose(b, a, atol=1e-5, rtol=0)
    assert n > 200


def test_standardised_outputs_equal_torch_with_unit_label_scale() -> None:
    """With y_std = 1 the 1e-5 is on the models' own (standardised) outputs."""
    ck = make_checkpoint(seed=3)
    ck = replace(ck, slip_scaler=replace(ck.slip_scaler, y_mean=0.0, y_std=1.0),
                 skid_scaler=replace(ck.skid_scaler, y_mean=0.0, y_std=1.0))
    rows = np.random.default_rng(3).normal(size=(200, 11)) * 3.0
    ref, fast = TorchEngine(ck), StreamingEngine(ck)
    got = [(ref.push(r), fast.push(r)) for r in rows]
    pairs = [(a, b) for a, b in got if a is not None and b is not None]
    assert len(pairs) == (200 - 50) // 2 + 1
    np.testing.assert_allclose([b for _, b in pairs], [a for a, _ in pairs], atol=1e-5, rtol=0)


def test_activations_are_within_1e6_of_tanh_and_sigmoid() -> None:
    x = np.concatenate([np.linspace(-30, 30, 200_001), [0.0, -0.0, 1e-30, 88.0, -88.0]])
    x = x.astype(np.float32)
    tanh, sigmoid = np.empty_like(x), np.empty_like(x)
    kernels.activations(x, tanh, sigmoid)
    x64 = x.astype(np.float64)
    assert np.abs(tanh - np.tanh(x64)).max() < 1e-6
    assert np.abs(sigmoid - 1.0 / (1.0 + np.exp(-x64))).max() < 1e-6
    assert tanh[-5] == 0.0 and np.all(np.abs(tanh) <= 1.0)
    assert np.all((sigmoid >= 0.0) & (sigmoid <= 1.0))


@pytest.mark.parametrize(("window", "period"), [(50, 2), (11, 4)])
def test_engines_are_independent_and_reset_restarts_identically(window: int,
                                                                 period: int) -> None:
    ck = make_checkpoint(window, period, seed=7)
    rows = np.random.default_rng(7).normal(size=(window * 3, 11))
    a, b = StreamingEngine(ck), StreamingEngine(ck)
    first = [a.push(r) for r in rows]
    b.push(rows[0] * 10.0)  # b's own state, not a's
    b.reset()
    again = [b.push(r) for r in rows]
    assert first == again  # bit-identical after a reset
    a.reset()
    assert [a.push(r) for r in rows] == first


def test_a_row_of_the_wrong_length_is_refused() -> None:
    fast = StreamingEngine(make_checkpoint())
    with pytest.raises(ValueError, match="a feature row of 11 values expected"):
        fast.push(np.zeros(10))
    # any real dtype is converted: float32 zeros give what float64 zeros give
    ref = StreamingEngine(make_checkpoint())
    rows32 = [fast.push(np.zeros(11, np.float32)) for _ in range(60)]
    rows64 = [ref.push(np.zeros(11)) for _ in range(60)]
    assert rows32 == rows64 and any(r is not None for r in rows64)


def test_deferred_work_changes_nothing_whenever_it_runs() -> None:
    """Each row's REST phase (catch_up) may run right after its push, as the drive loop does,
    or be left to the next push: the estimates are bit-identical, and equal torch's."""
    ck = make_checkpoint(seed=11)
    rows = np.random.default_rng(11).normal(size=(160, 11))
    ref, eager, lazy = TorchEngine(ck), StreamingEngine(ck), StreamingEngine(ck)
    n = 0
    for i, row in enumerate(rows):
        if i == 97:
            eager.reset()
            lazy.reset()
            ref.reset()
        a, b, c = ref.push(row), eager.push(row), lazy.push(row)
        eager.catch_up()
        eager.catch_up()  # a second call has nothing left to do
        assert b == c
        assert (a is None) == (b is None), i
        if a is not None and b is not None:
            n += 1
            np.testing.assert_allclose(b, a, atol=1e-5, rtol=0)
    assert n == 24 + 7  # rows 49, 51, .., 95, then 146, .., 158 after the reset


def test_the_push_that_emits_an_estimate_leaves_the_other_windows_to_catch_up() -> None:
    """An estimating push steps only the ending window: without the catch_up, the in-flight
    windows' states are still those of the row before."""
    ck = make_checkpoint(seed=2)
    rows = np.random.default_rng(2).normal(size=(60, 11))
    eng = StreamingEngine(ck)
    i = 0
    while eng.push(rows[i]) is None or i < 55:
        eng.catch_up()
        i += 1
    before = eng._ws.copy()
    eng.catch_up()
    changed = eng._ws != before
    assert changed.sum() > 1000  # the other windows' gates, cells and hidden states
    eng2 = StreamingEngine(ck)
    for r in rows[:i + 1]:
        eng2.push(r)
        eng2.catch_up()
    np.testing.assert_array_equal(eng._ws, eng2._ws)


@pytest.mark.parametrize(("window", "period"), [(50, 2), (20, 1), (13, 3), (9, 5)])
def test_pad_is_the_same_as_pushing_the_rest_row(window: int, period: int) -> None:
    """The start-up padding's shortcut (slot 0 stepped, its states copied to the windows that
    started later) gives the state of window - 1 pushes of the rest row."""
    from ssmr_cli.estimation.features import rest_row

    ck = make_checkpoint(window, period, seed=window + 1)
    rows = np.random.default_rng(window).normal(size=(window * 3, 11))
    rest = rest_row(rows[0])
    ref, padded, pushed = TorchEngine(ck), StreamingEngine(ck), StreamingEngine(ck)
    ref.pad(rest, window - 1)
    padded.pad(rest, window - 1)
    for _ in range(window - 1):
        pushed.push(rest)
    n = 0
    for row in rows:
        a, b, c = ref.push(row), padded.push(row), pushed.push(row)
        padded.catch_up()
        assert (a is None) == (b is None) == (c is None)
        if a is not None and b is not None and c is not None:
            n += 1
            np.testing.assert_allclose(b, c, atol=1e-6, rtol=0)
            np.testing.assert_allclose(b, a, atol=1e-5, rtol=0)
    assert n == (len(rows) - 1) // period + 1


def test_pad_only_starts_a_stream() -> None:
    ck = make_checkpoint(seed=4)
    eng = StreamingEngine(ck)
    with pytest.raises(ValueError, match="must be in"):
        eng.pad(np.zeros(11), 50)
    eng.push(np.zeros(11))
    with pytest.raises(ValueError, match="starts a stream"):
        eng.pad(np.zeros(11), 3)
    eng.reset()
    eng.pad(np.zeros(11), 49)
    assert eng.push(np.zeros(11)) is not None  # the 50th row ends the first window
