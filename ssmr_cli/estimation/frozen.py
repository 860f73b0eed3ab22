"""A checkpoint's contents for inference, without torch: what the compiled engine
(:mod:`~ssmr_cli.estimation.fast`) and the learned estimator's bookkeeping need.

:class:`~ssmr_cli.estimation.checkpoint.Checkpoint` holds torch modules (training, the
reference engine). A drive runs the compiled engine, which needs only each network's weights as
arrays; importing torch to unpickle them was ~2-3 CPU s of every process that drives SMC-SS
(most of a campaign's start-up). :func:`read_frozen` reads the same file with the torch-free
reader of :mod:`~ssmr_cli.estimation.torchzip` and checks it as
:func:`~ssmr_cli.estimation.checkpoint.load_checkpoint` does (the checks of the payload are
this module's, shared by both). A file it cannot take, or whose weights do not fit the
architecture or are not finite, is left to ``load_checkpoint`` (None), whose error names the
problem in torch's words.

The numbers are the same either way (tests, on every shipped checkpoint): float32 weights as
stored, the confidence fit's float64 arrays, the scalers' Python floats.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ssmr_cli import __version__
from ssmr_cli.errors import ModelError
from ssmr_cli.estimation import torchzip
from ssmr_cli.estimation.confidence import WindowDensity
from ssmr_cli.estimation.dataset import Scaler
from ssmr_cli.estimation.features import (
    INPUT_SETS,
    SKID_FEATURES,
    SLIP_FEATURES,
    InputSet,
    input_set_of,
    skid_features,
    slip_features,
)
from ssmr_cli.model.architectures import (
    SkidArch,
    SlipArch,
    min_window,
    skid_arch_from_dict,
    slip_arch_from_dict,
    weight_shapes,
)
from ssmr_cli.model.geometry import RobotProfile

FORMAT = "ssmr-slip-skid-estimators/1"

#: Robot geometry a checkpoint records (labels depend on it, Eqs. 11, 14, 15).
GEOMETRY_KEYS: tuple[str, ...] = ("name", "wheel_radius_m", "track_m", "x0_m")

#: bounds on a checkpoint's numbers, so a corrupt or hostile file cannot ask for a 3.6 GiB
#: window buffer or a network with negative layer sizes
MAX_WINDOW = 10_000
MAX_UNITS = 4096
MAX_RATE_HZ = 1000.0

F32 = npt.NDArray[np.float32]


def robot_geometry(profile: RobotProfile) -> dict[str, Any]:
    return {k: getattr(profile, k) for k in GEOMETRY_KEYS}


def _section(payload: dict[str, Any], key: str, where: str) -> Any:
    if key not in payload:
        raise ModelError(f"{where}: not an ssmr estimator checkpoint (no {key!r})")
    return payload[key]


def _int(value: Any, where: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ModelError(f"{where}: expected a whole number, got {value!r:.60}")
    if not lo <= value <= hi:
        raise ModelError(f"{where}: {value} is outside {lo}..{hi}")
    return value


def _check_arch(d: Any, default: SlipArch | SkidArch, where: str) -> dict[str, Any]:
    """An architecture mapping whose every field has the default's shape and a sane value."""
    if not isinstance(d, dict):
        raise ModelError(f"{where}: expected a mapping, got {type(d).__name__}")
    out: dict[str, Any] = {}
    for key, ref in default.as_dict().items():
        if key not in d:
            raise ModelError(f"{where}.{key}: missing")
        value = d[key]
        if isinstance(ref, float):  # a dropout rate
            if isinstance(value, bool) or not isinstance(value, int | float) or not (
                    0.0 <= float(value) < 1.0):
                raise ModelError(f"{where}.{key}: expected a rate in [0, 1), got {value!r:.60}")
            out[key] = float(value)
        elif isinstance(ref, tuple | list):
            if not isinstance(value, list | tuple) or len(value) != len(ref):
                raise ModelError(f"{where}.{key}: expected {len(ref)} whole numbers, got "
                                 f"{value!r:.60}")
            out[key] = [_int(v, f"{where}.{key}", 1, MAX_UNITS) for v in value]
        else:
            hi = 1_000_000 if key == "batch_size" else MAX_UNITS
            out[key] = _int(value, f"{where}.{key}", 1, hi)
    unknown = sorted(set(d) - set(out))
    if unknown:
        raise ModelError(f"{where}: unknown keys {unknown}")
    return out


def _check_scaler(d: Any, n_features: int, where: str) -> Scaler:
    """The scaler, with one finite mean and one positive std per feature."""
    if not isinstance(d, dict):
        raise ModelError(f"{where}: expected a mapping, got {type(d).__name__}")
    scaler = Scaler.from_dict(d)
    for key in ("x_mean", "x_std"):
        values = getattr(scaler, key)
        if len(values) != n_features:
            raise ModelError(f"{where}.{key}: {len(values)} values for {n_features} features")
    numbers = (*scaler.x_mean, *scaler.x_std, scaler.y_mean, scaler.y_std)
    if not all(math.isfinite(v) for v in numbers):
        raise ModelError(f"{where}: non-finite values")
    if min(*scaler.x_std, scaler.y_std) <= 0:
        raise ModelError(f"{where}: standard deviations must be positive")
    return scaler


@dataclass
class CheckpointContext:
    """What a checkpoint holds besides its two networks: the scalers, the robot and the
    timing its labels mean, its provenance and the OOD score's fit (None: a checkpoint
    without one; SMC-SS's fallback needs it). One definition for the trained
    :class:`~ssmr_cli.estimation.checkpoint.Checkpoint` and :class:`FrozenCheckpoint`."""

    slip_scaler: Scaler
    skid_scaler: Scaler
    robot: dict[str, Any]
    rate_hz: float
    window: int
    period_samples: int
    data_sha256: str
    package_version: str = __version__
    slip_features: tuple[str, ...] = SLIP_FEATURES
    skid_features: tuple[str, ...] = SKID_FEATURES
    extra: dict[str, Any] = field(default_factory=dict)
    confidence: WindowDensity | None = None
    path: Path | None = None
    file_sha256: str | None = None

    @property
    def inputs(self) -> InputSet:
        """The input set of the feature lists (:func:`~ssmr_cli.estimation.features.
        input_set_of`); a ModelError if they are none of this package's."""
        inputs = input_set_of(self.slip_features, self.skid_features)
        if inputs is None:
            where = str(self.path) if self.path else "checkpoint"
            raise ModelError(f"{where}: its features are none of this package's input sets")
        return inputs

    def context(self) -> dict[str, Any]:
        """The context's fields by name (to build the other kind of checkpoint from it)."""
        return {f.name: getattr(self, f.name) for f in fields(CheckpointContext)}


@dataclass(frozen=True)
class Header:
    """A checkpoint payload's contents besides the weights, checked (:func:`parse_payload`)."""

    slip_arch: SlipArch
    skid_arch: SkidArch
    context: CheckpointContext
    #: each network's weights as the payload holds them (torch tensors or numpy arrays)
    slip_state: Any
    skid_state: Any


def parse_payload(payload: Any, where: str) -> Header:
    """Check a checkpoint's payload (as unpickled, by torch or :mod:`torchzip`) but for its
    weights' fit; a ModelError naming ``where`` and the field otherwise."""
    p = where
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        fmt = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise ModelError(f"{p}: not an ssmr estimator checkpoint (format {fmt!r}, "
                         f"expected {FORMAT!r})")
    slip_d = _section(payload, "slip", str(p))
    skid_d = _section(payload, "skid", str(p))
    for name, section in (("slip", slip_d), ("skid", skid_d)):
        if not isinstance(section, dict) or "arch" not in section or "scaler" not in section:
            raise ModelError(f"{p}: {name}: expected a mapping with arch, scaler, state_dict")
        features = section.get("features", [])
        if not isinstance(features, list | tuple) or not all(
                isinstance(f, str) for f in features):
            raise ModelError(f"{p}: {name}.features: expected a list of column names")
    slip_arch: SlipArch = slip_arch_from_dict(_check_arch(slip_d["arch"], SlipArch(),
                                                          f"{p}: slip.arch"))
    skid_arch: SkidArch = skid_arch_from_dict(_check_arch(skid_d["arch"], SkidArch(),
                                                          f"{p}: skid.arch"))
    window = _int(_section(payload, "window", str(p)), f"{p}: window",
                  max(min_window(slip_arch), min_window(skid_arch)), MAX_WINDOW)
    period = _int(_section(payload, "period_samples", str(p)), f"{p}: period_samples", 1, window)
    rate = _section(payload, "rate_hz", str(p))
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not (
            math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise ModelError(f"{p}: rate_hz: expected a rate in (0, {MAX_RATE_HZ:g}] Hz, "
                         f"got {rate!r:.60}")
    extra = payload.get("extra", {})
    if not isinstance(extra, dict):
        raise ModelError(f"{p}: extra: expected a mapping, got {type(extra).__name__}")
    robot = _section(payload, "robot", str(p))
    if not isinstance(robot, dict):
        raise ModelError(f"{p}: robot: expected a mapping, got {type(robot).__name__}")
    slip_scaler = _check_scaler(slip_d["scaler"], slip_arch.n_features, f"{p}: slip.scaler")
    skid_scaler = _check_scaler(skid_d["scaler"], skid_arch.n_features, f"{p}: skid.scaler")
    states = [_state(slip_d, f"{p}: slip"), _state(skid_d, f"{p}: skid")]
    if isinstance(states[0], list) != isinstance(states[1], list) or (
            isinstance(states[0], list) and len(states[0]) != len(states[1])):
        raise ModelError(f"{p}: slip and skid must both be ensembles of as many members, or "
                         "both single networks")
    conf = payload.get("confidence")
    confidence = (WindowDensity.from_dict(conf, skid_arch.n_features, str(p))
                  if conf is not None else None)
    context = CheckpointContext(
        slip_scaler, skid_scaler, dict(robot), float(rate), window, period,
        str(_section(payload, "data_sha256", str(p))),
        str(payload.get("package_version", "unknown")), tuple(slip_d.get("features", ())),
        tuple(skid_d.get("features", ())), dict(extra), confidence)
    return Header(slip_arch, skid_arch, context, states[0], states[1])


def _state(section: dict[str, Any], where: str) -> Any:
    """A model's weights as the payload holds them: its ``state_dict``, or, for a deep
    ensemble, the list of its ``members``' state dicts (at least two); None if neither."""
    if "members" not in section:
        return section.get("state_dict")
    members = section["members"]
    if "state_dict" in section:
        raise ModelError(f"{where}: both state_dict and members; a network is one or the "
                         "other")
    if not isinstance(members, list) or len(members) < 2:
        raise ModelError(f"{where}.members: expected a list of at least 2 state dicts, got "
                         f"{members!r:.60}")
    return members


@dataclass(frozen=True)
class FrozenNet:
    """One trained network for inference: its architecture and its weights (float32 arrays,
    keyed as torch's state_dict: ``front.conv1.weight``, ``encoder.weight_ih_l0``...)."""

    arch: SlipArch | SkidArch
    weights: dict[str, F32]


@dataclass(frozen=True)
class FrozenEnsemble:
    """A deep ensemble of one model for inference: its members (at least two, one
    architecture); the estimate is the mean of theirs."""

    members: tuple[FrozenNet, ...]

    @property
    def arch(self) -> SlipArch | SkidArch:
        return self.members[0].arch


@dataclass
class FrozenCheckpoint(CheckpointContext):
    """A checkpoint for inference (the compiled engine): the context of
    :class:`~ssmr_cli.estimation.checkpoint.Checkpoint` with each network as a
    :class:`FrozenNet`, or a :class:`FrozenEnsemble` of them (``Checkpoint.frozen()`` gives
    one from a loaded checkpoint)."""

    slip: FrozenNet | FrozenEnsemble = field(kw_only=True)
    skid: FrozenNet | FrozenEnsemble = field(kw_only=True)

    @property
    def members(self) -> int:
        """How many networks per model (1: no ensemble)."""
        return len(self.slip.members) if isinstance(self.slip, FrozenEnsemble) else 1

    def member_checkpoints(self) -> list[FrozenCheckpoint]:
        """One checkpoint per ensemble member (its slip and skid networks, this context;
        ``[self]`` without an ensemble): what one compiled engine runs each."""
        if not isinstance(self.slip, FrozenEnsemble):
            return [self]
        assert isinstance(self.skid, FrozenEnsemble)
        return [dataclasses.replace(self, slip=a, skid=b)
                for a, b in zip(self.slip.members, self.skid.members, strict=True)]


def _frozen_net(state: Any, arch: SlipArch | SkidArch) -> FrozenNet | None:
    """The weights of ``state`` (numpy arrays from torchzip) if they are exactly the
    network's (same keys, shapes, float32, finite); None otherwise (torch's loader says
    what is wrong)."""
    shapes = weight_shapes(arch)
    if not isinstance(state, dict) or list(state) != list(shapes):
        return None
    weights: dict[str, F32] = {}
    for key, shape in shapes.items():
        a = state[key]
        if not (isinstance(a, np.ndarray) and a.dtype == np.float32 and a.shape == shape
                and np.isfinite(a).all()):
            return None
        a.setflags(write=False)  # shared by every drive of the process
        weights[key] = a
    return FrozenNet(arch, weights)


def _frozen_model(state: Any, arch: SlipArch | SkidArch) -> FrozenNet | FrozenEnsemble | None:
    """:func:`_frozen_net` of a network, or of each member of an ensemble (a list of state
    dicts); None if any does not fit."""
    if not isinstance(state, list):
        return _frozen_net(state, arch)
    members = [_frozen_net(s, arch) for s in state]
    if any(m is None for m in members):
        return None
    return FrozenEnsemble(tuple(m for m in members if m is not None))


def read_frozen(path: Path | str, data: bytes | None = None) -> FrozenCheckpoint | None:
    """The checkpoint at ``path`` (its bytes: ``data``, if read already) for inference,
    read without torch; None if this reader cannot take it or its weights do not fit (read
    it with ``load_checkpoint``, which says why). A payload that is read but wrong is the
    same ModelError ``load_checkpoint`` gives."""
    p = Path(path)
    if data is None:
        try:
            data = p.read_bytes()
        except OSError:
            return None
    try:
        payload = torchzip.load(data)
    except torchzip.Unsupported:
        return None
    h = parse_payload(payload, str(p))
    slip, skid = _frozen_model(h.slip_state, h.slip_arch), _frozen_model(h.skid_state,
                                                                        h.skid_arch)
    if slip is None or skid is None:
        return None
    return FrozenCheckpoint(slip=slip, skid=skid, **{
        **h.context.context(), "path": p, "file_sha256": hashlib.sha256(data).hexdigest()})


def check_compatible(ckpt: Any, profile: RobotProfile) -> None:
    """ModelError unless the checkpoint's (a Checkpoint's or a FrozenCheckpoint's) features
    are this package's and its robot geometry is ``profile``'s (the labels, and so the
    estimates, depend on r, 2c and x0)."""
    where = str(ckpt.path) if ckpt.path else "checkpoint"
    inputs = input_set_of(ckpt.slip_features, ckpt.skid_features)
    if inputs is None:
        known = "; ".join(f"{i}: slip {list(slip_features(i))}, skid {list(skid_features(i))}"
                          for i in INPUT_SETS)
        raise ModelError(
            f"{where}: features do not match: checkpoint has slip {list(ckpt.slip_features)} and "
            f"skid {list(ckpt.skid_features)}, this package computes the input sets {known}"
        )
    if ckpt.slip.arch.n_features != len(slip_features(inputs)) or (
        ckpt.skid.arch.n_features != len(skid_features(inputs))
    ):
        raise ModelError(f"{where}: model input sizes do not match the feature lists")
    mine = robot_geometry(profile)
    diff = []
    for key in GEOMETRY_KEYS:
        theirs = ckpt.robot.get(key)
        if key == "name" or not isinstance(theirs, int | float):
            same = theirs == mine[key]
        else:
            same = abs(float(theirs) - float(mine[key])) <= 1e-9
        if not same:
            diff.append(f"{key}: checkpoint {theirs!r}, robot {mine[key]!r}")
    if diff:
        raise ModelError(f"{where}: trained for another robot ({'; '.join(diff)})")
