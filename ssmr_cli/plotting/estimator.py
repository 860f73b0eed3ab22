"""Estimator figures of the paper (Figs. 16-17): actual vs predicted, error, error histogram."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ssmr_cli.analysis.metrics import SKID_COLUMNS, SLIP_COLUMNS
from ssmr_cli.errors import DataError
from ssmr_cli.plotting.style import (
    DESIRED_STYLE,
    axes_or_new,
    legend_above,
    paper_style,
    run_color,
)


@dataclass(frozen=True)
class Quantity:
    """An estimated quantity: its log columns, display scale and axis label."""

    actual: str
    estimate: str
    scale: float
    label: str
    unit: str
    #: the short axis label (the full name would not fit beside one panel)
    symbol: str


QUANTITIES: dict[str, Quantity] = {
    "slip": Quantity(*SLIP_COLUMNS, 100.0, "Slip ratio $s_v$", "%", "$s_v$"),
    "skid": Quantity(*SKID_COLUMNS, 1000.0, "Undesired skid $σ_v$", "mm/s", "$σ_v$"),
}


@dataclass(frozen=True)
class EstimatorSeries:
    """Actual and predicted values of several runs end to end (display units), rows where
    both are logged; ``boundaries`` are the sample indices where a new run starts."""

    quantity: str
    actual: npt.NDArray[np.float64]
    predicted: npt.NDArray[np.float64]
    boundaries: tuple[int, ...] = ()

    @property
    def error(self) -> npt.NDArray[np.float64]:
        """Estimation error, predicted - actual."""
        return self.predicted - self.actual


def estimator_series(logs: Sequence[pd.DataFrame], quantity: str,
                     names: Sequence[str] | None = None) -> EstimatorSeries:
    """Concatenate the (actual, estimate) pairs of ``logs`` for ``quantity`` (slip or skid)."""
    if quantity not in QUANTITIES:
        raise ValueError(f"quantity must be one of {', '.join(QUANTITIES)}, got {quantity!r}")
    q = QUANTITIES[quantity]
    names = list(names) if names is not None else [f"run {i + 1}" for i in range(len(logs))]
    actual, predicted, boundaries = [], [], []
    count = 0
    for name, log in zip(names, logs, strict=True):
        if q.actual not in log or q.estimate not in log:
            raise DataError(f"{name}: the log lacks {q.actual} or {q.estimate}")
        a = pd.to_numeric(log[q.actual], errors="coerce").to_numpy(dtype=float)
        f = pd.to_numeric(log[q.estimate], errors="coerce").to_numpy(dtype=float)
        ok = np.isfinite(a) & np.isfinite(f)
        if not ok.any():
            raise DataError(f"{name}: no row has both {q.actual} and {q.estimate}")
        if count:
            boundaries.append(count)
        actual.append(a[ok] * q.scale)
        predicted.append(f[ok] * q.scale)
        count += int(ok.sum())
    if not actual:
        raise ValueError("no runs given")
    return EstimatorSeries(quantity, np.concatenate(actual), np.concatenate(predicted),
                           tuple(boundaries))


def estimator_figure(series: EstimatorSeries, axes: Sequence[Axes] | None = None,
                     bins: int = 40) -> Figure:
    """Fig. 16 (slip) or 17 (skid): (top) actual and predicted against sample, (middle) the
    error against sample, (bottom) the distribution of the error. Dotted lines mark where a
    new run starts."""
    q = QUANTITIES[series.quantity]
    with paper_style():
        fig, (ax_val, ax_err, ax_hist) = axes_or_new(axes, 3, nrows=3, height_in=4.6)
        samples = np.arange(series.actual.size)
        ax_val.plot(samples, series.actual, label=f"Actual {q.label[0].lower()}{q.label[1:]}",
                    **DESIRED_STYLE)
        ax_val.plot(samples, series.predicted, color=run_color(1), label="Predicted",
                    linewidth=0.8)
        ax_err.plot(samples, series.error, color=run_color(0), linewidth=0.8, label="Error")
        for b in series.boundaries:
            for ax in (ax_val, ax_err):
                ax.axvline(b, color="grey", linestyle=":", linewidth=0.7)
        ax_hist.hist(series.error, bins=bins, color=run_color(1), alpha=0.8)
        ax_val.set(xlabel="Sample", ylabel=f"{q.symbol} ({q.unit})")
        ax_err.set(xlabel="Sample", ylabel=f"Error ({q.unit})")
        ax_hist.set(xlabel=f"Error, predicted − actual ({q.unit})", ylabel="Count")
        legend_above(ax_val)
    return fig
