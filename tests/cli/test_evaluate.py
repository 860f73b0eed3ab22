"""``ssmr evaluate`` as a user runs it: outputs, warnings naming runs, exit codes, folders
that are never overwritten, and the paper's own numbers (examples/paper-tables)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import typer
from typer.testing import CliRunner

from ssmr_cli.analysis.synthetic import write_synthetic_run
from ssmr_cli.cli import evaluate, plot, stats

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "paper-tables"


def make_app() -> typer.Typer:
    app = typer.Typer()
    for command in (evaluate, stats, plot):
        command.register(app)
    return app


def run_cli(*args: str):
    return CliRunner().invoke(make_app(), list(args))


@pytest.fixture
def runs_root(tmp_path: Path) -> Path:
    root = tmp_path / "runs"
    for m in ("straight", "circular"):
        for c in ("smc", "smc-ss"):
            write_synthetic_run(root, m, c, 1, duration_s=15.0)
    return root


def write_config(tmp_path: Path, text: str, name: str = "evaluate.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_paper_example_reproduces_the_tables(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    r = run_cli("evaluate", str(EXAMPLE / "evaluate.yaml"), "-o", str(out))
    assert r.exit_code == 0, r.output
    assert "evaluated 16 run(s) of 3 manoeuvre(s)" in r.stdout
    assert "printed values: 56 of 60 consistent with the data" in r.stdout
    assert ("Table 7 straight smc-ss rms_e_theta_deg (improvement_pct): printed 47.56, data "
            "give 47.1510 (consistent range 46.9875..47.3141)") in r.stdout
    assert ("Table 6 straight smc rms_e_theta_deg (average): printed 4.71, data give 4.6800\n"
            in r.stdout)
    avg = pd.read_csv(out / "averages.csv").set_index(["manoeuvre", "controller"])
    assert avg.loc[("circular", "smc-ss"), "mean_dis_cm"] == pytest.approx(7.5533, abs=1e-4)
    impr = pd.read_csv(out / "improvements.csv").set_index("manoeuvre")
    assert impr["mean_dis_impr_pct"].round(2).to_dict() == {
        "straight": 27.90, "circular": 38.31, "bow": 27.41}
    comparison = pd.read_csv(out / "printed_comparison.csv")
    assert (~comparison["consistent"]).sum() == 4
    assert sorted(p.name for p in out.iterdir()) == [
        "averages.csv", "improvements.csv", "per_run.csv", "printed_comparison.csv",
        "problems.csv", "settings.yaml", "tables"]
    assert sorted(p.name for p in (out / "tables").iterdir()) == [
        "averages_smc-ss.csv", "averages_smc.csv", "trials_bow.csv", "trials_circular.csv",
        "trials_straight.csv"]
    table7 = pd.read_csv(out / "tables" / "averages_smc-ss.csv", index_col=0)
    assert table7.loc["Straight-line", "SMC-SS: RMS e_theta (deg), (%)"] == "2.47, +47.15"


def test_existing_results_are_never_overwritten(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    assert run_cli("evaluate", str(EXAMPLE / "evaluate.yaml"), "-o", str(out)).exit_code == 0
    (out / "per_run.csv").write_text("mine\n")
    r = run_cli("evaluate", str(EXAMPLE / "evaluate.yaml"), "-o", str(out))
    assert r.exit_code == 0
    assert f"note: {out} exists; writing to {out}-2 instead" in r.stdout
    assert (out / "per_run.csv").read_text() == "mine\n"
    assert (tmp_path / "paper-2" / "per_run.csv").is_file()


def test_default_output_is_under_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    cfg = write_config(tmp_path, f"metrics_csv: [{EXAMPLE / 'paper-trials.csv'}]\n",
                       name="grass.yaml")
    assert run_cli("evaluate", str(cfg)).exit_code == 0
    assert (tmp_path / "runs" / "evaluate-grass" / "per_run.csv").is_file()


def test_runs_with_a_broken_folder(tmp_path: Path, runs_root: Path) -> None:
    (runs_root / "straight-smc-1" / "log.csv").write_text("t_s,dis_m\n0,0.1\n")
    cfg = write_config(tmp_path, "runs: ['runs/*']\nwindow: {start_s: 2.0}\n")
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 0, r.output
    assert (f"warning: {runs_root / 'straight-smc-1'}: log.csv: missing columns: e_x_m, e_y_m, "
            "e_theta_rad") in r.stderr
    per_run = pd.read_csv(tmp_path / "out" / "per_run.csv")
    assert sorted(per_run["run"]) == ["circular-smc-1", "circular-smc-ss-1", "straight-smc-ss-1"]
    problems = pd.read_csv(tmp_path / "out" / "problems.csv")
    assert list(problems["source"]) == [str(runs_root / "straight-smc-1")]
    estimators = pd.read_csv(tmp_path / "out" / "estimators.csv")
    assert list(estimators["manoeuvre"]) == ["straight", "circular", "all"]


def test_mixed_manoeuvres_where_one_is_expected(tmp_path: Path, runs_root: Path) -> None:
    cfg = write_config(tmp_path, "runs: ['runs/*']\nmanoeuvre: circular\n")
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 0
    assert r.stderr.count("manoeuvre is 'straight' but this evaluation is of 'circular'") == 2
    assert set(pd.read_csv(tmp_path / "out" / "per_run.csv")["manoeuvre"]) == {"circular"}


def test_strict_refuses_and_writes_nothing(tmp_path: Path, runs_root: Path) -> None:
    (runs_root / "straight-smc-1" / "run.yaml").write_text("just text\n")
    cfg = write_config(tmp_path, "runs: ['runs/*']\nstrict: true\n")
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 3
    assert "error: 1 input(s) had problems and strict is set; nothing written" in r.stderr
    assert not (tmp_path / "out").exists()


def test_nothing_evaluable_is_a_data_error(tmp_path: Path) -> None:
    (tmp_path / "runs" / "empty").mkdir(parents=True)
    cfg = write_config(tmp_path, "runs: [runs/empty]\n")
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 3
    assert "runs/empty: not a run folder (no run.yaml)" in r.stderr
    assert "error: nothing to evaluate: every input was left out" in r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("text", "code", "match"), [
    ("runs: [a]\nwindw: {start_s: 1}\n", 2, "evaluate.yaml: windw: unknown key"),
    ("baseline: smc\n", 2, "give run folders (runs) or per-run metrics CSVs (metrics_csv)"),
    ("runs: [a]\nwindow: {start_s: 5, end_s: 2}\n", 2, "window: end_s must be "
                                                        "greater than start_s"),
    ("runs: ['nothing-*']\n", 3, "evaluate.yaml: runs: {dir}/nothing-*: matches no run folder"),
    ("metrics_csv: [absent.csv]\n", 3, "evaluate.yaml: metrics_csv[0]: "),
    ("metrics_csv: [absent.csv]\n", 3, "absent.csv: metrics CSV not found"),
])
def test_config_and_input_errors(tmp_path: Path, text: str, code: int, match: str) -> None:
    r = run_cli("evaluate", str(write_config(tmp_path, text)), "-o", str(tmp_path / "out"))
    assert r.exit_code == code
    assert match.replace("{dir}", str(tmp_path)) in r.stderr  # paths from the config's folder
    assert not (tmp_path / "out").exists()


def test_baseline_without_runs_is_an_error(tmp_path: Path, runs_root: Path) -> None:
    # a typo used to leave improvements.csv and every "(%)" value out without a word
    cfg = write_config(tmp_path, "runs: ['runs/*']\nbaseline: foo\n")
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 3
    assert (f"error: {cfg}: baseline: no runs of controller 'foo' (present: smc, smc-ss); set "
            "it to one of them, or to null for no improvements") in r.stderr
    assert not (tmp_path / "out").exists()


def test_default_baseline_without_runs_is_a_note(tmp_path: Path, runs_root: Path) -> None:
    cfg = write_config(tmp_path, "runs: ['runs/*-smc-ss-1']\n")
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 0, r.output
    assert ("note: no runs of the default baseline 'smc' (present: smc-ss): no improvements; "
            "set baseline: to compare with another controller") in r.stdout
    assert not (tmp_path / "out" / "improvements.csv").exists()
    cfg = write_config(tmp_path, "runs: ['runs/*-smc-ss-1']\nbaseline: null\n")
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out2"))
    assert r.exit_code == 0, r.output
    assert "note:" not in r.stdout


def test_missing_metrics_csv_names_the_field(tmp_path: Path) -> None:
    cfg = write_config(tmp_path, f"metrics_csv: [{EXAMPLE / 'paper-trials.csv'}, absent.csv]\n")
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 3
    assert (f"error: {cfg}: metrics_csv[1]: {tmp_path / 'absent.csv'}: metrics CSV not found"
            in r.stderr)


def test_help_shows_an_example() -> None:
    r = run_cli("evaluate", "--help")
    assert r.exit_code == 0
    assert "ssmr evaluate examples/paper-tables/evaluate.yaml" in r.stdout


def test_the_ssmr_app_has_the_commands(tmp_path: Path) -> None:
    from ssmr_cli.cli.main import app

    r = CliRunner().invoke(app, ["evaluate", str(EXAMPLE / "evaluate.yaml"), "-o",
                                 str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    assert "printed 47.56, data give 47.1510 (consistent range 46.9875..47.3141)" in r.stdout
    for command in ("stats", "plot"):
        assert CliRunner().invoke(app, [command, "--help"]).exit_code == 0


def test_runs_of_several_terrains_get_a_note(tmp_path: Path, runs_root: Path) -> None:
    import yaml

    meta_path = runs_root / "straight-smc-ss-1" / "run.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    meta["terrain"] = "field"  # e.g. a run over links next to simulated ones
    meta_path.write_text(yaml.safe_dump(meta))
    cfg = write_config(tmp_path, "runs: ['runs/*']\n")
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 0, r.output
    assert ("note: runs of 2 terrains (field, grass) are averaged together; each terrain's "
            "are in terrain_averages.csv") in r.stdout
    assert (tmp_path / "out" / "terrain_averages.csv").is_file()
    assert (tmp_path / "out" / "tables" / "field").is_dir()
    meta["terrain"] = "grass"
    meta_path.write_text(yaml.safe_dump(meta))
    r = run_cli("evaluate", str(cfg), "-o", str(tmp_path / "out2"))
    assert "are averaged together" not in r.stdout


def test_a_folder_of_runs_is_evaluated_with_default_settings(
    tmp_path: Path, runs_root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # `ssmr evaluate runs/` is the natural first guess; campaigns' subfolders count too
    write_synthetic_run(runs_root / "campaign", "bow", "smc", 1, duration_s=5.0)
    monkeypatch.chdir(tmp_path)
    r = run_cli("evaluate", "runs/", "-o", "out")
    assert r.exit_code == 0, r.output
    assert "runs is a folder: evaluating the run folders in it" in r.stdout
    assert "evaluated 5 run(s) of 3 manoeuvre(s); results in out" in r.stdout


def test_the_config_output_is_relative_to_the_config(tmp_path: Path, runs_root: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = write_config(tmp_path, "runs: ['runs/*']\noutput: results/eval\n")
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    r = run_cli("evaluate", str(cfg))
    assert r.exit_code == 0, r.output
    assert (tmp_path / "results" / "eval" / "per_run.csv").is_file()
    assert not list((tmp_path / "elsewhere").iterdir())
    r = run_cli("evaluate", str(cfg), "-o", "here")  # the command line wins, from the cwd
    assert r.exit_code == 0, r.output
    assert (tmp_path / "elsewhere" / "here" / "per_run.csv").is_file()
