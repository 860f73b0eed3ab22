"""Xsens Xbus messages (MTi-3), both directions (pure: no I/O, no clock).

Facts from the sensors fact sheet §1 (MTi User Manual MT0605P.E §5.3, §5.7;
ethzasl_xsens_driver ``mtdef.py``; xspublic ``xsdataidentifier.h``). A message is::

    FA | BID (FF) | MID | LEN | [EXT_HI EXT_LO if LEN = FF] | DATA | CS

big-endian throughout; every byte after the preamble, CS included, sums to 0 mod 256. The
device acknowledges a request with MID + 1. Decoders raise only :class:`PacketError`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum

from ssmr_cli.links.framing import PacketError

PREAMBLE = 0xFA
BID_MASTER = 0xFF
HEADER = bytes([PREAMBLE, BID_MASTER])
#: data bytes a plain LEN can announce; longer data uses the extended length
MAX_SHORT_DATA = 254
#: largest data length accepted from a stream (bounds how long a false header can stall it)
MAX_DATA = 2048


class Mid(IntEnum):
    """Message identifiers (ethzasl ``mtdef.py``; acks are request + 1)."""

    REQ_DID = 0x00
    DEVICE_ID = 0x01
    GOTO_MEASUREMENT = 0x10
    GOTO_MEASUREMENT_ACK = 0x11
    GOTO_CONFIG = 0x30
    GOTO_CONFIG_ACK = 0x31
    MTDATA2 = 0x36
    WAKEUP = 0x3E
    WAKEUP_ACK = 0x3F
    ERROR = 0x42
    SET_OUTPUT_CONFIGURATION = 0xC0
    SET_OUTPUT_CONFIGURATION_ACK = 0xC1


def checksum(body: bytes | bytearray) -> int:
    """CS for ``body`` = BID..DATA: the byte that makes the sum 0 mod 256."""
    return -sum(body) & 0xFF


@dataclass(frozen=True, slots=True)
class XbusMessage:
    """One Xbus message: identifier, data, bus identifier (0xFF: the master device)."""

    mid: int
    data: bytes = b""
    bid: int = BID_MASTER

    def encode(self) -> bytes:
        if not (0 <= self.mid <= 0xFF and 0 <= self.bid <= 0xFF):
            raise PacketError(f"Xbus MID {self.mid} / BID {self.bid} is not a byte")
        n = len(self.data)
        if n > 0xFFFF:
            raise PacketError(f"Xbus data of {n} bytes exceeds the extended length")
        length = bytes([n]) if n <= MAX_SHORT_DATA else bytes([0xFF]) + n.to_bytes(2, "big")
        body = bytes([self.bid, self.mid]) + length + self.data
        return bytes([PREAMBLE]) + body + bytes([checksum(body)])

    @classmethod
    def decode(cls, frame: bytes) -> XbusMessage:
        frame = bytes(frame)
        if len(frame) < 5 or frame[0] != PREAMBLE:
            raise PacketError(f"not an Xbus message: {frame[:8].hex(' ')}")
        if frame[3] == 0xFF:
            if len(frame) < 7:
                raise PacketError(f"Xbus extended length cut off: {frame.hex(' ')}")
            start, n = 6, int.from_bytes(frame[4:6], "big")
        else:
            start, n = 4, frame[3]
        if len(frame) != start + n + 1:
            raise PacketError(f"Xbus length {n} does not match a {len(frame)}-byte frame")
        if sum(frame[1:]) & 0xFF:
            raise PacketError(f"Xbus checksum mismatch in {frame[:16].hex(' ')}")
        return cls(frame[2], frame[start : start + n], frame[1])


class _XbusFrameSpec:
    name = "Xbus"
    header = HEADER

    def __init__(self, max_data: int = MAX_DATA) -> None:
        self.max_data = max_data

    def frame_length(self, buf: bytes | bytearray) -> int | None:
        if len(buf) < 4:
            return 4
        if buf[3] != 0xFF:
            return 5 + buf[3]
        if len(buf) < 6:
            return 6
        n = buf[4] << 8 | buf[5]
        return None if n > self.max_data else 7 + n

    def is_valid(self, frame: bytes) -> bool:
        return not sum(frame[1:]) & 0xFF


#: framing of Xbus messages from the master device, for the StreamFramer
XBUS_FRAME = _XbusFrameSpec()


# ---------------------------------------------------------------------------------------------
# Output configuration


class Xdi(IntEnum):
    """Data identifiers with the low nibble 0 (float32, ENU) [XDI]."""

    PACKET_COUNTER = 0x1020
    SAMPLE_TIME_FINE = 0x1060
    QUATERNION = 0x2010
    EULER_ANGLES = 0x2030
    ACCELERATION = 0x4020
    FREE_ACCELERATION = 0x4030
    RATE_OF_TURN = 0x8020


#: XDI low nibble: bits 0-1 precision, bits 2-3 coordinate frame (orientation outputs)
PRECISION_MASK = 0x0003
FRAME_MASK = 0x000C
GROUP_MASK = 0xFFF0
F32, FP1220, FP1632, F64 = 0, 1, 2, 3
ENU, NED, NWU = 0x0, 0x4, 0x8
#: the rate MT Manager sends for counters and time stamps: with every packet
EVERY_PACKET = 0xFFFF


@dataclass(frozen=True, slots=True)
class OutputConfiguration:
    """SetOutputConfiguration data: up to 32 (XDI, rate Hz) pairs. The device's ack (0xC1)
    carries the same layout with the values it applied."""

    settings: tuple[tuple[int, int], ...]

    def to_message(self, mid: int = Mid.SET_OUTPUT_CONFIGURATION) -> XbusMessage:
        if len(self.settings) > 32:
            raise PacketError(f"{len(self.settings)} output settings; the MTi takes 32 at most")
        try:
            data = b"".join(struct.pack(">HH", xdi, hz) for xdi, hz in self.settings)
        except struct.error as exc:
            raise PacketError(f"output setting out of the uint16 range: {exc}") from exc
        return XbusMessage(mid, data)

    def encode(self) -> bytes:
        return self.to_message().encode()

    @classmethod
    def from_message(cls, message: XbusMessage) -> OutputConfiguration:
        mids = (Mid.SET_OUTPUT_CONFIGURATION, Mid.SET_OUTPUT_CONFIGURATION_ACK)
        if message.mid not in mids or len(message.data) % 4:
            raise PacketError(
                f"MID 0x{message.mid:02x} with {len(message.data)} bytes is not an output "
                "configuration"
            )
        pairs = struct.iter_unpack(">HH", message.data)
        return cls(tuple((xdi, hz) for xdi, hz in pairs))

    @classmethod
    def decode(cls, frame: bytes) -> OutputConfiguration:
        return cls.from_message(XbusMessage.decode(frame))


def rover_output_configuration(rate_hz: int = 100) -> OutputConfiguration:
    """The rover's configuration (fact sheet, ✅ bytes at 100 Hz): packet counter and sample
    time with every packet; Euler angles, quaternion, rate of turn, acceleration and free
    acceleration at ``rate_hz``, float32, ENU. Each MTData2 message is then 96 bytes."""
    return OutputConfiguration(
        (
            (Xdi.PACKET_COUNTER, EVERY_PACKET),
            (Xdi.SAMPLE_TIME_FINE, EVERY_PACKET),
            (Xdi.EULER_ANGLES, rate_hz),
            (Xdi.QUATERNION, rate_hz),
            (Xdi.RATE_OF_TURN, rate_hz),
            (Xdi.ACCELERATION, rate_hz),
            (Xdi.FREE_ACCELERATION, rate_hz),
        )
    )


# ---------------------------------------------------------------------------------------------
# MTData2

#: number of values in each float item
_VECTOR_LEN: dict[int, int] = {
    Xdi.QUATERNION: 4,
    Xdi.EULER_ANGLES: 3,
    Xdi.ACCELERATION: 3,
    Xdi.FREE_ACCELERATION: 3,
    Xdi.RATE_OF_TURN: 3,
}
_VALUE_SIZE = {F32: 4, FP1220: 4, FP1632: 6, F64: 8}
_INT_SIZE: dict[int, int] = {Xdi.PACKET_COUNTER: 2, Xdi.SAMPLE_TIME_FINE: 4}


@dataclass(frozen=True, slots=True)
class MtItem:
    """One MTData2 item: data identifier and its raw data."""

    xdi: int
    data: bytes


def _check_item_size(item: MtItem) -> None:
    group = item.xdi & GROUP_MASK
    if group in _INT_SIZE:
        expected = _INT_SIZE[group]
    elif group in _VECTOR_LEN:
        expected = _VECTOR_LEN[group] * _VALUE_SIZE[item.xdi & PRECISION_MASK]
    else:
        return  # an item this codec does not interpret is kept as it is
    if len(item.data) != expected:
        raise PacketError(
            f"MTData2 item 0x{item.xdi:04x} has {len(item.data)} bytes, expected {expected}"
        )


def _vector(item: MtItem) -> tuple[float, ...] | None:
    precision = item.xdi & PRECISION_MASK
    n = len(item.data) // _VALUE_SIZE[precision]
    if precision == F32:
        return struct.unpack(f">{n}f", item.data)
    if precision == F64:
        return struct.unpack(f">{n}d", item.data)
    if precision == FP1220:
        return tuple(v / 2.0**20 for v in struct.unpack(f">{n}i", item.data))
    return None  # fp16.32 is not interpreted


@dataclass(frozen=True, slots=True)
class MtData2:
    """An MTData2 message: a sequence of items (not every item is in every message).

    The typed accessors return None when an item is absent (or, for vectors, in fp16.32
    precision, which is not interpreted). Units: Euler angles deg (roll, pitch, yaw;
    Z-Y'-X''), quaternion (w, x, y, z) rotating sensor to local frame, accelerations m/s²
    (``acceleration`` includes gravity, in the sensor frame), rate of turn rad/s,
    ``sample_time_fine`` 0.1 ms ticks."""

    items: tuple[MtItem, ...] = ()

    def to_message(self) -> XbusMessage:
        out = bytearray()
        for item in self.items:
            _check_item_size(item)
            if not 0 <= item.xdi <= 0xFFFF or len(item.data) > 0xFF:
                raise PacketError(f"MTData2 item 0x{item.xdi:04x} cannot be encoded")
            out += struct.pack(">HB", item.xdi, len(item.data)) + item.data
        return XbusMessage(Mid.MTDATA2, bytes(out))

    def encode(self) -> bytes:
        return self.to_message().encode()

    @classmethod
    def from_message(cls, message: XbusMessage) -> MtData2:
        if message.mid != Mid.MTDATA2:
            raise PacketError(f"MID 0x{message.mid:02x} is not MTData2 (0x36)")
        data, offset, items = message.data, 0, []
        while offset < len(data):
            if offset + 3 > len(data):
                raise PacketError(f"MTData2 item header cut off at byte {offset}")
            xdi, size = struct.unpack_from(">HB", data, offset)
            if offset + 3 + size > len(data):
                raise PacketError(f"MTData2 item 0x{xdi:04x} of {size} bytes is cut off")
            item = MtItem(xdi, data[offset + 3 : offset + 3 + size])
            _check_item_size(item)
            items.append(item)
            offset += 3 + size
        return cls(tuple(items))

    @classmethod
    def decode(cls, frame: bytes) -> MtData2:
        return cls.from_message(XbusMessage.decode(frame))

    @classmethod
    def build(
        cls,
        *,
        packet_counter: int | None = None,
        sample_time_fine: int | None = None,
        euler_deg: tuple[float, float, float] | None = None,
        quaternion: tuple[float, float, float, float] | None = None,
        rate_of_turn: tuple[float, float, float] | None = None,
        acceleration: tuple[float, float, float] | None = None,
        free_acceleration: tuple[float, float, float] | None = None,
        double: bool = False,
    ) -> MtData2:
        """Items in the rover configuration's order, float32 (or float64 with ``double``)."""
        items = []
        if packet_counter is not None:
            items.append(MtItem(Xdi.PACKET_COUNTER, struct.pack(">H", packet_counter & 0xFFFF)))
        if sample_time_fine is not None:
            stf = sample_time_fine & 0xFFFFFFFF
            items.append(MtItem(Xdi.SAMPLE_TIME_FINE, struct.pack(">I", stf)))
        precision, code = (F64, "d") if double else (F32, "f")
        vectors = (
            (Xdi.EULER_ANGLES, euler_deg),
            (Xdi.QUATERNION, quaternion),
            (Xdi.RATE_OF_TURN, rate_of_turn),
            (Xdi.ACCELERATION, acceleration),
            (Xdi.FREE_ACCELERATION, free_acceleration),
        )
        for xdi, values in vectors:
            if values is not None:
                if len(values) != _VECTOR_LEN[xdi]:
                    raise PacketError(f"{xdi.name} needs {_VECTOR_LEN[xdi]} values")
                data = struct.pack(f">{len(values)}{code}", *values)
                items.append(MtItem(xdi | precision, data))
        return cls(tuple(items))

    def item(self, group: int) -> MtItem | None:
        """The first item of a data type, whatever its precision and frame bits."""
        return next((i for i in self.items if i.xdi & GROUP_MASK == group), None)

    def _int(self, group: int) -> int | None:
        item = self.item(group)
        return None if item is None else int.from_bytes(item.data, "big")

    def _vec(self, group: int) -> tuple[float, ...] | None:
        item = self.item(group)
        return None if item is None else _vector(item)

    @property
    def packet_counter(self) -> int | None:
        return self._int(Xdi.PACKET_COUNTER)

    @property
    def sample_time_fine(self) -> int | None:
        return self._int(Xdi.SAMPLE_TIME_FINE)

    @property
    def euler_deg(self) -> tuple[float, ...] | None:
        return self._vec(Xdi.EULER_ANGLES)

    @property
    def quaternion(self) -> tuple[float, ...] | None:
        return self._vec(Xdi.QUATERNION)

    @property
    def rate_of_turn(self) -> tuple[float, ...] | None:
        return self._vec(Xdi.RATE_OF_TURN)

    @property
    def acceleration(self) -> tuple[float, ...] | None:
        return self._vec(Xdi.ACCELERATION)

    @property
    def free_acceleration(self) -> tuple[float, ...] | None:
        return self._vec(Xdi.FREE_ACCELERATION)


def error_code(message: XbusMessage) -> int | None:
    """The code of an Error message (0x42; 4 = invalid or not implemented), else None."""
    if message.mid != Mid.ERROR or not message.data:
        return None
    return message.data[0]
