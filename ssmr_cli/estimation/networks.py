"""The slip (CNN-LSTM-AE) and undesired-skid (CNN-LSTM) estimators of Section V, Table 1.

Both take a window of past feature rows, shape (batch, window, features), standardised, and
return one standardised value per window (the label at the window's last sample).

Shared decisions (the paper's Fig. 2 is not shown, so these are ours):

- Conv1D layers use 'valid' padding (Keras' default) and ReLU; the dense layers before the
  output use ReLU; the output is linear. Average pooling of size 1 (Table 1) is the identity
  and is kept as such. Dropout rows of Table 1 sit where the table lists them.
- LSTMs have one bias vector per gate, as Keras has. torch's LSTM has two (``bias_ih`` and
  ``bias_hh``); ``bias_hh`` is zeroed and frozen, so the trainable parameter count is Keras'
  and matches the paper's 83,210 for the slip model (with 10 input features).

The "AE" of the slip model (a decision, documented in the README): an LSTM encoder-decoder.
The first LSTM (44 units) reads the convolutional feature sequence and its final hidden state
is the code -- a 44-value bottleneck of the whole window; the code is repeated once per time
step (Keras' RepeatVector) and the second LSTM (50 units) decodes it; the decoder's last hidden
state goes through the dense head. RepeatVector has no weights, so this reading reproduces the
stated 83,210 exactly, as does Table 1's layer list. The model is trained end-to-end on the
slip label only (no reconstruction loss: a reconstruction head would add weights the count does
not have). The skid model (CNN-LSTM) stacks its LSTMs plainly: the second reads the first's
whole output sequence.

Undesired-skid parameter count: Table 1 as printed, with 11 features, gives 126,527 trainable
parameters, not the 129,775 the text states. No single entry of Table 1 changed to another
value (1..399), nor torch's second bias, yields 129,775; we build Table 1 as printed.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from ssmr_cli.model.architectures import (  # Table 1, torch-free (configs use it)
    SkidArch,
    SlipArch,
)

#: Trainable parameters the paper states (Section V) and what Table 1 gives.
SLIP_PARAMETERS_PAPER = 83_210
SKID_PARAMETERS_PAPER = 129_775
SKID_PARAMETERS_TABLE1 = 126_527


def lstm_param(lstm: nn.LSTM, name: str) -> torch.Tensor:
    """A weight of a one-layer LSTM (``weight_ih_l0``, ``bias_hh_l0``, ...) as a tensor."""
    p = getattr(lstm, name)
    assert isinstance(p, torch.Tensor)
    return p


def _keras_lstm(n_in: int, n_hidden: int) -> nn.LSTM:
    lstm = nn.LSTM(n_in, n_hidden, batch_first=True)
    b_hh = lstm_param(lstm, "bias_hh_l0")
    with torch.no_grad():
        b_hh.zero_()
    b_hh.requires_grad_(False)
    return lstm


class _ConvFront(nn.Module):
    """Conv1D -> ReLU -> Conv1D -> ReLU -> AveragePooling(1) -> Dropout, on (B, W, F)."""

    def __init__(self, n_features: int, filters: tuple[int, int], kernels: tuple[int, int],
                 dropout: float) -> None:
        super().__init__()
        self.conv1 = nn.Conv1d(n_features, filters[0], kernels[0])
        self.conv2 = nn.Conv1d(filters[0], filters[1], kernels[1])
        self.pool = nn.AvgPool1d(1)
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = torch.relu(self.conv1(x.transpose(1, 2)))
        y = self.pool(torch.relu(self.conv2(y)))
        return self.dropout(y.transpose(1, 2))  # (B, T, C) for the LSTM


class SlipNet(nn.Module):
    """CNN-LSTM-AE slip estimator (Table 1, slip): conv front, LSTM encoder to a 44-value code,
    code repeated over the sequence, LSTM decoder, dense head."""

    def __init__(self, arch: SlipArch = SlipArch()) -> None:
        super().__init__()
        self.arch = arch
        self.front = _ConvFront(arch.n_features, arch.conv_filters, arch.conv_kernels,
                                arch.dropout_conv)
        self.encoder = _keras_lstm(arch.conv_filters[1], arch.lstm_units[0])
        self.decoder = _keras_lstm(arch.lstm_units[0], arch.lstm_units[1])
        self.dropout_lstm = nn.Dropout(arch.dropout_lstm)
        self.dense = nn.Linear(arch.lstm_units[1], arch.dense_units)
        self.dropout_dense = nn.Dropout(arch.dropout_dense)
        self.out = nn.Linear(arch.dense_units, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        seq = self.front(x)
        _, (h_enc, _) = self.encoder(seq)
        code = h_enc[-1]  # (B, 44): the bottleneck
        repeated = code.unsqueeze(1).expand(-1, seq.shape[1], -1).contiguous()
        _, (h_dec, _) = self.decoder(repeated)
        z = self.dropout_lstm(h_dec[-1])
        z = self.dropout_dense(torch.relu(self.dense(z)))
        return self.out(z).squeeze(-1)


class SkidNet(nn.Module):
    """CNN-LSTM undesired-skid estimator (Table 1, undesired skid): conv front, two stacked
    LSTMs, two dense layers."""

    def __init__(self, arch: SkidArch = SkidArch()) -> None:
        super().__init__()
        self.arch = arch
        self.front = _ConvFront(arch.n_features, arch.conv_filters, arch.conv_kernels,
                                arch.dropout_conv)
        self.lstm1 = _keras_lstm(arch.conv_filters[1], arch.lstm_units[0])
        self.lstm2 = _keras_lstm(arch.lstm_units[0], arch.lstm_units[1])
        self.dropout_lstm = nn.Dropout(arch.dropout_lstm)
        self.dense1 = nn.Linear(arch.lstm_units[1], arch.dense_units[0])
        self.dense2 = nn.Linear(arch.dense_units[0], arch.dense_units[1])
        self.dropout_dense = nn.Dropout(arch.dropout_dense)
        self.out = nn.Linear(arch.dense_units[1], 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        seq, _ = self.lstm1(self.front(x))
        _, (h2, _) = self.lstm2(seq)
        z = self.dropout_lstm(h2[-1])
        z = torch.relu(self.dense1(z))
        z = self.dropout_dense(torch.relu(self.dense2(z)))
        return self.out(z).squeeze(-1)


class Ensemble(nn.Module):
    """A deep ensemble: K trained networks of one architecture (``members``), whose estimate
    is the mean of theirs. The members share one scaler (trained on the same windows), so the
    mean of their standardised outputs is the mean in label units too."""

    def __init__(self, members: Sequence[SlipNet] | Sequence[SkidNet]) -> None:
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least 2 members, got {len(members)}")
        archs = {m.arch for m in members}
        if len(archs) != 1:
            raise ValueError("an ensemble's members must share one architecture")
        self.members = nn.ModuleList(members)
        self.arch: SlipArch | SkidArch = members[0].arch

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.stack([m(x) for m in self.members]).mean(dim=0)


def trainable_parameters(model: nn.Module) -> int:
    """Number of trainable parameters (Keras' "trainable params")."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
