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

The per-window result is the torch model's up to float32 rounding (tested to 1e-5). Matrix
products and the sigmoid/tanh of the gate matrices run in torch (its BLAS follows
``torch.set_num_threads``; numpy's OpenBLAS would start its own threads, which on a busy CPU
made a period 25x slower); the small element-wise operations are numpy's (cheaper calls), on
the same memory.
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


def _t(a: F32) -> torch.Tensor:
    """A torch view of a float32 numpy array (same memory)."""
    return torch.from_numpy(a)


def _lstm_weights(lstm: nn.LSTM) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(W_ih, W_hh^T, b) with the gates reordered from torch's (i, f, g, o) to (i, f, o, g),
    so that the three sigmoid gates are contiguous."""
    h = lstm.hidden_size
    order = np.r_[0:2 * h, 3 * h:4 * h, 2 * h:3 * h]
    w_ih = _np(lstm_param(lstm, "weight_ih_l0"))[order]
    w_hh = _np(lstm_param(lstm, "weight_hh_l0"))[order]
    b = np.add(_np(lstm_param(lstm, "bias_ih_l0")), _np(lstm_param(lstm, "bias_hh_l0")))[order]
    return (_t(np.ascontiguousarray(w_ih)), _t(np.ascontiguousarray(w_hh.T)),
            _t(np.ascontiguousarray(b)))


def _linear(layer: nn.Linear) -> tuple[torch.Tensor, torch.Tensor]:
    return _t(_np(layer.weight)), _t(_np(layer.bias))


class _Front:
    """Both convolutions, one new output column per sample."""

    def __init__(self, front: _ConvFront, scaler: Scaler, n_features: int) -> None:
        c1, c2 = front.conv1, front.conv2
        self.k1, self.k2 = int(c1.kernel_size[0]), int(c2.kernel_size[0])
        # Conv1d weight (out, in, k) -> (out, k*in) to match a (k, in) buffer flattened by rows
        self.w1 = _t(np.ascontiguousarray(
            _np(c1.weight).transpose(0, 2, 1).reshape(c1.out_channels, -1)))
        self.b1 = _t(_np(c1.bias))  # type: ignore[arg-type]
        self.w2 = _t(np.ascontiguousarray(
            _np(c2.weight).transpose(0, 2, 1).reshape(c2.out_channels, -1)))
        self.b2 = _t(_np(c2.bias))  # type: ignore[arg-type]
        self.mean = np.asarray(scaler.x_mean, dtype=np.float32)
        self.std = np.asarray(scaler.x_std, dtype=np.float32)
        self.n_features = n_features
        self.rows = np.zeros((self.k1, n_features), np.float32)
        self.cols1 = np.zeros((self.k2, c1.out_channels), np.float32)
        self.col1_new = np.zeros(c1.out_channels, np.float32)
        self.col2 = np.zeros(c2.out_channels, np.float32)
        self._rows_t, self._cols1_t = _t(self.rows).view(-1), _t(self.cols1).view(-1)
        self._col1_new_t, self.col2_t = _t(self.col1_new), _t(self.col2)
        self.count = 0

    def reset(self) -> None:
        self.count = 0

    def push(self, row: npt.NDArray[np.float64]) -> bool:
        """Take a feature row; True once ``col2_t`` holds a new column of the second
        convolution (False while the buffers fill)."""
        self.rows[:-1] = self.rows[1:]
        # as Scaler.transform_x: float64 arithmetic, then float32
        self.rows[-1] = (row[:self.n_features] - self.mean) / self.std
        self.count += 1
        if self.count < self.k1:
            return False
        torch.addmv(self.b1, self.w1, self._rows_t, out=self._col1_new_t)
        self.cols1[:-1] = self.cols1[1:]
        np.maximum(self.col1_new, 0.0, out=self.cols1[-1])
        if self.count < self.k1 + self.k2 - 1:
            return False
        torch.addmv(self.b2, self.w2, self._cols1_t, out=self.col2_t)
        np.maximum(self.col2, 0.0, out=self.col2)
        return True


class _Layer:
    """One LSTM layer's state for ``n`` in-flight windows, with preallocated work buffers.

    ``h`` may be a view into a wider buffer (the next layer's input), so a stacked layer reads
    [h1 | h2] with one matrix product."""

    def __init__(self, lstm: nn.LSTM, n: int, h_view: F32 | None = None) -> None:
        self.w_ih, self.w_hh_t, self.b = _lstm_weights(lstm)
        hd = lstm.hidden_size
        self.hd = hd
        self.h: F32 = h_view if h_view is not None else np.zeros((n, hd), np.float32)
        self.c: F32 = np.zeros((n, hd), np.float32)
        self.g: F32 = np.zeros((n, 4 * hd), np.float32)
        self.gx: F32 = np.zeros(4 * hd, np.float32)
        self.tmp: F32 = np.zeros((n, hd), np.float32)
        self.h_t, self.g_t, self.gx_t = _t(self.h), _t(self.g), _t(self.gx)
        self._sig = self.g_t[:, :3 * hd]
        self._tanh = self.g_t[:, 3 * hd:]
        self._c_t = _t(self.c)
        self._tmp_t = _t(self.tmp)
        self.i, self.f, self.o, self.gg = (self.g[:, :hd], self.g[:, hd:2 * hd],
                                           self.g[:, 2 * hd:3 * hd], self.g[:, 3 * hd:])

    def zero(self, slot: int) -> None:
        self.h[slot] = 0.0
        self.c[slot] = 0.0

    def step_shared_input(self, u: torch.Tensor) -> None:
        """One step of every window with the same input column ``u``."""
        torch.addmv(self.b, self.w_ih, u, out=self.gx_t)
        torch.addmm(self.gx_t, self.h_t, self.w_hh_t, out=self.g_t)
        self.cell()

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
    """What both models' streams share: the convolutions, the slot bookkeeping and the linear
    output layer."""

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

    def output(self, z: F32) -> float:
        """The linear output layer, back in label units."""
        return float(np.dot(z, self.w_o) + self.b_o) * self.y_std + self.y_mean


def _dense_relu(w: torch.Tensor, b: torch.Tensor, x: torch.Tensor, out: F32) -> F32:
    torch.addmv(b, w, x, out=_t(out))
    np.maximum(out, 0.0, out=out)
    return out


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
        self.w_d, self.b_d = _linear(net.dense)
        self.z = np.zeros(net.arch.dense_units, np.float32)

    def push(self, row: npt.NDArray[np.float64], sample: int) -> float | None:
        if not self.front.push(row):
            return None
        start = self.streams.starting_slot(sample)
        if start is not None:
            self.enc.zero(start)
        self.enc.step_shared_input(self.front.col2_t)
        end = self.streams.ending_slot(sample)
        if end is None:
            return None
        code = self.enc.h_t[end].view(1, 1, -1).expand(1, self.seq_len, -1).contiguous()
        with torch.inference_mode():
            # args after the weights: bias, layers, dropout, train, bidirectional, batch_first
            _, h_dec, _ = torch._VF.lstm(code, (self._dec_h0, self._dec_h0),
                                         self._dec_weights, True, 1, 0.0, False, False, True)
        return self.output(_dense_relu(self.w_d, self.b_d, h_dec[-1, 0], self.z))


class _SkidStream(_Stream):
    def __init__(self, net: SkidNet, scaler: Scaler, window: int, period: int) -> None:
        super().__init__(_Front(net.front, scaler, len(SKID_FEATURES)),
                         sequence_length(net.arch, window), period, net.out, scaler)
        n = self.streams.n
        h1, h2 = net.arch.lstm_units
        self.z = np.zeros((n, h1 + h2), np.float32)  # [h1 | h2]: the second layer's input
        self.z_t = _t(self.z)
        self.l1 = _Layer(net.lstm1, n, self.z[:, :h1])
        self.l2 = _Layer(net.lstm2, n, self.z[:, h1:])
        w2 = torch.cat([self.l2.w_ih.T, self.l2.w_hh_t], dim=0).contiguous()
        self.w2_t = w2
        self.w_d1, self.b_d1 = _linear(net.dense1)
        self.w_d2, self.b_d2 = _linear(net.dense2)
        self.z1 = np.zeros(net.arch.dense_units[0], np.float32)
        self.z2 = np.zeros(net.arch.dense_units[1], np.float32)

    def push(self, row: npt.NDArray[np.float64], sample: int) -> float | None:
        if not self.front.push(row):
            return None
        l1, l2 = self.l1, self.l2
        start = self.streams.starting_slot(sample)
        if start is not None:
            l1.zero(start)
            l2.zero(start)
        l1.step_shared_input(self.front.col2_t)
        torch.addmm(l2.b, self.z_t, self.w2_t, out=l2.g_t)
        l2.cell()
        end = self.streams.ending_slot(sample)
        if end is None:
            return None
        z1 = _dense_relu(self.w_d1, self.b_d1, l2.h_t[end], self.z1)
        return self.output(_dense_relu(self.w_d2, self.b_d2, _t(z1), self.z2))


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
