"""Streaming inference of both estimators: the same numbers as the torch models, less work per
estimate, one compiled (numba) call per feature row.

Windows overlap: with a 50-sample window and an estimate every 2 samples, consecutive windows
share 48 samples. This engine exploits it exactly (no approximation):

- the convolutions are local, so each new sample adds one new output column of each
  convolution and the older columns are reused;
- each window's LSTMs start from a zero state at the window's first column, so a window's
  recurrence cannot be reused by the next one -- but all windows that are "in flight" (started
  and not yet ended: sequence length / period of them) see the same new column at the same
  sample, so they are advanced together, one step per sample: one (windows x units) matrix
  product per layer instead of one matrix-vector product per window and time step. The first
  layer's input projection is shared by all of them; the skid model's second layer reads each
  window's [h1 | h2] row with one product;
- the slip model's decoder reads the code of a finished window repeated over time, so its
  input projection is computed once and only its recurrence runs, when a window ends.

- an estimate needs only the window that ends at its row: each row runs in two phases
  (:func:`ssmr_cli.estimation.kernels.push`). :meth:`StreamingEngine.push` runs NOW (the new
  columns, the shared projections, the ending window's steps, its decoder and heads) and
  returns the estimate; :meth:`StreamingEngine.catch_up` runs REST (every other in-flight
  window's step), which the drive loop calls after sending the command, so the estimate's
  latency is ~0.09 ms while the work per period is unchanged. The rows are independent, so
  when REST runs changes no result.
- a run's first window is padded with copies of the rest row (``pad_start``): with every input
  equal, a window that started j steps ago has the first window's state after j steps, so
  :meth:`StreamingEngine.pad` steps only the first window and copies (1.5 ms, not 10).

The work is then ~4.9 M multiply-adds per 2-sample period (``benchmarks/bench_estimator.py``
prints it with this core's GEMM peak: at least ~0.22 ms here), most of it the skid model's
second LSTM. At these sizes torch's and numpy's per-call overhead was most of the time (~50
calls per sample), so the engine compiles both models into one operation table run by
:func:`ssmr_cli.estimation.kernels.push` (see there: the loops, the activations, compile
time). Padding for whole AVX2 vectors is exact: extra inputs meet zero weights, and the slip
LSTMs' extra units (44 -> 48, 50 -> 56) have zero weights and bias, so their state stays 0.

The per-window result is the torch model's up to float32 rounding (tested to 1e-5): products
summed in another order, tanh/sigmoid within 1e-6; the input scaling is Scaler.transform_x's
(float64 arithmetic, then float32) except that the scaler's mean and std are held in float32
in the weights array (a relative 6e-8 each). Single-threaded whatever
``torch.set_num_threads`` says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ssmr_cli.estimation import kernels as K
from ssmr_cli.estimation.dataset import Scaler
from ssmr_cli.estimation.frozen import FrozenCheckpoint, FrozenNet
from ssmr_cli.model.architectures import SkidArch, SlipArch, sequence_length

if TYPE_CHECKING:  # torch-free at run time: a drive reads its checkpoint without torch
    from ssmr_cli.estimation.checkpoint import Checkpoint

F32 = npt.NDArray[np.float32]

#: blocks of ``ws`` and the recurrent inputs are padded to whole AVX2 vectors (zero weights)
_LANES = 8


def _np(a: npt.ArrayLike) -> F32:
    return np.ascontiguousarray(np.asarray(a, np.float32))


def _round_up(n: int) -> int:
    return -(-n // _LANES) * _LANES


def _padded(w: F32, cols: int) -> F32:
    out = np.zeros((w.shape[0], cols), np.float32)
    out[:, :w.shape[1]] = w
    return out


class _Program:
    """Lays out the flat float32 weights-and-state array ``ws`` and writes the operations (see
    :mod:`~ssmr_cli.estimation.kernels`) and the int64 ``meta`` record of each model."""

    def __init__(self, period: int) -> None:
        self.parts: list[F32] = []
        self.size = 0
        self.ops: list[list[int]] = []
        self.meta = np.zeros(K.META_LEN, np.int64)
        self.meta[K.PERIOD] = period
        self.period = period
        self._conv2: tuple[F32, int, int] | None = None

    def _place(self, a: F32) -> int:
        off = self.size
        block = np.zeros(_round_up(a.size) + _LANES, np.float32)
        block[:a.size] = a.ravel()
        self.parts.append(block)
        self.size += block.size
        return off

    def weight(self, a: npt.ArrayLike) -> int:
        return self._place(np.asarray(a, np.float32))

    def state(self, *shape: int) -> int:
        return self._place(np.zeros(shape, np.float32))

    def op(self, code: int, *args: int, slot: tuple[int, int, int] | None = None) -> None:
        """``slot`` = (meta field, argument, row stride): the argument moves to that row."""
        reg, fld, stride = slot if slot is not None else (-1, 0, 0)
        self.ops.append([code, reg, fld, stride, *args, *[0] * (K.N_ARGS - len(args))])

    def section(self, base: int, s: int, start: int) -> None:
        """Section ``s`` of the model at ``base`` is ops[start:] (the ops written since)."""
        self.meta[base + K.M_SECTIONS + 2 * s:base + K.M_SECTIONS + 2 * s + 2] = (
            start, len(self.ops))

    def lstm_step(self, gates: int, c: int, h: int, h_stride: int, h_col: int, n: int,
                  hd: int, w: F32, bias: int, steps: int = 1, in_flight: bool = True) -> None:
        """``steps`` steps of n rows: gates = bias + h[:, :k] @ w.T for w (4 hd, k), k a
        multiple of 8, then the cell into h[:, h_col:h_col + hd]. ``in_flight``: one row per
        window slot (the phases split them, see kernels.push)."""
        k = w.shape[1]
        assert w.shape[0] == 4 * hd and k % _LANES == 0 and k <= h_stride
        self.op(K.OP_LSTM, gates, c, h, h_stride, h_col, n, hd,
                self.weight(np.ascontiguousarray(w.T)), k, bias, steps, int(in_flight))

    def matvec(self, out: int, w: F32, x: int, bias: int, relu: bool,
               slot: tuple[int, int, int] | None = None) -> None:
        self.op(K.OP_MATVEC, out, self.weight(w), w.shape[0], w.shape[1], x, bias, int(relu),
                slot=slot)

    def model(self, m: int, net: FrozenNet, scaler: Scaler, n_features: int,
              seq: int) -> tuple[int, int]:
        """Model ``m``'s meta record and its op sections A (the new row in) and B (the first
        convolution's new column); returns (its meta base, its number of window slots)."""
        base = K.MODEL0 + m * K.MODEL_LEN
        w = net.weights
        k1, k2 = (int(k) for k in net.arch.conv_kernels)
        o1, o2 = (int(f) for f in net.arch.conv_filters)
        n = math.ceil(seq / self.period)
        self.meta[base + K.M_K1], self.meta[base + K.M_K2] = k1, k2
        self.meta[base + K.M_SEQ], self.meta[base + K.M_N] = seq, n
        self.meta[base + K.M_FIRST] = k1 + k2 - 2  # sample index of the first conv column
        rows, cols1 = self.state(k1, n_features), self.state(k2, o1)
        mean = self.weight(np.asarray(scaler.x_mean, np.float32))
        std = self.weight(np.asarray(scaler.x_std, np.float32))
        start = len(self.ops)
        self.op(K.OP_SHIFT, rows, k1 * n_features, n_features)
        self.op(K.OP_SCALE, rows + (k1 - 1) * n_features, mean, std, n_features)
        self.section(base, 0, start)
        start = len(self.ops)
        # Conv1d weight (out, in, k) -> (out, k*in) to match a (k, in) buffer flattened by rows
        self.op(K.OP_SHIFT, cols1, k2 * o1, o1)
        self.matvec(cols1 + (k2 - 1) * o1,
                    _np(w["front.conv1.weight"]).transpose(0, 2, 1).reshape(o1, -1),
                    rows, self.weight(w["front.conv1.bias"]), True)
        self.section(base, 1, start)
        self._conv2 = (_np(w["front.conv2.weight"]).transpose(0, 2, 1).reshape(o2, -1),
                       cols1, self.weight(w["front.conv2.bias"]))
        return base, n

    def conv2(self) -> int:
        """The second convolution's new column (first op of section C); returns its offset."""
        assert self._conv2 is not None, "model() first"
        w, cols1, bias = self._conv2
        col2 = self.state(w.shape[0])
        self.matvec(col2, w, cols1, bias, True)
        return col2

    def lstm(self, lstm: _Lstm, n: int, hp: int) -> tuple[int, int, int]:
        """State of an LSTM layer of ``hp`` units for n windows: (gate pre-activations, c,
        bias)."""
        b = _np(lstm.param("bias_ih_l0")) + _np(lstm.param("bias_hh_l0"))
        return self.state(n, 4 * hp), self.state(n, hp), self.weight(_units(b, hp))

    def array(self) -> F32:
        return np.concatenate(self.parts)


def _units(a: F32, hp: int) -> F32:
    """Gate-stacked rows (4 hd, ...) of an LSTM of hd units as one of hp >= hd units: the
    extra units have zero weights and bias, so their c and h stay exactly 0 (gates 1/2, 1/2,
    0, 1/2: c = c/2 + 0, h = tanh(0) / 2) and change nothing; whole vectors in the cells."""
    hd = a.shape[0] // 4
    out = np.zeros((4, hp, *a.shape[1:]), np.float32)
    out[:, :hd] = a.reshape(4, hd, *a.shape[1:])
    return out.reshape(4 * hp, *a.shape[1:])


@dataclass(frozen=True)
class _Lstm:
    """One of a network's LSTM layers: its weights' prefix in the network's weights
    (``encoder``, ``lstm1``...) and its number of units."""

    net: FrozenNet
    prefix: str
    hidden_size: int

    def param(self, name: str) -> F32:
        """``weight_ih_l0``, ``bias_hh_l0``, ... of this layer."""
        return self.net.weights[f"{self.prefix}.{name}"]


def _w_ih(lstm: _Lstm, hp: int | None = None) -> F32:
    return _units(_np(lstm.param("weight_ih_l0")), hp or lstm.hidden_size)


def _w_hh(lstm: _Lstm, cols: int, hp: int | None = None) -> F32:
    return _units(_padded(_np(lstm.param("weight_hh_l0")), cols), hp or lstm.hidden_size)


def _frozen(ckpt: Checkpoint | FrozenCheckpoint) -> FrozenCheckpoint:
    """``ckpt`` for inference (a Checkpoint's torch modules as arrays)."""
    return ckpt if isinstance(ckpt, FrozenCheckpoint) else ckpt.frozen()


@dataclass(frozen=True, slots=True)
class EngineView:
    """What a compiled cycle that runs a :class:`StreamingEngine` itself takes of it
    (:meth:`StreamingEngine.kernel_view`): its live arrays (``ws``, advanced in place; the
    program's ``meta`` and ``ops``), the feature row's width, where the two outputs land in
    ``ws`` and their de-scaling (slip std, mean, skid std, mean)."""

    ws: npt.NDArray[np.float32]
    meta: npt.NDArray[np.int64]
    ops: npt.NDArray[np.int64]
    n_features: int
    slip_out: int
    skid_out: int
    y_scale: tuple[float, float, float, float]


class StreamingEngine:
    """Drop-in for :class:`~ssmr_cli.estimation.online.TorchEngine`: same rows in, same
    estimates out, at the same samples."""

    def kernel_view(self) -> EngineView:
        """The arrays and constants a compiled cycle running this engine takes (live)."""
        return EngineView(self._ws, self._meta, self._ops, self._n_features, self._slip_out,
                          self._skid_out, self._y)

    @property
    def pending(self) -> bool:
        """Whether the last push's deferred REST phase is still to run (``catch_up``)."""
        return self._pending

    @pending.setter
    def pending(self, value: bool) -> None:
        self._pending = bool(value)

    def __init__(self, ckpt: Checkpoint | FrozenCheckpoint) -> None:
        ckpt = _frozen(ckpt)
        if ckpt.members > 1:
            raise ValueError(f"a deep ensemble of {ckpt.members} members: run it with "
                             "EnsembleEngine (one StreamingEngine per member)")
        self.window = ckpt.window
        self.period = ckpt.period_samples
        prog = _Program(self.period)
        self._slip_out = self._slip(prog, ckpt)
        self._skid_out = self._skid(prog, ckpt)
        self._ws = prog.array()
        self._meta = prog.meta
        self._ops = np.asarray(prog.ops, np.int64)
        self._n_features = max(ckpt.slip.arch.n_features, ckpt.skid.arch.n_features)
        sc, sk = ckpt.slip_scaler, ckpt.skid_scaler
        self._y = (float(sc.y_std), float(sc.y_mean), float(sk.y_std), float(sk.y_mean))
        self._no_row = np.zeros(self._n_features, np.float64)
        # each model's per-window state arrays, (offset of slot 0's row, row width): what its
        # Z section zeroes when a window starts
        self._slots: list[list[tuple[int, int]]] = []
        for m in range(2):
            b = K.MODEL0 + m * K.MODEL_LEN + K.M_SECTIONS + 2 * 2
            zs = self._ops[self._meta[b]:self._meta[b + 1]]
            assert all(op[0] == K.OP_ZERO and op[4 + op[2]] >= 0 and op[3] == op[5] for op in zs)
            self._slots.append([(int(op[4]), int(op[3])) for op in zs])
        self._pending = False
        self.reset()
        # compile (or load numba's cache: ~0.5 s) now, on scratch state, not at the first
        # push: the drive loop builds the estimator before it opens the robot
        for phase in (K.PHASE_NOW, K.PHASE_REST):
            K.push(self._ws.copy(), self._meta.copy(), self._ops, self._no_row, phase)

    @staticmethod
    def _slip(p: _Program, ckpt: FrozenCheckpoint) -> int:
        net = ckpt.slip
        assert isinstance(net, FrozenNet), "one network per model (EnsembleEngine: several)"
        arch = net.arch
        assert isinstance(arch, SlipArch)
        base, n = p.model(0, net, ckpt.slip_scaler, arch.n_features,
                          sequence_length(arch, ckpt.window))
        enc, dec = _Lstm(net, "encoder", arch.lstm_units[0]), _Lstm(net, "decoder",
                                                                   arch.lstm_units[1])
        w = net.weights
        # both LSTMs padded to whole vectors of units (see _units)
        he, hd = _round_up(enc.hidden_size), _round_up(dec.hidden_size)
        h_enc = p.state(n, he)
        g_enc, c_enc, b_enc = p.lstm(enc, n, he)
        g_dec, c_dec, b_dec = p.lstm(dec, 1, hd)
        h_dec, gx_enc, gx_dec = p.state(hd), p.state(4 * he), p.state(4 * hd)
        start, end = base + K.M_START, base + K.M_END
        # Z: a window starts in slot `start`
        z0 = len(p.ops)
        p.op(K.OP_ZERO, h_enc, he, slot=(start, 0, he))
        p.op(K.OP_ZERO, c_enc, he, slot=(start, 0, he))
        p.section(base, 2, z0)
        # C: the new column into every in-flight window (input projection shared)
        c0 = len(p.ops)
        col2 = p.conv2()
        p.matvec(gx_enc, _w_ih(enc, he), col2, b_enc, False)
        p.lstm_step(g_enc, c_enc, h_enc, he, 0, n, he, _w_hh(enc, he, he), gx_enc)
        p.section(base, 3, c0)
        # D: the window in slot `end` is complete: decode its code (the input projection of
        # the repeated code once, then the recurrence), dense head
        d0 = len(p.ops)
        p.matvec(gx_dec, _w_ih(dec, hd), h_enc, b_dec, False, slot=(end, 4, he))
        p.op(K.OP_ZERO, h_dec, hd)
        p.op(K.OP_ZERO, c_dec, hd)
        p.lstm_step(g_dec, c_dec, h_dec, hd, 0, 1, hd, _w_hh(dec, hd, hd), gx_dec,
                    steps=int(p.meta[base + K.M_SEQ]), in_flight=False)
        z = p.state(arch.dense_units)
        p.matvec(z, _np(w["dense.weight"]), h_dec, p.weight(w["dense.bias"]), True)
        out = p.state(1)
        p.op(K.OP_DOT, out, z, p.weight(w["out.weight"][0]), arch.dense_units,
             p.weight(w["out.bias"]))
        p.section(base, 4, d0)
        return out

    @staticmethod
    def _skid(p: _Program, ckpt: FrozenCheckpoint) -> int:
        net = ckpt.skid
        assert isinstance(net, FrozenNet), "one network per model (EnsembleEngine: several)"
        arch = net.arch
        assert isinstance(arch, SkidArch)
        base, n = p.model(1, net, ckpt.skid_scaler, arch.n_features,
                          sequence_length(arch, ckpt.window))
        l1, l2 = _Lstm(net, "lstm1", arch.lstm_units[0]), _Lstm(net, "lstm2", arch.lstm_units[1])
        w = net.weights
        h1, h2 = l1.hidden_size, l2.hidden_size
        zw = _round_up(h1 + h2)
        z = p.state(n, zw)  # [h1 | h2] rows: the second layer's input, one product
        g1, c1, b1 = p.lstm(l1, n, h1)
        g2, c2, b2 = p.lstm(l2, n, h2)
        gx1 = p.state(4 * h1)
        start, end = base + K.M_START, base + K.M_END
        z0 = len(p.ops)
        p.op(K.OP_ZERO, z, zw, slot=(start, 0, zw))
        p.op(K.OP_ZERO, c1, h1, slot=(start, 0, h1))
        p.op(K.OP_ZERO, c2, h2, slot=(start, 0, h2))
        p.section(base, 2, z0)
        c0 = len(p.ops)
        col2 = p.conv2()
        p.matvec(gx1, _w_ih(l1), col2, b1, False)
        # layer 1 reads z[:, :round_up(h1)]; the columns past h1 (h2's) meet zero weights
        p.lstm_step(g1, c1, z, zw, 0, n, h1, _w_hh(l1, min(_round_up(h1), zw)), gx1)
        w2 = np.concatenate([_w_ih(l2), _np(l2.param("weight_hh_l0"))], axis=1)
        p.lstm_step(g2, c2, z, zw, h1, n, h2, _padded(w2, zw), b2)
        p.section(base, 3, c0)
        d0 = len(p.ops)
        n1, n2 = arch.dense_units
        z1, z2 = p.state(n1), p.state(n2)
        p.matvec(z1, _np(w["dense1.weight"]), z + h1, p.weight(w["dense1.bias"]), True,
                 slot=(end, 4, zw))
        p.matvec(z2, _np(w["dense2.weight"]), z1, p.weight(w["dense2.bias"]), True)
        out = p.state(1)
        p.op(K.OP_DOT, out, z2, p.weight(w["out.weight"][0]), n2, p.weight(w["out.bias"]))
        p.section(base, 4, d0)
        return out

    def reset(self) -> None:
        K.reset_stream(self._meta)
        self._pending = False

    def _row(self, row: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        # one float64 vector for the compiled code (which does not check bounds)
        row = np.ascontiguousarray(row, dtype=np.float64)
        if row.shape != (self._n_features,):
            raise ValueError(f"a feature row of {self._n_features} values expected, "
                             f"got shape {row.shape}")
        return row

    def pad(self, row: npt.NDArray[np.float64], count: int) -> None:
        """``count`` (< window) copies of ``row`` as the start of a new stream (after
        construction or :meth:`reset`): the run's history at rest (``pad_start``). The same
        state as ``count`` pushes and catch_ups, in ~1 ms instead of ~10: with every input
        equal, each window's LSTM state is that of the first window after as many steps, so
        only the first window (slot 0) is stepped and its states are copied to the others."""
        row = self._row(row)
        meta, ws = self._meta, self._ws
        if meta[K.SAMPLE] != -1:
            raise ValueError("pad() starts a stream: call it before any push (or after reset)")
        if not 0 <= count < self.window:
            raise ValueError(f"pad count {count} must be in [0, {self.window})")
        states: list[list[F32]] = [[], []]  # per model: slot 0's state after 1, 2, .. steps
        for _ in range(count):
            K.push(ws, meta, self._ops, row, K.PHASE_NOW)  # no window ends before `window` rows
            K.push(ws, meta, self._ops, row, K.PHASE_SLOT0)
            for m in range(2):
                b = K.MODEL0 + m * K.MODEL_LEN
                if meta[K.SAMPLE] >= meta[b + K.M_FIRST]:  # its LSTMs stepped
                    states[m].append(np.concatenate([ws[o:o + w] for o, w in self._slots[m]]))
        p = self.period
        for m in range(2):
            b = K.MODEL0 + m * K.MODEL_LEN
            steps, n = len(states[m]), int(meta[b + K.M_N])
            for t0 in range(p, steps, p):  # the window started at step t0 (slot 0 started at 0)
                s = (t0 // p) % n
                st, i = states[m][steps - t0 - 1], 0
                for o, w in self._slots[m]:
                    ws[o + s * w:o + (s + 1) * w] = st[i:i + w]
                    i += w
        self._pending = False

    def push(self, row: npt.NDArray[np.float64]) -> tuple[float, float] | None:
        """The row's NOW phase (after the previous row's REST, if :meth:`catch_up` has not
        run it): the estimate, if one is due at this row."""
        row = self._row(row)
        self.catch_up()
        self._pending = True
        # both models' windows end at the same samples (window - 1 + q * period)
        if not K.push(self._ws, self._meta, self._ops, row, K.PHASE_NOW):
            return None
        ys, ms, yk, mk = self._y
        return (float(self._ws[self._slip_out]) * ys + ms,
                float(self._ws[self._skid_out]) * yk + mk)

    def catch_up(self) -> None:
        """The last row's REST phase: the in-flight windows' steps no estimate needed yet
        (~0.17 ms a row). The drive loop runs it after sending the command, so it never delays
        one; if nobody calls it, the next :meth:`push` does."""
        if self._pending:
            self._pending = False
            K.push(self._ws, self._meta, self._ops, self._no_row, K.PHASE_REST)


class EnsembleEngine:
    """The compiled engine of a deep ensemble's checkpoint: one :class:`StreamingEngine` per
    member (its slip and skid networks, the shared scalers) fed the same rows; the estimate
    is the mean of the members' (in label units: the members share the scalers, so this is
    the torch ensemble's mean of standardised outputs, up to float32 rounding). Work per
    row: K times one engine's."""

    def __init__(self, ckpt: Checkpoint | FrozenCheckpoint) -> None:
        members = _frozen(ckpt).member_checkpoints()
        if len(members) < 2:
            raise ValueError("EnsembleEngine: the checkpoint holds one network per model; "
                             "use StreamingEngine")
        self.engines = [StreamingEngine(m) for m in members]
        self.window = self.engines[0].window
        self.period = self.engines[0].period

    @property
    def pending(self) -> bool:
        return any(e.pending for e in self.engines)

    def reset(self) -> None:
        for e in self.engines:
            e.reset()

    def pad(self, row: npt.NDArray[np.float64], count: int) -> None:
        for e in self.engines:
            e.pad(row, count)

    def push(self, row: npt.NDArray[np.float64]) -> tuple[float, float] | None:
        outs = [e.push(row) for e in self.engines]
        if outs[0] is None:  # every member's windows end at the same samples
            return None
        slip = math.fsum(o[0] for o in outs if o is not None) / len(outs)
        skid = math.fsum(o[1] for o in outs if o is not None) / len(outs)
        return slip, skid

    def catch_up(self) -> None:
        for e in self.engines:
            e.catch_up()
