"""Orientation conversions between Z-Y'-X'' Euler angles (roll, pitch, yaw; rad) and unit
quaternions, one definition for every layer: the simulated MTi's quaternion output, the Xbus
client, the DRIVE importer, ROS bag import and MCAP export.

The quaternion (w, x, y, z) rotates the sensor (body) frame into the local frame, as the Xsens
MT Low-Level Communication Protocol and ROS's ``geometry_msgs/Quaternion`` (x, y, z, w) both use.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
F = TypeVar("F", float, FloatArray)


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the rotation R_z(yaw) R_y(pitch) R_x(roll); angles in rad."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quaternion_to_euler(w: F, x: F, y: F, z: F) -> tuple[F, F, F]:
    """(roll, pitch, yaw) in rad, Z-Y'-X'' order, of quaternions (w, x, y, z), normalised
    first; elementwise on arrays. Pitch is clipped to ±π/2 where rounding leaves
    ``2(wy − zx)`` just outside [−1, 1]."""
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def xyzw_to_euler(q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(roll, pitch, yaw) in rad of quaternions stored as rows (x, y, z, w), the order of ROS
    messages and DRIVE's ICP columns."""
    return quaternion_to_euler(q[:, 3], q[:, 0], q[:, 1], q[:, 2])
