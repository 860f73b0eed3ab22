"""Fake devices for the client tests, and servers that put them behind a pty or a socket.

A fake device is protocol logic only: ``receive(bytes) -> bytes`` answers what the client
sent, ``tick() -> bytes`` is what it sends on its own every ``period_s`` (SIPs, MTData2,
NAV messages). ``silent = True`` makes it stop answering and sending (a lost link).
"""

from __future__ import annotations

import contextlib
import math
import os
import select
import socket
import threading
import time
import tty
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Protocol

from ssmr_cli.links.arcos.codec import (
    ARCOS_FRAME,
    Cmd,
    Command,
    ConfigPacket,
    Sip,
    SyncReply,
)
from ssmr_cli.links.arcos.units import P3AT_SH, UNITS_BY_SUBCLASS, make_sip
from ssmr_cli.links.framing import StreamFramer
from ssmr_cli.links.ubx.codec import UBX_FRAME, NavHpposllh, NavPvt, UbxFrame, encode_ack
from ssmr_cli.links.ubx.geodesy import LocalEnu
from ssmr_cli.links.xbus.codec import XBUS_FRAME, Mid, MtData2, XbusMessage


class FakeDevice(Protocol):
    period_s: float
    silent: bool

    def receive(self, data: bytes) -> bytes: ...

    def tick(self) -> bytes: ...


@dataclass
class FakePioneer:
    """ARCOS server logic: sync states, OPEN, CONFIG, ENABLE, motion, SIPs when open."""

    name: str = "fake"
    subclass: str = "p3at-sh"
    period_s: float = 0.02
    ignore_syncs: int = 0  # SYNC0s to leave unanswered first
    already_open: bool = False
    answer_config: bool = True
    send_sips: bool = True
    junk: bytes = b""  # sent once, before the first answer
    silent: bool = False
    commands: list[Command] = field(default_factory=list)
    state: str = "idle"
    motors: bool = False
    v_mmps: int = 0
    w_degps: int = 0
    x_m: float = 0.0
    #: the CONFIG reply's SIP cycle, ms (0: not reported, as the fake's own cycle is not 100)
    sip_cycle_ms: int = 0
    #: a misbehaving robot: (index of the SIP, the SIP) -> the bytes sent instead
    tamper: Callable[[int, Sip], bytes] | None = None
    sips_sent: int = 0

    def __post_init__(self) -> None:
        self._framer = StreamFramer(ARCOS_FRAME)
        if self.already_open:
            self.state = "open"

    def receive(self, data: bytes) -> bytes:
        if self.silent:
            return b""
        out, self.junk = bytearray(self.junk), b""
        for frame in self._framer.feed(data):
            command = Command.decode(frame)
            self.commands.append(command)
            out += self._answer(command)
        return bytes(out)

    def _answer(self, command: Command) -> bytes:
        n = command.number
        if self.state == "open":
            if n == Cmd.CLOSE:
                self.state, self.motors = "idle", False
            elif n == Cmd.ENABLE:
                self.motors = bool(command.arg)
            elif n == Cmd.CONFIG and self.answer_config:
                return ConfigPacket("Pioneer", self.subclass, "SN1", name=self.name,
                                    sip_cycle=self.sip_cycle_ms).encode()
            elif n == Cmd.VEL:
                self.v_mmps = int(command.arg or 0)
            elif n == Cmd.RVEL:
                self.w_degps = int(command.arg or 0)
            return b""
        if n == 0:
            if self.ignore_syncs:
                self.ignore_syncs -= 1
                return b""
            self.state = "sync1"
            return SyncReply(0).encode()
        if n == 1 and self.state == "sync1":
            self.state = "sync2"
            return SyncReply(1).encode()
        if n == 2 and self.state == "sync2":
            self.state = "ready"
            return SyncReply(2, self.name, "Pioneer", self.subclass).encode()
        if n == 1 and self.state == "ready":
            self.state = "open"
        return b""

    def tick(self) -> bytes:
        if self.silent or self.state != "open" or not self.send_sips:
            return b""
        self.x_m += self.v_mmps / 1000.0 * self.period_s
        units = UNITS_BY_SUBCLASS.get(self.subclass, P3AT_SH)
        v = self.v_mmps / 1000.0
        w = math.radians(self.w_degps)
        sip = make_sip(units, x_m=self.x_m, y_m=0.0, theta_rad=0.0, left_mps=v, right_mps=v,
                       motors_enabled=self.motors, rot_vel_radps=w)  # fmt: skip
        self.sips_sent += 1
        if self.tamper is not None:
            return self.tamper(self.sips_sent - 1, sip)
        return sip.encode()


@dataclass
class FakeXsens:
    """Xbus device logic: Config/Measurement states, output configuration, MTData2."""

    period_s: float = 0.01
    measuring: bool = True
    error_code: int | None = None  # answer every request with this Error code
    skip_counters: int = 0  # packet counters to skip once (lost samples)
    quaternion_only: bool = False
    wakeup: bool = False  # send one WakeUp (as after a reset) with the next tick
    silent: bool = False
    received: list[XbusMessage] = field(default_factory=list)
    counter: int = 0

    def __post_init__(self) -> None:
        self._framer = StreamFramer(XBUS_FRAME)

    def receive(self, data: bytes) -> bytes:
        out = bytearray()
        for frame in self._framer.feed(data):
            message = XbusMessage.decode(frame)
            self.received.append(message)
            if self.silent:
                continue
            if self.error_code is not None:
                out += XbusMessage(Mid.ERROR, bytes([self.error_code])).encode()
            elif message.mid == Mid.GOTO_CONFIG:
                self.measuring = False
                out += XbusMessage(Mid.GOTO_CONFIG_ACK).encode()
            elif message.mid == Mid.SET_OUTPUT_CONFIGURATION:
                out += XbusMessage(Mid.SET_OUTPUT_CONFIGURATION_ACK, message.data).encode()
            elif message.mid == Mid.GOTO_MEASUREMENT:
                self.measuring, self.counter = True, 0
                out += XbusMessage(Mid.GOTO_MEASUREMENT_ACK).encode()
        return bytes(out)

    def sample(self, counter: int) -> MtData2:
        """What the device sends with packet counter ``counter``."""
        t = counter * self.period_s
        orientation: dict[str, tuple[float, ...]] = {"euler_deg": (1.0, -2.0, 30.0 + t)}
        if self.quaternion_only:
            half = math.radians(90.0) / 2  # 90° yaw
            orientation = {"quaternion": (math.cos(half), 0.0, 0.0, math.sin(half))}
        return MtData2.build(
            packet_counter=counter, sample_time_fine=counter * 100,
            rate_of_turn=(0.01, -0.02, 0.5), acceleration=(0.1, 0.2, 9.81),
            **orientation,  # type: ignore[arg-type]
        )  # fmt: skip

    def tick(self) -> bytes:
        if self.wakeup:
            self.wakeup = False
            return XbusMessage(Mid.WAKEUP).encode()
        if self.silent or not self.measuring:
            return b""
        if self.skip_counters and self.counter == 3:
            self.counter += self.skip_counters
        frame = self.sample(self.counter).encode()
        self.counter += 1
        return frame


@dataclass
class FakeUblox:
    """UBX receiver logic: ACKs configuration, sends NAV-PVT (+ NAV-HPPOSLLH) every epoch
    for a rover moving east at 0.5 m/s from (lat0, lon0, h0)."""

    period_s: float = 0.02
    origin: LocalEnu = field(default_factory=lambda: LocalEnu(47.3769, 8.5417, 410.0))
    high_precision: bool = True
    carr_soln: int = 2
    fix_ok: bool = True
    nak: bool = False
    silent: bool = False
    received: list[UbxFrame] = field(default_factory=list)
    epoch: int = 0
    sent_enu: list[tuple[float, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._framer = StreamFramer(UBX_FRAME)

    def receive(self, data: bytes) -> bytes:
        out = bytearray()
        for frame in self._framer.feed(data):
            message = UbxFrame.decode(frame)
            self.received.append(message)
            if not self.silent and message.cls_id == 0x06:
                out += encode_ack(message.cls_id, message.msg_id, ok=not self.nak)
        return bytes(out)

    def tick(self) -> bytes:
        if self.silent:
            return b""
        itow = 1000 + 200 * self.epoch
        east, north = 0.5 * self.epoch * 0.2 + 0.0012345, -3.0 + 0.0001 * self.epoch
        self.epoch += 1
        lat, lon, h = self.origin.to_geodetic(east, north, 1.5)
        self.sent_enu.append((east, north))
        pvt = NavPvt(itow, lat, lon, h, h_acc_m=0.021, carr_soln=self.carr_soln,
                     gnss_fix_ok=self.fix_ok, fix_type=3 if self.fix_ok else 0)  # fmt: skip
        out = pvt.encode()
        if self.high_precision:
            out += NavHpposllh(itow, lat, lon, h, h_acc_m=0.0142).encode()
        return out


class DeviceServer:
    """Serves a fake device on a pty (``transport="pty"``) or a localhost TCP socket.

    ``url`` is what the client opens: the pty's slave path, or ``socket://127.0.0.1:N``."""

    def __init__(self, device: FakeDevice, transport: str) -> None:
        self.device = device
        self._stop = threading.Event()
        self._fds: list[int] = []
        self._sockets: list[socket.socket] = []
        if transport == "pty":
            master, slave = os.openpty()
            tty.setraw(slave)
            self._fds = [master, slave]
            self.url = os.ttyname(slave)
            target = self._serve_pty
        elif transport == "tcp":
            listener = socket.create_server(("127.0.0.1", 0))
            self._sockets.append(listener)
            self.url = f"socket://127.0.0.1:{listener.getsockname()[1]}"
            target = self._serve_tcp
        else:
            raise ValueError(f"unknown transport {transport!r}")
        self._thread = threading.Thread(target=target, daemon=True)
        self._thread.start()

    def _serve(
        self, fileno: int, recv: Callable[[], bytes], send: Callable[[bytes], object]
    ) -> None:
        next_tick = time.monotonic()
        while not self._stop.is_set():
            timeout = max(0.0, next_tick - time.monotonic())
            ready, _, _ = select.select([fileno], [], [], min(timeout, 0.05))
            if ready:
                data = recv()
                if not data:
                    return
                if reply := self.device.receive(data):
                    send(reply)
            if time.monotonic() >= next_tick:
                next_tick += self.device.period_s
                if out := self.device.tick():
                    send(out)

    def _serve_pty(self) -> None:
        master = self._fds[0]
        with contextlib.suppress(OSError):
            self._serve(master, lambda: os.read(master, 4096), lambda b: os.write(master, b))

    def _serve_tcp(self) -> None:
        listener = self._sockets[0]
        listener.settimeout(0.05)
        while not self._stop.is_set():
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            self._sockets.append(conn)
            with contextlib.suppress(OSError):
                self._serve(conn.fileno(), lambda c=conn: c.recv(4096), conn.sendall)
            conn.close()

    def drop_connections(self) -> None:
        """Close accepted TCP connections (the peer sees the socket close)."""
        for conn in self._sockets[1:]:
            with contextlib.suppress(OSError):
                conn.shutdown(socket.SHUT_RDWR)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        for s in self._sockets:
            s.close()
        for fd in self._fds:
            with contextlib.suppress(OSError):
                os.close(fd)


@contextlib.contextmanager
def serve(device: FakeDevice, transport: str) -> Iterator[DeviceServer]:
    server = DeviceServer(device, transport)
    try:
        yield server
    finally:
        server.stop()


def eventually(condition: Callable[[], bool], timeout_s: float = 1.0) -> bool:
    """Wait until ``condition()`` holds (the fake device runs in another thread)."""
    end = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > end:
            return False
        time.sleep(0.005)
    return True
