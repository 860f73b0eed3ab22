"""``ssmr stats`` as a user runs it: the paper's Table 8 from its own trials, the framing
written next to the result, and inputs that cannot be tested."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from .test_evaluate import EXAMPLE, run_cli, write_config

TRIALS = EXAMPLE / "paper-trials.csv"


def test_paper_table8(tmp_path: Path) -> None:
    out = tmp_path / "t8"
    r = run_cli("stats", str(EXAMPLE / "stats.yaml"), "-o", str(out))
    assert r.exit_code == 0, r.output
    assert ("framing: blocks: 3 manoeuvre averages (straight; circular; bow) x 2 metric(s) "
            "(mean_dis_cm, rms_dis_cm) = 6 blocks") in r.stdout
    table8 = pd.read_csv(out / "table8.csv", dtype=str)
    assert table8.to_dict("records") == [
        {"Controller": "SMC vs SMC-SS", "FAR": "0.0333 (R)", "Post hoc Finner test": "0.00395"}]
    far = pd.read_csv(out / "far.csv").iloc[0]
    assert far["p_value"] == pytest.approx(0.033277, abs=1e-6) and far["n_blocks"] == 6
    finner = pd.read_csv(out / "finner.csv")
    assert finner["p_finner"].round(4).tolist() == [0.0039, 0.0039]
    blocks = pd.read_csv(out / "blocks.csv")
    assert list(blocks.columns) == ["block", "smc", "smc-ss"] and len(blocks) == 6
    framing = (out / "framing.txt").read_text()
    assert framing.splitlines()[1] == r.stdout.splitlines()[1]
    # the post hoc files hold the wrappers' values for these blocks (which tests/analysis/
    # test_posthoc.py checks against the textbook formulas)
    from ssmr_cli.analysis import stats

    matrix = blocks.set_index("block")
    for name, fn in (("nemenyi", stats.nemenyi), ("conover", stats.conover)):
        written = pd.read_csv(out / f"{name}.csv", index_col=0)
        assert list(written.columns) == ["smc", "smc-ss"]
        np.testing.assert_allclose(written.to_numpy(), fn(matrix).to_numpy(), rtol=1e-6)
    assert "note: every block ranks the controllers the same way" in framing


def test_trial_blocks(tmp_path: Path) -> None:
    cfg = write_config(tmp_path, f"metrics_csv: [{TRIALS}]\nmetrics: [mean_dis_cm]\n"
                                 "blocks: trial\ncontrol: smc\n", "stats.yaml")
    r = run_cli("stats", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 0, r.output
    assert "= 8 blocks" in r.stdout
    finner = pd.read_csv(tmp_path / "out" / "finner.csv")
    assert finner.loc[0, "comparison"] == "smc vs smc-ss"
    assert finner.loc[0, "p_finner"] == pytest.approx(0.00078, rel=0.01)


def _trials_without(tmp_path: Path, run: str) -> Path:
    frame = pd.read_csv(TRIALS)
    path = tmp_path / "trials.csv"
    frame[frame["run"] != run].to_csv(path, index=False)
    return path


@pytest.mark.parametrize(("extra", "match"), [
    ("blocks: trial\n", "block bow/trial 2/mean_dis_cm, smc-ss"),  # a missing pair is NaN
    ("controllers: [smc]\n", "need at least 2 controllers to compare, got 1 (smc)"),
    ("blocks: all\nmetrics: [mean_dis_cm]\n", "need at least 2 blocks, got 1"),
    # a name the data do not have: the error names the config and the field it was set in
    ("metrics: [mean_dis]\n", "stats.yaml: metrics: unknown metrics: mean_dis (per-run "
                              "metrics: mean_dis_cm, "),
    ("controllers: [smc, pid]\n", "stats.yaml: controllers: no runs of controller(s): pid "
                                  "(present: smc, smc-ss)"),
    ("manoeuvres: [zigzag]\n", "stats.yaml: manoeuvres: no runs of manoeuvre(s): zigzag"),
    ("control: pid\n", "stats.yaml: control: control 'pid' is not one of smc, smc-ss"),
])
def test_untestable_inputs(tmp_path: Path, extra: str, match: str) -> None:
    trials = _trials_without(tmp_path, "paper-bow-smc-ss-2")
    cfg = write_config(tmp_path, f"metrics_csv: [{trials.name}]\n{extra}", "stats.yaml")
    r = run_cli("stats", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 3
    assert match in r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("text", "match"), [
    (f"metrics_csv: [{TRIALS}]\nblocks: weekly\n", "stats.yaml: blocks: Input should be"),
    ("metrics: [mean_dis_cm]\n", "stats.yaml: metrics_csv: required field is missing"),
    (f"metrics_csv: [{TRIALS}]\nalpha: 2\n", "stats.yaml: alpha: Input should be less than 1"),
    (f"metrics_csv: [{TRIALS}]\nposthoc: [tukey]\n", "stats.yaml: posthoc[0]: Input should be"),
    # checked when the config is read, not as a statsmodels traceback after the tests ran
    (f"metrics_csv: [{TRIALS}]\nposthoc: [conover]\nconover_p_adjust: bogus\n",
     "stats.yaml: conover_p_adjust: Input should be 'bonferroni', 'sidak', 'holm-sidak', "
     "'holm', 'simes-hochberg', 'hommel', 'fdr_bh', 'fdr_by', 'fdr_tsbh', 'fdr_tsbky' or "
     "'fdr_gbs'"),
])
def test_config_errors(tmp_path: Path, text: str, match: str) -> None:
    r = run_cli("stats", str(write_config(tmp_path, text, "stats.yaml")), "-o",
                str(tmp_path / "out"))
    assert r.exit_code == 2
    assert match in r.stderr


def test_missing_metrics_csv_names_the_field(tmp_path: Path) -> None:
    cfg = write_config(tmp_path, f"metrics_csv: [{TRIALS}, absent.csv]\n", "stats.yaml")
    r = run_cli("stats", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 3
    assert (f"error: {cfg}: metrics_csv[1]: {tmp_path / 'absent.csv'}: metrics CSV not found"
            in r.stderr)
    assert not (tmp_path / "out").exists()


def test_conover_p_adjust(tmp_path: Path) -> None:
    cfg = write_config(tmp_path, f"metrics_csv: [{TRIALS}]\nblocks: trial\nposthoc: [conover]\n"
                                 "conover_p_adjust: holm\n", "stats.yaml")
    r = run_cli("stats", str(cfg), "-o", str(tmp_path / "out"))
    assert r.exit_code == 0, r.output
    from ssmr_cli.analysis import stats

    blocks = pd.read_csv(tmp_path / "out" / "blocks.csv").set_index("block")
    written = pd.read_csv(tmp_path / "out" / "conover.csv", index_col=0)
    np.testing.assert_allclose(written.to_numpy(), stats.conover(blocks, "holm").to_numpy(),
                               rtol=1e-6)


def test_help_shows_an_example() -> None:
    r = run_cli("stats", "--help")
    assert r.exit_code == 0 and "ssmr stats examples/paper-tables/stats.yaml" in r.stdout
