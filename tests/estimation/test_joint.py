"""Joint training (``data.extra_train`` and ``data.extra_share``): runs whose windows join the
networks' training, of a plain training and of every fold of a cross-validation, but that are
never a fold, never validate and are never tested; ``extra_share`` of the networks' training
windows come from them; the scalers, baselines and the OOD fit stay the real runs'; a glob
that finds nothing or an extra run that is also a data run is one clear error; without the
field a training is what it was."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from pydantic import ValidationError

import ssmr_cli.estimation.train as train_mod
from ssmr_cli.config.train import DataConfig, OutputConfig, TrainConfig
from ssmr_cli.errors import ConfigError, DataError
from ssmr_cli.estimation.checkpoint import load_checkpoint
from ssmr_cli.estimation.dataset import build_windows, load_run_rows
from ssmr_cli.estimation.train import (
    load_train_config,
    run_cross_validation,
    run_training,
    window_sets,
)
from ssmr_cli.model.geometry import PIONEER_3AT

from .synth import synth_log, write_run

torch.set_num_threads(1)


def _runs(root: Path) -> None:
    """Three short "real" runs and two longer "simulated" ones (other seeds)."""
    for i in range(3):
        if not (root / "runs" / f"real-{i}").exists():
            write_run(root / "runs" / f"real-{i}", synth_log(150, seed=i))
    for i in range(2):
        if not (root / "sim" / f"sim-{i}").exists():
            write_run(root / "sim" / f"sim-{i}", synth_log(300, seed=10 + i))


def _yaml(root: Path, name: str, data: dict[str, Any], **extra: object) -> Path:
    """A training config in ``root`` (its paths relative to it): real-0/1 train (their tails
    validate), real-2 tests."""
    _runs(root)
    cfg = {"data": {"train": ["runs/real-0", "runs/real-1"], "test": ["runs/real-2"], **data},
           "window": 20, "epochs": 1, "baselines": ["constants", "ridge"],
           "out": {"checkpoint": f"{name}.pt", "metrics_csv": f"{name}.csv"}, **extra}
    path = root / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    return path


def test_the_extra_runs_join_every_folds_training_and_are_never_a_fold(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _runs(tmp_path)
    seen: list[dict[str, Any]] = []
    real_train = train_mod.train_estimators

    def spy(cfg: TrainConfig, train: list[Any], val: list[Any], test: list[Any],
            data_hash: str, progress: Any = None, extra: Any = None) -> Any:
        out = real_train(cfg, train, val, test, data_hash, progress, extra)
        seen.append({"train": {r.name for r in train}, "val": {r.name for r in val},
                     "test": {r.name for r in test},
                     "extra": {r.name for r in extra or []}, "counts": out[3]})
        return out

    monkeypatch.setattr(train_mod, "train_estimators", spy)  # the real function, observed
    cfg = TrainConfig(data=DataConfig(train=[str(tmp_path / "runs" / "real-*")],
                                      extra_train=[str(tmp_path / "sim" / "sim-*")],
                                      extra_share=0.5),
                      out=OutputConfig(metrics_csv=str(tmp_path / "cv.csv")),
                      cross_validation="leave-one-run-out", baselines=["constants"],
                      window=20, epochs=1)
    res = run_cross_validation(cfg)
    reals = {f"real-{i}" for i in range(3)}
    assert [s["test"] for s in seen] == [{f"real-{i}"} for i in range(3)]  # folds: real only
    for s in seen:
        assert s["extra"] == {"sim-0", "sim-1"}  # in every fold's training
        others = reals - s["test"]  # validation: the other real runs' tails, nothing else
        assert s["train"] == {f"{r}[head]" for r in others}
        assert s["val"] == {f"{r}[tail]" for r in others}
        for m in ("slip", "skid"):  # half of the networks' training windows simulated
            assert s["counts"][m]["extra_train"] == s["counts"][m]["train"] > 0
    m = pd.read_csv(tmp_path / "cv.csv")
    assert sorted(set(m["fold"])) == sorted(reals)
    assert not m["run"].str.startswith("sim").any()  # never tested or validated
    assert set(res.summary["predictor"]) == {"network", "train-mean", "train-median",
                                             "test-mean"}


def test_the_share_is_honoured_and_the_scalers_are_the_real_windows(tmp_path: Path) -> None:
    _runs(tmp_path)
    rows = {name: load_run_rows(tmp_path / sub / name, PIONEER_3AT, 10.0, 0.05, 1.0, 0.05, name)
            for sub, name in (("runs", "real-0"), ("runs", "real-1"), ("runs", "real-2"),
                              ("sim", "sim-0"), ("sim", "sim-1"))}
    real, sim = [rows["real-0"], rows["real-1"]], [rows["sim-0"], rows["sim-1"]]
    n_real = len(build_windows(real, "s_v", 10, 20, 10.0))
    n_sim = len(build_windows(sim, "s_v", 10, 20, 10.0))
    assert n_sim > 2 * n_real  # enough simulated windows for every share below

    def sets(share: float, cap: int | None) -> dict[str, Any]:
        cfg = TrainConfig(data=DataConfig(train=["x"], extra_train=["y"], extra_share=share),
                          out=OutputConfig(checkpoint="m.pt", metrics_csv="m.csv"),
                          window=20, max_train_windows=cap)
        return window_sets(cfg, real, [rows["real-2"]], [rows["real-2"]], sim)["slip"]

    # no cap: every real window, and share / (1 - share) times as many simulated ones
    for share in (0.25, 0.5, 2 / 3):
        s = sets(share, None)
        assert len(s["train"]) == n_real
        assert len(s["extra_train"]) == round(n_real * share / (1 - share))
        assert set(s["extra_train"].names) == {"sim-0", "sim-1"}
    # a cap: the real windows get (1 - share) of it, the extra ones the rest
    s = sets(0.25, 80)
    assert (len(s["train"]), len(s["extra_train"])) == (60, 20)
    assert len(np.unique(s["extra_train"].last)) == 20  # drawn without replacement
    # too few simulated windows for the share: refused, never a smaller share silently
    with pytest.raises(DataError, match=r"data\.extra_share: 0\.99 of the slip model's "
                                        r"training windows .* needs \d+ windows"):
        sets(0.99, None)

    plain = run_training(load_train_config(_yaml(tmp_path, "plain", {})))
    joint = run_training(load_train_config(_yaml(tmp_path, "joint", {
        "extra_train": ["sim/sim-*"], "extra_share": 0.5})))
    ck = joint.checkpoint
    assert ck.slip_scaler == plain.checkpoint.slip_scaler  # fitted on the real windows
    assert ck.skid_scaler == plain.checkpoint.skid_scaler
    assert joint.windows["slip"]["extra_train"] == joint.windows["slip"]["train"]
    assert ck.extra["runs"]["extra_train"] == ["sim-0", "sim-1"]  # the checkpoint records them
    assert ck.extra["runs"]["train"] == ["real-0[head]", "real-1[head]"]
    assert ck.extra["train_config"]["data"]["extra_train"] == ["sim/sim-*"]  # as written
    assert ck.extra["train_config"]["data"]["extra_share"] == 0.5
    assert ck.data_sha256 != plain.checkpoint.data_sha256  # the extra runs are data it saw
    assert load_checkpoint(tmp_path / "joint.pt").extra["runs"] == ck.extra["runs"]
    # the baselines and constants: the real windows' (the same rows), the networks not
    key = ["split", "model", "run", "predictor"]
    a, b = plain.metrics.set_index(key), joint.metrics.set_index(key)
    base = [p for p in a.index.get_level_values("predictor").unique() if p != "network"]
    pd.testing.assert_frame_equal(a[a.index.get_level_values("predictor").isin(base)],
                                  b[b.index.get_level_values("predictor").isin(base)])
    assert not np.allclose(a.xs("network", level="predictor")["mae"],
                           b.xs("network", level="predictor")["mae"])
    assert ck.extra["ood_scores"] == plain.checkpoint.extra["ood_scores"]


def test_without_the_field_a_training_is_todays(tmp_path: Path) -> None:
    cfg = load_train_config(_yaml(tmp_path, "plain", {}))
    assert cfg.data.extra_train == [] and cfg.data.extra_share is None
    res = run_training(cfg)
    ck = res.checkpoint
    assert set(ck.extra["runs"]) == {"train", "val", "test"}
    assert all(set(c) == {"train", "val", "test"} for c in res.windows.values())
    assert ck.data_sha256 == train_mod.data_sha256([tmp_path / "runs" / "real-0",
                                                    tmp_path / "runs" / "real-1"])
    again = run_training(load_train_config(_yaml(tmp_path / "b", "plain", {})))
    for name in ("slip", "skid"):
        sa = getattr(ck, name).state_dict()
        sb = getattr(again.checkpoint, name).state_dict()
        assert all(torch.equal(sa[k], sb[k]) for k in sa)


def test_bad_extra_runs_are_one_clear_error(tmp_path: Path) -> None:
    nothing = _yaml(tmp_path, "nothing", {"extra_train": ["sim/nope-*"], "extra_share": 0.5})
    with pytest.raises(DataError, match=r"data\.extra_train: .*sim/nope-\*: matches no run "
                                        r"folder"):
        run_training(load_train_config(nothing))
    assert not (tmp_path / "nothing.pt").exists()
    # from the command line, the same error names the config file too (exit 3: bad data)
    from typer.testing import CliRunner

    from ssmr_cli.cli.main import app

    res = CliRunner().invoke(app, ["train", str(nothing), "-q"])
    assert res.exit_code == 3, res.output
    assert f"{nothing}: data.extra_train: " in res.output
    assert "sim/nope-*: matches no run folder" in res.output
    twice = _yaml(tmp_path, "twice", {"extra_train": ["runs/real-2"], "extra_share": 0.5})
    with pytest.raises(ConfigError, match=r"data\.extra_train: run\(s\) also in data\.train, "
                                          r"data\.val or data\.test .*real-2"):
        run_training(load_train_config(twice))
    cv = TrainConfig(data=DataConfig(train=[str(tmp_path / "runs" / "real-*")],
                                     extra_train=[str(tmp_path / "runs" / "real-1")],
                                     extra_share=0.5),
                     out=OutputConfig(metrics_csv=str(tmp_path / "cv.csv")),
                     cross_validation="leave-one-run-out", window=20)
    with pytest.raises(ConfigError, match=r"data\.extra_train: .*never a fold.*real-1"):
        run_cross_validation(cv)
    with pytest.raises(ConfigError, match=r"no_share\.yaml: data\.extra_share: required with "
                                          "extra_train"):
        load_train_config(_yaml(tmp_path, "no_share", {"extra_train": ["sim/*"]}))
    with pytest.raises(ConfigError, match=r"no_extra\.yaml: data\.extra_share: only with "
                                          "extra_train"):
        load_train_config(_yaml(tmp_path, "no_extra", {"extra_share": 0.5}))
    with pytest.raises(ValidationError, match="extra_share"):
        DataConfig(train=["x"], extra_train=["y"], extra_share=1.0)


@pytest.mark.parametrize(("name", "share"), [("warthog-grass-cv-joint", 0.5),
                                             ("warthog-grass-cv-joint-share20", 0.2)])
def test_the_shipped_joint_configs_are_the_twin_chains_with_the_twins_drives(
        repo: Path, name: str, share: float) -> None:
    """configs/train/warthog-grass-cv-joint*.yaml: warthog-grass-cv-calibrated.yaml's runs,
    settings, baselines and starting point, plus the twin campaign's drives as extra runs,
    with a cap that keeps every real window of a fold."""
    import fnmatch

    from ssmr_cli.campaign.grid import items, run_name
    from ssmr_cli.config.campaign import CampaignConfig
    from ssmr_cli.config.loader import load_config

    configs = repo / "configs"
    joint = load_train_config(configs / "train" / f"{name}.yaml")
    ref = load_train_config(configs / "train" / "warthog-grass-cv-calibrated.yaml")
    camp = load_config(configs / "campaign" / "training-warthog-twin.yaml", CampaignConfig)
    (pattern,) = joint.data.extra_train
    assert Path(pattern).parent == Path(camp.output_dir)
    names = [run_name(it, camp.estimator) for it in items(camp)]
    assert all(fnmatch.fnmatch(n, Path(pattern).name) for n in names)
    assert joint.data.extra_share == share
    assert Path(joint.out.metrics_csv).name == f"{name}.csv"
    assert joint.max_train_windows is not None
    # the largest fold's real skid training windows (5,753) are not sampled down
    assert joint.max_train_windows * (1 - joint.data.extra_share) >= 5753
    skip = {"data": {"extra_train", "extra_share"}, "max_train_windows": True, "out": True}
    assert joint.model_dump(exclude=skip) == ref.model_dump(exclude=skip)
