"""UbloxClient: optional configuration of the rover receiver, and fixes in local metres."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from pyubx2 import UBXMessage

from ssmr_cli.errors import HandshakeError, SensorTimeoutError
from ssmr_cli.links.client import LinkClient, Receiver
from ssmr_cli.links.framing import PacketError
from ssmr_cli.links.transport import DEFAULT_POLL_S, PacketLink, SerialLike, open_link
from ssmr_cli.links.ubx.codec import (
    ACK,
    ACK_ACK,
    ACK_NAK,
    CARR_FIXED,
    CARR_FLOAT,
    CFG,
    CFG_MSG,
    CFG_RATE,
    NAV,
    NAV_HPPOSLLH,
    NAV_PVT,
    UBX_FRAME,
    cfg_msg,
    cfg_rate,
    parse_ubx,
)
from ssmr_cli.links.ubx.geodesy import LocalEnu
from ssmr_cli.types import GpsFix

_RTK = {CARR_FLOAT: "float", CARR_FIXED: "fixed"}


class UbloxClient(LinkClient):
    """A UBX client: :meth:`configure` (optional) sets the rate and enables NAV-PVT and
    NAV-HPPOSLLH; :meth:`read_fix` returns GpsFixes in east/north metres around the first
    fix, with the RTK state from NAV-PVT's carrSoln.

    Once a NAV-HPPOSLLH has been seen (or :meth:`configure` enabled it), a fix waits for
    the NAV-PVT and NAV-HPPOSLLH of the same epoch (iTOW) and takes the position (1e-9 deg,
    0.1 mm) from the latter; before that each NAV-PVT with a valid fix is a fix.
    ``timeout_s``: silence (no valid UBX frame at all) before :class:`SensorTimeoutError`.
    """

    def __init__(
        self,
        port: SerialLike,
        *,
        owns_port: bool = False,
        ack_timeout_s: float = 0.5,
        tries: int = 3,
        timeout_s: float = 1.0,
        poll_s: float = DEFAULT_POLL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__(PacketLink(port, UBX_FRAME, poll_s=poll_s, clock=clock), owns_port)
        self.ack_timeout_s = ack_timeout_s
        self.tries = tries
        #: the local frame, set at the first fix
        self.origin: LocalEnu | None = None
        self._use_hp = False
        self._pvt: UBXMessage | None = None
        self._hp: UBXMessage | None = None
        self._fixes = Receiver(
            self._link, self._handle, silence_s=timeout_s, what="UBX frame",
            error=SensorTimeoutError,
        )  # fmt: skip
        self._link.stats.extra.update(malformed=0, no_fix=0)

    @classmethod
    def open(cls, url: str, baudrate: int = 115200, **kwargs: Any) -> UbloxClient:
        """A client on a port opened by URL; ``close()`` closes it."""
        return cls(open_link(url, baudrate), owns_port=True, **kwargs)

    def configure(self, rate_hz: float = 5.0, *, high_precision: bool = True) -> None:
        """CFG-RATE and CFG-MSG (NAV-PVT, and NAV-HPPOSLLH with ``high_precision``), each
        acknowledged. The rover manages 5 Hz with two constellations (C94-M8P guide)."""
        self._link.reset_capture()
        self._use_hp = high_precision  # pair every NAV-PVT with its NAV-HPPOSLLH from now on
        self._configure(cfg_rate(rate_hz), CFG_RATE, "CFG-RATE")
        self._configure(cfg_msg(NAV, NAV_PVT), CFG_MSG, "CFG-MSG NAV-PVT")
        if high_precision:
            self._configure(cfg_msg(NAV, NAV_HPPOSLLH), CFG_MSG, "CFG-MSG NAV-HPPOSLLH")
        self._fixes.restart_silence()

    def _configure(self, frame: bytes, msg_id: int, what: str) -> None:
        acks = (bytes([ACK, ACK_ACK]), bytes([ACK, ACK_NAK]))

        def answer(reply: bytes) -> bool | None:
            if reply[2:4] in acks and reply[6:8] == bytes([CFG, msg_id]):
                if reply[3] == ACK_NAK:
                    raise HandshakeError(f"{self.name}: the u-blox receiver refused {what}")
                return True
            if (fix := self._handle(reply)) is not None:  # navigation output keeps flowing
                self._fixes.items.append(fix)
            return None

        if not self._link.request(frame, answer, tries=self.tries, timeout_s=self.ack_timeout_s):
            raise HandshakeError(
                f"{self.name}: no ACK to {what} after {self.tries} tries of "
                f"{self.ack_timeout_s:.2f} s; {self._link.describe_received()}"
            )

    def read_fix(self, timeout: float | None = None) -> GpsFix | None:
        """The next fix, waiting at most ``timeout`` s (None: until one comes). None when
        ``timeout`` ran out; :class:`SensorTimeoutError` after ``timeout_s`` of silence."""
        return self._fixes.next(timeout)

    def _handle(self, frame: bytes) -> GpsFix | None:
        # any valid frame shows the receiver is alive, so it restarts the silence count
        self._fixes.restart_silence()
        if frame[2] != NAV or frame[3] not in (NAV_PVT, NAV_HPPOSLLH):
            return None
        try:
            message = parse_ubx(frame)
        except PacketError:
            self._link.stats.extra["malformed"] += 1
            return None
        if frame[3] == NAV_PVT:
            if not (message.gnssFixOk and message.fixType in (2, 3, 4)):
                self._link.stats.extra["no_fix"] += 1
                self._pvt = None
                return None
            self._pvt = message
        elif not message.invalidLlh:
            self._use_hp = True
            self._hp = message
        return self._epoch()

    def _epoch(self) -> GpsFix | None:
        pvt, hp = self._pvt, self._hp
        if pvt is None:
            return None
        if self._use_hp:
            if hp is None or hp.iTOW != pvt.iTOW:
                return None
            position, h_acc_mm = hp, hp.hAcc
        else:
            position, h_acc_mm = pvt, pvt.hAcc
        self._pvt = self._hp = None
        lat, lon, h_m = position.lat, position.lon, position.height / 1000.0
        if self.origin is None:
            self.origin = LocalEnu(lat, lon, h_m)
        east, north, _ = self.origin.to_enu(lat, lon, h_m)
        rtk = _RTK.get(pvt.carrSoln, "none")
        return GpsFix(self._link.clock(), float(east), float(north), rtk, h_acc_mm / 1000.0)
