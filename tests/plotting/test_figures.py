"""Every figure renders from small fixture runs with the expected axes, labels and lines;
files are written; nothing is left registered with pyplot."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from ssmr_cli.analysis.evaluation import EvaluationSettings, build_report, evaluate_folders
from ssmr_cli.analysis.metrics import wrap_angle
from ssmr_cli.analysis.output import write_csvs
from ssmr_cli.analysis.synthetic import synthetic_log, write_synthetic_run
from ssmr_cli.errors import DataError
from ssmr_cli.plotting.estimator import estimator_figure, estimator_series
from ssmr_cli.plotting.report import (
    default_figure_name,
    estimator_figures,
    evaluation_tables,
    run_figures,
    run_labels,
    save_figures,
)
from ssmr_cli.plotting.style import new_axes, save_figure
from ssmr_cli.plotting.tracking import (
    errors_figure,
    slip_skid_figure,
    states_figure,
    trajectory_figure,
)
from ssmr_cli.runs.reader import load_run


@pytest.fixture(autouse=True)
def no_pyplot_figures() -> Iterator[None]:
    plt.close("all")
    yield
    assert plt.get_fignums() == []  # figures are made off pyplot: nothing to leak
    plt.close("all")


@pytest.fixture(scope="module")
def logs() -> dict[str, pd.DataFrame]:
    return {"SMC": synthetic_log("circular", seed=1, duration_s=12.0, estimates=False),
            "SMC-SS": synthetic_log("circular", seed=2, duration_s=12.0, tau_s=4.0)}


def labels(ax) -> tuple[str, str]:
    return ax.get_xlabel(), ax.get_ylabel()


def legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    return [t.get_text() for t in legend.get_texts()] if legend else []


def test_trajectory_figure(logs: dict[str, pd.DataFrame]) -> None:
    fig = trajectory_figure(logs)
    ax_xy, ax_dis = fig.axes
    assert labels(ax_xy) == ("x (m)", "y (m)")
    assert labels(ax_dis) == ("Time (s)", "Distance error dis (cm)")
    assert [ln.get_label() for ln in ax_xy.get_lines()] == ["Desired", "SMC", "SMC-SS"]
    assert legend_texts(ax_xy) == ["Desired", "SMC", "SMC-SS"]
    assert len(ax_dis.get_lines()) == 2
    np.testing.assert_allclose(ax_dis.get_lines()[1].get_ydata(), 100 * logs["SMC-SS"]["dis_m"])
    np.testing.assert_allclose(ax_xy.get_lines()[0].get_xdata(), logs["SMC"]["x_d_m"])
    assert fig.get_figwidth() == pytest.approx(3.5)  # one paper column
    assert ax_xy.get_aspect() == 1.0  # a circle: 1 m = 1 m
    # SMC (first, underneath) wider than SMC-SS, so both show where they overlap
    assert ax_xy.get_lines()[1].get_linewidth() > ax_xy.get_lines()[2].get_linewidth()


@pytest.mark.parametrize("manoeuvre", ["straight", "bow"])
def test_a_long_thin_path_gets_axes_that_fit_it(manoeuvre: str) -> None:
    # equal axes over a 14 m straight line used to show a thin line in a 20 m-wide box
    log = synthetic_log(manoeuvre, seed=1, duration_s=40.0)
    fig = trajectory_figure({"SMC": log})
    ax_xy = fig.axes[0]
    assert ax_xy.get_aspect() == "auto"
    lo, hi = ax_xy.get_ylim() if manoeuvre == "straight" else ax_xy.get_xlim()
    span = np.ptp(log["y_m" if manoeuvre == "straight" else "x_m"])
    assert hi - lo < 1.5 * span


def test_states_figure(logs: dict[str, pd.DataFrame]) -> None:
    fig = states_figure(logs)
    assert [labels(ax)[1] for ax in fig.axes] == ["x (m)", "y (m)", "θ (deg)"]
    assert labels(fig.axes[2])[0] == "Time (s)"
    assert all(len(ax.get_lines()) == 3 for ax in fig.axes)


def test_states_figure_unwraps_headings() -> None:
    # 40 s of the circle is 8 rad; logged wrapped to (-pi, pi], it is drawn as one ramp
    log = synthetic_log("circular", seed=3, duration_s=40.0)
    wrapped = log.assign(theta_d_rad=wrap_angle(log["theta_d_rad"]),
                         theta_rad=wrap_angle(log["theta_rad"]))
    assert wrapped["theta_d_rad"].max() <= math.pi < log["theta_d_rad"].max()
    desired = states_figure({"SMC": wrapped}).axes[2].get_lines()[0].get_ydata()
    assert np.all(np.diff(desired) >= -1e-9)
    assert desired[-1] == pytest.approx(np.degrees(0.2 * 40.0), rel=1e-9)


def test_errors_figure(logs: dict[str, pd.DataFrame]) -> None:
    fig = errors_figure(logs)
    assert [labels(ax)[1] for ax in fig.axes] == ["$e_x$ (cm)", "$e_y$ (cm)", "$e_θ$ (deg)"]
    assert all([ln.get_label() for ln in ax.get_lines()] == ["SMC", "SMC-SS"] for ax in fig.axes)
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), 100 * logs["SMC"]["e_x_m"])


def test_slip_skid_figure(logs: dict[str, pd.DataFrame]) -> None:
    fig = slip_skid_figure(logs)
    ax_skid, ax_slip = fig.axes
    assert labels(ax_skid) == ("", "Skid $σ_v$ (mm/s)")  # shares the time axis below
    assert labels(ax_slip) == ("Time (s)", "Slip $s_v$ (%)")
    assert legend_texts(ax_skid) == ["SMC", "SMC-SS"]
    # stacked (one column wide, each time axis keeps its ticks), the legend above the data
    assert ax_skid.get_position().y0 > ax_slip.get_position().y1
    assert ax_skid.get_legend().get_bbox_to_anchor().y0 >= ax_skid.bbox.y1
    fig.canvas.draw()
    assert len([t for t in ax_slip.get_xticklabels() if t.get_text()]) >= 4
    np.testing.assert_allclose(ax_slip.get_lines()[0].get_ydata(), 100 * logs["SMC"]["s_v"])


def test_figures_draw_into_given_axes(logs: dict[str, pd.DataFrame]) -> None:
    axes = new_axes(3, 1)
    fig = errors_figure(logs, axes=axes)
    assert fig is axes[0].figure and fig.axes == axes
    with pytest.raises(ValueError, match=r"expected 2 axes, got 3"):
        trajectory_figure(logs, axes=axes)


@pytest.mark.parametrize(("figure", "drop", "match"), [
    (trajectory_figure, "x_d_m", r"SMC: the log lacks x_d_m \(needed for the trajectory figure\)"),
    (states_figure, "theta_rad", r"the log lacks theta_rad"),
    (errors_figure, "e_y_m", r"the log lacks e_y_m"),
])
def test_missing_columns_are_named(logs: dict[str, pd.DataFrame], figure, drop: str,
                                   match: str) -> None:
    with pytest.raises(DataError, match=match):
        figure({"SMC": logs["SMC"].drop(columns=[drop])})


def test_slip_skid_needs_actual_values(logs: dict[str, pd.DataFrame]) -> None:
    empty = logs["SMC"].assign(s_v=math.nan, sigma_v_mps=math.nan)
    with pytest.raises(DataError, match=r"SMC: the log has no actual slip or skid values"):
        slip_skid_figure({"SMC": empty})
    with pytest.raises(ValueError, match=r"no runs to plot"):
        slip_skid_figure({})


@pytest.mark.parametrize(("quantity", "ylabel", "scale"), [
    ("slip", "$s_v$ (%)", 100.0), ("skid", "$σ_v$ (mm/s)", 1000.0),
])
def test_estimator_figure(logs: dict[str, pd.DataFrame], quantity: str, ylabel: str,
                          scale: float) -> None:
    a, b = logs["SMC-SS"], logs["SMC-SS"].iloc[:40]
    series = estimator_series([a, b], quantity)
    assert series.boundaries == (len(a),)
    assert series.actual.size == len(a) + 40
    fig = estimator_figure(series, bins=20)
    ax_val, ax_err, ax_hist = fig.axes
    assert labels(ax_val) == ("Sample", ylabel)
    assert [ln.get_label() for ln in ax_val.get_lines()][:2] == [
        "Actual slip ratio $s_v$" if quantity == "slip" else "Actual undesired skid $σ_v$",
        "Predicted"]
    fig.canvas.draw()  # nothing clipped: the y-label inside the figure
    label = ax_val.yaxis.label.get_window_extent()
    assert label.y0 >= 0 and label.y1 <= fig.bbox.y1
    assert len(ax_val.get_lines()) == 3  # actual, predicted, one run boundary
    np.testing.assert_allclose(ax_err.get_lines()[0].get_ydata(), series.error)
    column = "s_v" if quantity == "slip" else "sigma_v_mps"
    np.testing.assert_allclose(series.actual[: len(a)], scale * a[column])
    assert len(ax_hist.patches) == 20
    assert ax_hist.get_ylabel() == "Count"


def test_estimator_series_errors(logs: dict[str, pd.DataFrame]) -> None:
    with pytest.raises(DataError, match=r"smc-run: no row has both s_v and s_v_hat"):
        estimator_series([logs["SMC"]], "slip", ["smc-run"])
    with pytest.raises(DataError, match=r"run 1: the log lacks sigma_v_mps or sigma_v_hat_mps"):
        estimator_series([logs["SMC"].drop(columns=["sigma_v_hat_mps"])], "skid")
    with pytest.raises(ValueError, match=r"quantity must be one of slip, skid"):
        estimator_series([logs["SMC"]], "speed")


def test_save_figure_writes_png_and_pdf(tmp_path: Path, logs: dict[str, pd.DataFrame]) -> None:
    paths = save_figure(errors_figure(logs), tmp_path / "fig06", ("png", "pdf"))
    assert [p.name for p in paths] == ["fig06.png", "fig06.pdf"]
    assert paths[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert paths[1].read_bytes()[:5] == b"%PDF-"


# --- from run folders (what ssmr plot does) ----------------------------------------------------

@pytest.fixture
def run_folders(tmp_path: Path) -> list[Path]:
    root = tmp_path / "runs"
    return [write_synthetic_run(root, m, c, 1, duration_s=10.0)
            for m in ("straight", "bow") for c in ("smc", "smc-ss")]


def test_run_figures_render_every_kind(tmp_path: Path, run_folders: list[Path]) -> None:
    runs = [load_run(f) for f in run_folders[:2]]
    assert run_labels(runs) == ["SMC", "SMC-SS"]
    assert default_figure_name(runs) == "straight-trial1"
    figures = run_figures(runs, ["trajectory", "states", "errors", "slip_skid"])
    assert [name for name, _ in figures] == [
        "straight-trial1_trajectory", "straight-trial1_states", "straight-trial1_errors",
        "straight-trial1_slip_skid"]
    assert [len(fig.axes) for _, fig in figures] == [2, 3, 3, 2]
    paths = save_figures(figures, tmp_path, ["png"])
    assert all(p.is_file() and p.stat().st_size > 1000 for p in paths)


def test_run_figures_refuse_mixed_manoeuvres(run_folders: list[Path]) -> None:
    runs = [load_run(f) for f in (run_folders[0], run_folders[3])]
    with pytest.raises(DataError, match=r"runs of different manoeuvres cannot share a figure: "
                                        r".*straight-smc-1 \(straight\), .*bow-smc-ss-1 \(bow\)"):
        run_figures(runs, ["trajectory"])


def test_run_labels_disambiguate(run_folders: list[Path]) -> None:
    runs = [load_run(run_folders[0]), load_run(run_folders[2])]  # two SMC trial-1 runs
    assert run_labels(runs) == ["SMC (straight-smc-1)", "SMC (bow-smc-1)"]


def test_estimator_figures_from_runs(run_folders: list[Path]) -> None:
    runs = [load_run(run_folders[1]), load_run(run_folders[3])]
    figures = estimator_figures(runs, ["slip", "skid"], name="fig16")
    assert [name for name, _ in figures] == ["fig16_slip", "fig16_skid"]


def test_tables_from_an_evaluation(tmp_path: Path, run_folders: list[Path]) -> None:
    report = build_report(evaluate_folders(run_folders, EvaluationSettings()), "smc")
    folder = tmp_path / "evaluation"
    folder.mkdir()
    write_csvs(folder, report.frames())
    names = [t.name for t in evaluation_tables(folder, "smc", estimator_labels={"learned": "X"})]
    assert names == ["trials_straight", "trials_bow", "averages_smc", "averages_smc-ss",
                     "estimator_slip", "estimator_skid"]
    with pytest.raises(DataError, match=r"not an evaluation folder \(no per_run.csv\)"):
        evaluation_tables(tmp_path)
