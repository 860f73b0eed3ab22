"""Pioneer ARCOS packets, both directions (pure: no I/O, no clock).

Facts from the arcos fact sheet (ARIA ``ArRobotPacket.cpp``, ``ArRobot.cpp``,
``ArCommands.h``; AMRISim ``EmulatePioneer.cc``). A packet is::

    FA FB | N | kind | data ... | checksum (high byte first)

where N counts the bytes from ``kind`` through the checksum. Integers are little-endian;
integer arguments travel as a sign byte (0x3B positive, 0x1B negative) and a 2-byte magnitude.

Client → robot: :class:`Command`. Robot → client: :class:`SyncReply`, :class:`Sip`,
:class:`ConfigPacket`, :class:`EncoderPacket`; :func:`decode_robot_packet` dispatches on the
type byte. Every class has ``encode() -> bytes`` (a whole framed packet) and
``decode(bytes)`` (a whole framed packet), plus ``to_packet``/``from_packet`` to work on an
already-checked :class:`ArcosPacket`. Values are raw protocol integers; SI conversion lives
in :mod:`ssmr_cli.links.arcos.units`. Decoders raise only :class:`PacketError`.
"""

from __future__ import annotations

import struct
from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, ClassVar, Self

from ssmr_cli.links.framing import PacketError

HEADER = b"\xfa\xfb"
#: largest N (bytes from the type byte through the checksum) accepted: "at most ~200"
MAX_COUNT = 200

ARG_INT_POS = 0x3B
ARG_INT_NEG = 0x1B
ARG_STR = 0x2B

#: packet types, robot → client
SIP_STOPPED = 0x32
SIP_MOVING = 0x33
CONFIG_TYPE = 0x20
ENCODER_TYPE = 0x90


def checksum(body: bytes | bytearray) -> int:
    """ARCOS checksum of ``body`` (the bytes from the type byte through the last data byte):
    the sum of big-endian 16-bit words, kept to 16 bits, with an odd last byte XORed in."""
    c = 0
    n = len(body)
    for i in range(0, n - 1, 2):
        c = (c + (body[i] << 8 | body[i + 1])) & 0xFFFF
    if n % 2:
        c ^= body[-1]
    return c


@dataclass(frozen=True, slots=True)
class ArcosPacket:
    """One framed packet: ``kind`` is the command number or packet type, ``data`` the rest."""

    kind: int
    data: bytes = b""

    def encode(self) -> bytes:
        if not 0 <= self.kind <= 0xFF:
            raise PacketError(f"ARCOS packet kind {self.kind} is not a byte")
        body = bytes([self.kind]) + self.data
        count = len(body) + 2
        if count > MAX_COUNT:
            raise PacketError(f"ARCOS packet too long: N = {count} > {MAX_COUNT}")
        c = checksum(body)
        return HEADER + bytes([count]) + body + bytes([c >> 8, c & 0xFF])

    @classmethod
    def decode(cls, frame: bytes) -> ArcosPacket:
        frame = bytes(frame)
        if len(frame) < 6 or not frame.startswith(HEADER):
            raise PacketError(f"not an ARCOS packet: {frame[:8].hex(' ')}")
        count = frame[2]
        if count != len(frame) - 3 or not 3 <= count <= MAX_COUNT:
            raise PacketError(f"ARCOS length byte {count} does not match {len(frame)} bytes")
        if checksum(frame[3:-2]) != (frame[-2] << 8 | frame[-1]):
            raise PacketError(f"ARCOS checksum mismatch in {frame.hex(' ')}")
        return cls(frame[3], frame[4:-2])


class _ArcosFrameSpec:
    name = "ARCOS"
    header = HEADER

    def frame_length(self, buf: bytes | bytearray) -> int | None:
        if len(buf) < 3:
            return 3
        count = buf[2]
        if not 3 <= count <= MAX_COUNT:
            return None
        return count + 3

    def is_valid(self, frame: bytes) -> bool:
        return checksum(frame[3:-2]) == (frame[-2] << 8 | frame[-1])


#: framing of ARCOS packets for :class:`ssmr_cli.links.framing.StreamFramer`
ARCOS_FRAME = _ArcosFrameSpec()


# ---------------------------------------------------------------------------------------------
# Arguments and commands (client → robot)


def encode_int_arg(value: int) -> bytes:
    """Sign byte (0x3B / 0x1B) and magnitude, 2 bytes little-endian."""
    if not -0xFFFF <= value <= 0xFFFF:
        raise PacketError(f"ARCOS integer argument {value} out of range ±65535")
    return bytes([ARG_INT_NEG if value < 0 else ARG_INT_POS]) + abs(value).to_bytes(2, "little")


def encode_str_arg(text: bytes) -> bytes:
    """0x2B, a length byte, the characters and a trailing NUL (as ARIA sends)."""
    if len(text) > MAX_COUNT - 6:
        raise PacketError(f"ARCOS string argument of {len(text)} bytes is too long")
    return bytes([ARG_STR, len(text)]) + text + b"\0"


def decode_arg(data: bytes) -> int | bytes | None:
    """The argument of a command packet: None, an int or the bytes of a string."""
    if not data:
        return None
    kind = data[0]
    if kind in (ARG_INT_POS, ARG_INT_NEG):
        if len(data) < 3:
            raise PacketError(f"ARCOS integer argument truncated: {data.hex(' ')}")
        magnitude = int.from_bytes(data[1:3], "little")
        return -magnitude if kind == ARG_INT_NEG else magnitude
    if kind == ARG_STR:
        if len(data) < 2 or len(data) < 2 + data[1]:
            raise PacketError(f"ARCOS string argument truncated: {data.hex(' ')}")
        return data[2 : 2 + data[1]]
    raise PacketError(f"unknown ARCOS argument type 0x{kind:02x}")


class Cmd(IntEnum):
    """Command numbers a trajectory tracker uses (fact sheet's table; SYNC0/1/2 are 0/1/2)."""

    PULSE = 0
    OPEN = 1
    CLOSE = 2
    ENABLE = 4
    SETA = 5
    SETV = 6
    SETO = 7
    SETRV = 10
    VEL = 11
    CONFIG = 18
    ENCODER = 19
    RVEL = 21
    SETRA = 23
    STOP = 29
    VEL2 = 32
    HOSTBAUD = 50
    ESTOP = 55
    GYRO = 58
    BATTERYINFO = 62


def vel2_pack(left: int, right: int) -> int:
    """VEL2's argument: two signed 8-bit wheel velocities (units of Vel2Divisor), left in
    the high byte, read as one signed 16-bit value. (-5, 10) -> 0xFB0A -> -1270."""
    for side, v in (("left", left), ("right", right)):
        if not -128 <= v <= 127:
            raise PacketError(f"VEL2 {side} wheel value {v} out of the signed byte range")
    packed = ((left & 0xFF) << 8) | (right & 0xFF)
    return packed - 0x10000 if packed >= 0x8000 else packed


def vel2_unpack(value: int) -> tuple[int, int]:
    """Inverse of :func:`vel2_pack`: (left, right) from the signed 16-bit argument."""
    raw = value & 0xFFFF
    left, right = raw >> 8, raw & 0xFF
    return (left - 256 if left >= 128 else left, right - 256 if right >= 128 else right)


@dataclass(frozen=True, slots=True)
class Command:
    """A client command: number and optional argument (int, or bytes for a string).

    OPEN without an argument is byte-identical to SYNC1, PULSE to SYNC0 and CLOSE to SYNC2;
    a server tells them apart by its connection state."""

    number: int
    arg: int | bytes | None = None

    @classmethod
    def vel2(cls, left: int, right: int) -> Command:
        """VEL2 from wheel values in units of Vel2Divisor."""
        return cls(Cmd.VEL2, vel2_pack(left, right))

    def vel2_wheels(self) -> tuple[int, int]:
        """(left, right) in units of Vel2Divisor, for a VEL2 command."""
        if self.number != Cmd.VEL2 or not isinstance(self.arg, int):
            raise PacketError(f"{self} is not a VEL2 command with an integer argument")
        return vel2_unpack(self.arg)

    def to_packet(self) -> ArcosPacket:
        if self.arg is None:
            data = b""
        elif isinstance(self.arg, bytes):
            data = encode_str_arg(self.arg)
        else:
            data = encode_int_arg(self.arg)
        return ArcosPacket(self.number, data)

    def encode(self) -> bytes:
        return self.to_packet().encode()

    @classmethod
    def from_packet(cls, packet: ArcosPacket) -> Command:
        return cls(packet.kind, decode_arg(packet.data))

    @classmethod
    def decode(cls, frame: bytes) -> Command:
        return cls.from_packet(ArcosPacket.decode(frame))


SYNC0 = Command(0)
SYNC1 = Command(1)
SYNC2 = Command(2)


# ---------------------------------------------------------------------------------------------
# Table-driven fields: "s" is a NUL-terminated string, anything else a struct code (LE).


def _pack_fields(values: list[tuple[str, Any]], where: str) -> bytes:
    out = bytearray()
    for code, value in values:
        if code == "s":
            if not isinstance(value, str) or "\0" in value:
                raise PacketError(f"{where}: {value!r} is not a string without NUL")
            try:
                out += value.encode("latin-1") + b"\0"
            except UnicodeEncodeError as exc:
                raise PacketError(f"{where}: {value!r} is not Latin-1: {exc}") from exc
        else:
            try:
                out += struct.pack("<" + code, value)
            except struct.error as exc:
                raise PacketError(f"{where}: value {value!r} does not fit '{code}': {exc}") from exc
    return bytes(out)


def _unpack_fields(
    data: bytes, codes: list[tuple[str, str]], offset: int = 0
) -> tuple[dict[str, Any], int]:
    """Read fields in order until the data ends; fields not reached are left out, and a
    field cut off by the end is not read."""
    values: dict[str, Any] = {}
    for name, code in codes:
        if offset >= len(data):
            break
        if code == "s":
            end = data.find(b"\0", offset)
            stop = len(data) if end < 0 else end
            values[name] = data[offset:stop].decode("latin-1")
            offset = stop + 1
            continue
        size = struct.calcsize("<" + code)
        if offset + size > len(data):
            break
        (values[name],) = struct.unpack_from("<" + code, data, offset)
        offset += size
    return values, offset


def _check_kind(packet: ArcosPacket, kinds: tuple[int, ...], what: str) -> None:
    if packet.kind not in kinds:
        expected = "/".join(f"0x{k:02x}" for k in kinds)
        raise PacketError(f"packet type 0x{packet.kind:02x} is not a {what} ({expected})")


class _Framed(ABC):
    """``encode``/``decode`` of whole framed packets in terms of ``to_packet``/``from_packet``."""

    __slots__ = ()

    @abstractmethod
    def to_packet(self) -> ArcosPacket: ...

    @classmethod
    @abstractmethod
    def from_packet(cls, packet: ArcosPacket) -> Self: ...

    def encode(self) -> bytes:
        return self.to_packet().encode()

    @classmethod
    def decode(cls, frame: bytes) -> Self:
        return cls.from_packet(ArcosPacket.decode(frame))


# ---------------------------------------------------------------------------------------------
# Robot → client


@dataclass(frozen=True, slots=True)
class SyncReply(_Framed):
    """The robot's echo of SYNC0/1/2 (packet type = ``seq``). The SYNC2 echo carries the
    robot's name, class and subclass as NUL-terminated strings."""

    seq: int
    name: str = ""
    robot_class: str = ""
    subclass: str = ""

    def to_packet(self) -> ArcosPacket:
        if self.seq not in (0, 1, 2):
            raise PacketError(f"sync reply number {self.seq} is not 0, 1 or 2")
        strings = [self.name, self.robot_class, self.subclass]
        if self.seq != 2:
            if any(strings):
                raise PacketError(f"only the SYNC2 reply carries strings, not SYNC{self.seq}")
            return ArcosPacket(self.seq)
        return ArcosPacket(2, _pack_fields([("s", s) for s in strings], "SYNC2 reply"))

    @classmethod
    def from_packet(cls, packet: ArcosPacket) -> SyncReply:
        _check_kind(packet, (0, 1, 2), "sync reply")
        if packet.kind != 2:
            return cls(packet.kind)
        values, _ = _unpack_fields(
            packet.data, [("name", "s"), ("robot_class", "s"), ("subclass", "s")]
        )
        return cls(2, **values)


#: optional SIP fields after the sonar readings, in order; a SIP may end after any of them
SIP_TAIL_FIELDS: tuple[tuple[str, str], ...] = (
    ("grip_state", "B"),
    ("anport", "B"),
    ("analog", "B"),
    ("digin", "B"),
    ("digout", "B"),
    ("battery_x10", "H"),
    ("charge_state", "B"),
    ("rot_vel_x10", "h"),
    ("fault_flags", "H"),
    ("lat_vel", "h"),
    ("temperature", "b"),
    ("state_of_charge", "B"),
)
_SIP_CORE = struct.Struct("<HHhhhBHhHBB")  # the fields below, then the sonar count
_SIP_CORE_NAMES = (
    "x", "y", "th", "vel_l", "vel_r", "battery", "stall_bumpers", "control", "flags", "compass",
)  # fmt: skip


@dataclass(frozen=True, slots=True)
class Sip(_Framed):
    """Server Information Packet, raw protocol units (see :mod:`..units` for SI).

    ``x``/``y`` are the raw uint16 position words (ARIA keeps 15 bits and unwraps, see
    :class:`~ssmr_cli.links.arcos.units.PositionUnwrapper`); ``th`` is in 2π/4096 rad;
    ``sonars`` holds (number, range) pairs. The tail fields are None when the SIP ended
    before them; when encoding, a set tail field needs every tail field before it set."""

    moving: bool
    x: int
    y: int
    th: int
    vel_l: int
    vel_r: int
    battery: int
    stall_bumpers: int = 0
    control: int = 0
    flags: int = 0
    compass: int = 0
    sonars: tuple[tuple[int, int], ...] = ()
    grip_state: int | None = None
    anport: int | None = None
    analog: int | None = None
    digin: int | None = None
    digout: int | None = None
    battery_x10: int | None = None
    charge_state: int | None = None
    rot_vel_x10: int | None = None
    fault_flags: int | None = None
    lat_vel: int | None = None
    temperature: int | None = None
    state_of_charge: int | None = None

    # FLAGS and STALL/BUMPERS bits
    @property
    def motors_enabled(self) -> bool:
        return bool(self.flags & 0x0001)

    @property
    def estop(self) -> bool:
        return bool(self.flags & 0x0020)

    @property
    def stall_left(self) -> bool:
        return bool(self.stall_bumpers & 0x0001)

    @property
    def stall_right(self) -> bool:
        return bool(self.stall_bumpers & 0x0100)

    @property
    def rear_bumpers(self) -> int:
        return (self.stall_bumpers >> 1) & 0x7F

    @property
    def front_bumpers(self) -> int:
        return (self.stall_bumpers >> 9) & 0x7F

    def to_packet(self) -> ArcosPacket:
        try:
            core = _SIP_CORE.pack(
                self.x, self.y, self.th, self.vel_l, self.vel_r, self.battery,
                self.stall_bumpers, self.control, self.flags, self.compass, len(self.sonars),
            )  # fmt: skip
            sonar = b"".join(struct.pack("<BH", n, r) for n, r in self.sonars)
        except struct.error as exc:
            raise PacketError(f"SIP field out of range: {exc}") from exc
        tail: list[tuple[str, Any]] = []
        for name, code in SIP_TAIL_FIELDS:
            value = getattr(self, name)
            if value is None:
                break
            tail.append((code, value))
        for name, _ in SIP_TAIL_FIELDS[len(tail) :]:
            if getattr(self, name) is not None:
                raise PacketError(f"SIP tail field {name} is set but an earlier one is not")
        kind = SIP_MOVING if self.moving else SIP_STOPPED
        return ArcosPacket(kind, core + sonar + _pack_fields(tail, "SIP"))

    @classmethod
    def from_packet(cls, packet: ArcosPacket) -> Sip:
        _check_kind(packet, (SIP_STOPPED, SIP_MOVING), "SIP")
        data = packet.data
        if len(data) < _SIP_CORE.size:
            raise PacketError(f"SIP of {len(data)} data bytes ends before its sonar count")
        *core, count = _SIP_CORE.unpack_from(data)
        offset = _SIP_CORE.size
        if len(data) < offset + 3 * count:
            raise PacketError(f"SIP announces {count} sonar readings but ends before them")
        sonars = tuple(struct.unpack_from("<BH", data, offset + 3 * i) for i in range(count))
        values, _ = _unpack_fields(data, list(SIP_TAIL_FIELDS), offset + 3 * count)
        values.update(zip(_SIP_CORE_NAMES, core, strict=True))
        return cls(moving=packet.kind == SIP_MOVING, sonars=sonars, **values)


#: CONFIG packet (type 0x20) fields in order ("s": NUL-terminated string)
CONFIG_FIELDS: tuple[tuple[str, str], ...] = (
    ("robot_type", "s"),
    ("subtype", "s"),
    ("serial_number", "s"),
    ("reserved", "B"),
    ("rot_vel_top", "H"),
    ("trans_vel_top", "H"),
    ("rot_acc_top", "H"),
    ("trans_acc_top", "H"),
    ("pwm_max", "H"),
    ("name", "s"),
    ("sip_cycle", "B"),
    ("host_baud", "B"),
    ("aux_baud", "B"),
    ("gripper", "H"),
    ("front_sonar", "H"),
    ("rear_sonar", "B"),
    ("low_battery", "H"),
    ("rev_count", "H"),
    ("watchdog", "H"),
    ("normal_mpacs", "B"),
    ("stall_val", "H"),
    ("stall_count", "H"),
    ("joy_vel", "H"),
    ("joy_rot_vel", "H"),
    ("rot_vel_max", "H"),
    ("trans_vel_max", "H"),
    ("rot_acc", "H"),
    ("rot_decel", "H"),
    ("rot_kp", "H"),
    ("rot_kv", "H"),
    ("rot_ki", "H"),
    ("trans_acc", "H"),
    ("trans_decel", "H"),
    ("trans_kp", "H"),
    ("trans_kv", "H"),
    ("trans_ki", "H"),
    ("front_bumps", "B"),
    ("rear_bumps", "B"),
    ("charger", "B"),
    ("sonar_cycle", "B"),
    ("autobaud", "B"),
    ("gyro_type", "B"),
    ("drift_factor", "h"),
    ("aux2_baud", "B"),
    ("aux3_baud", "B"),
    ("ticks_mm", "H"),
    ("shutdown_volts", "H"),
    ("firmware_version", "s"),
)


@dataclass(frozen=True, slots=True)
class ConfigPacket(_Framed):
    """The CONFIG reply (type 0x20). A short packet decodes with the missing fields 0 / "";
    bytes after the last known field are kept in ``extra``. Units as the firmware keeps
    them (mm, mm/s, deg/s, ms for ``watchdog``, decivolts for the battery limits)."""

    robot_type: str = ""
    subtype: str = ""
    serial_number: str = ""
    reserved: int = 0
    rot_vel_top: int = 0
    trans_vel_top: int = 0
    rot_acc_top: int = 0
    trans_acc_top: int = 0
    pwm_max: int = 0
    name: str = ""
    sip_cycle: int = 0
    host_baud: int = 0
    aux_baud: int = 0
    gripper: int = 0
    front_sonar: int = 0
    rear_sonar: int = 0
    low_battery: int = 0
    rev_count: int = 0
    watchdog: int = 0
    normal_mpacs: int = 0
    stall_val: int = 0
    stall_count: int = 0
    joy_vel: int = 0
    joy_rot_vel: int = 0
    rot_vel_max: int = 0
    trans_vel_max: int = 0
    rot_acc: int = 0
    rot_decel: int = 0
    rot_kp: int = 0
    rot_kv: int = 0
    rot_ki: int = 0
    trans_acc: int = 0
    trans_decel: int = 0
    trans_kp: int = 0
    trans_kv: int = 0
    trans_ki: int = 0
    front_bumps: int = 0
    rear_bumps: int = 0
    charger: int = 0
    sonar_cycle: int = 0
    autobaud: int = 0
    gyro_type: int = 0
    drift_factor: int = 0
    aux2_baud: int = 0
    aux3_baud: int = 0
    ticks_mm: int = 0
    shutdown_volts: int = 0
    firmware_version: str = ""
    extra: bytes = b""

    def to_packet(self) -> ArcosPacket:
        values = [(code, getattr(self, name)) for name, code in CONFIG_FIELDS]
        return ArcosPacket(CONFIG_TYPE, _pack_fields(values, "CONFIG") + self.extra)

    @classmethod
    def from_packet(cls, packet: ArcosPacket) -> ConfigPacket:
        _check_kind(packet, (CONFIG_TYPE,), "CONFIG packet")
        values, offset = _unpack_fields(packet.data, list(CONFIG_FIELDS))
        return cls(**values, extra=packet.data[offset:])


@dataclass(frozen=True, slots=True)
class EncoderPacket(_Framed):
    """ENCODER packet (type 0x90): raw left and right encoder counts."""

    left: int
    right: int

    _STRUCT: ClassVar[struct.Struct] = struct.Struct("<ii")

    def to_packet(self) -> ArcosPacket:
        try:
            return ArcosPacket(ENCODER_TYPE, self._STRUCT.pack(self.left, self.right))
        except struct.error as exc:
            raise PacketError(f"encoder count out of the int32 range: {exc}") from exc

    @classmethod
    def from_packet(cls, packet: ArcosPacket) -> EncoderPacket:
        _check_kind(packet, (ENCODER_TYPE,), "ENCODER packet")
        if len(packet.data) < cls._STRUCT.size:
            raise PacketError(f"ENCODER packet of {len(packet.data)} data bytes, needs 8")
        return cls(*cls._STRUCT.unpack_from(packet.data))


RobotPacket = SyncReply | Sip | ConfigPacket | EncoderPacket | ArcosPacket

_ROBOT_TYPES: dict[int, type[SyncReply | Sip | ConfigPacket | EncoderPacket]] = {
    0: SyncReply,
    1: SyncReply,
    2: SyncReply,
    SIP_STOPPED: Sip,
    SIP_MOVING: Sip,
    CONFIG_TYPE: ConfigPacket,
    ENCODER_TYPE: EncoderPacket,
}


def decode_robot_packet(frame: bytes) -> RobotPacket:
    """Decode a robot → client packet by its type; unknown types come back as ArcosPacket."""
    packet = ArcosPacket.decode(frame)
    kind = _ROBOT_TYPES.get(packet.kind)
    return packet if kind is None else kind.from_packet(packet)
