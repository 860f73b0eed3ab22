"""``fakerobot://[?subclass=p3at]``: an in-process fake Pioneer behind pyserial's API.

The shape of a project URL scheme (pyserial's ``protocol_loop.py`` pattern): a
``SerialBase`` subclass whose ``write`` feeds the device and whose ``read`` returns its
answers and the SIPs due by then, waiting at most ``timeout``.
"""

from __future__ import annotations

import time
import urllib.parse

import serial

from ..fakes import FakePioneer


class Serial(serial.SerialBase):  # type: ignore[misc]
    def open(self) -> None:
        if self.is_open:
            raise serial.SerialException("port already open")
        query = urllib.parse.parse_qs(urllib.parse.urlsplit(self.portstr).query)
        self.device = FakePioneer(subclass=query.get("subclass", ["p3at-sh"])[0])
        self._out = bytearray()
        self._next_tick = time.monotonic()
        self.is_open = True

    def close(self) -> None:
        self.is_open = False

    def _reconfigure_port(self) -> None:
        """Nothing to configure in process."""

    def _run(self) -> None:
        while time.monotonic() >= self._next_tick:
            self._next_tick += self.device.period_s
            self._out += self.device.tick()

    @property
    def in_waiting(self) -> int:
        self._run()
        return len(self._out)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise serial.PortNotOpenError()
        end = time.monotonic() + (self._timeout or 0.0)
        while True:
            self._run()
            if self._out or time.monotonic() >= end:
                data, self._out = bytes(self._out[:size]), self._out[size:]
                return data
            time.sleep(min(0.002, max(0.0, end - time.monotonic())))

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise serial.PortNotOpenError()
        self._out += self.device.receive(bytes(data))
        return len(data)

    def flush(self) -> None:
        """Writes take effect at once."""


def serial_class_for_url(url: str) -> tuple[str, type[Serial]]:
    return url, Serial
