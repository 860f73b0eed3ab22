"""Fixtures: an untrained checkpoint with a non-trivial scaler (fast to build)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ssmr_cli.estimation.checkpoint import Checkpoint, robot_geometry
from ssmr_cli.estimation.dataset import Scaler
from ssmr_cli.estimation.networks import SkidNet, SlipNet
from ssmr_cli.model.geometry import PIONEER_3AT

torch.set_num_threads(1)


def make_checkpoint(window: int = 50, period: int = 2, seed: int = 0) -> Checkpoint:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    def scaler(n: int) -> Scaler:
        return Scaler(tuple(rng.normal(size=n)), tuple(rng.uniform(0.5, 2.0, size=n)),
                      0.1, 0.3)

    return Checkpoint(SlipNet().eval(), SkidNet().eval(), scaler(10), scaler(11),
                      robot_geometry(PIONEER_3AT), 10.0, window, period, "0" * 64)


@pytest.fixture
def checkpoint() -> Checkpoint:
    return make_checkpoint()
