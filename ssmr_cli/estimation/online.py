"""The learned estimator SMC-SS uses online: both models fed from the live Observation stream.

The drive loop builds it from a checkpoint path::

    est = load_learned_estimator(path, robot.profile, cycle_s=robot.cycle_s)
    ...
    estimate = est.update(obs, v_cmd_prev, w_cmd_prev)   # once per control cycle
    robot.command(...)
    est.catch_up()                                       # the deferred work, off the critical path

Each cycle gives one feature row (:func:`~ssmr_cli.estimation.features.feature_rows`, the code
training uses); once ``window`` rows are in, both models run every ``period`` (the checkpoint's
estimator period, 0.2 s by default), and the newest estimate is returned until the next one.
``update`` returns None until the first full window, and again after a reset: a missing IMU
sample or a time step longer than 1.5 cycles (a gap the models never saw in training) empties
the window.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol, overload

import numpy as np
import numpy.typing as npt

from ssmr_cli import jit
from ssmr_cli.errors import ModelError
from ssmr_cli.estimation import confidence
from ssmr_cli.estimation.base import Estimate
from ssmr_cli.estimation.confidence import KIND, SMOOTHING_S, ScoreSmoother
from ssmr_cli.estimation.dataset import GAP_FACTOR
from ssmr_cli.estimation.features import feature_rows, needs_wheels, rest_row
from ssmr_cli.estimation.frozen import FrozenCheckpoint, check_compatible, read_frozen
from ssmr_cli.model.geometry import RobotProfile
from ssmr_cli.types import Observation

if TYPE_CHECKING:  # torch is imported only by the reference engine and by load_checkpoint
    from ssmr_cli.estimation.checkpoint import Checkpoint
    from ssmr_cli.estimation.fast import EngineView

Backend = Literal["fast", "torch"]
#: cycle_s may differ from 1/rate_hz by this fraction.
CYCLE_TOLERANCE = 0.02


class WindowEngine(Protocol):
    """Turns a stream of feature rows into (s_v, sigma_v) every period, None in between."""

    def push(self, row: npt.NDArray[np.float64]) -> tuple[float, float] | None: ...

    def catch_up(self) -> None:
        """Work of the last row that no estimate needed yet (none, or done by the next push)."""
        ...

    def pad(self, row: npt.NDArray[np.float64], count: int) -> None:
        """Start a new stream with ``count`` (< window) copies of ``row``: as many pushes."""
        ...

    def reset(self) -> None: ...


class TorchEngine:
    """Reference engine: keeps the last ``window`` rows and runs both torch models on them."""

    def __init__(self, ckpt: Checkpoint | FrozenCheckpoint) -> None:
        if isinstance(ckpt, FrozenCheckpoint):  # the torch modules: from the file
            if ckpt.path is None:
                raise ModelError("the torch backend needs the checkpoint's torch modules")
            from ssmr_cli.estimation.checkpoint import load_checkpoint

            loaded = load_checkpoint(ckpt.path)
            if loaded.file_sha256 != ckpt.file_sha256:
                raise ModelError(f"{ckpt.path}: the checkpoint file changed since it was read")
            ckpt = loaded
        self.ckpt: Checkpoint = ckpt
        self.window = ckpt.window
        self.period = ckpt.period_samples
        self.n_slip = len(ckpt.slip_features)  # the slip inputs: the row's first columns
        self._rows = np.zeros((self.window, len(ckpt.skid_features)), dtype=np.float64)
        self._count = 0

    def reset(self) -> None:
        self._count = 0

    def catch_up(self) -> None:
        """Nothing deferred: push does all the work."""

    def pad(self, row: npt.NDArray[np.float64], count: int) -> None:
        for _ in range(count):
            self.push(row)

    def push(self, row: npt.NDArray[np.float64]) -> tuple[float, float] | None:
        self._rows[:-1] = self._rows[1:]
        self._rows[-1] = row
        self._count += 1
        if self._count < self.window or (self._count - self.window) % self.period:
            return None
        import torch

        ck = self.ckpt
        with torch.inference_mode():
            xs = torch.from_numpy(ck.slip_scaler.transform_x(self._rows[None, :, :self.n_slip]))
            xk = torch.from_numpy(ck.skid_scaler.transform_x(self._rows[None]))
            ys = float(ck.slip(xs)[0])
            yk = float(ck.skid(xk)[0])
        return (ys * ck.slip_scaler.y_std + ck.slip_scaler.y_mean,
                yk * ck.skid_scaler.y_std + ck.skid_scaler.y_mean)


def make_engine(ckpt: Checkpoint | FrozenCheckpoint, backend: Backend) -> WindowEngine:
    if backend == "torch":
        return TorchEngine(ckpt)
    if backend == "fast":
        from ssmr_cli.estimation.fast import EnsembleEngine, StreamingEngine

        # a deep ensemble's checkpoint: one compiled engine per member, their mean
        return EnsembleEngine(ckpt) if ckpt.members > 1 else StreamingEngine(ckpt)
    raise ModelError(f"unknown estimator backend {backend!r}; expected 'fast' or 'torch'")


@dataclass(frozen=True, slots=True)
class LearnedState:
    """A :class:`LearnedEstimator`'s state besides its arrays (:meth:`LearnedEstimator.
    export_state`): the previous IMU sample's time and yaw (None after a reset), the last
    estimate, the OOD score's smoothed value, the resets counted, whether the run started
    (its first window padded), whether the engine's deferred REST phase is pending."""

    prev_t_s: float | None
    prev_yaw_rad: float | None
    last: Estimate | None
    ood_value: float
    resets: int
    started: bool
    pending: bool


@dataclass(frozen=True, slots=True)
class LearnedView:
    """What a compiled cycle that runs a :class:`LearnedEstimator` itself takes of it
    (:meth:`LearnedEstimator.kernel_view`): the compiled engine's view, the OOD window's rows
    (live, oldest first), the largest gap between samples before a reset (s) and the OOD
    score smoother's weight."""

    engine: EngineView
    rows: npt.NDArray[np.float64]
    gap_s: float
    ood_alpha: float


class LearnedEstimator:
    """:class:`~ssmr_cli.estimation.base.SlipSkidEstimator` running the trained CNN-LSTM-AE
    (slip) and CNN-LSTM (undesired skid) online. ``backend="fast"`` (default) is the streaming,
    numba-compiled implementation of :mod:`ssmr_cli.estimation.fast`, equal to the torch models
    to 1e-5; ``"torch"`` runs the torch models on each window."""

    kind = "learned"

    def __init__(self, ckpt: Checkpoint | FrozenCheckpoint, profile: RobotProfile,
                 cycle_s: float,
                 backend: Backend = "fast") -> None:
        check_compatible(ckpt, profile)
        where = str(ckpt.path) if ckpt.path else "checkpoint"
        if not (cycle_s > 0 and abs(cycle_s * ckpt.rate_hz - 1.0) <= CYCLE_TOLERANCE):
            raise ModelError(
                f"{where}: trained at {ckpt.rate_hz:g} Hz (one sample every "
                f"{1 / ckpt.rate_hz:g} s) but the robot cycle is {cycle_s:g} s"
            )
        self.ckpt = ckpt
        self.profile = profile
        self.cycle_s = float(cycle_s)
        self.backend: Backend = backend
        self._engine = make_engine(ckpt, backend)
        self._prev_t: float | None = None
        self._prev_yaw: float | None = None
        self._last: Estimate | None = None
        self.resets = 0
        #: the last ``window`` feature rows (the OOD score's window), oldest first
        self._rows = np.zeros((ckpt.window, len(ckpt.skid_features)), np.float64)
        self._ood = ScoreSmoother(ckpt.period_samples / ckpt.rate_hz)
        if ckpt.confidence is not None:
            jit.warm_up([confidence.JITTED])  # the OOD score, before the first cycle
        #: pad the run's first window with rest rows, as the models were trained
        self.pad_start = bool(ckpt.extra.get("pad_start", False))
        self._started = False
        #: the checkpoint's input set (the paper's, or with the measured wheel speeds)
        self.inputs = ckpt.inputs
        self._wheels = needs_wheels(self.inputs)

    @classmethod
    def from_checkpoint(cls, path: Path | str, profile: RobotProfile, cycle_s: float,
                        backend: Backend = "fast") -> LearnedEstimator:
        return cls(load_checkpoint_once(path, frozen=backend == "fast"), profile, cycle_s,
                   backend)

    @property
    def engine(self) -> Any:
        """The estimation engine (with ``backend: fast`` a StreamingEngine, or an
        EnsembleEngine for a deep ensemble's checkpoint; else TorchEngine)."""
        return self._engine

    def kernel_view(self) -> LearnedView:
        """The arrays and constants a compiled cycle running this estimator takes (live);
        the engine must be the compiled one (``backend: fast``)."""
        from ssmr_cli.estimation.fast import StreamingEngine

        if not isinstance(self._engine, StreamingEngine):
            raise TypeError(f"{type(self._engine).__name__}: not the compiled engine")
        return LearnedView(self._engine.kernel_view(), self._rows, GAP_FACTOR * self.cycle_s,
                           self._ood.alpha)

    def export_state(self) -> LearnedState:
        """The estimator's state besides its arrays (see :class:`LearnedState`)."""
        from ssmr_cli.estimation.fast import StreamingEngine

        pending = isinstance(self._engine, StreamingEngine) and self._engine.pending
        return LearnedState(self._prev_t, self._prev_yaw, self._last, self._ood.value,
                            self.resets, self._started, pending)

    def import_state(self, state: LearnedState) -> None:
        """Take ``state`` as the estimator's (after a compiled cycle advanced its arrays)."""
        self._prev_t, self._prev_yaw = state.prev_t_s, state.prev_yaw_rad
        self._last = state.last
        self._ood.value, self.resets = state.ood_value, state.resets
        self._started = state.started
        from ssmr_cli.estimation.fast import StreamingEngine

        if isinstance(self._engine, StreamingEngine):
            self._engine.pending = state.pending

    def reset(self) -> None:
        """Forget the window (the next estimate needs a full new one)."""
        self._engine.reset()
        self._prev_t = None
        self._prev_yaw = None
        self._last = None
        self._ood.reset()

    def update(self, obs: Observation, v_cmd_mps: float, w_cmd_radps: float) -> Estimate | None:
        imu = obs.imu
        if imu is None:
            if self._prev_t is not None:
                self.resets += 1
            self.reset()
            return None
        if self._prev_t is not None:
            dt = obs.t_s - self._prev_t
            if not (0.0 < dt <= GAP_FACTOR * self.cycle_s):
                self.resets += 1
                self.reset()
        if self._prev_yaw is None:
            self._prev_t, self._prev_yaw = obs.t_s, imu.yaw_rad
            return None
        row = feature_rows(
            v_cmd_mps, w_cmd_radps, imu.roll_rad, imu.pitch_rad,
            (imu.gyro_x_radps, imu.gyro_y_radps, imu.gyro_z_radps),
            (imu.acc_x_mps2, imu.acc_y_mps2, imu.acc_z_mps2),
            imu.yaw_rad, self._prev_yaw, self.inputs,
            obs.wheel_l_radps if self._wheels else None,
            obs.wheel_r_radps if self._wheels else None, self.profile,
        )[0]
        self._prev_t, self._prev_yaw = obs.t_s, imu.yaw_rad
        if not np.isfinite(row).all():
            self.resets += 1
            self.reset()
            return None
        if self.pad_start and not self._started:
            # the run starts at rest: its history before the first row is the rest row
            rest = rest_row(row, self.inputs)
            self._engine.pad(rest, self.ckpt.window - 1)
            self._rows[:] = rest
        self._started = True
        self._rows[:-1] = self._rows[1:]
        self._rows[-1] = row
        out = self._engine.push(row)
        if out is not None:
            conf = self.ckpt.confidence
            # the engine estimates only on a full window, so _rows is that window
            score = self._ood.update(conf.score(self._rows)) if conf is not None else math.nan
            self._last = Estimate(s_v=out[0], sigma_v_mps=out[1], ood_score=score)
        return self._last

    def catch_up(self) -> None:
        """The deferred part of the last update (the in-flight windows' steps that no estimate
        needed yet, ~0.17 ms): the drive loop calls it after sending the command."""
        self._engine.catch_up()

    def describe(self) -> dict[str, Any]:
        ck = self.ckpt
        return {
            "kind": self.kind,
            "checkpoint": str(ck.path) if ck.path else None,
            "checkpoint_sha256": ck.file_sha256,
            "data_sha256": ck.data_sha256,
            "trained_with": ck.package_version,
            "robot": ck.robot.get("name"),
            "rate_hz": ck.rate_hz,
            "window": ck.window,
            "inputs": self.inputs,
            "period_s": ck.period_samples / ck.rate_hz,
            "backend": self.backend,
            **({"members": ck.members} if ck.members > 1 else {}),
            "resets": self.resets,
            "confidence": ({"kind": KIND, "k": ck.confidence.k,
                            "reference_windows": len(ck.confidence.reference),
                            "threshold": ck.confidence.threshold,
                            "smoothing_s": SMOOTHING_S}
                           if ck.confidence is not None else None),
        }



#: checkpoints this process has loaded, by (file, sha256 of its bytes, frozen), newest last
_LOADED: dict[tuple[str, str, bool], Checkpoint | FrozenCheckpoint] = {}
_LOADED_MAX = 8


def _load_with_torch(path: Path, frozen: bool) -> Checkpoint | FrozenCheckpoint:
    from ssmr_cli.estimation.checkpoint import load_checkpoint  # imports torch

    ckpt = load_checkpoint(path)
    return ckpt.frozen() if frozen else ckpt


@overload
def load_checkpoint_once(path: Path | str, frozen: Literal[False] = False) -> Checkpoint: ...


@overload
def load_checkpoint_once(path: Path | str, frozen: Literal[True]) -> FrozenCheckpoint: ...


@overload
def load_checkpoint_once(path: Path | str,
                         frozen: bool) -> Checkpoint | FrozenCheckpoint: ...


def load_checkpoint_once(path: Path | str,
                         frozen: bool = False) -> Checkpoint | FrozenCheckpoint:
    """:func:`~ssmr_cli.estimation.checkpoint.load_checkpoint`, once per process for the same
    file content: a campaign's drives (and a benchmark's) share the parsed checkpoint (~25 ms
    of torch's weights-only unpickling a load; ~1 ms to hash the file). The estimators only
    read a checkpoint, so one object serves them all; a file rewritten in between (another
    sha256) is loaded anew.

    ``frozen``: the checkpoint for inference (what the compiled engine takes), read without
    torch (:func:`~ssmr_cli.estimation.frozen.read_frozen`; ~2-3 CPU s less in a process that
    has not imported torch); a file that reader cannot take is loaded with torch and
    converted (the same numbers), or refused with load_checkpoint's error."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError:
        return _load_with_torch(p, frozen)  # its error, naming the file
    digest = hashlib.sha256(data).hexdigest()
    key = (str(p.resolve()), digest, frozen)
    ckpt = _LOADED.pop(key, None)
    if ckpt is None:
        ckpt = read_frozen(p, data) if frozen else None
        if ckpt is None:
            ckpt = _load_with_torch(p, frozen)
        if ckpt.file_sha256 != digest:  # rewritten while it was read: not kept
            return ckpt
        while len(_LOADED) >= _LOADED_MAX:
            _LOADED.pop(next(iter(_LOADED)))
    _LOADED[key] = ckpt
    return ckpt


#: Where checkpoints shipped with the package live: ``<profile name>.pt``.
SHIPPED_CHECKPOINTS = Path(__file__).resolve().parent / "checkpoints"


def load_learned_estimator(
    checkpoint: Path | str | None, profile: RobotProfile, cycle_s: float = 0.1,
    backend: Backend = "fast",
) -> LearnedEstimator:
    """The learned estimator for ``profile`` from ``checkpoint``; None means the checkpoint
    shipped for this robot (``ssmr_cli/estimation/checkpoints/<profile>.pt``), which must
    exist. ``cycle_s`` is the robot's cycle (100 ms on a Pioneer)."""
    if checkpoint is None:
        path = SHIPPED_CHECKPOINTS / f"{profile.name}.pt"
        if not path.is_file():
            raise ModelError(
                f"no checkpoint given and none shipped for robot {profile.name!r} ({path}): "
                "train one with `ssmr train` and set controller.estimator.checkpoint"
            )
        checkpoint = path
    return LearnedEstimator.from_checkpoint(checkpoint, profile, cycle_s, backend)
