"""Deep ensembles (``members`` in the training config): K = 1 is the single network as before,
K members are trained with seeds seed, seed + 1, ... on the same windows and averaged, one
checkpoint holds them (torch and torch-free readers), the compiled engine equals the torch
mean, a drive's estimator runs them, and a cross-validation scores their mean per fold."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from pydantic import ValidationError

from ssmr_cli.config.train import DataConfig, OutputConfig, TrainConfig
from ssmr_cli.errors import ConfigError, ModelError
from ssmr_cli.estimation.checkpoint import Checkpoint, load_checkpoint
from ssmr_cli.estimation.fast import EnsembleEngine, StreamingEngine
from ssmr_cli.estimation.frozen import FrozenEnsemble, read_frozen
from ssmr_cli.estimation.networks import Ensemble, SkidNet, SlipNet
from ssmr_cli.estimation.online import LearnedEstimator, TorchEngine, load_checkpoint_once
from ssmr_cli.estimation.train import load_train_config, predict, run_training
from ssmr_cli.model.geometry import PIONEER_3AT

from .conftest import (
    in_distribution,
    learned_drive_imports,
    make_checkpoint,
    tiny_train_config,
)
from .synth import synth_log, write_run

torch.set_num_threads(1)


def _tiny(tmp_path: Path, **extra: object) -> Path:
    """Two training runs (their tails validate) and one test run, a config beside them."""
    return tiny_train_config(tmp_path, **extra)


def _ensemble_checkpoint(k: int, confidence: bool = False) -> Checkpoint:
    """An untrained K-member checkpoint (members seeded 0, 1, ...; scalers, confidence fit
    and context of :func:`make_checkpoint`)."""
    base = make_checkpoint(seed=7, confidence=confidence)
    slips, skids = [], []
    for i in range(k):
        torch.manual_seed(100 + i)
        slips.append(SlipNet().eval())
        skids.append(SkidNet().eval())
    return Checkpoint(slip=Ensemble(slips).eval(), skid=Ensemble(skids).eval(),
                      **base.context())


def test_one_member_is_todays_single_network_bit_for_bit(tmp_path: Path) -> None:
    one = run_training(load_train_config(_tiny(tmp_path / "a")))
    two = run_training(load_train_config(_tiny(tmp_path / "b", members=2)))
    # K = 1: one network per model, stored as before (no members anywhere)
    payload = torch.load(tmp_path / "a" / "m.pt", weights_only=True)
    assert "state_dict" in payload["slip"] and "members" not in payload["slip"]
    assert "members" not in payload["extra"] and "members_fit" not in payload["extra"]
    assert set(one.metrics["predictor"]) == {"network", "train-mean", "train-median",
                                             "test-mean"}
    assert isinstance(one.checkpoint.slip, SlipNet) and one.checkpoint.members == 1
    # member 0 of K = 2 is trained exactly as the K = 1 network (same seed, windows, order)
    ens = two.checkpoint.slip
    assert isinstance(ens, Ensemble) and two.checkpoint.members == 2
    for name, single, member in (("slip", one.checkpoint.slip, ens.members[0]),
                                 ("skid", one.checkpoint.skid,
                                  two.checkpoint.skid.members[0])):  # type: ignore[union-attr]
        for key, v in single.state_dict().items():
            assert torch.equal(member.state_dict()[key], v), (name, key)
    m1 = one.metrics.set_index(["split", "model", "run", "predictor"])
    m2 = two.metrics.set_index(["split", "model", "run", "predictor"])
    a = m1.xs("network", level="predictor")
    b = m2.xs("network-member-0", level="predictor")
    pd.testing.assert_frame_equal(a, b)
    # member 1 is another network (seed + 1), and the ensemble's row is neither member's
    assert not torch.equal(ens.members[0].out.weight, ens.members[1].out.weight)
    net = m2.xs("network", level="predictor")["mae"]
    assert not np.allclose(net, m2.xs("network-member-1", level="predictor")["mae"])
    assert two.checkpoint.extra["members"] == 2
    assert len(two.checkpoint.extra["members_fit"]) == 2
    assert two.checkpoint.slip_scaler == one.checkpoint.slip_scaler  # the same windows
    assert two.checkpoint.skid_scaler == one.checkpoint.skid_scaler


def test_the_ensemble_estimate_is_the_members_mean() -> None:
    ck = _ensemble_checkpoint(3)
    x = in_distribution(ck.skid_scaler, 40, ck.window, seed=1)
    assert isinstance(ck.skid, Ensemble)
    each = np.stack([predict(m, ck.skid_scaler, x) for m in ck.skid.members])
    got = predict(ck.skid, ck.skid_scaler, x)
    np.testing.assert_allclose(got, each.mean(axis=0), rtol=1e-5, atol=1e-7)
    assert np.ptp(each, axis=0).min() > 0  # the members disagree: a mean, not a copy


def test_a_k_member_checkpoint_round_trips_through_both_readers(tmp_path: Path) -> None:
    ck = _ensemble_checkpoint(3, confidence=True)
    ck.save(tmp_path / "e.pt")
    payload = torch.load(tmp_path / "e.pt", weights_only=True)
    assert "state_dict" not in payload["slip"] and len(payload["slip"]["members"]) == 3
    back = load_checkpoint(tmp_path / "e.pt")
    assert isinstance(back.slip, Ensemble) and back.members == 3
    for a, b in ((ck.slip, back.slip), (ck.skid, back.skid)):
        for key, v in a.state_dict().items():
            assert torch.equal(b.state_dict()[key], v), key
    frozen = read_frozen(tmp_path / "e.pt")  # torch-free
    assert frozen is not None and frozen.members == 3
    assert isinstance(frozen.slip, FrozenEnsemble) and isinstance(frozen.skid, FrozenEnsemble)
    for net, fz in ((back.slip, frozen.slip), (back.skid, frozen.skid)):
        for member, fm in zip(net.members, fz.members, strict=True):
            for key, v in member.state_dict().items():
                assert fm.weights[key].tobytes() == v.numpy().tobytes(), key
    assert frozen.file_sha256 == back.file_sha256
    assert frozen.confidence is not None and back.confidence is not None
    np.testing.assert_array_equal(frozen.confidence.reference, back.confidence.reference)
    # a torch-free reading converts to the same engine input as the torch one
    assert [m.slip.weights.keys() for m in frozen.member_checkpoints()] == [
        m.slip.weights.keys() for m in back.frozen().member_checkpoints()]


@pytest.mark.parametrize("source", ["torch", "frozen"])
def test_compiled_ensemble_engine_equals_the_torch_mean(tmp_path: Path, source: str) -> None:
    ck = _ensemble_checkpoint(2)
    ck.save(tmp_path / "e.pt")
    rows = in_distribution(ck.skid_scaler, 1, 240, seed=4)[0]
    rows[150:170] *= 5.0  # far out: saturated gates
    ref = TorchEngine(load_checkpoint(tmp_path / "e.pt"))
    fast = EnsembleEngine(read_frozen(tmp_path / "e.pt") if source == "frozen"
                          else load_checkpoint(tmp_path / "e.pt"))
    singles = [StreamingEngine(m) for m in ck.frozen().member_checkpoints()]
    n = 0
    for i, row in enumerate(rows):
        if i == 100:
            ref.reset()
            fast.reset()
            for s in singles:
                s.reset()
        a, b = ref.push(row), fast.push(row)
        each = [s.push(row) for s in singles]
        fast.catch_up()
        assert (a is None) == (b is None), i
        if a is not None and b is not None:
            n += 1
            np.testing.assert_allclose(b, a, atol=1e-5, rtol=0)
            got = np.mean([e for e in each if e is not None], axis=0)
            np.testing.assert_allclose(b, got, rtol=1e-12)
    assert n == (100 - 50) // 2 + 1 + (140 - 50) // 2 + 1


@pytest.mark.parametrize("backend", ["fast", "torch"])
def test_a_drive_estimator_runs_an_ensemble_checkpoint(tmp_path: Path, backend: str) -> None:
    from ssmr_cli.types import ImuSample, Observation

    ck = _ensemble_checkpoint(2, confidence=True)
    ck.save(tmp_path / "e.pt")
    est = LearnedEstimator.from_checkpoint(tmp_path / "e.pt", PIONEER_3AT, 0.1, backend)  # type: ignore[arg-type]
    if backend == "fast":
        assert isinstance(est.engine, EnsembleEngine)
    rng = np.random.default_rng(2)
    got = None
    for i in range(80):
        imu = ImuSample(0.1 * i, *(float(v) for v in rng.normal(scale=0.1, size=9)))
        got = est.update(Observation(0.1 * i, 1.0, 1.2, 0.0, 0.0, 0.0, imu=imu), 0.3,
                         0.1) or got
        est.catch_up()
    assert got is not None and got.finite and np.isfinite(got.ood_score)
    d = est.describe()
    assert d["members"] == 2 and d["backend"] == backend
    single = tmp_path / "one.pt"
    make_checkpoint(seed=7).save(single)
    one = LearnedEstimator.from_checkpoint(single, PIONEER_3AT, 0.1)
    assert "members" not in one.describe()
    assert load_checkpoint_once(tmp_path / "e.pt", frozen=True).members == 2


def test_cross_validation_trains_k_members_per_fold(tmp_path: Path) -> None:
    from ssmr_cli.estimation.train import run_cross_validation

    for i in range(3):
        write_run(tmp_path / f"run-{i}", synth_log(150, seed=i))
    cfg = TrainConfig(data=DataConfig(train=[str(tmp_path / "run-*")]),
                      out=OutputConfig(metrics_csv=str(tmp_path / "cv.csv")),
                      cross_validation="leave-one-run-out", baselines=["constants"],
                      window=20, epochs=1, max_train_windows=64, members=2)
    res = run_cross_validation(cfg)
    m = pd.read_csv(tmp_path / "cv.csv")
    test = m[(m["split"] == "test") & (m["run"] == m["fold"])]
    assert sorted(set(test["fold"])) == [f"run-{i}" for i in range(3)]
    assert {"network", "network-member-0", "network-member-1"} <= set(test["predictor"])
    # every fold: the ensemble's row and each member's, on the same windows
    per = test.pivot_table(index=["fold", "model"], columns="predictor", values="mae")
    assert len(per) == 6
    assert not np.allclose(per["network"], per["network-member-0"])
    n = test.groupby(["fold", "model"])["n_windows"].nunique()
    assert n.eq(1).all()
    s = res.summary
    assert set(s[s["model"] == "slip"]["predictor"]) >= {"network", "network-member-1"}


def test_bad_ensembles_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="members"):
        TrainConfig(data=DataConfig(train=["x"]), out=OutputConfig(checkpoint="m.pt",
                    metrics_csv="m.csv"), members=0)
    with pytest.raises(ValueError, match="at least 2 members"):
        Ensemble([SlipNet()])
    ck = _ensemble_checkpoint(2)
    payload = ck.to_payload()
    payload["skid"]["members"] = payload["skid"]["members"][:1]
    for name, bad, match in (
            ("one.pt", payload, r"skid\.members: expected a list of at least 2"),
            ("mixed.pt", {**payload, "skid": make_checkpoint().to_payload()["skid"]},
             "both be ensembles of as many members")):
        buf = io.BytesIO()
        torch.save(bad, buf)
        (tmp_path / name).write_bytes(buf.getvalue())
        with pytest.raises(ModelError, match=match):
            load_checkpoint(tmp_path / name)
        with pytest.raises(ModelError, match=match):
            read_frozen(tmp_path / name)
    # fine-tuning starts from one network per model, never silently from member 0
    ck.save(tmp_path / "e.pt")
    cfg = load_train_config(_tiny(tmp_path / "ft", init_checkpoint=str(tmp_path / "e.pt")))
    with pytest.raises(ConfigError, match=r"init_checkpoint: .*a deep ensemble of 2 members"):
        run_training(cfg)


def test_a_drive_with_an_ensemble_of_two_copies_drives_as_the_single_network(
        tmp_path: Path) -> None:
    """SMC-SS on the simulator with the shipped checkpoint, and with a two-member ensemble
    of that checkpoint's networks (whose mean is the network's estimate exactly): the same
    drive, row for row; run.yaml records the members."""
    from ssmr_cli.config.drive import DriveConfig
    from ssmr_cli.config.loader import load_config
    from ssmr_cli.drive.loop import drive
    from ssmr_cli.estimation.online import SHIPPED_CHECKPOINTS

    from ..conftest import TRAJECTORIES

    _two_copies(SHIPPED_CHECKPOINTS / "pioneer-3at.pt", tmp_path / "ens.pt")
    logs = {}
    for name, ckpt in (("single", SHIPPED_CHECKPOINTS / "pioneer-3at.pt"),
                       ("ensemble", tmp_path / "ens.pt")):
        cfg = load_config(TRAJECTORIES / "circular.yaml", DriveConfig, {
            "output_dir": str(tmp_path / name), "seed": 0, "controller.kind": "smc-ss",
            "controller.estimator.kind": "learned",
            "controller.estimator.checkpoint": str(ckpt)})
        res = drive(cfg)
        assert res.ended == "completed", res.message
        logs[name] = pd.read_csv(res.path / "log.csv")
        meta = yaml.safe_load((res.path / "run.yaml").read_text())
        assert meta["estimator"].get("members", 1) == (2 if name == "ensemble" else 1)
    a, b = logs["single"], logs["ensemble"]
    assert len(a) == len(b) > 400
    # the estimates were made (and compensated the command) from the third cycle on
    assert a[["s_v_hat", "sigma_v_hat_mps", "ood_score"]].notna().all(axis=1).sum() > 400
    pd.testing.assert_frame_equal(a, b)


def _two_copies(source: Path, path: Path) -> None:
    """Write at ``path`` the checkpoint ``source`` with each network an ensemble of two
    copies of it (the same scalers, confidence fit and context)."""
    single = load_checkpoint(source)
    copies = []
    for net in (single.slip, single.skid):
        assert not isinstance(net, Ensemble)
        twins = [type(net)(net.arch) for _ in range(2)]
        for t in twins:
            t.load_state_dict(net.state_dict())
        copies.append(Ensemble(twins).eval())
    Checkpoint(slip=copies[0], skid=copies[1],
               **{**single.context(), "path": None, "file_sha256": None}).save(path)


def test_a_drive_with_an_ensemble_imports_no_torch(tmp_path: Path) -> None:
    """The torch-free reader takes an ensemble's checkpoint and the compiled engines run it:
    a learned drive never imports torch."""
    from ssmr_cli.estimation.online import SHIPPED_CHECKPOINTS

    _two_copies(SHIPPED_CHECKPOINTS / "pioneer-3at.pt", tmp_path / "ens.pt")
    imported, run = learned_drive_imports(
        tmp_path, "{kind: learned, fallback: true, checkpoint: ens.pt}")
    assert "ssmr_cli.estimation.fast" in imported
    assert not {m for m in imported if m == "torch" or m.startswith("torch.")}
    meta = yaml.safe_load((run / "run.yaml").read_text())
    assert meta["ended"] == "completed" and meta["estimator"]["members"] == 2
    log = pd.read_csv(run / "log.csv")
    assert log["s_v_hat"].notna().sum() > 50


def test_an_ensemble_with_the_wheel_inputs_trains_and_runs_compiled(tmp_path: Path) -> None:
    """Each member is built with the config's inputs (paper+wheels: 12 slip, 13 skid); the
    torch-free reading of its checkpoint runs compiled as the torch mean."""
    result = run_training(load_train_config(_tiny(tmp_path, members=2,
                                                  inputs="paper+wheels")))
    ck = load_checkpoint(tmp_path / "m.pt")
    assert ck.members == 2 and isinstance(ck.skid, Ensemble)
    assert [m.arch.n_features for m in ck.skid.members] == [13, 13]
    assert len(ck.skid_features) == 13 and result.checkpoint.members == 2
    frozen = read_frozen(tmp_path / "m.pt")
    assert frozen is not None and frozen.members == 2
    ref, fast = TorchEngine(ck), EnsembleEngine(frozen)
    got = [(ref.push(r), fast.push(r)) for r in in_distribution(ck.skid_scaler, 1, 80, 3)[0]]
    assert all((a is None) == (b is None) for a, b in got)
    pairs = [(a, b) for a, b in got if a is not None and b is not None]
    assert len(pairs) == (80 - ck.window) // ck.period_samples + 1
    np.testing.assert_allclose([b for _, b in pairs], [a for a, _ in pairs], atol=1e-5, rtol=0)
