"""Checkpoints: both models' weights with everything needed to use them online.

One ``.pt`` file (``torch.save`` of plain containers and tensors, loaded with
``weights_only=True``) holding, per model, the architecture, the feature names, the scaler and
the weights; and, shared, the sample rate, window length, estimator period, the robot geometry
the labels were computed with, the package version, the SHA-256 of the training data and the
training configuration and metrics; and the out-of-distribution score's reference windows
and threshold, calibrated on the validation windows (``confidence``,
:mod:`~ssmr_cli.estimation.confidence`; absent in checkpoints trained before it existed).
"""

from __future__ import annotations

import hashlib
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from ssmr_cli.errors import ModelError

# the payload's format and checks, torch-free (a drive reads checkpoints without torch)
from ssmr_cli.estimation.frozen import (
    FORMAT,
    GEOMETRY_KEYS,
    CheckpointContext,
    FrozenCheckpoint,
    FrozenEnsemble,
    FrozenNet,
    check_compatible,
    parse_payload,
    robot_geometry,
)
from ssmr_cli.estimation.networks import Ensemble, SkidNet, SlipNet
from ssmr_cli.runs.atomic import write_bytes

__all__ = ["FORMAT", "GEOMETRY_KEYS", "Checkpoint", "check_compatible", "load_checkpoint",
           "robot_geometry"]


@dataclass
class Checkpoint(CheckpointContext):
    """Both trained estimators and their context; see the module docstring."""

    #: each model's network, or its deep ensemble (``members`` in the training config)
    slip: SlipNet | Ensemble = field(kw_only=True)
    skid: SkidNet | Ensemble = field(kw_only=True)

    @property
    def members(self) -> int:
        """How many networks per model (1: no ensemble)."""
        return len(self.slip.members) if isinstance(self.slip, Ensemble) else 1

    def to_payload(self) -> dict[str, Any]:
        if self.members != (len(self.skid.members) if isinstance(self.skid, Ensemble) else 1):
            raise ModelError("a checkpoint's slip and skid ensembles must have as many "
                             "members")
        return {
            "format": FORMAT,
            "package_version": self.package_version,
            "torch_version": str(torch.__version__),
            "robot": dict(self.robot),
            "rate_hz": float(self.rate_hz),
            "window": int(self.window),
            "period_samples": int(self.period_samples),
            "data_sha256": self.data_sha256,
            "slip": {"arch": self.slip.arch.as_dict(), "features": list(self.slip_features),
                     "scaler": self.slip_scaler.as_dict(), **_weights(self.slip)},
            "skid": {"arch": self.skid.arch.as_dict(), "features": list(self.skid_features),
                     "scaler": self.skid_scaler.as_dict(), **_weights(self.skid)},
            "extra": self.extra,
            **({"confidence": _tensor_reference(self.confidence.as_dict())}
               if self.confidence else {}),
        }

    def frozen(self) -> FrozenCheckpoint:
        """This checkpoint for inference: each network's weights as float32 arrays (what
        :func:`~ssmr_cli.estimation.frozen.read_frozen` reads from the file, without torch)."""
        def arrays(net: nn.Module) -> FrozenNet:
            return FrozenNet(net.arch, {k: np.ascontiguousarray(  # type: ignore[arg-type]
                v.detach().cpu().numpy().astype(np.float32)) for k, v in net.state_dict().items()})

        nets: list[FrozenNet | FrozenEnsemble] = [
            FrozenEnsemble(tuple(arrays(m) for m in net.members))
            if isinstance(net, Ensemble) else arrays(net) for net in (self.slip, self.skid)]
        return FrozenCheckpoint(slip=nets[0], skid=nets[1], **self.context())

    def save(self, path: Path | str) -> str:
        """Write the checkpoint; returns the file's SHA-256."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        buf = io.BytesIO()
        torch.save(self.to_payload(), buf)
        data = buf.getvalue()
        write_bytes(p, data)  # whole or not at all
        self.path = p
        self.file_sha256 = hashlib.sha256(data).hexdigest()
        return self.file_sha256


def _weights(net: nn.Module) -> dict[str, Any]:
    """A network's weights in its payload section: ``state_dict``, or an ensemble's
    ``members`` (one state dict each, in order). A reader that knows no ensemble finds no
    ``state_dict`` and refuses the file instead of driving one member."""
    if isinstance(net, Ensemble):
        return {"members": [m.state_dict() for m in net.members]}
    return {"state_dict": net.state_dict()}


def _tensor_reference(conf: dict[str, Any]) -> dict[str, Any]:
    """The confidence fit with its reference windows as one float64 tensor: torch's
    weights-only loader reads a tensor at once, where 2,000 × 22 Python floats took ~0.35 s
    (a cost every SMC-SS drive paid when it loaded the checkpoint)."""
    try:
        return {**conf, "reference": torch.tensor(conf["reference"], dtype=torch.float64)}
    except (KeyError, TypeError, ValueError):  # not an array: written as it is, refused on load
        return conf


def _check_finite(state: dict[str, torch.Tensor], where: str) -> None:
    """Every weight finite: a network with one NaN or infinite weight gives NaN estimates on
    every cycle, so SMC-SS would skip its compensation throughout and drive plain SMC."""
    for key, tensor in state.items():
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            bad = int((~torch.isfinite(tensor)).sum())
            raise ModelError(
                f"{where}[{key!r}]: {bad} of {tensor.numel()} weights are not finite (NaN or "
                "inf): the estimator cannot produce finite estimates; retrain it with "
                "`ssmr train`")


def load_checkpoint(path: Path | str) -> Checkpoint:
    """Read a checkpoint written by :meth:`Checkpoint.save`; a file that is not one, or whose
    weights do not fit its architecture, is a ModelError naming the file."""
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"{p}: checkpoint not found")
    data = p.read_bytes()
    try:
        payload = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds (pickle, zip, runtime)
        raise ModelError(f"{p}: not a readable torch checkpoint: {exc}") from None
    h = parse_payload(payload, str(p))
    try:
        if h.slip_state is None or h.skid_state is None:
            raise KeyError("state_dict")
        slip: SlipNet | Ensemble
        skid: SkidNet | Ensemble
        if isinstance(h.slip_state, list):  # an ensemble (parse_payload: both, as many)
            slips = [SlipNet(h.slip_arch) for _ in h.slip_state]
            skids = [SkidNet(h.skid_arch) for _ in h.skid_state]
            for net, state in zip([*slips, *skids], [*h.slip_state, *h.skid_state],
                                  strict=True):
                net.load_state_dict(state)
            slip, skid = Ensemble(slips), Ensemble(skids)
        else:
            slip, skid = SlipNet(h.slip_arch), SkidNet(h.skid_arch)
            slip.load_state_dict(h.slip_state)
            skid.load_state_dict(h.skid_state)
    except (KeyError, TypeError, RuntimeError) as exc:
        raise ModelError(f"{p}: weights do not fit the architecture: {exc}") from None
    for name, net in (("slip", slip), ("skid", skid)):
        _check_finite(net.state_dict(), f"{p}: {name}.state_dict")
    slip.eval()
    skid.eval()
    return Checkpoint(slip=slip, skid=skid, **{
        **h.context.context(), "path": p, "file_sha256": hashlib.sha256(data).hexdigest()})
