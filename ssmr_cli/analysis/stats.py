"""Significance tests over a blocks x controllers matrix (lower values better).

The paper (Sec. VI-D, Table 8) uses the Friedman aligned-ranks (FAR) test and the Finner post
hoc procedure (García, Fernández, Luengo & Herrera 2010, Information Sciences 180). Neither is
in scikit-posthocs or statsmodels, so both are here, with the formulas shared by STAC, scmamp
and KEEL (see reference/statistics.md):

- aligned value x_ij - mean_j(x_ij); ranks 1..nk over all aligned values, ties averaged;
- T = (k-1)[sum_j R_j^2 - (k n^2/4)(kn+1)^2] / {kn(kn+1)(2kn+1)/6 - (1/k) sum_i R_i^2},
  p = chi2_{k-1} survival at T;
- z = |Rbar_i - Rbar_j| / sqrt(k(nk+1)/6), p = 2(1 - Phi(z));
- Finner: p_adj(i) = min(1, max_{j<=i} 1 - (1 - p_(j))^(m/j)) over sorted p.

The other Friedman-family post hoc tests (Nemenyi, Conover) come from scikit-posthocs.
What a block is (a trial, a manoeuvre average, a metric) is the caller's choice:
:func:`build_blocks` makes the matrix from per-run metrics and says which framing it used.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy import stats as sps

from ssmr_cli.analysis.metrics import ESTIMATOR_METRICS, TRACKING_METRICS
from ssmr_cli.analysis.tables import (
    averages,
    controller_title,
    ordered_controllers,
    ordered_manoeuvres,
    to_float,
)
from ssmr_cli.errors import DataError

#: Aligned values closer than this, relative to the largest |x|, are ties. Mathematically
#: equal aligned values often differ in the last bits of a double (x - mean), and splitting
#: such ties changes T (reference/statistics.md, trap 1).
TIE_TOLERANCE = 1e-10

#: The ``p_adjust`` methods of statsmodels' ``multipletests`` that :func:`conover` accepts, by
#: their full names (statsmodels also takes abbreviations; ``lfdr`` depends on the scipy
#: version). ``ssmr stats`` checks ``conover_p_adjust`` against this list when it reads the
#: config, so a typo is a config error instead of a statsmodels traceback after the tests ran.
CONOVER_P_ADJUST: tuple[str, ...] = (
    "bonferroni", "sidak", "holm-sidak", "holm", "simes-hochberg", "hommel",
    "fdr_bh", "fdr_by", "fdr_tsbh", "fdr_tsbky", "fdr_gbs",
)


class SelectionError(DataError):
    """A chosen metric, manoeuvre, controller or control is not in the data. ``argument`` is
    the :func:`significance` argument it came from, which is also the ``ssmr stats`` config
    field of that name: the CLI prefixes it, so the message says where the name was set."""

    def __init__(self, argument: str, message: str) -> None:
        super().__init__(message)
        self.argument = argument


@dataclass(frozen=True)
class FarResult:
    """Friedman aligned-ranks test: statistic T, its chi-squared p, mean aligned ranks (rank 1
    = lowest aligned value) and the post hoc standard error sqrt(k(nk+1)/6)."""

    algorithms: tuple[str, ...]
    blocks: tuple[str, ...]
    statistic: float
    df: int
    p_value: float
    mean_ranks: dict[str, float]
    posthoc_se: float

    @property
    def n_blocks(self) -> int:
        return len(self.blocks)

    @property
    def k(self) -> int:
        return len(self.algorithms)


@dataclass(frozen=True)
class Comparison:
    """One post hoc hypothesis: z, unadjusted and Finner-adjusted p."""

    first: str
    second: str
    z: float
    p_unadjusted: float
    p_finner: float

    @property
    def label(self) -> str:
        return f"{self.first} vs {self.second}"


def check_matrix(matrix: pd.DataFrame) -> npt.NDArray[np.float64]:
    """The values of a blocks (rows) x algorithms (columns) matrix, or a DataError saying why
    it cannot be tested: fewer than 2 blocks or algorithms, or a missing value."""
    n, k = matrix.shape
    if k < 2:
        raise DataError(
            f"need at least 2 controllers to compare, got {k}"
            + (f" ({', '.join(map(str, matrix.columns))})" if k else "")
        )
    if n < 2:
        raise DataError(f"need at least 2 blocks, got {n}: a single block cannot be ranked "
                        "against anything (choose a finer framing, e.g. blocks per trial)")
    try:
        x = matrix.to_numpy(dtype=float)
    except (TypeError, ValueError) as exc:
        raise DataError(f"the matrix has non-numeric values: {exc}") from None
    bad = ~np.isfinite(x)
    if bad.any():
        cells = [f"block {matrix.index[i]!s}, {matrix.columns[j]!s}"
                 for i, j in zip(*np.nonzero(bad), strict=True)]
        raise DataError(f"missing or non-finite values (NaN) in {len(cells)} cell(s): "
                        + "; ".join(cells[:5]) + ("; ..." if len(cells) > 5 else ""))
    return x


def average_ranks(values: npt.NDArray[np.float64], tol: float) -> npt.NDArray[np.float64]:
    """Ranks 1..N of ``values`` (any shape); values within ``tol`` of their neighbour in sorted
    order form one tie group and share its average rank."""
    flat = values.ravel()
    order = np.argsort(flat, kind="mergesort")
    group = np.concatenate(([0], np.cumsum(np.diff(flat[order]) > tol)))
    positions = np.arange(1, flat.size + 1, dtype=float)
    mean_rank = np.bincount(group, weights=positions) / np.bincount(group)
    ranks = np.empty(flat.size)
    ranks[order] = mean_rank[group]
    return ranks.reshape(values.shape)


def friedman_aligned_ranks(matrix: pd.DataFrame) -> FarResult:
    """The FAR test of ``matrix`` (rows = blocks, columns = controllers, lower = better)."""
    x = check_matrix(matrix)
    n, k = x.shape
    aligned = x - x.mean(axis=1, keepdims=True)
    scale = float(np.max(np.abs(x))) or 1.0
    ranks = average_ranks(aligned, TIE_TOLERANCE * scale)
    r_cols = ranks.sum(axis=0)
    r_rows = ranks.sum(axis=1)
    kn = k * n
    numerator = (k - 1) * (np.sum(r_cols**2) - (k * n**2 / 4.0) * (kn + 1) ** 2)
    denominator = kn * (kn + 1) * (2 * kn + 1) / 6.0 - np.sum(r_rows**2) / k
    statistic = float(numerator / denominator)
    algorithms = tuple(str(c) for c in matrix.columns)
    return FarResult(
        algorithms=algorithms,
        blocks=tuple(str(b) for b in matrix.index),
        statistic=statistic,
        df=k - 1,
        p_value=float(sps.chi2.sf(statistic, k - 1)),
        mean_ranks=dict(zip(algorithms, (r_cols / n).tolist(), strict=True)),
        posthoc_se=math.sqrt(k * (n * k + 1) / 6.0),
    )


def finner(p_values: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Finner-adjusted p-values, in the order given (m = number of p-values)."""
    p = np.asarray(p_values, dtype=float).ravel()
    if p.size == 0:
        return p
    if not np.all((p >= 0) & (p <= 1)):
        raise ValueError(f"p-values must lie in [0, 1], got {p.tolist()}")
    m = p.size
    order = np.argsort(p, kind="mergesort")
    exponent = m / np.arange(1, m + 1)
    with np.errstate(divide="ignore"):  # p = 1: log1p(-1) = -inf, adjusted value 1
        stepwise = -np.expm1(exponent * np.log1p(-p[order]))
    adjusted = np.minimum(1.0, np.maximum.accumulate(stepwise))
    out = np.empty(m)
    out[order] = adjusted
    return out


def _compare(result: FarResult, pairs: Sequence[tuple[str, str]]) -> list[Comparison]:
    z = [abs(result.mean_ranks[a] - result.mean_ranks[b]) / result.posthoc_se for a, b in pairs]
    p = [float(2.0 * sps.norm.sf(v)) for v in z]
    adjusted = finner(p)
    return [Comparison(a, b, float(zv), pv, float(pa))
            for (a, b), zv, pv, pa in zip(pairs, z, p, adjusted, strict=True)]


def best_algorithm(result: FarResult) -> str:
    """The algorithm with the lowest mean aligned rank (the first of equals)."""
    return min(result.algorithms, key=lambda a: result.mean_ranks[a])


def vs_control(result: FarResult, control: str | None = None) -> list[Comparison]:
    """Post hoc comparisons of ``control`` (default: :func:`best_algorithm`) with each other
    algorithm, in column order, Finner-adjusted over the k - 1 hypotheses."""
    control = control if control is not None else best_algorithm(result)
    if control not in result.algorithms:
        raise SelectionError("control", f"control {control!r} is not one of "
                             f"{', '.join(result.algorithms)}")
    return _compare(result, [(control, a) for a in result.algorithms if a != control])


def all_pairs(result: FarResult) -> list[Comparison]:
    """Post hoc comparisons of all k(k-1)/2 pairs in column order, Finner-adjusted."""
    algs = result.algorithms
    return _compare(result, [(algs[i], algs[j])
                             for i in range(len(algs)) for j in range(i + 1, len(algs))])


def _labelled(p: pd.DataFrame, matrix: pd.DataFrame) -> pd.DataFrame:
    names = [str(c) for c in matrix.columns]
    p = p.copy()
    p.index = pd.Index(names)
    p.columns = pd.Index(names)
    return p


def nemenyi(matrix: pd.DataFrame) -> pd.DataFrame:
    """Nemenyi post hoc p-values of the Friedman test (plain ranks; scikit-posthocs)."""
    import scikit_posthocs as sp  # imports pyplot: ~1.5 s, so only when asked for

    x = check_matrix(matrix)
    return _labelled(sp.posthoc_nemenyi_friedman(x), matrix)


def identical_block_rankings(matrix: pd.DataFrame) -> bool:
    """True if every block ranks the controllers the same way (plain within-block ranks).
    Conover's residual variance is then zero: its t is infinite and every p is 0."""
    x = check_matrix(matrix)
    ranks = sps.rankdata(x, axis=1)
    return bool(np.all(ranks == ranks[0]))


def conover(matrix: pd.DataFrame, p_adjust: str | None = None) -> pd.DataFrame:
    """Conover post hoc p-values of the Friedman test (scikit-posthocs); ``p_adjust`` is a
    method of :data:`CONOVER_P_ADJUST` (``holm``, ``bonferroni``...) or None. See
    :func:`identical_block_rankings` for the case where its p-values are all 0."""
    import scikit_posthocs as sp

    if p_adjust is not None and p_adjust not in CONOVER_P_ADJUST:
        # checked here too: statsmodels only says "method not recognized", without the name
        raise ValueError(f"unknown p_adjust method {p_adjust!r}: use one of "
                         f"{', '.join(CONOVER_P_ADJUST)}")
    x = check_matrix(matrix)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = sp.posthoc_conover_friedman(x, p_adjust=p_adjust)
    return _labelled(p, matrix)


# --- framing: what a block is -----------------------------------------------------------------

BlockUnit = Literal["trial", "manoeuvre", "all"]

_UNIT_WORDS = {"trial": "trials", "manoeuvre": "manoeuvre averages", "all": "overall averages"}


def build_blocks(
    per_run: pd.DataFrame,
    unit: BlockUnit,
    metrics: Sequence[str],
    controllers: Sequence[str] | None = None,
    manoeuvres: Sequence[str] | None = None,
) -> tuple[pd.DataFrame, str]:
    """The blocks x controllers matrix from per-run metrics, and a sentence saying what it is.

    A block is one ``unit`` for one metric: ``trial`` = the runs of one (manoeuvre, trial),
    paired across controllers by trial number; ``manoeuvre`` = each controller's average over
    the trials of a manoeuvre; ``all`` = its average over every run. Blocks = units x metrics.
    Missing pairs stay NaN, for :func:`check_matrix` to report by block. A metric,
    manoeuvre or controller not in ``per_run`` is a :class:`SelectionError`.
    """
    if not metrics:
        raise SelectionError("metrics", "no metrics chosen for the blocks")
    unknown = [m for m in metrics if m not in per_run]
    if unknown:
        known = [m for m in (*TRACKING_METRICS, *ESTIMATOR_METRICS) if m in per_run]
        raise SelectionError("metrics", f"unknown metrics: {', '.join(unknown)} "
                             f"(per-run metrics: {', '.join(known)})")
    data = per_run
    if manoeuvres is not None:
        absent = [m for m in manoeuvres if m not in set(per_run["manoeuvre"])]
        if absent:
            present_m = ordered_manoeuvres(per_run["manoeuvre"])
            raise SelectionError("manoeuvres", f"no runs of manoeuvre(s): {', '.join(absent)} "
                                 f"(present: {', '.join(present_m)})")
        data = data[data["manoeuvre"].isin(manoeuvres)]
    present = ordered_controllers(data["controller"])
    if controllers is None:
        controllers = present
    else:
        absent = [c for c in controllers if c not in present]
        if absent:
            raise SelectionError("controllers", f"no runs of controller(s): {', '.join(absent)} "
                                 f"(present: {', '.join(present)})")
        data = data[data["controller"].isin(controllers)]
    chosen = ordered_manoeuvres(data["manoeuvre"])
    rows: dict[str, dict[str, float]] = {}
    units: list[str] = []
    n_units = 0
    if unit == "trial":
        dup = data[data.duplicated(["manoeuvre", "controller", "trial"], keep=False)]
        if len(dup):
            first = dup.iloc[0]
            runs = dup[(dup["manoeuvre"] == first["manoeuvre"]) & (
                dup["controller"] == first["controller"]) & (dup["trial"] == first["trial"])]
            raise DataError(
                f"runs {', '.join(map(str, runs['run']))} are all {first['controller']} "
                f"trial {first['trial']} of {first['manoeuvre']}: a trial block needs one "
                "run per controller")
        for manoeuvre in chosen:
            of_m = data[data["manoeuvre"] == manoeuvre]
            trials = sorted(of_m["trial"].unique())
            units.append(f"{manoeuvre}: {', '.join(map(str, trials))}")
            n_units += len(trials)
            for trial in trials:
                of_t = of_m[of_m["trial"] == trial].set_index("controller")
                for metric in metrics:
                    rows[f"{manoeuvre}/trial {trial}/{metric}"] = {
                        c: to_float(of_t.at[c, metric]) if c in of_t.index else math.nan
                        for c in controllers}
    elif unit == "manoeuvre":
        avg = averages(data, metrics).set_index(["manoeuvre", "controller"])
        units = list(chosen)
        n_units = len(units)
        for manoeuvre in chosen:
            for metric in metrics:
                rows[f"{manoeuvre}/{metric}"] = {
                    c: to_float(avg.at[(manoeuvre, c), metric])
                    if (manoeuvre, c) in avg.index else math.nan for c in controllers}
    elif unit == "all":
        units = ["all runs"]
        n_units = 1
        for metric in metrics:
            rows[metric] = {c: float(data.loc[data["controller"] == c, metric].mean(skipna=False))
                            for c in controllers}
    else:
        raise DataError(f"unknown block unit {unit!r}: use trial, manoeuvre or all")
    matrix = pd.DataFrame.from_dict(rows, orient="index", columns=list(controllers))
    matrix.index.name = "block"
    framing = (
        f"blocks: {n_units} {_UNIT_WORDS[unit]} ({'; '.join(units)}) x {len(metrics)} "
        f"metric(s) ({', '.join(metrics)}) = {len(matrix)} blocks; columns: "
        f"{len(controllers)} controllers ({', '.join(controllers)}); lower values are better"
    )
    return matrix, framing


# --- result frames ------------------------------------------------------------------------------


def far_frame(result: FarResult, alpha: float) -> pd.DataFrame:
    """One row: the FAR statistic, df, p, decision, and each controller's mean aligned rank."""
    row: dict[str, object] = {
        "n_blocks": result.n_blocks, "k": result.k, "statistic": result.statistic,
        "df": result.df, "p_value": result.p_value, "alpha": alpha,
        "rejected": result.p_value < alpha, "posthoc_se": result.posthoc_se,
    }
    row.update({f"mean_rank_{a}": r for a, r in result.mean_ranks.items()})
    return pd.DataFrame([row])


def comparisons_frame(family: str, comparisons: Sequence[Comparison], alpha: float) -> pd.DataFrame:
    """Post hoc results, one row a hypothesis; ``family`` is ``vs_control`` or ``all_pairs``."""
    return pd.DataFrame(
        [{"family": family, "comparison": c.label, "first": c.first, "second": c.second,
          "z": c.z, "p_unadjusted": c.p_unadjusted, "p_finner": c.p_finner,
          "rejected": c.p_finner < alpha} for c in comparisons],
        columns=["family", "comparison", "first", "second", "z", "p_unadjusted", "p_finner",
                 "rejected"],
    )


def table8_frame(
    result: FarResult, comparisons: Sequence[Comparison], alpha: float
) -> pd.DataFrame:
    """Table 8's layout: ``Controller`` ("SMC vs SMC-SS"), ``FAR`` ("0.0333 (R)", R:
    rejected at ``alpha``) and ``Post hoc Finner test`` (Finner-adjusted p against the
    control), three significant digits."""
    far = f"{result.p_value:.3g}" + (" (R)" if result.p_value < alpha else "")
    return pd.DataFrame(
        [{"Controller": f"{controller_title(c.second)} vs {controller_title(c.first)}",
          "FAR": far, "Post hoc Finner test": f"{c.p_finner:.3g}"} for c in comparisons],
        columns=["Controller", "FAR", "Post hoc Finner test"],
    )


# --- the whole analysis ---------------------------------------------------------------------

POSTHOC_TESTS: tuple[str, ...] = ("nemenyi", "conover")


@dataclass
class Significance:
    """FAR + Finner on one framing, with optional scikit-posthocs tests and notes."""

    framing: str
    matrix: pd.DataFrame
    far: FarResult
    control: list[Comparison]
    pairs: list[Comparison]
    alpha: float
    posthoc: dict[str, pd.DataFrame]
    notes: list[str]

    def frames(self) -> dict[str, pd.DataFrame]:
        """``blocks`` (the matrix tested), ``far``, ``finner`` (both families), ``table8``
        and one p-value matrix per extra post hoc test."""
        frames = {
            "blocks": self.matrix.reset_index(),
            "far": far_frame(self.far, self.alpha),
            "finner": pd.concat([comparisons_frame("vs_control", self.control, self.alpha),
                                 comparisons_frame("all_pairs", self.pairs, self.alpha)],
                                ignore_index=True),
            "table8": table8_frame(self.far, self.control, self.alpha),
        }
        for name, p in self.posthoc.items():
            frames[name] = p.rename_axis("controller").reset_index()
        return frames

    def summary(self) -> str:
        """What was tested and what came out, in words (printed, and written next to the CSV)."""
        far = self.far
        decision = "rejected" if far.p_value < self.alpha else "not rejected"
        lines = [
            "Friedman aligned-ranks (FAR) test and Finner post hoc procedure "
            "(García, Fernández, Luengo & Herrera 2010)",
            f"framing: {self.framing}",
            "aligned values: x_ij - block mean; average ranks over all n*k = "
            f"{far.n_blocks * far.k} values; aligned values within {TIE_TOLERANCE:g} x max|x| "
            "are ties",
            f"FAR: T = {far.statistic:.6g}, df = {far.df}, p = {far.p_value:.6g} "
            f"({decision} at alpha = {self.alpha:g})",
            "mean aligned ranks: " + ", ".join(f"{a} {r:.6g}" for a, r in far.mean_ranks.items()),
            f"post hoc: z = |mean rank difference| / {far.posthoc_se:.6g} "
            "(sqrt(k(nk+1)/6)), p = 2(1 - Phi(z)), Finner-adjusted",
        ]
        for title, comps in (("against the control", self.control), ("all pairs", self.pairs)):
            lines.append(f"Finner, {title}:")
            lines += [f"  {c.label}: z = {c.z:.6g}, p = {c.p_unadjusted:.6g}, Finner p = "
                      f"{c.p_finner:.6g}" + (" (rejected)" if c.p_finner < self.alpha else "")
                      for c in comps]
        for name, p in self.posthoc.items():
            lines.append(f"{name} (scikit-posthocs, plain Friedman ranks), p-values:")
            lines += ["  " + line for line in p.to_string(float_format="{:.6g}".format)
                      .splitlines()]
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines) + "\n"


def significance(
    per_run: pd.DataFrame,
    unit: BlockUnit,
    metrics: Sequence[str],
    controllers: Sequence[str] | None = None,
    manoeuvres: Sequence[str] | None = None,
    control: str | None = None,
    alpha: float = 0.05,
    posthoc: Sequence[str] = (),
    conover_p_adjust: str | None = None,
) -> Significance:
    """Build the blocks (:func:`build_blocks`), run FAR and Finner (against ``control``,
    default the best controller, and all pairs) and the chosen :data:`POSTHOC_TESTS`."""
    matrix, framing = build_blocks(per_run, unit, metrics, controllers, manoeuvres)
    far = friedman_aligned_ranks(matrix)
    notes = []
    extra: dict[str, pd.DataFrame] = {}
    for name in posthoc:
        if name == "nemenyi":
            extra[name] = nemenyi(matrix)
        elif name == "conover":
            extra[name] = conover(matrix, conover_p_adjust)
            if identical_block_rankings(matrix):
                notes.append("every block ranks the controllers the same way, so Conover's "
                             "residual variance is zero and its p-values are 0: not informative")
        else:
            raise DataError(f"unknown post hoc test {name!r}: use {', '.join(POSTHOC_TESTS)}")
    if far.k == 2:
        notes.append("with 2 controllers Finner has one hypothesis: adjusted p = raw p")
    return Significance(framing, matrix, far, vs_control(far, control), all_pairs(far), alpha,
                        extra, notes)
