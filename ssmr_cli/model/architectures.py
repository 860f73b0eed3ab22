"""The two estimators' architectures as printed in Table 1 (Section V): plain data, no torch,
so that configs (``ssmr train``'s batch sizes and window bounds) and checkpoints can use them
without importing the networks (:mod:`ssmr_cli.estimation.networks` builds them)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

#: The estimators' input sets (their columns: ssmr_cli.estimation.features): the paper's
#: (Section V) and, beyond the paper, the paper's plus the wheels' measured no-slip velocity.
#: Here, below both, so that the training config and the feature code share one definition.
InputSet = Literal["paper", "paper+wheels"]


@dataclass(frozen=True)
class SlipArch:
    """Table 1, slip column."""

    n_features: int = 10
    conv_filters: tuple[int, int] = (67, 73)
    conv_kernels: tuple[int, int] = (5, 5)
    dropout_conv: float = 0.2
    lstm_units: tuple[int, int] = (44, 50)
    dropout_lstm: float = 0.4
    dense_units: int = 298
    dropout_dense: float = 0.0
    batch_size: int = 64

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class SkidArch:
    """Table 1, undesired-skid column."""

    n_features: int = 11
    conv_filters: tuple[int, int] = (28, 32)
    conv_kernels: tuple[int, int] = (3, 3)
    dropout_conv: float = 0.0
    lstm_units: tuple[int, int] = (42, 121)
    dropout_lstm: float = 0.4
    dense_units: tuple[int, int] = (131, 112)
    dropout_dense: float = 0.5
    batch_size: int = 128

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def min_window(arch: SlipArch | SkidArch) -> int:
    """Shortest window the 'valid' convolutions accept (one time step left for the LSTMs)."""
    return arch.conv_kernels[0] + arch.conv_kernels[1] - 1


def sequence_length(arch: SlipArch | SkidArch, window: int) -> int:
    """Time steps the LSTMs see for a window of ``window`` samples."""
    return window - (arch.conv_kernels[0] - 1) - (arch.conv_kernels[1] - 1)


def _tuples(d: dict[str, Any]) -> dict[str, Any]:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}


def slip_arch_from_dict(d: dict[str, Any]) -> SlipArch:
    """The architecture as stored in a checkpoint (lists back to tuples)."""
    return SlipArch(**_tuples(d))


def skid_arch_from_dict(d: dict[str, Any]) -> SkidArch:
    return SkidArch(**_tuples(d))


def _lstm_shapes(prefix: str, n_in: int, units: int) -> dict[str, tuple[int, ...]]:
    return {f"{prefix}.weight_ih_l0": (4 * units, n_in),
            f"{prefix}.weight_hh_l0": (4 * units, units),
            f"{prefix}.bias_ih_l0": (4 * units,), f"{prefix}.bias_hh_l0": (4 * units,)}


def weight_shapes(arch: SlipArch | SkidArch) -> dict[str, tuple[int, ...]]:
    """Every weight of the network ``arch`` describes (its torch state_dict's keys) and its
    shape: what a checkpoint read without torch must hold (a test checks it against the
    networks of :mod:`ssmr_cli.estimation.networks`)."""
    (f0, f1), (k0, k1), (u0, u1) = arch.conv_filters, arch.conv_kernels, arch.lstm_units
    shapes: dict[str, tuple[int, ...]] = {
        "front.conv1.weight": (f0, arch.n_features, k0), "front.conv1.bias": (f0,),
        "front.conv2.weight": (f1, f0, k1), "front.conv2.bias": (f1,),
    }
    if isinstance(arch, SlipArch):
        shapes |= _lstm_shapes("encoder", f1, u0) | _lstm_shapes("decoder", u0, u1)
        shapes |= {"dense.weight": (arch.dense_units, u1), "dense.bias": (arch.dense_units,),
                   "out.weight": (1, arch.dense_units), "out.bias": (1,)}
    else:
        d0, d1 = arch.dense_units
        shapes |= _lstm_shapes("lstm1", f1, u0) | _lstm_shapes("lstm2", u0, u1)
        shapes |= {"dense1.weight": (d0, u1), "dense1.bias": (d0,),
                   "dense2.weight": (d1, d0), "dense2.bias": (d1,),
                   "out.weight": (1, d1), "out.bias": (1,)}
    return shapes
