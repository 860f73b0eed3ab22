"""Averages, improvements, the paper's table layouts and the check against printed values,
on the paper's own per-trial values (Tables 3-5, examples/paper-tables)."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from ssmr_cli.analysis import tables
from ssmr_cli.analysis.evaluation import read_metrics_csv
from ssmr_cli.errors import DataError

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "paper-tables"


@pytest.fixture(scope="module")
def paper() -> pd.DataFrame:
    return read_metrics_csv(EXAMPLE / "paper-trials.csv")[0]


def test_averages_of_table3(paper: pd.DataFrame) -> None:
    avg = tables.averages(paper).set_index(["manoeuvre", "controller"])
    assert list(avg.index.get_level_values(0).unique()) == ["straight", "circular", "bow"]
    row = avg.loc[("straight", "smc")]
    assert row["runs"] == 3
    assert row["mean_dis_cm"] == pytest.approx((14.83 + 15.50 + 16.33) / 3, rel=1e-12)
    assert row["rms_e_theta_deg"] == pytest.approx(4.68, rel=1e-12)  # printed 4.7 / 4.71


def test_an_empty_trial_makes_the_average_empty(paper: pd.DataFrame) -> None:
    holed = paper.copy()
    holed.loc[0, "mean_dis_cm"] = math.nan
    avg = tables.averages(holed).set_index(["manoeuvre", "controller"])
    assert math.isnan(avg.loc[("straight", "smc"), "mean_dis_cm"])
    assert not math.isnan(avg.loc[("straight", "smc"), "rms_dis_cm"])


def test_improvements_of_table7(paper: pd.DataFrame) -> None:
    impr = tables.improvements(tables.averages(paper), "smc").set_index("manoeuvre")
    # (base - new) / base x 100 from the trials' averages
    assert impr.loc["straight", "mean_dis_impr_pct"] == pytest.approx(
        (15.5533333 - 11.2133333) / 15.5533333 * 100, rel=1e-6)
    assert impr.loc["straight", "rms_e_theta_impr_pct"] == pytest.approx(47.151, abs=1e-3)
    assert impr.loc["bow", "rms_dis_impr_pct"] == pytest.approx(26.3577, abs=1e-4)
    assert list(impr["controller"]) == ["smc-ss"] * 3


def test_improvements_skip_manoeuvres_without_baseline(paper: pd.DataFrame) -> None:
    no_bow_smc = paper[~((paper["manoeuvre"] == "bow") & (paper["controller"] == "smc"))]
    impr = tables.improvements(tables.averages(no_bow_smc), "smc")
    assert list(impr["manoeuvre"]) == ["straight", "circular"]


def test_printed_values_that_differ_by_more_than_rounding(paper: pd.DataFrame) -> None:
    printed = tables.read_printed(EXAMPLE / "printed.csv")
    result = tables.compare_printed(paper, printed, "smc")
    assert len(result) == 60
    bad = result[~result["consistent"]]
    assert sorted(zip(bad["table"], bad["manoeuvre"], bad["metric"], bad["quantity"],
                      strict=True)) == [
        ("Table 4 Average", "circular", "rms_e_theta_deg", "average"),  # 13.3467 printed 13.34
        ("Table 6", "straight", "rms_e_theta_deg", "average"),  # 4.68 printed 4.71
        ("Table 7", "circular", "rms_e_theta_deg", "average"),  # 13.3467 printed 13.34
        ("Table 7", "straight", "rms_e_theta_deg", "improvement_pct"),  # ~47.2 printed 47.56
    ]
    pct = bad[bad["quantity"] == "improvement_pct"].iloc[0]
    assert pct["computed"] == pytest.approx(47.151, abs=1e-3)
    assert pct["low"] < pct["computed"] < pct["high"] < 47.555


def test_rounding_allowances(paper: pd.DataFrame) -> None:
    rows = pd.DataFrame([
        # 4.68 printed with one decimal: within rounding
        ["T", "straight", "smc", "rms_e_theta_deg", "average", "4.7"],
        # 27.904 from full precision; 27.91 from the 2-decimal averages 15.55 and 11.21
        ["T", "straight", "smc-ss", "mean_dis_cm", "improvement_pct", "27.91"],
        ["T", "straight", "smc-ss", "mean_dis_cm", "improvement_pct", "28.1"],
        ["T", "zigzag", "smc", "mean_dis_cm", "average", "1.0"],  # nothing to compare with
    ], columns=list(tables.PRINTED_COLUMNS))
    result = tables.compare_printed(paper, rows, "smc")
    assert list(result["consistent"]) == [True, True, False, False]
    with pytest.raises(DataError, match=r"unknown metrics: nope"):
        tables.compare_printed(paper, rows.assign(metric="nope"), "smc")


@pytest.mark.parametrize(("text", "match"), [
    ("table,manoeuvre,controller,metric,quantity\n", r"missing columns: printed"),
    ("table,manoeuvre,controller,metric,quantity,printed\nT,straight,smc,mean_dis_cm,mean,1\n",
     r"line 2: quantity must be average or improvement_pct, got 'mean'"),
    ("table,manoeuvre,controller,metric,quantity,printed\nT,straight,smc,mean_dis_cm,average,x\n",
     r"line 2: printed: not a number: 'x'"),
])
def test_bad_printed_files(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "printed.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=match):
        tables.read_printed(path)


def test_trials_table_layout(paper: pd.DataFrame) -> None:
    table = tables.trials_table(paper, "straight")
    assert table.name == "trials_straight"
    assert [label for label, _ in table.rows] == ["1", "2", "3", "Average"]
    assert table.rows[0][1] == ("14.83, 10.45", "27.04, 19.37", "3.38, 1.82", "4.54, 2.31")
    assert table.rows[3][1] == ("15.55, 11.21", "26.89, 21.03", "3.65, 1.84", "4.68, 2.47")
    assert table.groups == (("SMC, SMC-SS", 4),)
    assert table.caption.startswith("Performance of SMC and SMC-SS controllers tracking the "
                                    "straight-line trajectory on grass terrain.")


def test_trials_table_marks_a_missing_run(paper: pd.DataFrame) -> None:
    table = tables.trials_table(paper[paper["run"] != "paper-bow-smc-ss-2"], "bow")
    assert table.rows[1] == ("2", ("10.32, –", "14.66, –", "21.51, –", "35.13, –"))
    assert table.rows[2][1][0] == "9.74, 6.83"


def test_averages_tables_6_and_7(paper: pd.DataFrame) -> None:
    t6 = tables.averages_table(paper, "smc")
    assert t6.rows[0] == ("Straight-line", ("15.55", "26.89", "3.65", "4.68"))
    t7 = tables.averages_table(paper, "smc-ss", baseline="smc")
    assert t7.rows[0] == ("Straight-line", (
        "11.21, +27.90", "21.03, +21.79", "1.84, +49.54", "2.47, +47.15"))
    assert t7.columns[0].md == "M *dis*, (%)"
    with pytest.raises(DataError, match=r"no runs of controller 'pid'"):
        tables.averages_table(paper, "pid")
    with pytest.raises(DataError, match=r"no runs of manoeuvre 'zigzag'"):
        tables.trials_table(paper, "zigzag")


def test_markdown_rendering(paper: pd.DataFrame) -> None:
    md = tables.to_markdown(tables.trials_table(paper, "bow"))
    lines = md.splitlines()
    assert lines[2] == "| Trial | SMC, SMC-SS |  |  |  |"
    assert lines[3] == "|---|---|---|---|---|"
    assert lines[4] == "| | **M *dis*** | **RMS *dis*** | **M \\|eθ\\|** | **RMS eθ** |"
    assert lines[-1] == "| **Average** | 9.74, 7.07 | 13.81, 10.17 | 20.79, 18.52 | 35.70, 32.17 |"


def test_latex_rendering(paper: pd.DataFrame) -> None:
    tex = tables.to_latex(tables.averages_table(paper, "smc-ss", baseline="smc"))
    assert r"\begin{tabular}{lcccc}" in tex
    assert r"& \multicolumn{4}{c}{SMC-SS} \\" in tex
    assert r"M $dis$, (\%)" in tex
    assert r"Bow-shape & 7.07, +27.41 & 10.17, +26.36 & 18.52, +10.92 & 32.17, +9.90 \\" in tex
    assert r"\caption{The average performance of the SMC-SS controller" in tex
    assert "(\\%) indicates" in tex


def test_latex_marks_the_average_row_and_escapes(paper: pd.DataFrame) -> None:
    tex = tables.to_latex(tables.trials_table(paper, "circular"))
    lines = tex.splitlines()
    assert lines[lines.index(next(x for x in lines if x.startswith("Average"))) - 1] == r"\midrule"
    assert tables._tex_escape("50% a_b & c ↑") == r"50\% a\_b \& c $\uparrow$"


def test_estimator_table_layout() -> None:
    summary = pd.DataFrame([
        {"estimator": "learned", "manoeuvre": "straight", "runs": 2, "slip_n": 10,
         "slip_mae_pct": 1.0, "slip_smape_pct": 2.0, "slip_f1_pct": 3.0, "skid_n": 0,
         "skid_mae_mmps": math.nan, "skid_smape_pct": math.nan, "skid_acc_pct": math.nan},
        {"estimator": "learned", "manoeuvre": "all", "runs": 8, "slip_n": 40,
         "slip_mae_pct": 7.06, "slip_smape_pct": 15.74, "slip_f1_pct": 87.01, "skid_n": 0,
         "skid_mae_mmps": math.nan, "skid_smape_pct": math.nan, "skid_acc_pct": math.nan},
    ])
    table = tables.estimator_table(summary, "slip", {"learned": "CNN-LSTM-AE"})
    assert table.rows == (("CNN-LSTM-AE", ("7.06", "15.74", "87.01")),)
    assert table.groups == (("Regression", 2), ("Classification", 1))
    assert "over 8 runs" in table.caption
    with pytest.raises(DataError, match=r"no run logged both the actual and the estimated skid"):
        tables.estimator_table(summary, "skid")


@pytest.mark.parametrize(("value", "decimals", "sign", "text"), [
    ((32.42 + 31.91) / 2, 2, False, "32.17"), (4.680000000000001, 2, False, "4.68"),
    (-0.005, 2, True, "-0.01"), (9.9, 0, True, "+10"), (math.nan, 2, False, "–"),
])
def test_cell_rounding(value: float, decimals: int, sign: bool, text: str) -> None:
    assert tables._fmt(value, decimals, sign) == text


def test_write_table(tmp_path: Path, paper: pd.DataFrame) -> None:
    paths = tables.write_table(tables.trials_table(paper, "straight"), tmp_path)
    assert [p.name for p in paths] == ["trials_straight.csv", "trials_straight.md",
                                       "trials_straight.tex"]
    assert tables.write_table(tables.averages_table(paper, "smc"), tmp_path, ["md"]) == [
        tmp_path / "averages_smc.md"]
    with pytest.raises(ValueError, match=r"unknown table format 'html'"):
        tables.write_table(tables.averages_table(paper, "smc"), tmp_path, ["html"])
    csv = pd.read_csv(paths[0], index_col=0)
    assert csv.columns[0] == "SMC, SMC-SS: M dis (cm)"
    assert csv.loc["Average", "SMC, SMC-SS: RMS e_theta (deg)"] == "4.68, 2.47"


def test_paper_tables_choose_what_the_data_support(paper: pd.DataFrame) -> None:
    names = [t.name for t in tables.paper_tables(paper, None, "smc")]
    assert names == ["trials_straight", "trials_circular", "trials_bow", "averages_smc",
                     "averages_smc-ss"]
    no_values = paper.assign(**{m: math.nan for m in tables.PAPER_METRICS})
    assert [t.name for t in tables.paper_tables(no_values)] == ["averages_smc",
                                                                "averages_smc-ss"]


def test_orders_and_titles() -> None:
    assert tables.ordered_manoeuvres(["zz", "bow", "straight", "bow"]) == ["straight", "bow", "zz"]
    assert tables.ordered_controllers(["pid", "smc-ss", "smc"]) == ["smc", "smc-ss", "pid"]
    assert tables.controller_title("pid") == "PID"
    assert tables.manoeuvre_title("bow") == "Bow-shape"
    assert tables.improvement_column("convergence_time_s") == "convergence_time_impr_pct"
    assert math.isnan(tables.improvement_pct(0.0, 1.0))
