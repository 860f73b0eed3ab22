"""``ssmr plot`` as a user runs it: every figure and table file from small fixture runs, and
nothing written when an input is wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from ssmr_cli.analysis.synthetic import write_synthetic_run

from .test_evaluate import run_cli, write_config


@pytest.fixture
def root(tmp_path: Path) -> Path:
    for m in ("straight", "bow"):
        for c in ("smc", "smc-ss"):
            write_synthetic_run(tmp_path / "runs", m, c, 1, duration_s=10.0)
    cfg = write_config(tmp_path, "runs: ['runs/*']\n")
    assert run_cli("evaluate", str(cfg), "-o", str(tmp_path / "evaluation")).exit_code == 0
    return tmp_path


PLOT = """
figures:
  - runs: [runs/straight-smc-1, runs/straight-smc-ss-1]
    kinds: [trajectory, slip_skid]
  - runs: [runs/bow-smc-1, runs/bow-smc-ss-1]
    kinds: [errors]
    name: fig14
estimator_figures:
  - runs: [runs/straight-smc-ss-1, runs/bow-smc-ss-1]
    quantities: [skid]
tables:
  evaluation: evaluation
  estimator_labels: {learned: CNN-LSTM}
"""


def test_figures_and_tables(root: Path) -> None:
    out = root / "plots"
    r = run_cli("plot", str(write_config(root, PLOT, "plot.yaml")), "-o", str(out))
    assert r.exit_code == 0, r.output
    figures = {"straight-trial1_trajectory", "straight-trial1_slip_skid", "fig14_errors",
               "estimator_skid"}
    assert {p.name for p in out.glob("*.png")} == {f"{f}.png" for f in figures}
    assert {p.name for p in out.glob("*.pdf")} == {f"{f}.pdf" for f in figures}
    tables = {"trials_straight", "trials_bow", "averages_smc", "averages_smc-ss",
              "estimator_slip", "estimator_skid"}
    assert {p.name for p in (out / "tables").iterdir()} == {
        f"{t}.{ext}" for t in tables for ext in ("csv", "md", "tex")}
    assert "| **CNN-LSTM** |" in (out / "tables" / "estimator_skid.md").read_text()
    assert "26 file(s) in" in r.stdout  # 4 figures x (png, pdf) + 6 tables x 3


def test_one_figure_as_svg(root: Path) -> None:
    cfg = write_config(root, "formats: [svg]\nfigures:\n  - runs: [runs/bow-smc-1]\n"
                             "    kinds: [errors]\n", "plot.yaml")
    r = run_cli("plot", str(cfg), "-o", str(root / "p"))
    assert r.exit_code == 0, r.output
    assert [p.name for p in (root / "p").iterdir()] == ["bow-trial1_errors.svg"]


@pytest.mark.parametrize(("text", "code", "match"), [
    ("figures:\n  - runs: [runs/straight-smc-1, runs/bow-smc-ss-1]\n", 3,
     "runs of different manoeuvres cannot share a figure"),
    ("estimator_figures:\n  - runs: [runs/straight-smc-1]\n", 3,
     "straight-smc-1: no row has both s_v and s_v_hat"),
    ("tables: {evaluation: runs}\n", 3, "not an evaluation folder (no per_run.csv)"),
    ("figures:\n  - runs: [runs/nope]\n", 3,
     "plot.yaml: figures[0].runs: {dir}/runs/nope: no such run folder"),
    ("formats: [png]\n", 2, "nothing to make: give figures, estimator_figures or tables"),
    ("figures:\n  - runs: [runs/bow-smc-1]\n    kinds: [heatmap]\n", 2,
     "plot.yaml: figures[0].kinds[0]: Input should be"),
    # two sets writing one file used to overwrite each other (and count it twice)
    ("figures:\n  - runs: [runs/straight-smc-1]\n  - runs: [runs/straight-smc-ss-1]\n", 2,
     "plot.yaml: figures[1]: default name 'straight-trial1' (<manoeuvre>-trial<N> of its runs) "
     "makes straight-trial1_trajectory, as figures[0] does; set name: to tell them apart"),
    ("figures:\n  - runs: [runs/bow-smc-1]\n    name: f\n  - runs: [runs/straight-smc-1]\n"
     "    kinds: [states, errors]\n    name: f\n", 2,
     "plot.yaml: figures[1].name: name 'f' makes f_states, as figures[0] does"),
    ("estimator_figures:\n  - runs: [runs/bow-smc-ss-1]\n  - runs: [runs/straight-smc-ss-1]\n"
     "    quantities: [skid]\n", 2,
     "plot.yaml: estimator_figures[1]: default name 'estimator' (the default for "
     "estimator_figures) makes estimator_skid, as estimator_figures[0] does"),
    ("tables: {evaluation: evaluation, baseline: foo}\n", 3,
     "plot.yaml: tables.baseline: no runs of controller 'foo' (present: smc, smc-ss)"),
])
def test_nothing_written_on_errors(root: Path, text: str, code: int, match: str) -> None:
    r = run_cli("plot", str(write_config(root, text, "plot.yaml")), "-o", str(root / "p"))
    assert r.exit_code == code
    assert match.replace("{dir}", str(root)) in r.stderr  # paths from the config's folder
    assert not (root / "p").exists()


def test_sets_with_one_name_but_other_files(root: Path) -> None:
    # only files that would be overwritten are an error: one name may be split over kinds
    cfg = write_config(root, "formats: [svg]\nfigures:\n"
                             "  - runs: [runs/straight-smc-1]\n    kinds: [errors]\n"
                             "  - runs: [runs/straight-smc-ss-1]\n    kinds: [states]\n",
                       "plot.yaml")
    r = run_cli("plot", str(cfg), "-o", str(root / "p"))
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in (root / "p").iterdir()) == [
        "straight-trial1_errors.svg", "straight-trial1_states.svg"]
    assert "2 file(s) in" in r.stdout


def test_default_tables_baseline_without_runs_is_a_note(root: Path) -> None:
    evaluate = write_config(root, "runs: ['runs/*-smc-ss-1']\nbaseline: null\n")
    assert run_cli("evaluate", str(evaluate), "-o", str(root / "ev-ss")).exit_code == 0
    cfg = write_config(root, "tables: {evaluation: ev-ss}\n", "plot.yaml")
    r = run_cli("plot", str(cfg), "-o", str(root / "p"))
    assert r.exit_code == 0, r.output
    assert "note: no runs of the default baseline 'smc' (present: smc-ss)" in r.stdout


def test_help_shows_an_example() -> None:
    r = run_cli("plot", "--help")
    assert r.exit_code == 0 and "ssmr plot examples/paper-tables/plot.yaml" in r.stdout
    assert "formats: [png, pdf]" in r.stdout  # not eaten as rich markup
