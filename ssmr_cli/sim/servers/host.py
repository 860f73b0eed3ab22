"""SimHost: the three device servers behind real byte channels, run in lock step.

Channels: a pseudo-terminal per device (the client opens the slave path, e.g. ``/dev/pts/5``),
a TCP listener per device (one client at a time; MobileSim's robot port is 127.0.0.1:8101),
and in-process socket pairs (:meth:`SimHost.connect_pair`, used by the ``simbytes://`` URL).
One thread runs everything with ``select``: bytes from a client are answered as they arrive
(a command takes effect for the next 10 ms step), and every ``tick_s`` of the
:class:`RealTimeClock` the world steps once, then the IMU messages, the GPS messages and, on
every 10th step, the SIP go out, in that order. The clock restarts when a client OPENs the
robot, so SIP k leaves at k x 100 ms after OPEN carrying the state at t = k x 100 ms and a
command that answers it within 10 ms acts on the whole next cycle, exactly as with the
in-process simulator.

A TCP client of the robot that does not own a session and has sent nothing for
``IDLE_TIMEOUT_S`` is disconnected, so one idle connection cannot lock every other client out.

Writes never block: each channel keeps what the peer has not read yet, up to ``OUT_LIMIT_BYTES``
(beyond that the oldest output is dropped and counted, as a serial line would lose it).
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import socket
import threading
import time
import tty
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ssmr_cli.links.ubx.geodesy import LocalEnu
from ssmr_cli.sim.servers.arcos_server import ArcosServer
from ssmr_cli.sim.servers.clock import RealTimeClock
from ssmr_cli.sim.servers.ublox_server import UbloxServer
from ssmr_cli.sim.servers.world import SimWorld
from ssmr_cli.sim.servers.xsens_server import XsensServer

OUT_LIMIT_BYTES = 65536
#: a robot TCP client without a session, silent this long, is dropped, s (a client's
#: handshake sends a SYNC at least every 0.5 s)
IDLE_TIMEOUT_S = 2.0
DEVICES = ("robot", "imu", "gps")
#: the field origin of a simulated world unless configured (ssmr sim, simbytes://): Zurich
FIELD_ORIGIN = LocalEnu(47.3769, 8.5417, 410.0)


class _Channel(ABC):
    """One connected byte stream to a client (a pty, a TCP connection)."""

    kind = "channel"

    def __init__(self, device: str, label: str) -> None:
        self.device = device
        self.label = label
        self.out = bytearray()
        self.dropped_bytes = 0
        self.closed = False
        #: time.monotonic() of the last bytes from the client (or of the connection)
        self.last_rx_s = time.monotonic()

    @abstractmethod
    def fileno(self) -> int:
        """The descriptor to select on."""

    @abstractmethod
    def recv(self) -> bytes | None:
        """Bytes from the client; None when nothing is there; b"" when it went away."""

    @abstractmethod
    def _write(self, data: bytes) -> int:
        """Write what the OS takes now; returns the count."""

    def send(self, data: bytes) -> None:
        if self.closed or not data:
            return
        self.out += data
        if len(self.out) > OUT_LIMIT_BYTES:
            excess = len(self.out) - OUT_LIMIT_BYTES
            del self.out[:excess]
            self.dropped_bytes += excess
        self.flush()

    def flush(self) -> None:
        if self.closed or not self.out:
            return
        try:
            n = self._write(bytes(self.out))
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self.out.clear()
            return
        del self.out[:n]

    def close(self) -> None:
        self.closed = True


class _PtyChannel(_Channel):
    """The master side of a pseudo-terminal; the server keeps the slave open too, so a client
    may close and reopen the path and the line is never hung up."""

    kind = "pty"

    def __init__(self, device: str) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self.master, self.slave = master, slave
        self.path = os.ttyname(slave)
        super().__init__(device, self.path)

    def fileno(self) -> int:
        return self.master

    def recv(self) -> bytes | None:
        try:
            return os.read(self.master, 4096) or None
        except (BlockingIOError, InterruptedError):
            return None
        except OSError as exc:  # EIO: no reader on the slave side right now
            if exc.errno == errno.EIO:
                return None
            raise

    def _write(self, data: bytes) -> int:
        return os.write(self.master, data)

    def close(self) -> None:
        if not self.closed:
            for fd in (self.master, self.slave):
                with contextlib.suppress(OSError):
                    os.close(fd)
        super().close()


class _SocketChannel(_Channel):
    kind = "socket"

    def __init__(self, device: str, sock: socket.socket, label: str) -> None:
        sock.setblocking(False)
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock = sock
        super().__init__(device, label)

    def fileno(self) -> int:
        return self.sock.fileno()

    def recv(self) -> bytes | None:
        try:
            return self.sock.recv(4096)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            return b""

    def _write(self, data: bytes) -> int:
        return self.sock.send(data)

    def close(self) -> None:
        if not self.closed:
            with contextlib.suppress(OSError):
                self.sock.close()
        super().close()


class _TcpListener:
    """Serves one client at a time; the next is accepted once the current one has left or
    ended its robot session (CLOSE), and refused (closed at once, logged) before that."""

    def __init__(self, device: str, host: str, port: int) -> None:
        self.device = device
        self.sock = socket.create_server((host, port), reuse_port=False)
        self.sock.setblocking(False)
        self.host, self.port = self.sock.getsockname()[:2]
        self.url = f"socket://{self.host}:{self.port}"
        self.current: _SocketChannel | None = None

    def fileno(self) -> int:
        return self.sock.fileno()

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.sock.close()


@dataclass
class LinkInfo:
    device: str
    kind: str  # "pty" | "tcp"
    url: str


@dataclass
class HostStats:
    ticks: int = 0
    max_lag_ms: float = 0.0
    dropped_bytes: dict[str, int] = field(default_factory=dict)


class SimHost:
    """The world, its three servers and their channels; :meth:`serve` runs the loop."""

    def __init__(
        self,
        world: SimWorld,
        *,
        origin: LocalEnu,
        robot_name: str = "ssmr-sim",
        tick_s: float = 0.01,
        exit_on_close: bool = False,
        clock: RealTimeClock | None = None,
    ) -> None:
        self.world = world
        self.arcos = ArcosServer(world, name=robot_name)
        self.xsens = XsensServer()
        self.ublox = UbloxServer(origin)
        self.clock = clock or RealTimeClock(tick_s)
        self.exit_on_close = exit_on_close
        self.links: list[LinkInfo] = []
        self.stats = HostStats()
        self._channels: list[_Channel] = []
        self._listeners: list[_TcpListener] = []
        self._owner: _Channel | None = None
        self._pending: list[_Channel] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._closed = False
        #: called with a one-line message when something noteworthy happens (sessions)
        self.log: Callable[[str], None] = lambda _msg: None

    # -- channels --------------------------------------------------------------------------
    def add_pty(self, device: str) -> str:
        """Serve ``device`` on a new pseudo-terminal; returns the slave path to open."""
        ch = _PtyChannel(device)
        self._channels.append(ch)
        self.links.append(LinkInfo(device, "pty", ch.path))
        return ch.path

    def add_tcp(self, device: str, host: str, port: int) -> str:
        """Serve ``device`` on a TCP listener (``port`` 0: any free port); returns its URL."""
        listener = _TcpListener(device, host, port)
        self._listeners.append(listener)
        self.links.append(LinkInfo(device, "tcp", listener.url))
        return listener.url

    def connect_pair(self, device: str) -> socket.socket:
        """A new in-process client connection to ``device``: returns the client's socket."""
        if device not in DEVICES:
            raise ValueError(f"unknown device {device!r}; expected one of {DEVICES}")
        server_end, client_end = socket.socketpair()
        with self._lock:
            self._pending.append(_SocketChannel(device, server_end, "in-process"))
        return client_end

    # -- loop ------------------------------------------------------------------------------
    def start(self) -> None:
        """Run :meth:`serve` in a daemon thread."""
        self._thread = threading.Thread(target=self.serve, name="ssmr-sim-host", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    @property
    def stopped(self) -> bool:
        return self._stop.is_set()

    def serve(self) -> None:
        """Run until :meth:`stop` (or, with ``exit_on_close``, the robot client's CLOSE)."""
        self.clock.restart()
        try:
            while not self._stop.is_set():
                self._poll(self.clock.time_to_next())
                while self.clock.take_due():
                    self._tick()
        finally:
            self.close()

    def _poll(self, timeout: float) -> None:
        with self._lock:
            if self._pending:
                self._channels += self._pending
                self._pending.clear()
        for lst in self._listeners:
            if self._idle(lst.current):
                assert lst.current is not None
                self.log(f"{lst.device}: {lst.current.label} sent nothing for "
                         f"{IDLE_TIMEOUT_S:.1f} s without a session; disconnected")
                self._drop(lst.current)
        readers: dict[int, Any] = {}
        for ch in self._channels:
            if not ch.closed:
                readers[ch.fileno()] = ch
        for lst in self._listeners:  # always: a second client is refused at once
            readers[lst.fileno()] = lst
        writers = [ch.fileno() for ch in self._channels if ch.out and not ch.closed]
        try:
            ready, wready, _ = select.select(list(readers), writers, [], timeout)
        except InterruptedError:
            return
        for fd in wready:
            if isinstance(readers.get(fd), _Channel):
                readers[fd].flush()
        for fd in ready:
            obj = readers[fd]
            if isinstance(obj, _TcpListener):
                self._accept(obj)
            else:
                self._receive(obj)
        self._channels = [ch for ch in self._channels if not ch.closed]

    def _idle(self, ch: _Channel | None) -> bool:
        """A robot client that holds the listener without a session and sends nothing."""
        return (ch is not None and not ch.closed and ch.device == "robot"
                and ch is not self._owner
                and time.monotonic() - ch.last_rx_s > IDLE_TIMEOUT_S)

    def _session_ended(self, ch: _Channel) -> bool:
        return ch.device == "robot" and ch is not self._owner and self.arcos.closed_by_client

    def _accept(self, lst: _TcpListener) -> None:
        try:
            sock, peer = lst.sock.accept()
        except (BlockingIOError, InterruptedError):
            return
        current = lst.current
        if current is not None and not current.closed:
            if not self._session_ended(current):
                # one client at a time: refuse the next at once (it sees the connection
                # closed) rather than leave it waiting in the listen backlog
                self.log(
                    f"{lst.device}: refused a second client from {peer[0]}:{peer[1]} "
                    f"(serving {current.label})"
                )
                with contextlib.suppress(OSError):
                    sock.close()
                return
            self._drop(current)
        ch = _SocketChannel(lst.device, sock, f"tcp {peer[0]}:{peer[1]}")
        lst.current = ch
        self._channels.append(ch)
        self.log(f"{lst.device}: client connected from {peer[0]}:{peer[1]}")

    def _receive(self, ch: _Channel) -> None:
        data = ch.recv()
        if data is None:
            return
        if not data:
            self._drop(ch)
            return
        ch.last_rx_s = time.monotonic()
        if ch.device == "robot":
            sessions = self.arcos.stats.sessions
            was_open = self.arcos.state == "open"
            reply = self.arcos.receive(data)
            if self.arcos.stats.sessions != sessions:
                self._owner = ch
                self.clock.restart()
                self.log(f"robot: session {self.arcos.stats.sessions} opened ({ch.label})")
            ch.send(reply)
            if was_open and self.arcos.state != "open":
                self._owner = None
                self.log(f"robot: session {self.arcos.stats.sessions} closed by the client")
                if self.exit_on_close:
                    self._stop.set()
        elif ch.device == "imu":
            ch.send(self.xsens.receive(data))
        else:
            ch.send(self.ublox.receive(data))

    def _drop(self, ch: _Channel) -> None:
        """A client went away (or was replaced): a robot owner's session ends."""
        ch.flush()
        ch.close()
        if ch is self._owner:
            self._owner = None
            if self.arcos.state == "open":
                self.arcos.end_session()
                self.log("robot: client disconnected; session ended")

    def _tick(self) -> None:
        out = self.world.step()
        self.stats.ticks += 1
        served = {ch.device for ch in self._channels}
        imu = self.xsens.samples(out.imu) if out.imu and "imu" in served else b""
        gps = self.ublox.fixes(out.gps) if out.gps and "gps" in served else b""
        sip = self.arcos.tick(out.sip_due)
        for ch in self._channels:
            if ch.device == "imu":
                ch.send(imu)
            elif ch.device == "gps":
                ch.send(gps)
        if sip and self._owner is not None:
            self._owner.send(sip)

    # -- reporting -----------------------------------------------------------------------------
    def describe(self) -> dict[str, Any]:
        a = self.arcos.stats
        return {
            "world": self.world.describe(),
            "robot": {
                "sessions": a.sessions, "commands": a.commands, "sips": a.sips,
                "encoder_packets": a.encoder_packets, "late_commands": a.late_commands,
                "bytes_skipped": a.bytes_skipped,
                "by_command": dict(a.counts),
            },
            "imu": {"messages": self.xsens.messages},
            "gps": {"epochs": self.ublox.epochs},
            "ticks": self.stats.ticks,
            "max_lag_ms": round(1000.0 * self.clock.max_lag_s, 3),
        }  # fmt: skip

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        with self._lock:
            self._channels += self._pending
            self._pending.clear()
        for ch in self._channels:
            ch.flush()
            ch.close()
        for lst in self._listeners:
            lst.close()
