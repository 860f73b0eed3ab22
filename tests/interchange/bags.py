"""Small ROS 1 and ROS 2 bags written with rosbags itself (no binary fixtures).

:func:`write_rosaria_bag` records what a RosAria Pioneer with an Xsens IMU and an RTK receiver
would have published during a drive of the built-in simulator: the drive's commands on
``/RosAria/cmd_vel`` (10 Hz, no header: the bag's time), the firmware odometry on
``/RosAria/pose`` (10 Hz, body velocity of the wheel speeds), the IMU on ``/imu/data`` at
100 Hz (the cycle's values, interpolated), the simulator's true position as RTK fixes on
``/rtk/fix`` (NavSatFix around an origin) or as ``/rtk/odom`` (Odometry), and the desired pose
on ``/ssmr/desired``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from ssmr_cli.links.ubx.geodesy import LocalEnu
from ssmr_cli.model.geometry import PIONEER_3AT
from ssmr_cli.model.orientation import euler_to_quaternion

Storage = Literal["ros1", "sqlite3", "mcap"]
T0_NS = 1_700_000_000_000_000_000  # a wall-clock start, as a real recording has
ORIGIN = LocalEnu(47.3769, 8.5417, 410.0)


class BagWriter:
    """One interface over rosbags' ROS 1 and ROS 2 writers: ``add(topic, type)`` then
    ``write(topic, t_ns, msg)``; messages are built from ``types``."""

    def __init__(self, path: Path, storage: Storage) -> None:
        self.ros1 = storage == "ros1"
        self.ts = get_typestore(Stores.ROS1_NOETIC if self.ros1 else Stores.ROS2_HUMBLE)
        self.types = self.ts.types
        if self.ros1:
            self.writer: Any = Writer1(path)
        else:
            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            self.writer = Writer2(path, version=9, storage_plugin=plugin)
        self.writer.open()
        self.conns: dict[str, Any] = {}

    def add(self, topic: str, msgtype: str) -> None:
        self.conns[topic] = self.writer.add_connection(topic, msgtype, typestore=self.ts)

    def write(self, topic: str, t_ns: int, msg: Any) -> None:
        c = self.conns[topic]
        data = (self.ts.serialize_ros1(msg, c.msgtype) if self.ros1
                else self.ts.serialize_cdr(msg, c.msgtype))
        self.writer.write(c, t_ns, data)

    def close(self) -> None:
        self.writer.close()

    # --- message builders
    def header(self, t_ns: int, frame: str = "base_link") -> Any:
        stamp = self.types["builtin_interfaces/msg/Time"](sec=t_ns // 10**9,
                                                          nanosec=t_ns % 10**9)
        if self.ros1:
            return self.types["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def vec(self, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
        return self.types["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def quat(self, roll: float, pitch: float, yaw: float) -> Any:
        w, x, y, z = euler_to_quaternion(roll, pitch, yaw)
        return self.types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def twist(self, v: float, w: float) -> Any:
        return self.types["geometry_msgs/msg/Twist"](linear=self.vec(v), angular=self.vec(z=w))

    def odometry(self, t_ns: int, x: float, y: float, yaw: float, v: float, w: float) -> Any:
        t = self.types
        pose = t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                           orientation=self.quat(0.0, 0.0, yaw))
        return t["nav_msgs/msg/Odometry"](
            header=self.header(t_ns, "odom"), child_frame_id="base_link",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=self.twist(v, w),
                                                            covariance=np.zeros(36)))

    def imu(self, t_ns: int, r: np.ndarray) -> Any:
        z9 = np.zeros(9)
        return self.types["sensor_msgs/msg/Imu"](
            header=self.header(t_ns, "imu_link"), orientation=self.quat(r[0], r[1], r[2]),
            orientation_covariance=z9, angular_velocity=self.vec(*r[3:6]),
            angular_velocity_covariance=z9, linear_acceleration=self.vec(*r[6:9]),
            linear_acceleration_covariance=z9)

    def fix(self, t_ns: int, east: float, north: float, status: int = 2) -> Any:
        lat, lon, h = ORIGIN.to_geodetic(east, north, 0.0)
        st = self.types["sensor_msgs/msg/NavSatStatus"](status=status, service=1)
        return self.types["sensor_msgs/msg/NavSatFix"](
            header=self.header(t_ns, "gps"), status=st, latitude=lat, longitude=lon,
            altitude=h, position_covariance=np.zeros(9), position_covariance_type=0)


IMU_COLUMNS = ["roll_rad", "pitch_rad", "yaw_rad", "gyro_x_radps", "gyro_y_radps",
               "gyro_z_radps", "acc_x_mps2", "acc_y_mps2", "acc_z_mps2"]


def write_rosaria_bag(
    log: pd.DataFrame, path: Path, storage: Storage, ground_truth: str = "navsatfix",
    imu_hz: float = 100.0, edit: Callable[[BagWriter, dict[str, list[tuple[int, Any]]]],
                                          None] | None = None,
    types: dict[str, str] | None = None,
) -> Path:
    """A RosAria-shaped bag of a drive's log (see the module docstring). ``edit`` may change
    the per-topic message lists (topic -> [(t_ns, msg)]) before they are written; ``types``
    gives the message type of a topic it adds or changes."""
    bag = BagWriter(path, storage)
    t = log["t_s"].to_numpy(float)
    t_ns = T0_NS + np.round(t * 1e9).astype(np.int64)
    # what the firmware reports (ARIA's getVel, getRotVel): the sides' difference over the
    # firmware's effective track (DiffConvFactor), not the physical one
    r, tr = PIONEER_3AT.wheel_radius_m, 2.0 * PIONEER_3AT.firmware_half_track_m
    wl, wr = log["wheel_l_radps"].to_numpy(float), log["wheel_r_radps"].to_numpy(float)
    v_i, w_i = r * (wl + wr) / 2, r * (wr - wl) / tr
    xt, yt, tht = (log[c].to_numpy(float) for c in ("x_true_m", "y_true_m", "theta_true_rad"))
    msgs: dict[str, list[tuple[int, Any]]] = {
        "/RosAria/cmd_vel": [], "/RosAria/pose": [], "/imu/data": [], "/ssmr/desired": [],
        "/rtk/fix" if ground_truth == "navsatfix" else "/rtk/odom": []}
    ox = oy = oth = 0.0
    for k in range(len(log)):
        tk = int(t_ns[k])
        msgs["/RosAria/cmd_vel"].append(
            (tk, bag.twist(float(log["v_cmd_mps"].iloc[k]), float(log["w_cmd_radps"].iloc[k]))))
        if k:
            dt = t[k] - t[k - 1]
            ox += v_i[k - 1] * math.cos(oth) * dt
            oy += v_i[k - 1] * math.sin(oth) * dt
            oth += w_i[k - 1] * dt
        msgs["/RosAria/pose"].append((tk, bag.odometry(tk, ox, oy, oth, v_i[k], w_i[k])))
        if ground_truth == "navsatfix":
            msgs["/rtk/fix"].append((tk, bag.fix(tk, xt[k], yt[k])))
        else:
            msgs["/rtk/odom"].append((tk, bag.odometry(tk, xt[k], yt[k], tht[k], 0.0, 0.0)))
        d = [float(log[c].iloc[k]) for c in ("x_d_m", "y_d_m", "theta_d_rad", "v_d_mps",
                                             "w_d_radps")]
        msgs["/ssmr/desired"].append((tk, bag.odometry(tk, *d)))
    # IMU at imu_hz: each log row's values hold for its cycle (t_{k-1}, t_k]
    t_imu = np.arange(t[0], t[-1] + 1e-9, 1.0 / imu_hz)
    cycle = np.clip(np.searchsorted(t, t_imu - 1e-9, side="left"), 0, len(t) - 1)
    imu = log[IMU_COLUMNS].to_numpy(float)
    for ti, c in zip(t_imu, cycle, strict=True):
        tk = T0_NS + round(ti * 1e9)
        if not np.isfinite(imu[c]).all():  # the drive's first cycle, before the IMU's first
            continue
        msgs["/imu/data"].append((tk, bag.imu(tk, imu[c])))
    if edit is not None:
        edit(bag, msgs)
    types = {**{"/RosAria/cmd_vel": "geometry_msgs/msg/Twist",
             "/RosAria/pose": "nav_msgs/msg/Odometry", "/imu/data": "sensor_msgs/msg/Imu",
             "/rtk/fix": "sensor_msgs/msg/NavSatFix", "/rtk/odom": "nav_msgs/msg/Odometry",
             "/ssmr/desired": "nav_msgs/msg/Odometry",
             "/joint_states": "sensor_msgs/msg/JointState"}, **(types or {})}
    for topic in msgs:
        bag.add(topic, types[topic])
    merged = sorted(((tk, topic, m) for topic, lst in msgs.items() for tk, m in lst),
                    key=lambda e: e[0])
    for tk, topic, m in merged:
        bag.write(topic, tk, m)
    bag.close()
    return path
