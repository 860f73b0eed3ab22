"""XsensClient over a pty and a localhost socket with a fake MTi."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssmr_cli.errors import HandshakeError, SensorTimeoutError
from ssmr_cli.links.xbus.client import XsensClient, imu_sample
from ssmr_cli.links.xbus.codec import Mid, MtData2, rover_output_configuration
from ssmr_cli.model.orientation import quaternion_to_euler

from .fakes import FakeXsens, eventually, serve


@pytest.mark.parametrize("transport", ["pty", "tcp"])
def test_configure_then_read_samples(transport: str) -> None:
    device = FakeXsens(measuring=True)  # streaming when we connect, as after power-up
    with serve(device, transport) as server, XsensClient.open(server.url) as client:
        applied = client.configure()
        assert applied == rover_output_configuration(100)
        mids = [m.mid for m in device.received]
        assert mids == [Mid.GOTO_CONFIG, Mid.SET_OUTPUT_CONFIGURATION, Mid.GOTO_MEASUREMENT]
        assert device.received[1].encode() == rover_output_configuration(100).encode()
        sample = client.read_sample(timeout=1.0)
        assert sample is not None
        np.testing.assert_allclose(
            [sample.roll_rad, sample.pitch_rad], np.radians([1.0, -2.0]), rtol=0, atol=1e-7
        )
        np.testing.assert_allclose(
            [sample.gyro_x_radps, sample.gyro_y_radps, sample.gyro_z_radps],
            [0.01, -0.02, 0.5], rtol=1e-6,
        )  # fmt: skip
        np.testing.assert_allclose(sample.acc_z_mps2, 9.81, rtol=1e-6)
        for _ in range(5):
            assert client.read_sample(timeout=1.0) is not None
        assert client.stats().packets_ok >= 6 and client.stats().extra["samples_lost"] == 0


def test_packet_counter_gaps_count_lost_samples() -> None:
    device = FakeXsens(measuring=False, skip_counters=4)
    with serve(device, "pty") as server, XsensClient.open(server.url) as client:
        client.configure()
        for _ in range(8):
            client.read_sample(timeout=1.0)
        assert client.stats().extra["samples_lost"] == 4


def test_reconfiguring_restarts_the_counter_check() -> None:
    device = FakeXsens()
    with serve(device, "pty") as server, XsensClient.open(server.url) as client:
        for _ in range(2):
            client.configure()  # the device's counter starts again from 0
            for _ in range(6):
                assert client.read_sample(timeout=1.0) is not None
        assert client.stats().extra["samples_lost"] == 0


def test_error_reply_is_a_handshake_error() -> None:
    with (
        serve(FakeXsens(error_code=4), "pty") as server,
        XsensClient.open(server.url) as client,
        pytest.raises(HandshakeError, match="answered GOTO_CONFIG with error code 4"),
    ):
        client.configure()


def test_no_ack_is_a_handshake_error_naming_the_port() -> None:
    device = FakeXsens(silent=True)
    with serve(device, "pty") as server:
        with XsensClient.open(server.url, ack_timeout_s=0.05, tries=2) as client:
            match = rf"{server.url} at 115200 baud: no GOTO_CONFIG_ACK to GOTO_CONFIG after 2"
            with pytest.raises(HandshakeError, match=match + ".*received nothing"):
                client.configure()
        assert len(device.received) == 2


def test_silence_after_configure_is_a_sensor_timeout() -> None:
    device = FakeXsens()
    with serve(device, "pty") as server, XsensClient.open(server.url, timeout_s=0.2) as client:
        client.configure()
        assert client.read_sample(timeout=1.0) is not None
        device.silent = True
        with pytest.raises(SensorTimeoutError, match=r"no valid IMU sample .*limit 0\.20 s"):
            while True:
                client.read_sample()


def test_wakeup_is_answered() -> None:
    device = FakeXsens()
    with serve(device, "pty") as server, XsensClient.open(server.url) as client:
        client.configure()
        device.wakeup = True
        client.read_sample(timeout=1.0)
        client.read_sample(timeout=1.0)
        assert eventually(lambda: device.received[-1].mid == Mid.WAKEUP_ACK)


def test_quaternion_gives_euler_angles_when_they_are_not_sent() -> None:
    device = FakeXsens(quaternion_only=True)
    with serve(device, "pty") as server, XsensClient.open(server.url) as client:
        client.configure()
        sample = client.read_sample(timeout=1.0)
        assert sample is not None
        np.testing.assert_allclose(sample.yaw_rad, math.pi / 2, rtol=0, atol=1e-6)


def test_quaternion_to_euler_inverts_the_zyx_composition() -> None:
    roll, pitch, yaw = 0.3, -0.4, 2.0
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    q = (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
         cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)  # fmt: skip
    np.testing.assert_allclose(quaternion_to_euler(*q), (roll, pitch, yaw), rtol=0, atol=1e-12)


def test_incomplete_mtdata2_gives_no_sample() -> None:
    assert imu_sample(MtData2.build(euler_deg=(0.0, 0.0, 0.0)), 0.0) is None
    assert imu_sample(MtData2.build(rate_of_turn=(0, 0, 0), acceleration=(0, 0, 0)), 0.0) is None
