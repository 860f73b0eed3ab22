"""Ensemble members from different starts (``init_checkpoint`` as a list, one checkpoint per
member): member k starts from entry k, the checkpoint records each member's start (name and
SHA-256 of the file), a list of the wrong length or a bad entry is one error naming the file,
the field and the entry, before any member trains; a single path is the single start of every
member as before."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import torch

import ssmr_cli.estimation.train as train_module
from ssmr_cli.errors import ConfigError
from ssmr_cli.estimation.checkpoint import load_checkpoint
from ssmr_cli.estimation.networks import Ensemble
from ssmr_cli.estimation.train import load_train_config, run_cross_validation, run_training

from .conftest import make_checkpoint, tiny_train_config

torch.set_num_threads(1)


def _tiny(tmp_path: Path, **extra: object) -> Path:
    """The tiny runs and config of :func:`tiny_train_config` (one epoch), and two different
    start checkpoints beside them (a.pt, b.pt: untrained networks of other seeds)."""
    path = tiny_train_config(tmp_path, **{"epochs": 1, **extra})
    make_checkpoint(window=20, seed=7).save(tmp_path / "a.pt")
    make_checkpoint(window=20, seed=8).save(tmp_path / "b.pt")
    return path


def _max_diff(a: torch.nn.Module, b: torch.nn.Module) -> float:
    sa, sb = a.state_dict(), b.state_dict()
    return max(float((sa[k].float() - sb[k].float()).abs().max()) for k in sa)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_each_member_starts_from_its_own_entry_and_the_checkpoint_records_it(
        tmp_path: Path) -> None:
    # paths relative to the YAML file; a learning rate so small that one epoch cannot move
    # a weight measurably, so each member ends where it started
    cfg = load_train_config(_tiny(tmp_path, members=2, learning_rate=1e-12,
                                  init_checkpoint=["a.pt", "b.pt"]))
    result = run_training(cfg)
    a, b = load_checkpoint(tmp_path / "a.pt"), load_checkpoint(tmp_path / "b.pt")
    for net in ("slip", "skid"):
        ens = getattr(result.checkpoint, net)
        assert isinstance(ens, Ensemble)
        assert _max_diff(ens.members[0], getattr(a, net)) < 1e-6
        assert _max_diff(ens.members[1], getattr(b, net)) < 1e-6
        # the two starts really differ, so the checks above could fail
        assert _max_diff(getattr(a, net), getattr(b, net)) > 1e-2
    saved = load_checkpoint(tmp_path / "m.pt")
    assert saved.extra["member_starts"] == [
        {"member": 0, "name": "a.pt", "sha256": _sha256(tmp_path / "a.pt")},
        {"member": 1, "name": "b.pt", "sha256": _sha256(tmp_path / "b.pt")}]
    assert saved.extra["train_config"]["init_checkpoint"] == ["a.pt", "b.pt"]


def test_a_single_path_starts_every_member_there_as_before(tmp_path: Path) -> None:
    single = run_training(load_train_config(_tiny(tmp_path / "one", members=2,
                                                  init_checkpoint="a.pt")))
    listed = run_training(load_train_config(_tiny(tmp_path / "two", members=2,
                                                  init_checkpoint=["a.pt", "a.pt"])))
    # the same start for both members: the list trains exactly what the single path does
    for net in ("slip", "skid"):
        for m_single, m_listed in zip(getattr(single.checkpoint, net).members,
                                      getattr(listed.checkpoint, net).members, strict=True):
            assert _max_diff(m_single, m_listed) == 0.0
    assert single.metrics.drop(columns="run").equals(listed.metrics.drop(columns="run"))
    # and a single path's checkpoint records what it did before: the config, no list
    assert "member_starts" not in load_checkpoint(tmp_path / "one" / "m.pt").extra
    assert "member_starts" in load_checkpoint(tmp_path / "two" / "m.pt").extra


def test_in_cross_validation_every_fold_starts_member_k_from_entry_k(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _tiny(tmp_path, members=2, init_checkpoint=["a.pt", "b.pt"],
                 cross_validation="leave-one-run-out", data={"train": ["runs/*"]},
                 out={"metrics_csv": "cv.csv"})
    starts = [load_checkpoint(tmp_path / n) for n in ("a.pt", "b.pt")]
    seen: list[int] = []
    real_start = train_module.start_from

    def checking_start(cfg: object, slip: torch.nn.Module, skid: torch.nn.Module,
                       member: int = 0) -> object:
        ckpt = real_start(cfg, slip, skid, member)  # type: ignore[arg-type]
        assert _max_diff(slip, starts[member].slip) == 0.0
        assert _max_diff(skid, starts[member].skid) == 0.0
        seen.append(member)
        return ckpt

    monkeypatch.setattr(train_module, "start_from", checking_start)
    cv = run_cross_validation(load_train_config(path))
    # three folds, each: both entries checked first, then member 0 and member 1 started
    assert seen == [0, 1, 0, 1] * 3
    assert set(cv.metrics["predictor"]) >= {"network", "network-member-0", "network-member-1"}


@pytest.mark.parametrize(("members", "starts", "match"), [
    (2, ["a.pt", "b.pt", "a.pt"], r"train\.yaml.*init_checkpoint: a list of 3 checkpoints, "
                                  r"but members is 2"),
    (3, ["a.pt"], r"train\.yaml.*init_checkpoint: a list of 1 checkpoint, but members is 3"),
])
def test_a_list_of_another_length_than_members_is_refused(
        tmp_path: Path, members: int, starts: list[str], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_train_config(_tiny(tmp_path, members=members, init_checkpoint=starts))


def test_the_members_override_is_checked_against_the_list(tmp_path: Path) -> None:
    path = _tiny(tmp_path, members=2, init_checkpoint=["a.pt", "b.pt"])
    with pytest.raises(ConfigError, match=r"init_checkpoint: a list of 2 checkpoints, but "
                                          r"members is 3"):
        load_train_config(path, {"members": 3})


@pytest.mark.parametrize(("bad", "match"), [
    ("window", r"init_checkpoint\[1\]: .*c\.pt: trained with window 30, this config has 20"),
    ("missing", r"init_checkpoint\[1\]: .*nope\.pt: checkpoint not found"),
])
def test_a_bad_entry_is_named_before_any_member_trains(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, bad: str, match: str) -> None:
    entry = "nope.pt" if bad == "missing" else "c.pt"
    path = _tiny(tmp_path, members=2, init_checkpoint=["a.pt", entry])
    make_checkpoint(window=30, seed=9).save(tmp_path / "c.pt")
    fits: list[str] = []
    real_fit = train_module.fit_model

    def counting_fit(name: str, *args: object, **kw: object) -> object:
        fits.append(name)
        return real_fit(name, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(train_module, "fit_model", counting_fit)
    with pytest.raises(ConfigError, match=match):
        run_training(load_train_config(path))
    assert fits == []  # member 0 (a good entry) was not trained first
    assert not (tmp_path / "m.pt").exists()


def test_from_the_command_line_a_missing_entry_names_the_config_file_and_the_path_once(
        tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from ssmr_cli.cli.main import app

    path = _tiny(tmp_path, members=2, init_checkpoint=["a.pt", "nope.pt"])
    res = CliRunner().invoke(app, ["train", str(path), "-q"])
    assert res.exit_code == 2, res.output
    line = next(x for x in res.output.splitlines() if x.startswith("error:"))
    assert line == (f"error: {path}: init_checkpoint[1]: {tmp_path / 'nope.pt'}: "
                    "checkpoint not found")
    assert not (tmp_path / "m.pt").exists()


def test_the_shipped_diverse_ensemble_fits_its_pretrainings(repo: Path) -> None:
    """configs/train/warthog-grass-cv-diverse-ensemble.yaml: the three-member twin
    ensemble's cross-validation (the same real runs, windows, settings and baselines) with four
    members, each from one of the pretrainings its header names: the twin's and the
    stand-in's, seeds 0 and 1 (seed 0 at the pretraining configs' own checkpoint paths)."""
    configs = repo / "configs" / "train"
    cv = load_train_config(configs / "warthog-grass-cv-diverse-ensemble.yaml")
    ref = load_train_config(configs / "warthog-grass-cv-calibrated-ensemble.yaml")
    twin = load_train_config(configs / "warthog-twin-grass.yaml")
    stand_in = load_train_config(configs / "warthog-sim-grass.yaml")
    assert isinstance(cv.init_checkpoint, list) and cv.members == len(cv.init_checkpoint) == 4
    assert cv.init_checkpoint[:2] == [twin.out.checkpoint, stand_in.out.checkpoint]
    for seed_0, seed_1 in ((twin, cv.init_checkpoint[2]), (stand_in, cv.init_checkpoint[3])):
        assert seed_1 == str(Path(str(seed_0.out.checkpoint)).with_name(
            Path(str(seed_0.out.checkpoint)).stem + "-s1.pt"))
    assert len(set(cv.init_checkpoint)) == 4
    assert cv.model_dump(exclude={"init_checkpoint", "members", "out"}) == \
        ref.model_dump(exclude={"init_checkpoint", "members", "out"})
    header = (configs / "warthog-grass-cv-diverse-ensemble.yaml").read_text()
    for entry in cv.init_checkpoint[2:]:  # the commands that make the seed-1 starts
        assert f"--checkpoint runs/models/{Path(entry).name}" in header
