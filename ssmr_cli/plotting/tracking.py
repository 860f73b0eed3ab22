"""Tracking figures of the paper (Figs. 4-15) from run logs.

Each function takes ``logs``, a mapping from a legend label (``"SMC"``, ``"SMC-SS"``) to a
log frame with the columns of :mod:`ssmr_cli.runs.schema`, and optionally the axes to draw
into; it returns the figure. Times are since each log's first row. The desired trajectory is
drawn from the first log.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ssmr_cli.analysis.metrics import wrap_angle
from ssmr_cli.errors import DataError
from ssmr_cli.plotting.style import (
    DESIRED_STYLE,
    axes_or_new,
    fit_aspect,
    legend_above,
    paper_style,
    run_style,
)

Logs = Mapping[str, pd.DataFrame]

#: Log columns each figure kind needs.
FIGURE_COLUMNS: dict[str, tuple[str, ...]] = {
    "trajectory": ("t_s", "x_m", "y_m", "x_d_m", "y_d_m", "dis_m"),
    "states": ("t_s", "x_m", "y_m", "theta_rad", "x_d_m", "y_d_m", "theta_d_rad"),
    "errors": ("t_s", "e_x_m", "e_y_m", "e_theta_rad"),
    "slip_skid": ("t_s", "s_v", "sigma_v_mps"),
}


def check_logs(logs: Logs, figure: str) -> None:
    """DataError naming the log (by its key) that cannot make the ``figure`` kind."""
    if not logs:
        raise ValueError(f"no runs to plot in the {figure} figure")
    for name, log in logs.items():
        missing = [c for c in FIGURE_COLUMNS[figure] if c not in log]
        if missing:
            raise DataError(f"{name}: the log lacks {', '.join(missing)} "
                            f"(needed for the {figure} figure)")
        if figure == "slip_skid" and log["s_v"].isna().all() and log["sigma_v_mps"].isna().all():
            raise DataError(f"{name}: the log has no actual slip or skid values "
                            "(s_v and sigma_v_mps are empty)")


def _time(log: pd.DataFrame) -> npt.NDArray[np.float64]:
    t = log["t_s"].to_numpy(dtype=float)
    return t - t[0]


def _col(log: pd.DataFrame, name: str, scale: float = 1.0) -> npt.NDArray[np.float64]:
    return log[name].to_numpy(dtype=float) * scale


def trajectory_figure(logs: Logs, axes: Sequence[Axes] | None = None) -> Figure:
    """Figs. 4, 8, 12: (top) the paths in the plane with the desired path, (bottom) the
    distance error dis (Eq. 58) in cm against time. The path panel is 1:1 when the path's
    extent is roughly square; a straight line gets axes that fit it (:func:`fit_aspect`)."""
    check_logs(logs, "trajectory")
    with paper_style():
        fig, (ax_xy, ax_dis) = axes_or_new(axes, 2, nrows=2, height_in=4.4)
        first = next(iter(logs.values()))
        ax_xy.plot(_col(first, "x_d_m"), _col(first, "y_d_m"), label="Desired", **DESIRED_STYLE)
        for i, (label, log) in enumerate(logs.items()):
            ax_xy.plot(_col(log, "x_m"), _col(log, "y_m"), label=label, **run_style(i))
            ax_dis.plot(_time(log), _col(log, "dis_m", 100.0), label=label, **run_style(i))
        fit_aspect(ax_xy, [_col(first, "x_d_m"), *(_col(log, "x_m") for log in logs.values())],
                   [_col(first, "y_d_m"), *(_col(log, "y_m") for log in logs.values())])
        ax_xy.set(xlabel="x (m)", ylabel="y (m)")
        ax_dis.set(xlabel="Time (s)", ylabel="Distance error dis (cm)")
        legend_above(ax_xy)  # one legend: the colours are the same in both panels
    return fig


@dataclass(frozen=True)
class Panel:
    """One axes of values against time: ``value(log)`` per run, ``desired(first log)`` dashed."""

    ylabel: str
    value: Callable[[pd.DataFrame], npt.NDArray[np.float64]]
    desired: Callable[[pd.DataFrame], npt.NDArray[np.float64]] | None = None


def _time_panels(
    logs: Logs, axes: Sequence[Axes] | None, panels: Sequence[Panel], ncols: int = 1,
    height_in: float = 4.6, legend_panel: int = 0,
) -> Figure:
    nrows = len(panels) // ncols
    fig, made = axes_or_new(axes, len(panels), nrows=nrows, ncols=ncols, height_in=height_in,
                            sharex=ncols == 1)
    first = next(iter(logs.values()))
    for ax, panel in zip(made, panels, strict=True):
        if panel.desired is not None:
            ax.plot(_time(first), panel.desired(first), label="Desired", **DESIRED_STYLE)
        for i, (label, log) in enumerate(logs.items()):
            ax.plot(_time(log), panel.value(log), label=label, **run_style(i))
        ax.set(ylabel=panel.ylabel)
    for ax in made[-ncols:]:
        ax.set(xlabel="Time (s)")
    legend_above(made[legend_panel])
    return fig


def _heading_deg(column: str) -> Callable[[pd.DataFrame], npt.NDArray[np.float64]]:
    return lambda log: np.degrees(np.unwrap(_col(log, column)))


def _scaled(column: str, scale: float = 1.0) -> Callable[[pd.DataFrame], npt.NDArray[np.float64]]:
    return lambda log: _col(log, column, scale)


def states_figure(logs: Logs, axes: Sequence[Axes] | None = None) -> Figure:
    """Figs. 5, 9, 13: x, y and heading theta against time, with the desired ones. Headings
    are unwrapped (continuous) so that a circle shows as a ramp, not a saw-tooth."""
    check_logs(logs, "states")
    with paper_style():
        return _time_panels(logs, axes, (
            Panel("x (m)", _scaled("x_m"), _scaled("x_d_m")),
            Panel("y (m)", _scaled("y_m"), _scaled("y_d_m")),
            Panel("θ (deg)", _heading_deg("theta_rad"), _heading_deg("theta_d_rad")),
        ))


def errors_figure(logs: Logs, axes: Sequence[Axes] | None = None) -> Figure:
    """Figs. 6, 10, 14: tracking errors e_x, e_y (cm) and e_theta (deg, wrapped to
    (-180, 180]) against time (Eq. 23)."""
    check_logs(logs, "errors")
    with paper_style():
        return _time_panels(logs, axes, (
            Panel("$e_x$ (cm)", _scaled("e_x_m", 100.0)),
            Panel("$e_y$ (cm)", _scaled("e_y_m", 100.0)),
            Panel("$e_θ$ (deg)", lambda log: np.degrees(wrap_angle(_col(log, "e_theta_rad")))),
        ))


def slip_skid_figure(logs: Logs, axes: Sequence[Axes] | None = None) -> Figure:
    """Figs. 7, 11, 15: the actual undesired skid sigma_v in mm/s (top) and slip ratio s_v
    in % (bottom) of each run against time (Eqs. 10-15); empty samples leave gaps. Stacked
    rather than side by side (the paper's layout), so that at one column's width each time
    axis keeps its ticks."""
    check_logs(logs, "slip_skid")
    with paper_style():
        return _time_panels(logs, axes, (
            Panel("Skid $σ_v$ (mm/s)", _scaled("sigma_v_mps", 1000.0)),
            Panel("Slip $s_v$ (%)", _scaled("s_v", 100.0)),
        ), height_in=3.2)


#: Figure kinds of :data:`TRACKING_FIGURES`, by the name a plot config uses.
TRACKING_FIGURES = {
    "trajectory": trajectory_figure,
    "states": states_figure,
    "errors": errors_figure,
    "slip_skid": slip_skid_figure,
}
