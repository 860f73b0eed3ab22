"""``ssmr train``: a tiny end-to-end run and the exit codes of bad input."""

from __future__ import annotations

import re
from pathlib import Path

import torch
import yaml
from typer.testing import CliRunner

from ssmr_cli.cli.main import app
from ssmr_cli.estimation.checkpoint import load_checkpoint
from tests.estimation.synth import synth_log, write_run

torch.set_num_threads(1)
runner = CliRunner()


def _config(tmp_path: Path, **extra: object) -> Path:
    cfg = {"robot": "pioneer-3at", "window": 20, "epochs": 1, "max_train_windows": 64,
           "data": {"train": [str(tmp_path / "run-0")], "test": [str(tmp_path / "run-1")]},
           "out": {"checkpoint": str(tmp_path / "out" / "m.pt"),
                   "metrics_csv": str(tmp_path / "out" / "m.csv")}, **extra}
    path = tmp_path / "train.yaml"
    path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    return path


def test_train_writes_checkpoint_and_metrics(tmp_path: Path) -> None:
    for i in range(2):
        write_run(tmp_path / f"run-{i}", synth_log(150, seed=i))
    res = runner.invoke(app, ["train", str(_config(tmp_path)), "-q"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "out" / "m.pt").is_file()
    assert (tmp_path / "out" / "m.csv").read_text().startswith("split,model,n_windows,mae")
    assert "checkpoint:" in res.output and "test  slip" in res.output


def test_train_an_ensemble_prints_each_members_fit(tmp_path: Path) -> None:
    for i in range(2):
        write_run(tmp_path / f"run-{i}", synth_log(150, seed=i))
    res = runner.invoke(app, ["train", str(_config(tmp_path)), "-q", "--members", "2"])
    assert res.exit_code == 0, res.output
    for line in ("slip member 0: 1 epochs", "skid member 0: 1 epochs", "slip member 1: 1 epochs",
                 "skid member 1: 1 epochs"):
        assert line in res.output, res.output
    assert "network-member-1" in res.output
    assert load_checkpoint(tmp_path / "out" / "m.pt").members == 2


def test_train_with_several_seeds_prints_and_writes_their_spread(tmp_path: Path) -> None:
    for i in range(2):
        write_run(tmp_path / f"run-{i}", synth_log(150, seed=i))
    res = runner.invoke(app, ["train", str(_config(tmp_path, seeds=[0, 1])), "-q"])
    assert res.exit_code == 0, res.output
    assert "over the training seeds:" in res.output
    assert f"spread over the seeds: {tmp_path / 'out' / 'm-seeds-summary.csv'}" in res.output
    head = (tmp_path / "out" / "m-seeds-summary.csv").read_text().splitlines()[0]
    assert head.startswith("split,model,predictor,run,seeds,n_windows,mae_unit,mae_mean,mae_std")


def test_seed_option_trains_that_seed_alone(tmp_path: Path) -> None:
    """--seed N (e.g. an ensemble's second model) overrides the config's seeds list: one model,
    trained and recorded with seed N, no spread CSVs."""
    for i in range(2):
        write_run(tmp_path / f"run-{i}", synth_log(150, seed=i))
    cfg = _config(tmp_path, seeds=[0, 1])
    res = runner.invoke(app, ["train", str(cfg), "-q", "--seed", "1",
                              "--checkpoint", str(tmp_path / "s1" / "m.pt"),
                              "--metrics-csv", str(tmp_path / "s1" / "m.csv")])
    assert res.exit_code == 0, res.output
    assert "over the training seeds:" not in res.output
    assert not (tmp_path / "s1" / "m-seeds-summary.csv").exists()
    assert load_checkpoint(tmp_path / "s1" / "m.pt").extra["train_config"]["seed"] == 1
    res0 = runner.invoke(app, ["train", str(cfg), "-q", "--seed", "0"])
    assert res0.exit_code == 0, res0.output
    w0 = load_checkpoint(tmp_path / "out" / "m.pt").slip.state_dict()
    w1 = load_checkpoint(tmp_path / "s1" / "m.pt").slip.state_dict()
    assert any(not torch.equal(w0[k], w1[k]) for k in w0)


def test_unknown_key_is_exit_2_naming_the_field(tmp_path: Path) -> None:
    res = runner.invoke(app, ["train", str(_config(tmp_path, epochz=3))])
    assert res.exit_code == 2
    assert "train.yaml: epochz: unknown key" in res.output


def test_missing_run_is_exit_3(tmp_path: Path) -> None:
    res = runner.invoke(app, ["train", str(_config(tmp_path))])
    assert res.exit_code == 3
    assert "data.train:" in res.output and "no such run folder" in res.output


def test_help_has_an_example() -> None:
    res = runner.invoke(app, ["train", "--help"])
    assert res.exit_code == 0
    assert "configs/train/warthog.yaml" in res.output


def test_train_imports_drive_csvs_then_cross_validates(tmp_path: Path) -> None:
    from tests.interchange.test_warthog import drive_frame

    imports = []
    for i, slip in enumerate((0.05, 0.15)):
        csv = tmp_path / f"drive-{i}.csv.gz"
        drive_frame(seconds=20.0, slip=slip).to_csv(csv, index=False, compression="gzip")
        imports.append({"csv": str(csv), "out": str(tmp_path / "imp" / f"run-{i}"),
                        "terrain": "grass"})
    cfg = {"robot": "warthog", "window": 20, "epochs": 1, "max_train_windows": 64,
           "cross_validation": "leave-one-run-out", "baselines": ["constants"],
           "slip_min_speed_mps": 0.2,
           "data": {"imports": imports, "train": [str(tmp_path / "imp" / "run-*")]},
           "out": {"metrics_csv": str(tmp_path / "out" / "cv.csv")}}
    path = tmp_path / "cv.yaml"
    path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    res = runner.invoke(app, ["train", str(path), "-q"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "imp" / "run-1" / "log.csv").is_file()
    assert yaml.safe_load((tmp_path / "imp" / "run-0" / "run.yaml").read_text())["terrain"] \
        == "grass"
    assert "train-mean" in res.output and "summary:" in res.output
    # one line per finished fold, even with -q: the networks' and the best baseline's MAE
    folds = [ln for ln in res.output.splitlines() if ln.startswith("fold ")]
    assert [ln.split(":")[0] for ln in folds] == ["fold 1/2 (run-0)", "fold 2/2 (run-1)"]
    assert all(re.search(r"slip \d+\.\d\d pp \(best baseline (train-mean|train-median|"
                         r"test-mean) \d+\.\d\d\), skid \d+\.\d\d mm/s", ln) for ln in folds), folds
    assert (tmp_path / "out" / "cv-summary.csv").is_file()
    # a deep ensemble: the fold line gives the mean's MAE, its members' range apart from
    # the baselines
    ens = {**cfg, "members": 2, "out": {"metrics_csv": str(tmp_path / "out" / "ens.csv")}}
    path.write_text(yaml.safe_dump(ens), encoding="utf-8")
    res = runner.invoke(app, ["train", str(path), "-q"])
    assert res.exit_code == 0, res.output
    folds = [ln for ln in res.output.splitlines() if ln.startswith("fold ")]
    assert len(folds) == 2 and all(re.search(
        r"slip \d+\.\d\d pp \(its 2 members alone \d+\.\d\d to \d+\.\d\d; best baseline "
        r"(train-mean|train-median|test-mean) \d+\.\d\d\)", ln) for ln in folds), folds
    # an import that fails names its entry
    imports[1]["csv"] = str(tmp_path / "missing.csv.gz")
    path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    res = runner.invoke(app, ["train", str(path), "-q"])
    assert res.exit_code != 0 and "data.imports[1]:" in res.output


def test_train_never_writes_over_a_log_it_reads_even_with_overwrite(tmp_path: Path) -> None:
    for i in range(2):
        write_run(tmp_path / f"run-{i}", synth_log(150, seed=i))
    log = tmp_path / "run-0" / "log.csv"
    before = log.read_bytes()
    res = runner.invoke(app, ["train", str(_config(tmp_path)), "-q", "--overwrite",
                              "--checkpoint", str(log)])
    assert res.exit_code == 2, res.output
    assert res.output.strip().splitlines() == [
        f"error: out.checkpoint: {log} is a file this command reads ({log}); it never writes "
        "over its own input: choose another output"]
    assert log.read_bytes() == before
    assert not (tmp_path / "out").exists()


def test_train_refuses_the_package_folder_unless_asked(tmp_path: Path) -> None:
    from ssmr_cli.runs.guard import PACKAGE_DIR

    for i in range(2):
        write_run(tmp_path / f"run-{i}", synth_log(150, seed=i))
    shipped = PACKAGE_DIR / "estimation" / "checkpoints" / "pioneer-3at.pt"
    before = shipped.read_bytes()
    res = runner.invoke(app, ["train", str(_config(tmp_path)), "-q", "--overwrite",
                              "--checkpoint", str(shipped)])
    assert res.exit_code == 2, res.output
    (line,) = res.output.strip().splitlines()
    assert line.startswith(f"error: out.checkpoint: {shipped} is inside the ssmr package")
    assert line.endswith("pass --allow-package-write if you mean it")
    assert shipped.read_bytes() == before
    # asked explicitly, it may (into a scratch name, removed again)
    scratch = PACKAGE_DIR / "estimation" / "checkpoints" / "test-scratch-allowed.pt"
    try:
        res = runner.invoke(app, ["train", str(_config(tmp_path)), "-q",
                                  "--checkpoint", str(scratch), "--allow-package-write"])
        assert res.exit_code == 0, res.output
        assert scratch.is_file()
    finally:
        scratch.unlink(missing_ok=True)


def test_training_on_columns_that_never_vary_warns_naming_them(tmp_path: Path) -> None:
    for i in range(2):
        log = synth_log(150, seed=i)
        log["acc_y_mps2"] = 0.0  # a sensor axis not logged: all constant
        log["gyro_x_radps"] = 0.25
        write_run(tmp_path / f"run-{i}", log)
    res = runner.invoke(app, ["train", str(_config(tmp_path)), "-q"])
    assert res.exit_code == 0, res.output
    warned = [line for line in res.output.splitlines() if line.startswith("warning:")]
    assert warned == [
        f"warning: {m} model: the training data's gyro_x_radps, acc_y_mps2 never vary (all "
        "constant: a sensor not logged?); the model learns nothing from them"
        for m in ("slip", "skid")]
    assert (tmp_path / "out" / "m.pt").is_file()


def test_training_on_varied_columns_does_not_warn(tmp_path: Path) -> None:
    for i in range(2):
        write_run(tmp_path / f"run-{i}", synth_log(150, seed=i))
    res = runner.invoke(app, ["train", str(_config(tmp_path)), "-q"])
    assert res.exit_code == 0 and "warning:" not in res.output, res.output
