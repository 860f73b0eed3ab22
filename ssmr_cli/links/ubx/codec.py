"""u-blox UBX: framing, byte-exact NAV encoders for the simulator, pyubx2 for the rest.

Facts from the sensors fact sheet §2 (pyubx2 1.4.0, KumarRobotics ublox_msgs,
C94-M8P user guide). A frame is ``B5 62 | class | id | len u16 LE | payload | CK_A CK_B``
with an 8-bit Fletcher checksum over class..payload.

The receiving side parses with pyubx2 (:func:`parse_ubx`) and generates configuration
messages with it (:func:`cfg_rate`, :func:`cfg_msg`). pyubx2 encodes scaled keyword values
as ``int(v / scale)``, one LSB low in many cases, so the simulator side packs NAV-PVT and
NAV-HPPOSLLH payloads itself (:class:`NavPvt`, :class:`NavHpposllh`), rounding to the
nearest LSB.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any

from pyubx2 import GET, SET, UBXMessage, UBXReader
from pyubx2.exceptions import UBXMessageError, UBXParseError, UBXTypeError

from ssmr_cli.links.framing import PacketError

HEADER = b"\xb5\x62"
#: largest payload accepted from a stream (NAV-PVT is 92 bytes; bounds a false header's stall)
MAX_PAYLOAD = 1024

NAV, ACK, CFG = 0x01, 0x05, 0x06
NAV_PVT, NAV_HPPOSLLH, NAV_RELPOSNED = 0x07, 0x14, 0x3C
ACK_NAK, ACK_ACK = 0x00, 0x01
CFG_MSG, CFG_RATE = 0x01, 0x08

#: payload lengths pyubx2 would otherwise pad or truncate silently
NAV_PVT_LEN = 92
NAV_HPPOSLLH_LEN = 36
NAV_RELPOSNED_LEN = {0: 40, 1: 64}  # by version byte: M8P (v0), F9 (v1)

#: NAV-PVT / NAV-RELPOSNED carrSoln values
CARR_NONE, CARR_FLOAT, CARR_FIXED = 0, 1, 2


def fletcher(body: bytes | bytearray) -> bytes:
    """CK_A, CK_B over ``body`` = class..payload."""
    a = b = 0
    for x in body:
        a = (a + x) & 0xFF
        b = (b + a) & 0xFF
    return bytes([a, b])


@dataclass(frozen=True, slots=True)
class UbxFrame:
    """One UBX frame: class, id and payload."""

    cls_id: int
    msg_id: int
    payload: bytes = b""

    def encode(self) -> bytes:
        if not (0 <= self.cls_id <= 0xFF and 0 <= self.msg_id <= 0xFF):
            raise PacketError(f"UBX class/id 0x{self.cls_id:x}/0x{self.msg_id:x} not bytes")
        if len(self.payload) > 0xFFFF:
            raise PacketError(f"UBX payload of {len(self.payload)} bytes is too long")
        body = bytes([self.cls_id, self.msg_id]) + len(self.payload).to_bytes(2, "little")
        body += self.payload
        return HEADER + body + fletcher(body)

    @classmethod
    def decode(cls, frame: bytes) -> UbxFrame:
        frame = bytes(frame)
        if len(frame) < 8 or not frame.startswith(HEADER):
            raise PacketError(f"not a UBX frame: {frame[:8].hex(' ')}")
        n = int.from_bytes(frame[4:6], "little")
        if len(frame) != 8 + n:
            raise PacketError(f"UBX length {n} does not match a {len(frame)}-byte frame")
        if fletcher(frame[2:-2]) != frame[-2:]:
            raise PacketError(f"UBX checksum mismatch in {frame[:16].hex(' ')}")
        return cls(frame[2], frame[3], frame[6:-2])


class _UbxFrameSpec:
    name = "UBX"
    header = HEADER

    def __init__(self, max_payload: int = MAX_PAYLOAD) -> None:
        self.max_payload = max_payload

    def frame_length(self, buf: bytes | bytearray) -> int | None:
        if len(buf) < 6:
            return 6
        n = buf[4] | buf[5] << 8
        return None if n > self.max_payload else 8 + n

    def is_valid(self, frame: bytes) -> bool:
        return fletcher(frame[2:-2]) == frame[-2:]


#: framing of UBX frames, for the StreamFramer
UBX_FRAME = _UbxFrameSpec()


# ---------------------------------------------------------------------------------------------
# Simulator side: byte-exact encoders


def _rint(value: float, scale: float) -> int:
    return round(value / scale)


def _split_hp(total: int, factor: int) -> tuple[int, int]:
    """(standard, high-precision) parts of ``total`` LSBs with ``|hp| < factor`` and the
    sign of the total, as u-blox sends them."""
    standard = abs(total) // factor * (1 if total >= 0 else -1)
    return standard, total - standard * factor


_NAV_PVT = struct.Struct("<IHBBBBBBIiBBBBiiiiIIiiiiiIIHHIihH")
_NAV_HPPOSLLH = struct.Struct("<BHBIiiiibbbbII")


def _pack(fmt: struct.Struct, what: str, *values: int) -> bytes:
    try:
        return fmt.pack(*values)
    except struct.error as exc:
        raise PacketError(f"{what} field out of range: {exc}") from exc


@dataclass(frozen=True, slots=True)
class NavPvt:
    """NAV-PVT (01 07, 92 bytes) from SI values: degrees, metres, m/s. ``height_m`` is above
    the ellipsoid; ``carr_soln`` 0 none, 1 float, 2 fixed. UTC fields default to "not valid"."""

    itow_ms: int
    lat_deg: float
    lon_deg: float
    height_m: float
    h_msl_m: float = 0.0
    h_acc_m: float = 0.02
    v_acc_m: float = 0.03
    vel_n_mps: float = 0.0
    vel_e_mps: float = 0.0
    vel_d_mps: float = 0.0
    head_mot_deg: float = 0.0
    s_acc_mps: float = 0.05
    head_acc_deg: float = 1.0
    fix_type: int = 3
    gnss_fix_ok: bool = True
    diff_soln: bool = True
    carr_soln: int = CARR_FIXED
    num_sv: int = 12
    p_dop: float = 1.2
    year: int = 0
    month: int = 0
    day: int = 0
    hour: int = 0
    minute: int = 0
    second: int = 0
    valid: int = 0
    t_acc_ns: int = 0
    nano_ns: int = 0

    def payload(self) -> bytes:
        flags = int(self.gnss_fix_ok) | int(self.diff_soln) << 1 | (self.carr_soln & 0x3) << 6
        g_speed = math.hypot(self.vel_n_mps, self.vel_e_mps)
        return _pack(
            _NAV_PVT, "NAV-PVT",
            self.itow_ms, self.year, self.month, self.day, self.hour, self.minute, self.second,
            self.valid, self.t_acc_ns, self.nano_ns, self.fix_type, flags, 0, self.num_sv,
            _rint(self.lon_deg, 1e-7), _rint(self.lat_deg, 1e-7),
            _rint(self.height_m, 1e-3), _rint(self.h_msl_m, 1e-3),
            _rint(self.h_acc_m, 1e-3), _rint(self.v_acc_m, 1e-3),
            _rint(self.vel_n_mps, 1e-3), _rint(self.vel_e_mps, 1e-3),
            _rint(self.vel_d_mps, 1e-3), _rint(g_speed, 1e-3),
            _rint(self.head_mot_deg, 1e-5), _rint(self.s_acc_mps, 1e-3),
            _rint(self.head_acc_deg, 1e-5), _rint(self.p_dop, 1e-2), 0, 0, 0, 0, 0,
        )  # fmt: skip

    def encode(self) -> bytes:
        return UbxFrame(NAV, NAV_PVT, self.payload()).encode()


@dataclass(frozen=True, slots=True)
class NavHpposllh:
    """NAV-HPPOSLLH (01 14, 36 bytes) from SI values: position to 1e-9 deg and 0.1 mm,
    split into the standard and high-precision fields as the receiver does."""

    itow_ms: int
    lat_deg: float
    lon_deg: float
    height_m: float
    h_msl_m: float = 0.0
    h_acc_m: float = 0.014
    v_acc_m: float = 0.02
    invalid_llh: bool = False

    def payload(self) -> bytes:
        lon, lon_hp = _split_hp(_rint(self.lon_deg, 1e-9), 100)
        lat, lat_hp = _split_hp(_rint(self.lat_deg, 1e-9), 100)
        height, height_hp = _split_hp(_rint(self.height_m, 1e-4), 10)
        h_msl, h_msl_hp = _split_hp(_rint(self.h_msl_m, 1e-4), 10)
        return _pack(
            _NAV_HPPOSLLH, "NAV-HPPOSLLH",
            0, 0, int(self.invalid_llh), self.itow_ms, lon, lat, height, h_msl,
            lon_hp, lat_hp, height_hp, h_msl_hp,
            _rint(self.h_acc_m, 1e-4), _rint(self.v_acc_m, 1e-4),
        )  # fmt: skip

    def encode(self) -> bytes:
        return UbxFrame(NAV, NAV_HPPOSLLH, self.payload()).encode()


def encode_ack(cls_id: int, msg_id: int, *, ok: bool = True) -> bytes:
    """ACK-ACK (or ACK-NAK) for a configuration message of class ``cls_id``, id ``msg_id``."""
    return UbxFrame(ACK, ACK_ACK if ok else ACK_NAK, bytes([cls_id, msg_id])).encode()


# ---------------------------------------------------------------------------------------------
# Receiver side: pyubx2


def cfg_rate(rate_hz: float) -> bytes:
    """CFG-RATE: one navigation solution per measurement at ``rate_hz``, GPS time."""
    meas_ms = round(1000.0 / rate_hz)
    return _serialize("CFG-RATE", measRate=meas_ms, navRate=1, timeRef=1)


def cfg_msg(cls_id: int, msg_id: int, *, uart1: int = 1, usb: int = 1) -> bytes:
    """CFG-MSG: output message ``cls_id``/``msg_id`` once per solution on UART1 and USB."""
    return _serialize(
        "CFG-MSG", msgClass=cls_id, msgID=msg_id, rateDDC=0, rateUART1=uart1, rateUART2=0,
        rateUSB=usb, rateSPI=0,
    )  # fmt: skip


def _serialize(identity: str, **fields: Any) -> bytes:
    return bytes(UBXMessage("CFG", identity, SET, **fields).serialize())


_PARSE_ERRORS = (
    UBXParseError, UBXMessageError, UBXTypeError, ValueError, IndexError, KeyError,
    TypeError, struct.error,
)  # fmt: skip


def parse_ubx(frame: bytes, msgmode: int = GET) -> UBXMessage:
    """Parse a whole frame with pyubx2 (``msgmode`` SET for what a receiver is sent).

    NAV-PVT, NAV-HPPOSLLH and NAV-RELPOSNED must have their full length (pyubx2 would
    zero-fill a short payload). Raises only :class:`PacketError`."""
    frame = bytes(frame)
    if len(frame) >= 8 and frame[2] == NAV:
        n = len(frame) - 8
        expected: int | None = {NAV_PVT: NAV_PVT_LEN, NAV_HPPOSLLH: NAV_HPPOSLLH_LEN}.get(frame[3])
        if frame[3] == NAV_RELPOSNED:
            expected = NAV_RELPOSNED_LEN.get(frame[6]) if n else None
        if frame[3] in (NAV_PVT, NAV_HPPOSLLH, NAV_RELPOSNED) and n != expected:
            raise PacketError(f"UBX NAV 0x{frame[3]:02x} payload of {n} bytes, expected {expected}")
    try:
        return UBXReader.parse(frame, msgmode=msgmode)
    except _PARSE_ERRORS as exc:
        raise PacketError(f"UBX frame not understood: {exc}") from exc
