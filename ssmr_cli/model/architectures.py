"""The two estimators' architectures as printed in Table 1 (Section V): plain data, no torch,
so that configs (``ssmr train``'s batch sizes and window bounds) and checkpoints can use them
without importing the networks (:mod:`ssmr_cli.estimation.networks` builds them)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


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
