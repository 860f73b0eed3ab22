"""Input sets beyond the paper's (``inputs: paper+wheels``): the wheels' measured no-slip
velocity computed by the one feature function in training and online, recorded in the
checkpoint, run by the compiled engine as by torch, and refused where it cannot work."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.train import DataConfig, OutputConfig, TrainConfig
from ssmr_cli.drive.loop import check_signals
from ssmr_cli.errors import ConfigError, DataError, ModelError
from ssmr_cli.estimation.checkpoint import Checkpoint, load_checkpoint, robot_geometry
from ssmr_cli.estimation.dataset import Scaler, build_windows, pad_start, rows_from_log
from ssmr_cli.estimation.fast import StreamingEngine
from ssmr_cli.estimation.features import (
    SKID_FEATURES,
    SLIP_FEATURES,
    WHEEL_FEATURES,
    feature_rows,
    input_set_of,
    log_features,
    rest_row,
    skid_features,
    slip_features,
)
from ssmr_cli.estimation.frozen import check_compatible, read_frozen
from ssmr_cli.estimation.networks import SkidNet, SlipNet
from ssmr_cli.estimation.online import LearnedEstimator, TorchEngine
from ssmr_cli.estimation.train import input_arch, predict, run_training
from ssmr_cli.model.architectures import SkidArch, SlipArch
from ssmr_cli.model.geometry import PIONEER_3AT
from ssmr_cli.model.kinematics import no_slip_velocity

from ..conftest import TRAJECTORIES
from .synth import synth_log, write_run
from .test_online import observations

WHEELS = "paper+wheels"


def test_the_input_sets_keep_the_slip_inputs_first_and_the_change_of_yaw_last() -> None:
    assert slip_features("paper") == SLIP_FEATURES and skid_features("paper") == SKID_FEATURES
    assert slip_features(WHEELS) == (*SLIP_FEATURES, *WHEEL_FEATURES)
    assert skid_features(WHEELS) == (*SLIP_FEATURES, *WHEEL_FEATURES, "dyaw_rad")
    assert input_set_of(slip_features(WHEELS), skid_features(WHEELS)) == WHEELS
    assert input_set_of(SLIP_FEATURES, skid_features(WHEELS)) is None
    with pytest.raises(DataError, match=r"unknown estimator input set 'wheels'; known: paper, "
                                        r"paper\+wheels"):
        slip_features("wheels")  # type: ignore[arg-type]


def test_log_features_with_wheels_are_the_papers_plus_each_rows_no_slip_velocity() -> None:
    log = synth_log(60, seed=3)
    log["wheel_l_radps"] += np.random.default_rng(3).normal(0.0, 0.2, len(log))  # not the command's
    paper = log_features(log)
    wheels = log_features(log, WHEELS, PIONEER_3AT)
    assert wheels.shape == (60, 13) and np.isnan(wheels[0]).all()
    np.testing.assert_array_equal(wheels[:, :10], paper[:, :10])
    np.testing.assert_array_equal(wheels[:, 12], paper[:, 10])  # the change of yaw, last
    v_ix, w_i = no_slip_velocity(log["wheel_l_radps"].to_numpy(), log["wheel_r_radps"].to_numpy(),
                                 PIONEER_3AT.wheel_radius_m, PIONEER_3AT.track_m)
    # row k's wheel inputs are row k's wheels (measured in that cycle, like its IMU values)
    np.testing.assert_array_equal(wheels[1:, 10], v_ix[1:])
    np.testing.assert_array_equal(wheels[1:, 11], w_i[1:])
    with pytest.raises(DataError, match=r"log lacks the estimator input columns: wheel_l_radps"):
        log_features(log.drop(columns="wheel_l_radps"), WHEELS, PIONEER_3AT)
    with pytest.raises(DataError, match=r"inputs 'paper\+wheels' need the measured wheel speeds "
                                        r"and the robot profile"):
        feature_rows(0.1, 0.0, 0.0, 0.0, (0, 0, 0), (0, 0, 9.8), 0.0, 0.0, WHEELS, 1.0, 1.0)


def test_rest_rows_have_the_wheels_at_rest_and_padding_uses_them() -> None:
    row = np.arange(1.0, 14.0)
    rest = rest_row(row, WHEELS)
    names = skid_features(WHEELS)
    zero = {"v_cmd_mps", "w_cmd_radps", "v_wheel_mps", "w_wheel_radps", "dyaw_rad"}
    for i, name in enumerate(names):
        assert rest[i] == (0.0 if name in zero else row[i]), name
    with pytest.raises(ValueError, match=r"a feature row of 13 values for the 11 inputs of "
                                         r"'paper'"):
        rest_row(row)
    rows = rows_from_log(synth_log(80), "x", PIONEER_3AT, 10.0, 0.0, 1e9, inputs=WHEELS)
    padded = pad_start(rows, 20, 10.0)
    np.testing.assert_array_equal(padded.features[0], rest_row(rows.features[1], WHEELS))
    assert padded.inputs == WHEELS


def wheels_checkpoint(window: int = 50, period: int = 2, seed: int = 0) -> Checkpoint:
    """Untrained networks for the wheel inputs with random scalers."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    def scaler(n: int) -> Scaler:
        return Scaler(tuple(rng.normal(size=n)), tuple(rng.uniform(0.5, 2.0, size=n)), 0.1, 0.3)

    return Checkpoint(scaler(12), scaler(13), robot_geometry(PIONEER_3AT), 10.0, window, period,
                      "0" * 64, slip_features=slip_features(WHEELS),
                      skid_features=skid_features(WHEELS),
                      slip=SlipNet(SlipArch(n_features=12)).eval(),
                      skid=SkidNet(SkidArch(n_features=13)).eval())


@pytest.mark.parametrize("backend", ["fast", "torch"])
def test_online_wheel_features_and_estimates_are_trainings(backend: str) -> None:
    """The Observation stream gives the feature rows the log gives, and so the models'
    estimates on the log's windows (to the compiled engine's 1e-5)."""
    ck = wheels_checkpoint()
    log = synth_log(80, seed=1)
    log["wheel_r_radps"] *= 1.1  # wheels that are not the command's
    est = LearnedEstimator(ck, PIONEER_3AT, 0.1, backend=backend)  # type: ignore[arg-type]
    assert est.inputs == WHEELS and est.describe()["inputs"] == WHEELS
    got = [est.update(*o) for o in observations(log)]
    rows = rows_from_log(log, "x", PIONEER_3AT, 10.0, 0.0, 1e9, inputs=WHEELS)
    np.testing.assert_array_equal(est._rows, rows.features[-50:])  # the last window, exactly
    slip_w = build_windows([rows], "s_v", 12, 50, 10.0, stride=2)
    skid_w = build_windows([rows], "sigma_v_mps", 13, 50, 10.0, stride=2)
    slip_ref = predict(ck.slip, ck.slip_scaler, slip_w.x)
    skid_ref = predict(ck.skid, ck.skid_scaler, skid_w.x)
    assert len(slip_w) == 15
    for i, end in enumerate(slip_w.end_row):
        e = got[end]
        assert e is not None
        assert e.s_v == pytest.approx(slip_ref[i], abs=1e-5)
        assert e.sigma_v_mps == pytest.approx(skid_ref[i], abs=1e-5)


@pytest.mark.parametrize(("window", "period"), [(50, 2), (13, 3)])
def test_compiled_engine_equals_torch_for_the_wider_rows(window: int, period: int) -> None:
    ck = wheels_checkpoint(window, period, seed=window)
    ref, fast = TorchEngine(ck), StreamingEngine(ck.frozen())
    rows = np.random.default_rng(window).normal(size=(window * 3, 13))
    n = 0
    for row in rows:
        a, b = ref.push(row), fast.push(row)
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            n += 1
            assert b == pytest.approx(a, abs=1e-5)
    assert n > 5
    with pytest.raises(ValueError, match="a feature row of 13 values expected"):
        fast.push(np.zeros(11))


def test_checkpoint_round_trip_keeps_the_input_set(tmp_path: Path) -> None:
    ck = wheels_checkpoint()
    ck.save(tmp_path / "w.pt")
    back = load_checkpoint(tmp_path / "w.pt")
    frozen = read_frozen(tmp_path / "w.pt")
    assert frozen is not None  # the torch-free reader takes it
    for c in (back, frozen):
        assert c.inputs == WHEELS
        assert c.slip_features == slip_features(WHEELS)
        assert c.skid_features == skid_features(WHEELS)
        assert (c.slip.arch.n_features, c.skid.arch.n_features) == (12, 13)
        check_compatible(c, PIONEER_3AT)
    x = np.random.default_rng(0).normal(size=(4, 50, 13)).astype(np.float32)
    np.testing.assert_array_equal(predict(back.skid, back.skid_scaler, x),
                                  predict(ck.skid, ck.skid_scaler, x))
    np.testing.assert_array_equal(frozen.slip.weights["front.conv1.weight"],
                                  ck.slip.state_dict()["front.conv1.weight"].numpy())


def test_a_checkpoint_whose_inputs_and_widths_disagree_is_refused() -> None:
    ck = wheels_checkpoint()
    odd = dataclasses.replace(ck, skid_features=(*SKID_FEATURES, "v_wheel_mps"))
    with pytest.raises(ModelError, match=r"features do not match: .* this package computes "
                                         r"the input sets paper: .*; paper\+wheels: "):
        check_compatible(odd, PIONEER_3AT)
    narrow = dataclasses.replace(ck, slip_features=SLIP_FEATURES, skid_features=SKID_FEATURES)
    with pytest.raises(ModelError, match="model input sizes do not match the feature lists"):
        check_compatible(narrow, PIONEER_3AT)


def _train_cfg(tmp_path: Path, **kw: object) -> TrainConfig:
    for i in range(3):
        write_run(tmp_path / f"run-{i}", synth_log(150, seed=i))
    data = DataConfig(train=[str(tmp_path / "run-0"), str(tmp_path / "run-1")],
                      test=[str(tmp_path / "run-2")])
    return TrainConfig(data=data, out=OutputConfig(checkpoint=str(tmp_path / "m.pt"),
                                                   metrics_csv=str(tmp_path / "m.csv")),
                       window=20, epochs=1, max_train_windows=64, **kw)  # type: ignore[arg-type]


def test_training_with_wheel_inputs_records_them_and_paper_stays_the_default(
    tmp_path: Path,
) -> None:
    cfg = _train_cfg(tmp_path, inputs=WHEELS, baselines=["constants", "gbm-l1"])
    result = run_training(cfg)
    ck = load_checkpoint(tmp_path / "m.pt")
    assert ck.inputs == WHEELS and ck.extra["train_config"]["inputs"] == WHEELS
    assert ck.slip.arch.n_features == 12 and ck.skid_scaler.x_mean.__len__() == 13
    assert set(result.metrics["predictor"]) >= {"network", "gbm-l1", "train-mean"}
    # the default is the paper's: its features and Table 1's input widths
    assert input_arch(SlipArch(), _train_cfg(tmp_path / "p")) == SlipArch()
    assert TrainConfig.model_fields["inputs"].default == "paper"


def test_pretrained_weights_for_other_inputs_are_refused(tmp_path: Path) -> None:
    cfg = _train_cfg(tmp_path)  # the paper's inputs
    run_training(cfg)
    wheels = cfg.model_copy(update={"inputs": WHEELS, "init_checkpoint": str(tmp_path / "m.pt"),
                                    "out": OutputConfig(checkpoint=str(tmp_path / "w.pt"),
                                                        metrics_csv=str(tmp_path / "w.csv"))})
    with pytest.raises(ConfigError, match=r"init_checkpoint: .*m\.pt: trained with inputs paper "
                                          r"\(11 skid features\), this config has inputs "
                                          r"paper\+wheels \(13\): .*pretrain one with inputs: "
                                          r"paper\+wheels"):
        run_training(wheels)


def test_smc_ss_is_refused_before_motion_on_a_robot_without_wheel_speeds() -> None:
    cfg = DriveConfig.model_validate({
        "manoeuvre": {"kind": "straight", "duration_s": 1.0},
        "controller": {"kind": "smc-ss"}, "robot": {"url": "socket://127.0.0.1:9"},
    })
    with pytest.raises(ConfigError, match=r"\(wheel speeds: set robot\.url"):
        check_signals(cfg, frozenset({"odometry", "imu"}))


def test_a_non_finite_wheel_speed_empties_the_window_not_the_estimate() -> None:
    ck = wheels_checkpoint(window=13, period=1)
    est = LearnedEstimator(ck, PIONEER_3AT, 0.1)
    obs = observations(synth_log(40, seed=2))
    got = [est.update(*o) for o in obs[:20]]
    assert got[12] is None and got[19] is not None  # the first full window ends at row 13
    bad = dataclasses.replace(obs[20][0], wheel_l_radps=float("nan"))
    assert est.update(bad, obs[20][1], obs[20][2]) is None
    assert est.resets == 1


def test_a_simulated_smc_ss_drive_estimates_from_the_wheel_inputs(tmp_path: Path) -> None:
    """End to end: ``ssmr drive``'s loop with a paper+wheels checkpoint; its logged estimates
    are the models' on the windows of its own log (the features training would cut from it)."""
    from ssmr_cli.config.loader import load_config
    from ssmr_cli.drive import loop

    wheels_checkpoint(window=20, period=2).save(tmp_path / "w.pt")
    cfg = load_config(TRAJECTORIES / "straight.yaml", DriveConfig, {
        "output_dir": str(tmp_path / "runs"), "manoeuvre.duration_s": 6.0,
        "controller.kind": "smc-ss", "controller.estimator.kind": "learned",
        "controller.estimator.checkpoint": str(tmp_path / "w.pt"),
        "controller.estimator.fallback": False})
    res = loop.drive(cfg)
    assert res.ended == "completed"
    meta = yaml.safe_load((res.path / "run.yaml").read_text())
    assert meta["estimator"]["inputs"] == WHEELS
    log = pd.read_csv(res.path / "log.csv")
    rows = rows_from_log(log.assign(s_v=0.0, sigma_v_mps=0.0), "drive", PIONEER_3AT, 10.0, 0.0,
                         1e9, inputs=WHEELS)
    ws = build_windows([rows], "s_v", 12, 20, 10.0)
    ck = load_checkpoint(tmp_path / "w.pt")
    # the drive hands the estimator the cycles after the one the robot opened with: its
    # first window ends one row after the log's first, then one estimate every 2 rows
    fresh = (ws.end_row >= ws.end_row[0] + 1) & ((ws.end_row - ws.end_row[0] - 1) % 2 == 0)
    logged = log["s_v_hat"].to_numpy()
    assert np.isnan(logged[: ws.end_row[0] + 1]).all() and fresh.sum() > 10
    # the log's floats are rounded as written: the estimates agree to that
    np.testing.assert_allclose(logged[ws.end_row[fresh]],
                               predict(ck.slip, ck.slip_scaler, ws.x[fresh]), atol=1e-5)
