"""Parameter counts and shapes of the two estimators (Section V, Table 1)."""

from __future__ import annotations

import pytest
import torch

from ssmr_cli.estimation.networks import (
    SKID_PARAMETERS_PAPER,
    SKID_PARAMETERS_TABLE1,
    SLIP_PARAMETERS_PAPER,
    SkidNet,
    SlipNet,
    trainable_parameters,
)
from ssmr_cli.model.architectures import SkidArch, min_window, sequence_length

torch.set_num_threads(1)


def test_slip_model_has_the_papers_83210_trainable_parameters() -> None:
    assert trainable_parameters(SlipNet()) == SLIP_PARAMETERS_PAPER == 83_210


def test_skid_model_has_table1s_count_not_the_stated_one() -> None:
    # Table 1 as printed with 11 features: 952 + 2720 (convs) + 12600 + 79376 (LSTMs, one
    # bias per gate) + 15982 + 14784 + 113 (dense) = 126,527; the text says 129,775.
    n = trainable_parameters(SkidNet())
    assert n == SKID_PARAMETERS_TABLE1 == 126_527
    assert n != SKID_PARAMETERS_PAPER


@pytest.mark.parametrize("net", [SlipNet, SkidNet])
def test_second_lstm_bias_is_zero_and_frozen(net: type[torch.nn.Module]) -> None:
    m = net()
    lstms = [mod for mod in m.modules() if isinstance(mod, torch.nn.LSTM)]
    assert len(lstms) == 2
    for lstm in lstms:
        assert not lstm.bias_hh_l0.requires_grad
        assert torch.count_nonzero(lstm.bias_hh_l0) == 0
    # torch's own count (two biases per gate) is larger by 4 * units per LSTM
    total = sum(p.numel() for p in m.parameters())
    assert total - trainable_parameters(m) == sum(4 * lstm.hidden_size for lstm in lstms)


@pytest.mark.parametrize(("net", "features"), [(SlipNet, 10), (SkidNet, 11)])
@pytest.mark.parametrize("window", [9, 20, 50])
def test_one_output_per_window(net: type[torch.nn.Module], features: int, window: int) -> None:
    torch.manual_seed(0)
    m = net().eval()
    with torch.inference_mode():
        y = m(torch.randn(3, window, features))
    assert y.shape == (3,)
    assert torch.isfinite(y).all()


def test_sequence_length_after_valid_convolutions() -> None:
    assert sequence_length(SkidArch(), 50) == 46
    assert min_window(SkidArch()) == 5
    assert sequence_length(SlipNet().arch, 50) == 42


def test_slip_decoder_reads_the_repeated_code() -> None:
    # The AE: changing the input only through the encoder's code changes the output; the
    # decoder sees the same vector at every step.
    torch.manual_seed(0)
    m = SlipNet().eval()
    seen = []
    m.decoder.register_forward_hook(lambda mod, inp, out: seen.append(inp[0]))
    with torch.inference_mode():
        m(torch.randn(2, 30, 10))
    dec_in = seen[0]
    assert dec_in.shape == (2, 30 - 8, 44)
    assert torch.equal(dec_in[:, :1].expand_as(dec_in), dec_in)
