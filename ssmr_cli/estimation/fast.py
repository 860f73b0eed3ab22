"""Streaming inference of both estimators: the same numbers as the torch models, less work per
estimate.

Windows overlap: with a 50-sample window and an estimate every 2 samples, consecutive windows
share 48 samples. This engine exploits it exactly (no approximation):

- the convolutions are local, so each new sample adds one new output column of each
  convolution and the older columns are reused;
- each window's LSTMs start from a zero state at the window's first column, so a window's
  recurrence cannot be reused by the next one -- but all windows that are "in flight" (started
  and not yet ended: sequence length / period of them) see the same new column at the same
  sample, so they are advanced together, one step per sample: one (windows x units) matrix
  product per layer instead of one matrix-vector product per window and time step. The first
  layer's input projection is shared by all of them;
- the slip model's decoder reads the code of a finished window repeated over time, so it runs
  when a window ends (torch's LSTM kernel, one call).

The per-window result is the torch model's up to float32 rounding (tested to 1e-5). Small
element-wise operations are numpy's (cheap calls); the sigmoid/tanh of the gate matrices run
in torch on the same memory (vectorised, faster than numpy's tanh here).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import torch
from torch import nn

from ssmr_cli.estimation.checkpoint import Checkpoint
from ssmr_cli.estimation.dataset import Scaler
from ssmr_cli.estimation.features import SKID_FEATURES, SLIP_FEATURES
from ssmr_cli.estimation.networks import (
    SkidNet,
    SlipNet,
    _ConvFront,
    lstm_param,
    sequence_length,
)

F32 = npt.NDArray[np.float32]


def _np(t: torch.Tensor) -> F32:
    return np.ascontiguousarray(t.detach().cpu().numpy().astype(np.float32))


def _lstm_weights(lstm: nn.LSTM) -> tuple[F32, F32, F32]:
    """(W_ih^T, W_hh^T, b) with the gates reordered from torch's (i, f, g, o) to (i, f, o, g),
    so that the three sigmoid gates are contiguous."""
    h = lstm.hidden_size
    order = np.r_[0:2 * h, 3 * h:4 * h, 2 * h:3 * h]
    w_ih = _np(lstm_param(lstm, "weight_ih_l0"))[order]
    w_hh = _np(lstm_param(lstm, "weight_hh_l0"))[order]
    b = np.add(_np(lstm_param(lstm, "bias_ih_l0")), _np(lstm_param(lstm, "bias_hh_l0")))[order]
    return np.ascontiguousarray(w_ih.T), np.ascontiguousarray(w_hh.T), b


class _Front:
    """Both convolutions, one new output column per sample."""

    def __init__(self, front: _ConvFront, scaler: Scaler, n_features: int) -> None:
        c1, c2 = front.conv1, front.conv2
        self.k1, self.k2 = int(c1.kernel_size[0]), int(c2.kernel_size[0])
        # Conv1d weight (out, in, k) -> (out, k*in) to match a (k, in) buffer flattened by rows
        self.w1 = np.ascontiguousarray(
            _np(c1.weight).transpose(0, 2, 1).reshape(c1.out_channels, -1))
        self.b1 = _np(c1.bias)  # type: ignore[arg-type]
        self.w2 = np.ascontiguousarray(
            _np(c2.weight).transpose(0, 2, 1).reshape(c2.out_channels, -1))
        self.b2 = _np(c2.bias)  # type: ignore[arg-type]
        self.mean = np.asarray(scaler.x_mean, dtype=np.float32)
        self.std = np.asarray(scaler.x_std, dtype=np.float32)
        self.n_features = n_features
        self.rows = np.zeros((self.k1, n_features), np.float32)
        self.cols1 = np.zeros((self.k2, c1.out_channels), np.float32)
        self.count = 0

    def reset(self) -> None:
        self.count = 0

    def push(self, row: npt.NDArray[np.float64]) -> F32 | None:
        """The new column of the second convolution, or None while the buffers fill."""
        self.rows[:-1] = self.rows[1:]
        # as Scaler.transform_x: float64 arithmetic, then float32
        self.rows[-1] = (row[:self.n_features] - self.mean) / self.std
        self.count += 1
        if self.count < self.k1:
            return None
        self.cols1[:-1] = self.cols1[1:]
        np.maximum(self.w1 @ self.rows.ravel() + self.b1, 0.0, out=self.cols1[-1])
        if self.count < self.k1 + self.k2 - 1:
            return None
        out: F32 = np.maximum(self.w2 @ self.cols1.ravel() + self.b2, 0.0)
        return out


class _Layer:
    """One LSTM layer's state for ``n`` in-flight windows, with preallocated work buffers.

    ``h`` may be a view into a wider buffer (the next layer's input), so a stacked layer reads
    [h1 | h2] with one matrix product."""

    def __init__(self, lstm: nn.LSTM, n: int, h_view: F32 | None = None) -> None:
        self.w_ih_t, self.w_hh_t, self.b = _lstm_weights(lstm)
        hd = lstm.hidden_size
        self.hd = hd
        self.h: F32 = h_view if h_view is not None else np.zeros((n, hd), np.float32)
        self.c: F32 = np.zeros((n, hd), np.float32)
        self.g: F32 = np.zeros((n, 4 * hd), np.float32)
        self.tmp: F32 = np.zeros((n, hd), np.float32)
        g_t = torch.from_numpy(self.g)
        self._sig = g_t[:, :3 * hd]
        self._tanh = g_t[:, 3 * hd:]
        self._c_t = torch.from_numpy(self.c)
        self._tmp_t = torch.from_numpy(self.tmp)
        self.i, self.f, self.o, self.gg = (self.g[:, :hd], self.g[:, hd:2 * hd],
                                           self.g[:, 2 * hd:3 * hd], self.g[:, 3 * hd:])

    def zero(self, slot: int) -> None:
        self.h[slot] = 0.0
        self.c[slot] = 0.0

    def cell(self) -> None:
        """Finish a step from the pre-activations in ``g``."""
        self._sig.sigmoid_()
        self._tanh.tanh_()
        np.multiply(self.c, self.f, out=self.c)
        np.multiply(self.i, self.gg, out=self.tmp)
        np.add(self.c, self.tmp, out=self.c)
        torch.tanh(self._c_t, out=self._tmp_t)
        np.multiply(self.o, self.tmp, out=self.h)


class _Streams:
    """In-flight bookkeeping shared by both models: which slot starts, which window ends."""

    def __init__(self, seq_len: int, first_col: int, period: int) -> None:
        self.seq_len = seq_len
        self.first_col = first_col  # sample index (from 0) of the first conv column
        self.period = period
        self.n = math.ceil(seq_len / period)

    def starting_slot(self, sample: int) -> int | None:
        r = sample - self.first_col
        return (r // self.period) % self.n if r >= 0 and r % self.period == 0 else None

    def ending_slot(self, sample: int) -> int | None:
        r = sample - self.first_col - self.seq_len + 1
        return (r // self.period) % self.n if r >= 0 and r % self.period == 0 else None


class _Stream:
    """What both models' streams share: the convolutions, the slot bookkeeping, the first
    LSTM layer's step (its input column is the same for every window) and the output."""

    def __init__(self, front: _Front, seq_len: int, period: int, out: nn.Linear,
                 scaler: Scaler) -> None:
        self.front = front
        self.seq_len = seq_len
        self.streams = _Streams(seq_len, front.k1 + front.k2 - 2, period)
        self.w_o = _np(out.weight)[0]
        self.b_o = float(out.bias.detach()[0])
        self.y_mean, self.y_std = scaler.y_mean, scaler.y_std

    def reset(self) -> None:
        self.front.reset()

    @staticmethod
    def first_layer_step(layer: _Layer, u: F32) -> None:
        gx = u @ layer.w_ih_t + layer.b
        np.matmul(layer.h, layer.w_hh_t, out=layer.g)
        layer.g += gx
        layer.cell()

    def output(self, z: F32) -> float:
        """The linear output layer, back in label units."""
        return float(z @ self.w_o + self.b_o) * self.y_std + self.y_mean


class _SlipStream(_Stream):
    def __init__(self, net: SlipNet, scaler: Scaler, window: int, period: int) -> None:
        super().__init__(_Front(net.front, scaler, len(SLIP_FEATURES)),
                         sequence_length(net.arch, window), period, net.out, scaler)
        self.enc = _Layer(net.encoder, self.streams.n)
        dec = net.decoder
        # torch's LSTM kernel called directly (the module's forward adds ~0.1 ms of checks)
        self._dec_weights = [lstm_param(dec, n).detach() for n in
                             ("weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0")]
        self._dec_h0 = torch.zeros(1, 1, dec.hidden_size)
        self.w_d = _np(net.dense.weight)
        self.b_d = _np(net.dense.bias)

    def push(self, row: npt.NDArray[np.float64], sample: int) -> float | None:
        u = self.front.push(row)
        if u is None:
            return None
        start = self.streams.starting_slot(sample)
        if start is not None:
            self.enc.zero(start)
        self.first_layer_step(self.enc, u)
        end = self.streams.ending_slot(sample)
        if end is None:
            return None
        code = torch.from_numpy(np.repeat(self.enc.h[end][None, None, :], self.seq_len, axis=1))
        with torch.inference_mode():
            # args after the weights: bias, layers, dropout, train, bidirectional, batch_first
            _, h_dec, _ = torch._VF.lstm(code, (self._dec_h0, self._dec_h0),
                                         self._dec_weights, True, 1, 0.0, False, False, True)
        return self.output(np.maximum(self.w_d @ h_dec[-1, 0].numpy() + self.b_d, 0.0))


class _SkidStream(_Stream):
    def __init__(self, net: SkidNet, scaler: Scaler, window: int, period: int) -> None:
        super().__init__(_Front(net.front, scaler, len(SKID_FEATURES)),
                         sequence_length(net.arch, window), period, net.out, scaler)
        n = self.streams.n
        h1, h2 = net.arch.lstm_units
        self.z = np.zeros((n, h1 + h2), np.float32)  # [h1 | h2]: the second layer's input
        self.l1 = _Layer(net.lstm1, n, self.z[:, :h1])
        self.l2 = _Layer(net.lstm2, n, self.z[:, h1:])
        self.w2_t = np.ascontiguousarray(np.vstack([self.l2.w_ih_t, self.l2.w_hh_t]))
        self.w_d1, self.b_d1 = _np(net.dense1.weight), _np(net.dense1.bias)
        self.w_d2, self.b_d2 = _np(net.dense2.weight), _np(net.dense2.bias)

    def push(self, row: npt.NDArray[np.float64], sample: int) -> float | None:
        u = self.front.push(row)
        if u is None:
            return None
        l1, l2 = self.l1, self.l2
        start = self.streams.starting_slot(sample)
        if start is not None:
            l1.zero(start)
            l2.zero(start)
        self.first_layer_step(l1, u)
        np.matmul(self.z, self.w2_t, out=l2.g)
        l2.g += l2.b
        l2.cell()
        end = self.streams.ending_slot(sample)
        if end is None:
            return None
        z = np.maximum(self.w_d1 @ l2.h[end] + self.b_d1, 0.0)
        return self.output(np.maximum(self.w_d2 @ z + self.b_d2, 0.0))


class StreamingEngine:
    """Drop-in for :class:`~ssmr_cli.estimation.online.TorchEngine`: same rows in, same
    estimates out, at the same samples."""

    def __init__(self, ckpt: Checkpoint) -> None:
        self.window = ckpt.window
        self.period = ckpt.period_samples
        self.slip = _SlipStream(ckpt.slip, ckpt.slip_scaler, ckpt.window, ckpt.period_samples)
        self.skid = _SkidStream(ckpt.skid, ckpt.skid_scaler, ckpt.window, ckpt.period_samples)
        self._sample = -1

    def reset(self) -> None:
        self._sample = -1
        self.slip.reset()
        self.skid.reset()

    def push(self, row: npt.NDArray[np.float64]) -> tuple[float, float] | None:
        self._sample += 1
        s = self.slip.push(row, self._sample)
        k = self.skid.push(row, self._sample)
        if s is None or k is None:
            # both models' windows end at the same samples (window - 1 + q * period)
            return None
        return s, k
