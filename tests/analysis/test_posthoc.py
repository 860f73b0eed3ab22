"""Nemenyi and Conover post hoc p-values checked by value, against the textbook formulas
computed here with scipy alone (not scikit-posthocs, which ssmr wraps):

* Nemenyi (Demšar 2006, J. Mach. Learn. Res. 7, Sec. 3.2.2): q = |R̄_i − R̄_j| /
  sqrt(k(k+1)/(6N)) with mean ranks R̄, p from the studentized range at q·√2, k, ∞;
* Conover (Practical Nonparametric Statistics, 3rd ed., 1999, Sec. 5.8): t = |R_i − R_j| /
  sqrt(2 (N A1 − Σ R_j²) / ((N−1)(k−1))) with rank sums R and A1 = Σ r², p two-sided from
  Student's t with (N−1)(k−1) degrees of freedom.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import scipy.stats as sps

from ssmr_cli.analysis import stats

#: 6 blocks (rows) x 4 controllers, no ties within a block
MATRIX = pd.DataFrame(
    [[3.1, 2.2, 1.9, 4.0], [2.8, 2.9, 1.5, 3.9], [3.6, 2.1, 2.4, 3.3],
     [2.9, 2.5, 2.0, 4.2], [3.3, 3.4, 1.8, 3.0], [3.0, 2.6, 2.3, 3.8]],
    columns=["smc", "smc-ss", "oracle", "paper"],
)


def _ranks() -> np.ndarray:
    return sps.rankdata(MATRIX.to_numpy(), axis=1)


def _nemenyi() -> np.ndarray:
    n, k = MATRIX.shape
    mean = _ranks().mean(axis=0)
    q = np.abs(mean[:, None] - mean[None, :]) / np.sqrt(k * (k + 1) / (6.0 * n))
    p = sps.studentized_range.sf(q * np.sqrt(2.0), k, np.inf)
    np.fill_diagonal(p, 1.0)
    return p


def _conover() -> np.ndarray:
    n, k = MATRIX.shape
    r = _ranks()
    sums = r.sum(axis=0)
    df = (n - 1) * (k - 1)
    se = np.sqrt(2.0 * (n * (r**2).sum() - (sums**2).sum()) / df)
    p = 2.0 * sps.t.sf(np.abs(sums[:, None] - sums[None, :]) / se, df)
    np.fill_diagonal(p, 1.0)
    return p


def test_the_reference_matrix_is_informative() -> None:
    """Not all p-values alike: some pairs differ clearly, some not at all."""
    p = _conover()
    assert p[2, 3] < 0.001 and p[0, 2] < 0.01 and p[0, 3] > 0.3


def test_nemenyi_by_value() -> None:
    got = stats.nemenyi(MATRIX)
    assert list(got.columns) == list(got.index) == list(MATRIX.columns)
    np.testing.assert_allclose(got.to_numpy(), _nemenyi(), rtol=1e-9, atol=1e-12)


def test_conover_by_value() -> None:
    got = stats.conover(MATRIX)
    np.testing.assert_allclose(got.to_numpy(), _conover(), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("method", ["bonferroni", "holm"])
def test_conover_adjusted_by_value(method: str) -> None:
    """Bonferroni: each p times the number of pairs (capped at 1); Holm: step-down."""
    raw = _conover()[np.triu_indices(4, 1)]
    m = len(raw)
    if method == "bonferroni":
        adj = np.minimum(raw * m, 1.0)
    else:
        order = np.argsort(raw)
        stepped = np.maximum.accumulate(raw[order] * (m - np.arange(m)))
        adj = np.empty(m)
        adj[order] = np.minimum(stepped, 1.0)
    got = stats.conover(MATRIX, method).to_numpy()[np.triu_indices(4, 1)]
    np.testing.assert_allclose(got, adj, rtol=1e-9, atol=1e-12)
