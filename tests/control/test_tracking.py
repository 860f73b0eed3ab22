"""The regulated point: the tracked point forwards, its mirror behind the turning centre
backwards (ssmr_cli/control/tracking.py)."""

import math

import pytest

from ssmr_cli.control.smc import DEFAULT_GAINS, smc_step
from ssmr_cli.control.tracking import track_step
from ssmr_cli.model.dynamics import NOMINAL
from ssmr_cli.model.trajectory import ReferencePoint

X0 = -0.135


def _ref(v: float) -> ReferencePoint:
    return ReferencePoint(1.0, 0.5, 0.3, v, 0.1, 0.01, 0.0)


def test_forwards_it_is_the_smc_on_the_tracked_point() -> None:
    got = track_step(0.95, 0.48, 0.25, 0.18, 0.09, 0.01, _ref(0.2), DEFAULT_GAINS, NOMINAL, X0)
    want = smc_step(0.95, 0.48, 0.25, 0.18, 0.09, 1.0, 0.5, 0.3, 0.2, 0.1, 0.01, 0.0,
                    DEFAULT_GAINS, NOMINAL, 0.01, X0, X0)  # fmt: skip
    assert got == want


def test_backwards_it_regulates_the_mirror_point() -> None:
    th, thd, back = 0.25, 0.3, -2 * X0
    got = track_step(0.95, 0.48, th, -0.18, 0.09, 0.01, _ref(-0.2), DEFAULT_GAINS, NOMINAL, X0)
    want = smc_step(
        0.95 - back * math.cos(th), 0.48 - back * math.sin(th), th, -0.18, 0.09,
        1.0 - back * math.cos(thd), 0.5 - back * math.sin(thd), thd, -0.2, 0.1, 0.01, 0.0,
        DEFAULT_GAINS, NOMINAL, 0.01 - back * 0.09, -X0, -X0,
    )  # fmt: skip
    assert got == want
    # the mirror point's errors differ from the tracked point's
    fwd = smc_step(0.95, 0.48, th, -0.18, 0.09, 1.0, 0.5, thd, -0.2, 0.1, 0.01, 0.0,
                   DEFAULT_GAINS, NOMINAL, 0.01, X0, X0)  # fmt: skip
    assert got.eps2_m != pytest.approx(fwd.eps2_m)
