"""UbloxClient over a pty and a localhost socket with a fake C94-M8P rover."""

from __future__ import annotations

import numpy as np
import pytest

from ssmr_cli.errors import HandshakeError, SensorTimeoutError
from ssmr_cli.links.ubx.client import UbloxClient
from ssmr_cli.links.ubx.codec import NAV, NAV_HPPOSLLH, NAV_PVT, cfg_msg, cfg_rate
from ssmr_cli.types import GpsFix

from .fakes import FakeUblox, serve


def read_fixes(client: UbloxClient, n: int) -> list[GpsFix]:
    fixes = [client.read_fix(timeout=1.0) for _ in range(n)]
    assert all(f is not None for f in fixes)
    return fixes  # type: ignore[return-value]


@pytest.mark.parametrize("transport", ["pty", "tcp"])
def test_configure_and_read_high_precision_fixes(transport: str) -> None:
    device = FakeUblox()
    with serve(device, transport) as server, UbloxClient.open(server.url) as client:
        client.configure(rate_hz=5.0)
        assert [f.encode() for f in device.received] == [
            cfg_rate(5.0), cfg_msg(NAV, NAV_PVT), cfg_msg(NAV, NAV_HPPOSLLH),
        ]  # fmt: skip
        fixes = read_fixes(client, 6)
        assert (fixes[0].east_m, fixes[0].north_m) == (0.0, 0.0)  # the first fix is the origin
        # the rover moves 0.1 m east and 0.1 mm north per epoch; NAV-HPPOSLLH resolves
        # 1e-9 deg (0.1 mm) and the local frame is the exact inverse of the simulator's
        np.testing.assert_allclose(np.diff([f.east_m for f in fixes]), 0.1, rtol=0, atol=3e-4)
        np.testing.assert_allclose(np.diff([f.north_m for f in fixes]), 1e-4, rtol=0, atol=3e-4)
        assert {f.rtk for f in fixes} == {"fixed"}
        np.testing.assert_allclose([f.h_acc_m for f in fixes], 0.0142, rtol=0, atol=1e-7)
        assert client.origin is not None
        np.testing.assert_allclose(client.origin.lat0_deg, device.origin.lat0_deg, atol=1e-4)


@pytest.mark.parametrize(("carr_soln", "rtk"), [(0, "none"), (1, "float"), (2, "fixed")])
def test_nav_pvt_alone_gives_fixes_with_the_rtk_state(carr_soln: int, rtk: str) -> None:
    device = FakeUblox(high_precision=False, carr_soln=carr_soln)
    with serve(device, "pty") as server, UbloxClient.open(server.url) as client:
        fixes = read_fixes(client, 4)
        # NAV-PVT's 1e-7 deg is about 1.1 cm of latitude
        np.testing.assert_allclose(np.diff([f.east_m for f in fixes]), 0.1, rtol=0, atol=0.02)
        assert {f.rtk for f in fixes} == {rtk}
        np.testing.assert_allclose(fixes[0].h_acc_m, 0.021, rtol=0, atol=1e-9)


def test_epochs_without_a_fix_are_counted_not_returned() -> None:
    device = FakeUblox(fix_ok=False)
    with serve(device, "pty") as server, UbloxClient.open(server.url) as client:
        assert client.read_fix(timeout=0.2) is None
        assert client.stats().extra["no_fix"] >= 3
        assert client.origin is None


def test_nak_is_a_handshake_error() -> None:
    with (
        serve(FakeUblox(nak=True), "pty") as server,
        UbloxClient.open(server.url) as client,
        pytest.raises(HandshakeError, match="refused CFG-RATE"),
    ):
        client.configure()


def test_no_ack_is_a_handshake_error_with_what_was_received() -> None:
    class Deaf(FakeUblox):
        def receive(self, data: bytes) -> bytes:
            return b""

    with (
        serve(Deaf(), "pty") as server,
        UbloxClient.open(server.url, ack_timeout_s=0.05, tries=2) as client,
        pytest.raises(HandshakeError, match=r"no ACK to CFG-RATE after 2 tries.*b5 62 01 07"),
    ):
        client.configure()


def test_silence_is_a_sensor_timeout() -> None:
    device = FakeUblox()
    with serve(device, "pty") as server, UbloxClient.open(server.url, timeout_s=0.2) as client:
        assert client.read_fix(timeout=1.0) is not None
        device.silent = True
        with pytest.raises(SensorTimeoutError, match=r"no valid UBX frame .*limit 0\.20 s"):
            while True:
                client.read_fix()
