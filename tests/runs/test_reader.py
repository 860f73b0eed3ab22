"""Run folders: loading, validation messages that name the run, finding runs by path/glob."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ssmr_cli.errors import DataError
from ssmr_cli.runs.reader import (
    find_runs,
    is_run_folder,
    load_run,
    load_runs,
    read_log,
    run_labels,
)
from ssmr_cli.runs.schema import BASE_COLUMNS, TRACKING_COLUMNS

META = "name: r1\nmanoeuvre: straight\ncontroller: smc-ss\ntrial: 2\nended: completed\n"


def make_run(folder: Path, meta: str = META, rows: int = 3, columns: tuple[str, ...] = BASE_COLUMNS,
             cell: str = "0.5") -> Path:
    """A run folder whose log has ``rows`` rows of ``cell`` (t_s = row index); the optional
    estimate columns are left empty."""
    folder.mkdir(parents=True)
    (folder / "run.yaml").write_text(meta, encoding="utf-8")
    lines = [",".join(columns)]
    for i in range(rows):
        values = [str(i) if c == "t_s" else "" if c.endswith("_hat") or c.endswith("hat_mps")
                  else cell for c in columns]
        lines.append(",".join(values))
    (folder / "log.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return folder


def test_load_run_reads_meta_and_log(tmp_path: Path) -> None:
    run = load_run(make_run(tmp_path / "a"), required=TRACKING_COLUMNS)
    assert (run.name, run.manoeuvre, run.controller, run.trial) == ("r1", "straight", "smc-ss", 2)
    assert list(run.log.columns) == list(BASE_COLUMNS)
    np.testing.assert_allclose(run.log["t_s"], [0.0, 1.0, 2.0])
    assert run.log["s_v_hat"].isna().all()  # empty optional fields are NaN
    np.testing.assert_allclose(run.log["dis_m"], 0.5)


def test_columns_limits_what_is_read(tmp_path: Path) -> None:
    run = load_run(make_run(tmp_path / "a"), required=("t_s",),
                   columns=("dis_m", "not_in_this_log"))
    assert list(run.log.columns) == ["t_s", "dis_m"]


def test_name_falls_back_to_folder(tmp_path: Path) -> None:
    run = load_run(make_run(tmp_path / "folder-name", meta="manoeuvre: bow\n"))
    assert run.name == "folder-name"


@pytest.mark.parametrize(
    ("setup", "match"),
    [
        (lambda p: None, r"a: not a run folder \(no such folder\)"),
        (lambda p: p.mkdir(), r"a: not a run folder \(no run.yaml\)"),
        (lambda p: (p.mkdir(), (p / "run.yaml").write_text("- a\n- b\n")),
         r"a: run.yaml: expected a mapping of keys to values, got list"),
        (lambda p: (p.mkdir(), (p / "run.yaml").write_text("a: [1,\n")),
         r"a: run.yaml: not valid YAML"),
        (lambda p: (p.mkdir(), (p / "run.yaml").write_text(META)),
         r"a: not a run folder \(no log.csv\)"),
    ],
)
def test_not_a_run(tmp_path: Path, setup, match: str) -> None:
    folder = tmp_path / "a"
    setup(folder)
    with pytest.raises(DataError, match=match):
        load_run(folder)


def test_missing_columns_are_named(tmp_path: Path) -> None:
    folder = make_run(tmp_path / "a", columns=("t_s", "e_x_m", "e_y_m"))
    with pytest.raises(DataError, match=r"a: log.csv: missing columns: e_theta_rad, dis_m"):
        load_run(folder, required=TRACKING_COLUMNS)


def test_non_numeric_value_is_located(tmp_path: Path) -> None:
    folder = make_run(tmp_path / "a", cell="oops")
    with pytest.raises(DataError, match=r"column e_x_m: non-numeric value 'oops' on line 2"):
        load_run(folder, required=TRACKING_COLUMNS)


def set_cell(folder: Path, line: int, column: str, value: str) -> None:
    """Put ``value`` into ``column`` on (1-based) ``line`` of the folder's log.csv."""
    text = (folder / "log.csv").read_text().splitlines()
    row = text[line - 1].split(",")
    row[text[0].split(",").index(column)] = value
    text[line - 1] = ",".join(row)
    (folder / "log.csv").write_text("\n".join(text) + "\n")


def test_empty_required_value_is_located(tmp_path: Path) -> None:
    folder = make_run(tmp_path / "a")
    set_cell(folder, 3, "dis_m", "")
    with pytest.raises(DataError, match=r"column dis_m: 1 empty value\(s\), first on line 3"):
        load_run(folder, required=TRACKING_COLUMNS)


@pytest.mark.parametrize(("content", "match"), [
    ("", r"log.csv: not a CSV log"),
    (",".join(BASE_COLUMNS) + "\n", r"log.csv: has a header but no rows"),
])
def test_empty_logs(tmp_path: Path, content: str, match: str) -> None:
    folder = make_run(tmp_path / "a")
    (folder / "log.csv").write_text(content)
    with pytest.raises(DataError, match=match):
        read_log(folder)


@pytest.mark.parametrize(("meta", "prop", "match"), [
    ("name: x\n", "manoeuvre", r"run.yaml: manoeuvre: required key is missing or empty"),
    ("controller: ''\n", "controller", r"controller: required key is missing or empty"),
    ("trial: two\n", "trial", r"trial: expected an integer, got 'two'"),
    ("trial: true\n", "trial", r"trial: expected an integer, got True"),
    ("manoeuvre: [a]\n", "manoeuvre", r"manoeuvre: expected text, got list"),
])
def test_meta_values_are_checked(tmp_path: Path, meta: str, prop: str, match: str) -> None:
    run = load_run(make_run(tmp_path / "a", meta=meta))
    with pytest.raises(DataError, match=match):
        getattr(run, prop)


def test_trial_as_text_digits(tmp_path: Path) -> None:
    assert load_run(make_run(tmp_path / "a", meta="trial: '3'\n")).trial == 3


def test_find_runs_globs_keep_runs_only(tmp_path: Path) -> None:
    for name in ("b", "a", "c"):
        make_run(tmp_path / "runs" / name)
    (tmp_path / "runs" / "evaluate-x").mkdir()  # a result folder, not a run
    (tmp_path / "runs" / "README.md").write_text("output only\n")
    found = find_runs(["runs/*"], base=tmp_path)
    assert [p.name for p in found] == ["a", "b", "c"]
    assert all(is_run_folder(p) for p in found)


def test_find_runs_order_and_repeats(tmp_path: Path) -> None:
    for name in ("a", "b"):
        make_run(tmp_path / name)
    found = find_runs([tmp_path / "b", "*", "a"], base=tmp_path)
    assert [p.name for p in found] == ["b", "a"]


def test_find_runs_recursive_glob(tmp_path: Path) -> None:
    make_run(tmp_path / "x" / "deep" / "r")
    assert [p.name for p in find_runs(["**/r"], base=tmp_path)] == ["r"]


def test_find_runs_keeps_plain_non_run_paths_for_load_to_explain(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    [folder] = find_runs(["empty"], base=tmp_path)
    with pytest.raises(DataError, match=r"empty: not a run folder \(no run.yaml\)"):
        load_run(folder)


@pytest.mark.parametrize(("pattern", "match"), [
    ("nothing-*", r"nothing-\*: matches no run folder"),
    ("missing", r"missing: no such run folder"),
])
def test_find_runs_errors(tmp_path: Path, pattern: str, match: str) -> None:
    with pytest.raises(DataError, match=match):
        find_runs([pattern], base=tmp_path)


def test_load_runs_collects_errors(tmp_path: Path) -> None:
    good = make_run(tmp_path / "good")
    (tmp_path / "bad").mkdir()
    runs, errors = load_runs([good, tmp_path / "bad"])
    assert [r.name for r in runs] == ["r1"]
    assert len(errors) == 1 and "bad: not a run folder" in str(errors[0])


def test_text_in_an_optional_numeric_column_is_an_error_not_a_nan(tmp_path: Path) -> None:
    """Optional schema columns may be empty, but text there is a located error (it used to
    become NaN in evaluate and a traceback in training and plotting)."""
    folder = make_run(tmp_path / "a")
    set_cell(folder, 4, "gyro_z_radps", "abc")
    with pytest.raises(DataError, match=r"column gyro_z_radps: non-numeric value 'abc' on line 4"):
        load_run(folder, required=TRACKING_COLUMNS)
    run = load_run(folder, required=TRACKING_COLUMNS, columns=("dis_m",))  # not read: fine
    assert "gyro_z_radps" not in run.log.columns


def test_run_labels_are_names_made_unique_by_as_few_parents_as_needed(tmp_path: Path) -> None:
    a, b, c = tmp_path / "a" / "x" / "run-1", tmp_path / "b" / "x" / "run-1", tmp_path / "run-2"
    assert run_labels([a, c]) == ["run-1", "run-2"]
    assert run_labels([a, b, c]) == ["a/x/run-1", "b/x/run-1", "run-2"]
    assert run_labels([a, a / ".." / "run-1"]) == ["run-1", "run-1"]  # one folder, one label
    assert run_labels([]) == []
