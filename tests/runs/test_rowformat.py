"""The compiled row formatter (ssmr_cli.runs.rowformat) writes CPython's repr of every float,
byte for byte: random bit patterns, every binade, subnormals, integers, powers of ten and
their neighbours, the special values."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from ssmr_cli.runs import rowformat


def _formatted(values: np.ndarray, kinds: np.ndarray | None = None) -> list[str]:
    block = np.ascontiguousarray(values.reshape(-1, 1) if values.ndim == 1 else values)
    if kinds is None:
        kinds = np.full(block.shape[1], rowformat.FLOAT, np.uint8)
    out = np.empty(block.size * rowformat.CELL_BYTES + block.shape[0], np.uint8)
    n = rowformat.format_rows(block, block.shape[0], kinds, out)
    return out[:n].tobytes().decode("ascii").split("\n")[:-1]


@functools.cache
def _cases() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(15)
    tens = np.array([10.0**k for k in range(-307, 309)])
    return {
        "random bit patterns": rng.integers(0, 2**64, 60_000, dtype=np.uint64).view(np.float64),
        "log-uniform": rng.standard_normal(50_000) * 10.0 ** rng.integers(-25, 25, 50_000),
        "short decimals": np.round(rng.uniform(-100, 100, 50_000), rng.integers(0, 12)),
        "integers": np.arange(-2000.0, 2000.0),
        "large integers": rng.integers(0, 2**53, 20_000) * 2.0 ** rng.integers(-60, 80, 20_000),
        "powers of two": np.array([2.0**k for k in range(-1074, 1024)]),
        "powers of ten": tens,
        "around powers of ten": np.concatenate([np.nextafter(tens, np.inf),
                                                np.nextafter(tens, -np.inf)]),
        "special": np.array([0.0, -0.0, math.inf, -math.inf, 5e-324, -5e-324,
                             2.2250738585072014e-308, 2.225073858507201e-308,
                             1.7976931348623157e308, 0.1, 0.2, 0.3, 1 / 3, 1e15, 1e16,
                             9007199254740993.0, 9999999999999998.0, 1e-4, 1e-5, 123456789.0]),
    }


@pytest.mark.parametrize("case", list(_cases()))
def test_every_float_is_its_repr(case: str) -> None:
    values = _cases()[case]
    values = values[~np.isnan(values)]
    got = _formatted(values)
    want = [repr(v) for v in values.tolist()]
    bad = [(v.hex(), g, w) for v, g, w in zip(values.tolist(), got, want, strict=True) if g != w]
    assert not bad, bad[:5]


def test_nan_is_an_empty_cell_and_bool_columns_are_one_or_zero() -> None:
    block = np.array([[math.nan, 1.0, 0.5], [2.5, 0.0, math.nan], [-0.0, math.nan, 1e-7]])
    kinds = np.array([rowformat.FLOAT, rowformat.BOOL, rowformat.FLOAT], np.uint8)
    assert _formatted(block, kinds) == [",1,0.5", "2.5,0,", "-0.0,,1e-07"]


def test_warm_up_is_once_per_process() -> None:
    from ssmr_cli import jit

    jit.warm_up([rowformat.JITTED])
    said: list[str] = []
    assert jit.warm_up([rowformat.JITTED], said.append) == 0.0 and said == []
    assert jit.in_disk_cache(rowformat.format_rows)
