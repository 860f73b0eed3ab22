"""The paper's figure style, figure creation on the Agg canvas, and saving.

Figures are made as :class:`matplotlib.figure.Figure` on an Agg canvas, never through
``pyplot``: nothing is registered globally, nothing needs closing, no window can open.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, cast

import matplotlib as mpl
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

#: One column of a two-column paper (IEEE: 3.5 in).
COLUMN_WIDTH_IN = 3.5

#: Readable at column width: 8 pt text, 7 pt ticks and legends, thin lines, light grid.
PAPER_RC: dict[str, Any] = {
    "font.size": 8,
    "axes.labelsize": 8,
    "axes.titlesize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "lines.linewidth": 1.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "legend.frameon": False,
    "pdf.fonttype": 42,  # TrueType in PDFs: editable text, accepted by publishers
    "ps.fonttype": 42,
}

#: The desired trajectory (and actual values against estimates): dashed black, drawn on top.
DESIRED_STYLE: dict[str, Any] = {"color": "black", "linestyle": "--", "linewidth": 0.9,
                                 "zorder": 3}
#: Colours of the compared runs in order (SMC red, SMC-SS blue, as in the paper's figures).
RUN_COLORS: tuple[str, ...] = ("tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple")


@contextmanager
def paper_style() -> Iterator[None]:
    """Apply :data:`PAPER_RC` while artists are created (sizes are fixed at creation)."""
    with mpl.rc_context(cast(Any, PAPER_RC)):
        yield


def new_axes(
    nrows: int, ncols: int = 1, height_in: float = 2.0, width_in: float = COLUMN_WIDTH_IN,
    sharex: bool = False,
) -> list[Axes]:
    """A fresh figure on an Agg canvas with ``nrows x ncols`` axes (row-major list)."""
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    return [ax for row in grid for ax in row]


def axes_or_new(
    axes: Sequence[Axes] | None, count: int, **layout: Any
) -> tuple[Figure, list[Axes]]:
    """The given axes (checked to be ``count``) or new ones laid out by :func:`new_axes`."""
    if axes is None:
        made = new_axes(**layout)
    else:
        made = list(axes)
        if len(made) != count:
            raise ValueError(f"expected {count} axes, got {len(made)}")
    fig = made[0].get_figure(root=True)
    if not isinstance(fig, Figure):
        raise ValueError("the axes belong to no figure")
    return fig, made


def run_color(index: int) -> str:
    return RUN_COLORS[index % len(RUN_COLORS)]


def save_figure(fig: Figure, stem: Path, formats: Iterable[str] = ("png", "pdf"),
                dpi: int = 300) -> list[Path]:
    """Save ``fig`` as ``<stem>.<format>`` for each format; returns the paths written."""
    paths = []
    for fmt in formats:
        path = stem.with_name(f"{stem.name}.{fmt}")
        fig.savefig(path, dpi=dpi, format=fmt)
        paths.append(path)
    return paths
