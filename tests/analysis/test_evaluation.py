"""From run folders and metrics CSVs to the per-run table: problems named per run, pooled
estimator metrics, the report's frames."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from ssmr_cli.analysis.evaluation import (
    PER_RUN_COLUMNS,
    EvaluationSettings,
    build_report,
    evaluate_folders,
    evaluate_inputs,
    read_metrics_csv,
    terrain_frames,
    terrain_reports,
)
from ssmr_cli.analysis.metrics import Convergence, TimeWindow, rms
from ssmr_cli.analysis.synthetic import write_synthetic_run
from ssmr_cli.errors import DataError


@pytest.fixture
def runs(tmp_path: Path) -> list[Path]:
    root = tmp_path / "runs"
    return [write_synthetic_run(root, m, c, t, duration_s=20.0)
            for m in ("straight", "bow") for c in ("smc", "smc-ss") for t in (1, 2)]


def _meta(folder: Path, **changes: object) -> None:
    path = folder / "run.yaml"
    meta = yaml.safe_load(path.read_text())
    meta.update(changes)
    path.write_text(yaml.safe_dump(meta))


def test_per_run_rows_from_logs(runs: list[Path]) -> None:
    result = evaluate_folders(runs, EvaluationSettings())
    assert result.problems == []
    per_run = result.per_run
    assert list(per_run.columns) == list(PER_RUN_COLUMNS)
    assert len(per_run) == 8
    row = per_run.iloc[0]
    log = pd.read_csv(runs[0] / "log.csv")
    assert (row["run"], row["manoeuvre"], row["controller"], row["trial"]) == (
        "straight-smc-1", "straight", "smc", 1)
    assert row["mean_dis_cm"] == pytest.approx(100 * log["dis_m"].mean(), rel=1e-12)
    assert row["rms_e_x_cm"] == pytest.approx(100 * rms(log["e_x_m"]), rel=1e-12)
    assert row["rows"] == len(log) and row["duration_s"] == pytest.approx(20.0)
    assert row["estimator"] == "none" and row["slip_n"] == 0 and math.isnan(row["slip_mae_pct"])
    ss = per_run[per_run["controller"] == "smc-ss"].iloc[0]
    assert ss["estimator"] == "learned" and ss["slip_n"] == len(log)


def test_settings_reach_the_metrics(runs: list[Path]) -> None:
    settings = EvaluationSettings(window=TimeWindow(start_s=10.0),
                                  convergence=Convergence(band_m=1.0, hold_s=1.0))
    row = evaluate_folders(runs[:1], settings).per_run.iloc[0]
    log = pd.read_csv(runs[0] / "log.csv")
    late = log["dis_m"][log["t_s"] >= 10.0 - 1e-9]
    assert row["mean_dis_cm"] == pytest.approx(100 * late.mean(), rel=1e-12)
    assert row["convergence_time_s"] == 0.0  # everything is inside a 1 m band


def test_bad_folders_are_problems_and_the_rest_is_evaluated(runs: list[Path],
                                                           tmp_path: Path) -> None:
    not_a_run = tmp_path / "notes"
    not_a_run.mkdir()
    log = runs[1] / "log.csv"
    frame = pd.read_csv(log).drop(columns=["e_theta_rad"])
    frame.to_csv(log, index=False)
    _meta(runs[2], ended="interrupted")
    _meta(runs[3], trial="first")
    result = evaluate_folders([*runs, not_a_run], EvaluationSettings())
    assert len(result.per_run) == 5  # 8 runs, 3 of them broken
    messages = {Path(p.source).name: p.message for p in result.problems}
    assert messages == {
        "straight-smc-2": "log.csv: missing columns: e_theta_rad",
        "straight-smc-ss-1": "run ended 'interrupted', not 'completed'; left out "
                             "(set include_incomplete: true to evaluate it)",
        "straight-smc-ss-2": "run.yaml: trial: expected an integer, got 'first'",
        "notes": "not a run folder (no run.yaml)",
    }
    assert str(result.problems[0]).startswith(str(runs[1]) + ": log.csv")
    with_incomplete = evaluate_folders([runs[2]], EvaluationSettings(include_incomplete=True))
    assert len(with_incomplete.per_run) == 1 and not with_incomplete.problems


def test_expected_manoeuvre_and_repeated_trials(runs: list[Path], tmp_path: Path) -> None:
    again = write_synthetic_run(tmp_path / "more", "bow", "smc", 1, duration_s=5.0)
    _meta(again, name="bow-smc-1-again", start_time="2999-01-01T00:00:00+00:00")
    # default duplicates: error -- the colliding runs are named, nothing is chosen by order
    with pytest.raises(DataError, match=r"1 key\(s\) have more than one run .*\(bow, smc, "
                       r"trial 1, grass\): 'bow-smc-1', 'bow-smc-1-again'\. .*duplicates: newest"):
        evaluate_inputs([*runs, again], [], EvaluationSettings(manoeuvre="bow"))
    result = evaluate_inputs([*runs, again], [],
                             EvaluationSettings(manoeuvre="bow", duplicates="newest"))
    assert sorted(result.per_run["run"]) == ["bow-smc-1-again", "bow-smc-2", "bow-smc-ss-1",
                                             "bow-smc-ss-2"]
    messages = [str(p) for p in result.problems]
    assert sum("manoeuvre is 'straight' but this evaluation is of 'bow'" in m
               for m in messages) == 4
    assert ("bow-smc-1: same manoeuvre, controller, trial and terrain as the newer run "
            "'bow-smc-1-again' (duplicates: newest); left out") in messages


def test_newest_needs_start_times(runs: list[Path], tmp_path: Path) -> None:
    csv = tmp_path / "m.csv"
    evaluate_inputs([runs[4]], [], EvaluationSettings()).per_run.assign(
        run="from-csv").to_csv(csv, index=False)
    with pytest.raises(DataError, match=r"needs each colliding run's run.yaml start_time.*"
                       r"'bow-smc-1', 'from-csv'"):
        evaluate_inputs([runs[4]], [csv], EvaluationSettings(duplicates="newest"))


def test_repeated_run_names_are_left_out(runs: list[Path], tmp_path: Path) -> None:
    twin = write_synthetic_run(tmp_path / "elsewhere", "bow", "smc", 7, duration_s=5.0)
    _meta(twin, name="bow-smc-1")
    result = evaluate_folders([runs[4], twin], EvaluationSettings())
    assert list(result.per_run["run"]) == ["bow-smc-1"]
    assert result.problems[0].message == (f"run name 'bow-smc-1' (run.yaml name) is already "
                                          f"taken by {runs[4]}; left out (a copied run folder?)")
    csv = tmp_path / "m.csv"
    result.per_run.assign(trial=9).to_csv(csv, index=False)
    mixed = evaluate_inputs([runs[4]], [csv], EvaluationSettings())
    assert len(mixed.per_run) == 1
    assert str(mixed.problems[0]) == "bow-smc-1: another input has the same run name; left out"


def test_window_past_the_end_is_a_problem(runs: list[Path]) -> None:
    result = evaluate_folders(runs[:1], EvaluationSettings(window=TimeWindow(start_s=100.0)))
    assert result.per_run.empty
    assert "holds no rows; the log spans 20 s" in result.problems[0].message


def test_pooled_estimator_metrics_equal_one_pass_over_all_rows(runs: list[Path]) -> None:
    result = evaluate_folders(runs, EvaluationSettings())
    report = build_report(result, "smc")
    est = report.estimators.set_index("manoeuvre")
    assert list(est.index) == ["straight", "bow", "all"]
    assert (est["estimator"] == "learned").all() and est.loc["all", "runs"] == 4
    logs = pd.concat([pd.read_csv(r / "log.csv") for r in runs if "smc-ss" in r.name])
    a, f = logs["s_v"].to_numpy(), logs["s_v_hat"].to_numpy()
    assert est.loc["all", "slip_n"] == len(logs)
    assert est.loc["all", "slip_mae_pct"] == pytest.approx(100 * np.mean(np.abs(f - a)),
                                                           rel=1e-12)
    smape = np.mean(np.abs(f - a) / ((np.abs(a) + np.abs(f)) / 2))
    assert est.loc["all", "slip_smape_pct"] == pytest.approx(100 * smape, rel=1e-12)
    hi_a, hi_f = a >= 0.2, f >= 0.2
    tp = np.sum(hi_a & hi_f)
    f1 = 2 * tp / (2 * tp + np.sum(hi_f & ~hi_a) + np.sum(hi_a & ~hi_f))
    assert est.loc["all", "slip_f1_pct"] == pytest.approx(100 * f1, rel=1e-12)
    s, s_hat = logs["sigma_v_mps"].to_numpy(), logs["sigma_v_hat_mps"].to_numpy()
    assert est.loc["all", "skid_acc_pct"] == pytest.approx(
        100 * np.mean((s >= 0) == (s_hat >= 0)), rel=1e-12)
    assert est.loc["all", "skid_mae_mmps"] == pytest.approx(
        1000 * np.mean(np.abs(s_hat - s)), rel=1e-12)


def test_report_frames(runs: list[Path]) -> None:
    report = build_report(evaluate_folders(runs, EvaluationSettings()), "smc")
    assert list(report.frames()) == ["per_run", "averages", "improvements", "estimators",
                                     "problems"]
    assert list(report.improvements["controller"]) == ["smc-ss", "smc-ss"]
    no_base = build_report(evaluate_folders(runs, EvaluationSettings()), "pid")
    assert no_base.improvements is None
    with pytest.raises(DataError, match=r"printed improvements need runs of the baseline 'pid'"):
        build_report(evaluate_folders(runs, EvaluationSettings()), "pid",
                     printed=pd.DataFrame())


def test_metrics_csv_round_trip(runs: list[Path], tmp_path: Path) -> None:
    per_run = evaluate_folders(runs, EvaluationSettings()).per_run
    path = tmp_path / "per_run.csv"
    per_run.to_csv(path, index=False)
    back, problems = read_metrics_csv(path)
    assert problems == []
    pd.testing.assert_frame_equal(back, per_run, check_exact=False, rtol=1e-12)


def test_metrics_csv_may_leave_columns_out(tmp_path: Path) -> None:
    path = tmp_path / "mine.csv"
    path.write_text("run,manoeuvre,controller,trial,mean_dis_cm,note\nr1,bow,smc,1,9.5,hi\n")
    frame, problems = read_metrics_csv(path)
    assert frame.loc[0, "mean_dis_cm"] == 9.5 and math.isnan(frame.loc[0, "rms_dis_cm"])
    assert frame.loc[0, "terrain"] == ""
    assert [p.message for p in problems] == ["ignored unknown columns: note"]


@pytest.mark.parametrize(("text", "match"), [
    ("run,manoeuvre,trial\nr,bow,1\n", r"missing columns: controller"),
    ("run,manoeuvre,controller,trial\nr,bow,smc,1.5\n",
     r"line 2: column trial: expected an integer, got '1.5'"),
    ("run,manoeuvre,controller,trial\nr,bow,smc,\n",
     r"line 2: column trial: expected an integer, got ''"),
    ("run,manoeuvre,controller,trial,mean_dis_cm\nr,bow,smc,1,1\nq,bow,smc,2,n/a\n",
     r"line 3: column mean_dis_cm: expected a number or nothing, got 'n/a'"),
    ("run,manoeuvre,controller,trial\nr,,smc,1\n", r"line 2: column manoeuvre is empty"),
])
def test_bad_metrics_csv(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "m.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=match):
        read_metrics_csv(path)
    with pytest.raises(DataError, match=r"metrics CSV not found"):
        read_metrics_csv(tmp_path / "absent.csv")


def test_oracle_smc_ss_is_its_own_controller(runs: list[Path]) -> None:
    """SMC-SS with the simulator's truth as its "estimates" is never averaged with learned
    SMC-SS: it is the controller smc-ss-oracle, with its own averages, improvements and
    tables (three controllers used to break the averages table)."""
    from ssmr_cli.analysis.tables import paper_tables

    oracle = [r for r in runs if r.name.endswith("smc-ss-2")]
    for folder in oracle:
        _meta(folder, estimator={"kind": "oracle"})
    report = build_report(evaluate_folders(runs, EvaluationSettings()), "smc")
    per_run = report.per_run
    assert sorted(per_run.loc[per_run["estimator"] == "oracle", "controller"].unique()) == [
        "smc-ss-oracle"]
    assert set(per_run["controller"]) == {"smc", "smc-ss", "smc-ss-oracle"}
    assert report.improvements is not None
    assert list(report.improvements["controller"]) == ["smc-ss", "smc-ss-oracle"] * 2
    names = [t.name for t in paper_tables(report.per_run, None, "smc")]
    assert {"averages_smc-ss", "averages_smc-ss-oracle"} <= set(names)


def test_three_controllers_and_smc_yd_oracle(tmp_path: Path) -> None:
    """SMC, SMC-SS and SMC-YD side by side (issue 16): three controllers in the averages and
    improvements, SMC-YD's oracle runs labelled smc-yd-oracle, in the tables' order."""
    from ssmr_cli.analysis.evaluation import oracle_label
    from ssmr_cli.analysis.tables import ordered_controllers

    root = tmp_path / "runs"
    runs = [write_synthetic_run(root, m, c, t, duration_s=20.0)
            for m in ("straight", "bow") for c in ("smc", "smc-ss", "smc-yd") for t in (1, 2)]
    for folder in runs:
        if folder.name.endswith("smc-yd-2"):
            _meta(folder, estimator={"kind": "oracle"})
    report = build_report(evaluate_folders(runs, EvaluationSettings()), "smc")
    assert ordered_controllers(report.per_run["controller"]) == [
        "smc", "smc-ss", "smc-yd", "smc-yd-oracle"]
    assert oracle_label("smc-yd") == "smc-yd-oracle"
    assert report.improvements is not None
    assert list(report.improvements["controller"]) == ["smc-ss", "smc-yd", "smc-yd-oracle"] * 2

def test_runs_of_several_terrains_get_a_report_each(tmp_path: Path) -> None:
    """The same trials on two terrains are not duplicates; each terrain gets Tables 6-7's
    averages and improvements and Tables 9-10's estimator errors of its own runs alone."""
    folders = []
    for terrain, tau in (("sand", 3.0), ("asphalt", 12.0)):
        for c in ("smc", "smc-ss"):
            for t in (1, 2):
                f = write_synthetic_run(tmp_path / terrain, "straight", c, t, duration_s=20.0,
                                        tau_s=tau if c == "smc-ss" else 9.0)
                meta = yaml.safe_load((f / "run.yaml").read_text())
                meta.update(terrain=terrain, name=f"{f.name}-{terrain}")
                (f / "run.yaml").write_text(yaml.safe_dump(meta))
                folders.append(f)
    evaluation = evaluate_inputs(folders, [], EvaluationSettings())
    assert len(evaluation.per_run) == 8 and not evaluation.problems
    reports = terrain_reports(evaluation, "smc")
    assert list(reports) == ["sand", "asphalt"]
    alone = build_report(evaluate_folders(folders[:4], EvaluationSettings()), "smc")
    pd.testing.assert_frame_equal(reports["sand"].improvements, alone.improvements)
    frames = terrain_frames(reports)
    impr = frames["terrain_improvements"].set_index("terrain")["mean_dis_impr_pct"]
    assert impr["sand"] > 0 > impr["asphalt"]  # faster, then slower convergence than SMC
    est = frames["terrain_estimators"]
    assert list(est.columns[:3]) == ["terrain", "estimator", "manoeuvre"]
    assert set(est["terrain"]) == {"sand", "asphalt"}
    assert terrain_reports(evaluate_inputs(folders[:4], [], EvaluationSettings()), "smc") == {}


def test_trust_signals_are_the_runs_means_and_empty_without_them(runs: list[Path]) -> None:
    """ood_score_mean and gps_slip_residual_mean: each log column's mean over its rows (NaN
    rows left out), and empty where a log has no such column (SMC, older logs)."""
    ss = runs[2]  # straight, smc-ss, trial 1
    log = pd.read_csv(ss / "log.csv")
    log["ood_score"] = np.linspace(0.5, 1.5, len(log))
    log["gps_slip_residual"] = np.where(np.arange(len(log)) < 40, np.nan, 0.04)
    log.to_csv(ss / "log.csv", index=False)
    old = pd.read_csv(runs[0] / "log.csv").drop(columns=["ood_score", "gps_slip_residual"])
    old.to_csv(runs[0] / "log.csv", index=False)  # a log from before the columns
    result = evaluate_folders(runs, EvaluationSettings())
    row = result.per_run.set_index("run").loc[ss.name]
    assert row["ood_score_mean"] == pytest.approx(1.0, rel=1e-12)
    assert row["gps_slip_residual_mean"] == pytest.approx(0.04, rel=1e-12)
    older = result.per_run.set_index("run").loc[runs[0].name]
    assert math.isnan(older["ood_score_mean"]) and math.isnan(older["gps_slip_residual_mean"])
