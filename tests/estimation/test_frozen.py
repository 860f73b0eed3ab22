"""Checkpoints read without torch (torchzip, frozen): the same numbers as torch.load and
load_checkpoint, on every shipped checkpoint and on hostile files; a learned drive imports no
torch."""

from __future__ import annotations

import io
import math
import os
import zipfile
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest
import torch

from ssmr_cli.errors import ModelError
from ssmr_cli.estimation import online, torchzip
from ssmr_cli.estimation.checkpoint import Checkpoint, load_checkpoint
from ssmr_cli.estimation.fast import StreamingEngine
from ssmr_cli.estimation.frozen import FrozenCheckpoint, read_frozen
from ssmr_cli.estimation.networks import SkidNet, SlipNet
from ssmr_cli.model.architectures import SkidArch, SlipArch, weight_shapes

from .conftest import learned_drive_imports

SHIPPED = sorted(online.SHIPPED_CHECKPOINTS.glob("*.pt"))


def _same(ours: object, theirs: object, where: str = "payload") -> None:
    """``ours`` (torchzip) is ``theirs`` (torch.load) with every tensor a numpy array of the
    same dtype, shape and bits."""
    if isinstance(theirs, torch.Tensor):
        assert isinstance(ours, np.ndarray), where
        want = theirs.numpy()
        assert ours.dtype == want.dtype and ours.shape == want.shape, where
        assert ours.tobytes() == np.ascontiguousarray(want).tobytes(), where
    elif isinstance(theirs, dict):
        assert isinstance(ours, dict) and list(ours) == list(theirs), where
        assert type(ours) is type(theirs), where  # an OrderedDict stays one
        for k in theirs:
            _same(ours[k], theirs[k], f"{where}[{k!r}]")
    elif isinstance(theirs, list | tuple):
        assert type(ours) is type(theirs) and len(ours) == len(theirs), where
        for i, (a, b) in enumerate(zip(ours, theirs, strict=True)):
            _same(a, b, f"{where}[{i}]")
    elif isinstance(theirs, float) and math.isnan(theirs):
        assert isinstance(ours, float) and math.isnan(ours), where
    else:
        assert type(ours) is type(theirs) and ours == theirs, where


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_every_shipped_checkpoint_reads_tensor_for_tensor_as_torch_load(path: Path) -> None:
    data = path.read_bytes()
    theirs = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    _same(torchzip.load(data), theirs)


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_a_shipped_checkpoint_read_without_torch_is_load_checkpoint_frozen(path: Path) -> None:
    ours = read_frozen(path)
    assert isinstance(ours, FrozenCheckpoint)
    ref = load_checkpoint(path).frozen()
    for net, want in ((ours.slip, ref.slip), (ours.skid, ref.skid)):
        assert net.arch == want.arch and list(net.weights) == list(want.weights)
        for k, a in net.weights.items():
            assert a.dtype == np.float32 and a.tobytes() == want.weights[k].tobytes(), k
    for f in ("slip_scaler", "skid_scaler", "robot", "rate_hz", "window", "period_samples",
              "data_sha256", "package_version", "slip_features", "skid_features", "path",
              "file_sha256"):
        assert getattr(ours, f) == getattr(ref, f), f
    assert ours.extra.keys() == ref.extra.keys()
    assert (ours.confidence is None) == (ref.confidence is None)
    if ours.confidence is not None and ref.confidence is not None:
        for f in ("x_mean", "x_std", "z_mean", "z_std", "reference", "ref_sq"):
            assert getattr(ours.confidence, f).tobytes() == getattr(ref.confidence, f).tobytes()
        assert (ours.confidence.k, ours.confidence.threshold) == (ref.confidence.k,
                                                                   ref.confidence.threshold)
    # and the compiled engine built from either gives the same estimates, bit for bit
    rows = np.random.default_rng(7).normal(size=(80, len(ref.skid_features)))
    a, b = StreamingEngine(ours), StreamingEngine(ref)
    for row in rows:
        assert a.push(row) == b.push(row)


def test_weight_shapes_are_the_networks_state_dicts() -> None:
    for arch, net in ((SlipArch(), SlipNet()), (SkidArch(), SkidNet()),
                      (SlipArch(n_features=10, conv_filters=(8, 9), lstm_units=(5, 7),
                                dense_units=11), None),
                      (SkidArch(conv_kernels=(2, 4), dense_units=(6, 3)), None)):
        model = net if net is not None else (SlipNet(arch) if isinstance(arch, SlipArch)
                                             else SkidNet(arch))  # type: ignore[arg-type]
        assert weight_shapes(arch) == {k: tuple(v.shape)
                                       for k, v in model.state_dict().items()}


def test_a_saved_checkpoint_reads_without_torch_as_it_was_saved(checkpoint: Checkpoint,
                                                                 tmp_path: Path) -> None:
    sha = checkpoint.save(tmp_path / "m.pt")
    ours = read_frozen(tmp_path / "m.pt")
    assert ours is not None and ours.file_sha256 == sha
    want = checkpoint.frozen()
    for k, a in ours.skid.weights.items():
        assert a.tobytes() == want.skid.weights[k].tobytes()
        assert not a.flags.writeable  # shared by every drive of a process


def _zip_with_pickle(tmp_path: Path, obj: object) -> bytes:
    """A torch-format zip whose data.pkl is ``obj`` pickled by the standard pickler."""
    import pickle

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("archive/data.pkl", pickle.dumps(obj, protocol=2))
        z.writestr("archive/byteorder", "little")
    return buf.getvalue()


def test_anything_but_plain_containers_and_tensors_is_left_to_torch(tmp_path: Path) -> None:
    with pytest.raises(torchzip.Unsupported, match=r"(os|posix)\.system"):
        torchzip.load(_zip_with_pickle(tmp_path, os.system))
    with pytest.raises(torchzip.Unsupported, match="not a zip archive"):
        torchzip.load(b"not a torch file")
    buf = io.BytesIO()
    torch.save({"t": torch.zeros(3, dtype=torch.complex64)}, buf)  # no plain storage type
    with pytest.raises(torchzip.Unsupported, match="ComplexFloatStorage"):
        torchzip.load(buf.getvalue())
    buf = io.BytesIO()
    torch.save({"a": torch.arange(12.0).reshape(3, 4).t()[1:], "b": OrderedDict(x=1)}, buf)
    out = torchzip.load(buf.getvalue())  # a strided view of a shared storage: its values
    np.testing.assert_array_equal(out["a"], np.arange(12.0, dtype=np.float32)
                                  .reshape(3, 4).T[1:])
    assert isinstance(out["b"], OrderedDict)


def test_a_damaged_storage_is_left_to_torch(checkpoint: Checkpoint, tmp_path: Path) -> None:
    checkpoint.save(tmp_path / "m.pt")
    src = zipfile.ZipFile(tmp_path / "m.pt")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for info in src.infolist():
            data = src.read(info)
            z.writestr(info, data[:-4] if info.filename.endswith("/data/0") else data)
    (tmp_path / "cut.pt").write_bytes(buf.getvalue())
    assert read_frozen(tmp_path / "cut.pt") is None
    with pytest.raises(ModelError, match=r"cut\.pt: "):  # torch's loader says what is wrong
        online.load_checkpoint_once(tmp_path / "cut.pt", frozen=True)


def test_weights_that_do_not_fit_are_load_checkpoints_error_on_the_torch_free_path(
        checkpoint: Checkpoint, tmp_path: Path) -> None:
    payload = checkpoint.to_payload()
    payload["slip"]["arch"]["lstm_units"] = [40, 50]
    torch.save(payload, tmp_path / "bad.pt")
    assert read_frozen(tmp_path / "bad.pt") is None
    with pytest.raises(ModelError, match=r"bad\.pt: weights do not fit the architecture"):
        online.load_checkpoint_once(tmp_path / "bad.pt", frozen=True)
    payload = checkpoint.to_payload()
    payload["skid"]["state_dict"]["out.bias"] = torch.tensor([math.nan])
    torch.save(payload, tmp_path / "nan.pt")
    with pytest.raises(ModelError, match=r"nan\.pt: skid\.state_dict\['out\.bias'\]: 1 of 1 "
                                         r"weights are not finite"):
        online.load_checkpoint_once(tmp_path / "nan.pt", frozen=True)
    torch.save({"format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(ModelError, match=r"other\.pt: not an ssmr estimator checkpoint"):
        read_frozen(tmp_path / "other.pt")


def test_a_learned_drive_imports_no_torch(tmp_path: Path) -> None:
    """`ssmr drive --controller smc-ss` reads the shipped checkpoint without torch and its
    compiled estimator runs: torch is never imported (~2-3 CPU s of start-up a process), nor
    scipy.linalg (~0.4 CPU s)."""
    imported, run = learned_drive_imports(tmp_path, "{kind: learned, fallback: true}")
    assert "ssmr_cli.estimation.fast" in imported  # the learned estimator ran ...
    assert not {m for m in imported if m == "torch" or m.startswith("torch.")}  # ... no torch
    # ... and no scipy.linalg, which numba's BLAS probe would import (ssmr_cli.jit): the
    # probe's attempt is listed, but none of the modules scipy.linalg's own import loads
    assert "numba.np.arraymath" in imported
    assert not {m for m in imported if m.startswith("scipy.linalg._")}
    meta = (run / "run.yaml").read_text()
    assert "checkpoint_sha256" in meta and "ended: completed" in meta
