"""The one Euler <-> quaternion definition (model/orientation.py)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ssmr_cli.model.orientation import euler_to_quaternion, quaternion_to_euler, xyzw_to_euler

_angle = st.floats(-math.pi + 1e-6, math.pi - 1e-6)


@given(_angle, st.floats(-1.5, 1.5), _angle)
def test_round_trip(roll: float, pitch: float, yaw: float) -> None:
    q = euler_to_quaternion(roll, pitch, yaw)
    assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12)
    np.testing.assert_allclose(quaternion_to_euler(*q), (roll, pitch, yaw), atol=1e-9)


def test_yaw_only_rotation_in_ros_order() -> None:
    # a rotation of 0.8 rad about z, stored (x, y, z, w) as ROS and DRIVE store it
    q = np.array([[0.0, 0.0, math.sin(0.4), math.cos(0.4)]])
    r, p, y = xyzw_to_euler(q)
    np.testing.assert_allclose([r[0], p[0], y[0]], [0.0, 0.0, 0.8], atol=1e-12)


def test_unnormalised_quaternion_and_pitch_clip() -> None:
    # scaled quaternions give the same angles; rounding past |2(wy - zx)| = 1 is clipped
    w, x, y, z = (2.0 * c for c in euler_to_quaternion(0.1, 0.2, 0.3))
    np.testing.assert_allclose(quaternion_to_euler(w, x, y, z), (0.1, 0.2, 0.3), atol=1e-12)
    s = math.sqrt(0.5) * (1 + 1e-15)
    assert quaternion_to_euler(s, 0.0, s, 0.0)[1] == math.pi / 2
