"""Fuzzing the three codecs where it matters: valid frames, then corrupted.

Random bytes almost never get past a header, so they exercise header rejection only. Here each
frame is valid first (it decodes back to itself), then one byte is changed, the frame is cut
short or bytes are appended: every such frame must be a PacketError (each codec's checksum
catches any single-byte change: ARCOS's 16-bit word sum, Xbus's byte sum, UBX's Fletcher-8), and
a corrupted payload re-framed with a valid checksum reaches the typed decoders, which raise
PacketError or decode, nothing else.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssmr_cli.links.arcos.codec import ArcosPacket, Command, decode_robot_packet
from ssmr_cli.links.framing import PacketError
from ssmr_cli.links.ubx.codec import UbxFrame, parse_ubx
from ssmr_cli.links.xbus.codec import Mid, MtData2, OutputConfiguration, XbusMessage

from .test_arcos_codec import sips

Frame = tuple[bytes, Callable[[bytes], object]]


def _arcos(kind: int, payload: bytes) -> Frame:
    return ArcosPacket(kind, payload).encode(), ArcosPacket.decode


def _xbus(mid: int, payload: bytes) -> Frame:
    return XbusMessage(mid, payload).encode(), XbusMessage.decode


def _ubx(cls_id: int, msg_id: int, payload: bytes) -> Frame:
    return UbxFrame(cls_id, msg_id, payload).encode(), UbxFrame.decode


frames = st.one_of(
    st.builds(_arcos, st.integers(0, 255), st.binary(max_size=120)),
    st.builds(_xbus, st.integers(0, 255), st.binary(max_size=300)),
    st.builds(_ubx, st.integers(0, 255), st.integers(0, 255), st.binary(max_size=120)),
    sips().map(lambda sip: (sip.encode(), decode_robot_packet)),
)


@settings(max_examples=300)
@given(frames, st.data())
def test_any_single_byte_change_of_a_valid_frame_is_rejected(frame: Frame,
                                                             data: st.DataObject) -> None:
    raw, decode = frame
    decode(raw)  # valid before the change
    i = data.draw(st.integers(0, len(raw) - 1), label="position")
    flip = data.draw(st.integers(1, 255), label="xor")
    bad = raw[:i] + bytes([raw[i] ^ flip]) + raw[i + 1 :]
    with pytest.raises(PacketError):
        decode(bad)


@settings(max_examples=200)
@given(frames, st.data())
def test_a_cut_or_extended_frame_is_rejected(frame: Frame, data: st.DataObject) -> None:
    raw, decode = frame
    cut = data.draw(st.integers(0, len(raw) - 1), label="keep")
    with pytest.raises(PacketError):
        decode(raw[:cut])
    extra = data.draw(st.binary(min_size=1, max_size=8), label="extra")
    with pytest.raises(PacketError):
        decode(raw + extra)


@settings(max_examples=200)
@given(sips(), st.data())
def test_a_corrupted_sip_payload_with_a_valid_checksum_is_decoded_or_rejected(
    sip: object, data: st.DataObject
) -> None:
    payload = bytearray(sip.encode()[3:-2])  # type: ignore[attr-defined]
    i = data.draw(st.integers(0, len(payload) - 1))
    payload[i] ^= data.draw(st.integers(1, 255))
    cut = data.draw(st.integers(1, len(payload)))
    reframed = ArcosPacket(payload[0], bytes(payload[1:cut])).encode()
    for decoder in (decode_robot_packet, Command.decode):
        with contextlib.suppress(PacketError):
            decoder(reframed)


@settings(max_examples=200)
@given(st.binary(min_size=1, max_size=200), st.data())
def test_corrupted_typed_payloads_with_valid_checksums_are_decoded_or_rejected(
    payload: bytes, data: st.DataObject
) -> None:
    for mid in (Mid.MTDATA2, Mid.SET_OUTPUT_CONFIGURATION):
        msg = XbusMessage(mid, payload)
        for decoder in (MtData2.decode, OutputConfiguration.decode):
            with contextlib.suppress(PacketError):
                decoder(msg.encode())
    cls_id, msg_id = data.draw(st.sampled_from([(0x01, 0x07), (0x01, 0x14), (0x01, 0x3C),
                                                (0x05, 0x01), (0x06, 0x01), (0x06, 0x08)]))
    with contextlib.suppress(PacketError):
        parse_ubx(UbxFrame(cls_id, msg_id, payload).encode())
