"""Fine-tuning (``init_checkpoint``): the networks start from a checkpoint's weights, and a
checkpoint that does not fit the config is refused before training, naming the field."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from ssmr_cli.config.train import DataConfig, OutputConfig, TrainConfig
from ssmr_cli.errors import ConfigError
from ssmr_cli.estimation.checkpoint import load_checkpoint, robot_geometry
from ssmr_cli.estimation.train import run_cross_validation, run_training
from ssmr_cli.model.geometry import WARTHOG

from .conftest import make_checkpoint
from .synth import synth_log, write_run

torch.set_num_threads(1)


def _cfg(tmp_path: Path, name: str, **kw: object) -> TrainConfig:
    for i in range(3):
        if not (tmp_path / f"run-{i}").exists():
            write_run(tmp_path / f"run-{i}", synth_log(300, seed=i))
    data = DataConfig(train=[str(tmp_path / "run-0"), str(tmp_path / "run-1")],
                      test=[str(tmp_path / "run-2")])
    return TrainConfig(data=data, window=50, epochs=1, max_train_windows=64, seed=0,
                       out=OutputConfig(checkpoint=str(tmp_path / f"{name}.pt"),
                                        metrics_csv=str(tmp_path / f"{name}.csv")),
                       **kw)  # type: ignore[arg-type]


def _max_diff(a: torch.nn.Module, b: torch.nn.Module) -> float:
    sa, sb = a.state_dict(), b.state_dict()
    return max(float((sa[k].float() - sb[k].float()).abs().max()) for k in sa)


def test_fine_tuning_starts_from_the_checkpoints_weights(tmp_path: Path) -> None:
    start = make_checkpoint(window=50, seed=7)
    start.save(tmp_path / "start.pt")
    # a learning rate so small that one epoch cannot move a weight measurably: what training
    # returns is where it started
    tuned = run_training(_cfg(tmp_path, "tuned", learning_rate=1e-12,
                              init_checkpoint=str(tmp_path / "start.pt")))
    fresh = run_training(_cfg(tmp_path, "fresh", learning_rate=1e-12))
    for net in ("slip", "skid"):
        assert _max_diff(getattr(tuned.checkpoint, net), getattr(start, net)) < 1e-6
        # without it the same seed starts elsewhere, so the check above could fail
        assert _max_diff(getattr(fresh.checkpoint, net), getattr(start, net)) > 1e-2
    # the scalers are this config's training windows', not the checkpoint's
    assert tuned.checkpoint.slip_scaler == fresh.checkpoint.slip_scaler
    assert tuned.checkpoint.slip_scaler != start.slip_scaler
    saved = load_checkpoint(tmp_path / "tuned.pt")
    assert saved.extra["train_config"]["init_checkpoint"].endswith("start.pt")


def test_fine_tuning_moves_the_weights_and_every_fold_starts_there(tmp_path: Path) -> None:
    start = make_checkpoint(window=50, seed=7)
    start.save(tmp_path / "start.pt")
    tuned = run_training(_cfg(tmp_path, "tuned", learning_rate=1e-3,
                              init_checkpoint=str(tmp_path / "start.pt")))
    assert _max_diff(tuned.checkpoint.slip, start.slip) > 1e-5  # it trains from there
    base = _cfg(tmp_path, "cv", init_checkpoint=str(tmp_path / "start.pt"))
    cv = TrainConfig(**{**base.model_dump(), "cross_validation": "leave-one-run-out",
                        "data": DataConfig(train=[str(tmp_path / "run-*")]),
                        "out": OutputConfig(metrics_csv=str(tmp_path / "cv.csv"))})
    seen: list[str] = []
    import ssmr_cli.estimation.train as train_module

    original = train_module.start_from

    def spy(cfg: TrainConfig, slip: torch.nn.Module, skid: torch.nn.Module,
            member: int = 0) -> object:
        ckpt = original(cfg, slip, skid, member)  # type: ignore[arg-type]
        assert _max_diff(slip, start.slip) == 0.0 and _max_diff(skid, start.skid) == 0.0
        seen.append("fold")
        return ckpt

    train_module.start_from = spy  # type: ignore[assignment]
    try:
        run_cross_validation(cv)
    finally:
        train_module.start_from = original  # type: ignore[assignment]
    assert len(seen) == 3


@pytest.mark.parametrize(("change", "match"), [
    ({"window": 40}, r"init_checkpoint: .*start\.pt: trained with window 40, this config "
                     r"has 50"),
    ({"rate_hz": 5.0}, r"init_checkpoint: .*trained with rate_hz 5, this config has 10"),
    ({"robot": robot_geometry(WARTHOG)}, r"init_checkpoint: .*trained for another robot "
                                         r"\(.*wheel_radius_m"),
])
def test_a_checkpoint_that_does_not_fit_is_refused(tmp_path: Path, change: dict[str, object],
                                                   match: str) -> None:
    start = make_checkpoint(window=50, seed=7)
    for key, value in change.items():
        setattr(start, key, value)
    start.save(tmp_path / "start.pt")
    with pytest.raises(ConfigError, match=match):
        run_training(_cfg(tmp_path, "m", init_checkpoint=str(tmp_path / "start.pt")))
    assert not (tmp_path / "m.pt").exists()


def test_a_missing_checkpoint_is_refused_naming_the_field(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"init_checkpoint: .*nope\.pt: checkpoint not found"):
        run_training(_cfg(tmp_path, "m", init_checkpoint=str(tmp_path / "nope.pt")))


def test_the_stand_in_warthog_simulates_with_the_real_warthogs_label_geometry(
        repo: Path) -> None:
    # simulated and real labels (Eqs. 10-15) must mean the same for pretraining to transfer
    from ssmr_cli.model.geometry import load_profile

    sim = load_profile(str(repo / "configs" / "robots" / "warthog-sim.yaml"))
    assert robot_geometry(sim) == robot_geometry(WARTHOG)
    assert sim.body is not None and sim.dynamics is not None  # it can be driven


def test_the_twin_pretraining_chain_fits_together(repo: Path) -> None:
    """The shipped chain campaign -> pretraining -> fine-tuned cross-validation: the campaign
    drives the shipped warthog profile on the calibrated twin (not a preset or a stand-in
    robot), the pretraining reads every run it writes and nothing else, and the
    cross-validation starts from the pretraining's checkpoint with the settings that shape the
    networks' inputs unchanged (else init_checkpoint would be refused, or mean something
    else)."""
    import fnmatch

    from ssmr_cli.campaign.grid import items, run_name
    from ssmr_cli.config.campaign import CampaignConfig
    from ssmr_cli.config.loader import load_config
    from ssmr_cli.estimation.train import load_train_config

    configs = repo / "configs"
    camp = load_config(configs / "campaign" / "training-warthog-twin.yaml", CampaignConfig)
    pre = load_train_config(configs / "train" / "warthog-twin-grass.yaml")
    cv = load_train_config(configs / "train" / "warthog-grass-cv-calibrated.yaml")
    assert camp.robot == pre.robot == cv.robot == "warthog"
    assert camp.terrains == ["warthog-grass"] and camp.estimator == "oracle"
    assert min(camp.seeds) >= 1000  # training seeds, never an evaluation campaign's
    for m in camp.manoeuvres:  # the manoeuvres at the Warthog's scale, not the Pioneer's
        assert "warthog-twin" in str(camp.drive_configs[m])
    names = [run_name(it, camp.estimator) for it in items(camp)]
    assert len(names) == 3 * 2 * 12
    (pattern,) = pre.data.train
    assert Path(pattern).parent == Path(camp.output_dir)
    assert all(fnmatch.fnmatch(n, Path(pattern).name) for n in names)
    assert not fnmatch.fnmatch("bow-smc-grass-s1000-t1", Path(pattern).name)  # the preset's
    assert cv.init_checkpoint == pre.out.checkpoint
    assert cv.cross_validation == "leave-one-run-out"
    same = ("window", "rate_hz", "period_s", "min_wheel_speed_mps", "slip_min_speed_mps",
            "max_abs_slip", "slip_f1_threshold", "loss")
    assert {k: getattr(pre, k) for k in same} == {k: getattr(cv, k) for k in same}
    # the same real runs, windows and baselines as the random-start cross-validation
    ref = load_train_config(configs / "train" / "warthog-grass-cv.yaml")
    assert cv.model_dump(exclude={"init_checkpoint", "out"}) == \
        ref.model_dump(exclude={"init_checkpoint", "out"})
