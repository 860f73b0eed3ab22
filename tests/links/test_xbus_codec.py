"""Xbus codec: the fact sheet's captured frames, MTData2 round trips, fuzzing."""

from __future__ import annotations

import contextlib
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssmr_cli.links.framing import PacketError
from ssmr_cli.links.xbus.codec import (
    FP1220,
    FP1632,
    NED,
    Mid,
    MtData2,
    MtItem,
    OutputConfiguration,
    XbusMessage,
    Xdi,
    error_code,
    rover_output_configuration,
)

# sensors fact sheet §1 (✅: reproduced from MT Manager captures)
ROVER_CONFIG = (
    "FA FF C0 1C 10 20 FF FF 10 60 FF FF 20 30 00 64 20 10 00 64 80 20 00 64 40 20 00 64 "
    "40 30 00 64 A5"
)
GOLDEN = [
    (Mid.WAKEUP_ACK, "FA FF 3F 00 C2"),
    (Mid.GOTO_CONFIG, "FA FF 30 00 D1"),
    (Mid.GOTO_MEASUREMENT, "FA FF 10 00 F1"),
    (Mid.REQ_DID, "FA FF 00 00 01"),
]


@pytest.mark.parametrize(("mid", "golden"), GOLDEN, ids=[m.name for m, _ in GOLDEN])
def test_golden_empty_messages(mid: Mid, golden: str) -> None:
    assert XbusMessage(mid).encode() == bytes.fromhex(golden)
    assert XbusMessage.decode(bytes.fromhex(golden)) == XbusMessage(mid)


def test_rover_output_configuration_reproduces_the_captured_bytes() -> None:
    frame = rover_output_configuration(100).encode()
    assert frame == bytes.fromhex(ROVER_CONFIG)
    assert OutputConfiguration.decode(frame) == rover_output_configuration(100)


def test_output_configuration_ack_echoes_the_settings() -> None:
    config = rover_output_configuration(50)
    ack = XbusMessage(Mid.SET_OUTPUT_CONFIGURATION_ACK, config.to_message().data).encode()
    assert OutputConfiguration.decode(ack) == config


@pytest.mark.parametrize(
    ("config", "match"),
    [
        (OutputConfiguration(((Xdi.EULER_ANGLES, 100),) * 33), "32 at most"),
        (OutputConfiguration(((Xdi.EULER_ANGLES, 70000),)), "uint16"),
    ],
)
def test_output_configuration_errors(config: OutputConfiguration, match: str) -> None:
    with pytest.raises(PacketError, match=match):
        config.encode()


def test_output_configuration_from_another_message_is_an_error() -> None:
    with pytest.raises(PacketError, match="is not an output configuration"):
        OutputConfiguration.from_message(XbusMessage(Mid.MTDATA2, bytes(4)))


def test_extended_length_frame() -> None:
    message = XbusMessage(0x36, bytes(range(256)) * 2)
    frame = message.encode()
    assert frame[:6] == bytes.fromhex("FA FF 36 FF 02 00")
    assert sum(frame[1:]) % 256 == 0
    assert XbusMessage.decode(frame) == message


@given(st.integers(0, 255), st.binary(max_size=600))
def test_message_round_trip(mid: int, data: bytes) -> None:
    message = XbusMessage(mid, data)
    assert XbusMessage.decode(message.encode()) == message


@pytest.mark.parametrize(
    ("frame", "match"),
    [
        ("FA FF 30", "not an Xbus message"),
        ("FB FF 30 00 D1", "not an Xbus message"),
        ("FA FF 30 01 D1", "does not match"),
        ("FA FF 30 00 D2", "checksum"),
        ("FA FF 36 FF 00 D1", "extended length cut off"),
    ],
)
def test_message_decode_errors(frame: str, match: str) -> None:
    with pytest.raises(PacketError, match=match):
        XbusMessage.decode(bytes.fromhex(frame))


def test_mtdata2_of_the_rover_configuration_is_96_bytes() -> None:
    data = MtData2.build(
        packet_counter=7, sample_time_fine=123456, euler_deg=(1.5, -2.0, 90.0),
        quaternion=(1.0, 0.0, 0.0, 0.0), rate_of_turn=(0.1, 0.2, -0.3),
        acceleration=(0.0, 0.0, 9.82), free_acceleration=(0.0, 0.0, 0.01),
    )  # fmt: skip
    frame = data.encode()
    assert len(frame) == 96  # fact sheet: "Each MTData2 frame is then 96 bytes"
    # items in the configured order, each XDI u16 | size u8 | data, big-endian
    assert frame[4:9] == bytes.fromhex("10 20 02 00 07")
    decoded = MtData2.decode(frame)
    assert decoded == data
    assert (decoded.packet_counter, decoded.sample_time_fine) == (7, 123456)
    np.testing.assert_allclose(decoded.euler_deg, (1.5, -2.0, 90.0), rtol=0, atol=1e-6)
    np.testing.assert_allclose(decoded.acceleration, (0.0, 0.0, 9.82), rtol=1e-6)
    np.testing.assert_allclose(decoded.quaternion, (1.0, 0.0, 0.0, 0.0), atol=0)
    np.testing.assert_allclose(decoded.free_acceleration, (0.0, 0.0, 0.01), rtol=1e-6)


def test_missing_items_are_none_and_double_precision_decodes() -> None:
    data = MtData2.decode(MtData2.build(rate_of_turn=(0.1, 0.2, 0.3), double=True).encode())
    assert data.euler_deg is None and data.packet_counter is None
    assert data.rate_of_turn == (0.1, 0.2, 0.3)  # float64: exact
    assert data.item(Xdi.RATE_OF_TURN) == MtItem(
        Xdi.RATE_OF_TURN | 3, struct.pack(">3d", 0.1, 0.2, 0.3)
    )


def test_fixed_point_12_20_decodes_and_16_32_is_not_interpreted() -> None:
    fp = MtItem(Xdi.ACCELERATION | FP1220, struct.pack(">3i", 2**20, -(2**19), 3))
    wide = MtItem(Xdi.RATE_OF_TURN | FP1632, bytes(18))
    ned = MtItem(Xdi.EULER_ANGLES | NED, struct.pack(">3f", 1, 2, 3))
    data = MtData2.decode(MtData2((fp, wide, ned)).encode())
    assert data.acceleration == (1.0, -0.5, 3 / 2**20)
    assert data.rate_of_turn is None
    assert data.euler_deg == (1.0, 2.0, 3.0)  # the frame bits do not change the item type


def test_unknown_items_are_kept() -> None:
    status = MtItem(0xE020, b"\x00\x00\x00\x01")
    assert MtData2.decode(MtData2((status,)).encode()).items == (status,)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (bytes.fromhex("10 20"), "header cut off"),
        (bytes.fromhex("10 20 02 00"), "cut off"),
        (bytes.fromhex("20 30 04 00 00 00 00"), "has 4 bytes, expected 12"),
    ],
)
def test_mtdata2_decode_errors(data: bytes, match: str) -> None:
    with pytest.raises(PacketError, match=match):
        MtData2.from_message(XbusMessage(Mid.MTDATA2, data))


def test_mtdata2_build_and_message_type_errors() -> None:
    with pytest.raises(PacketError, match="needs 3 values"):
        MtData2.build(euler_deg=(1.0, 2.0))  # type: ignore[arg-type]
    with pytest.raises(PacketError, match="is not MTData2"):
        MtData2.from_message(XbusMessage(Mid.GOTO_CONFIG_ACK))


def test_error_code() -> None:
    assert error_code(XbusMessage(Mid.ERROR, b"\x04")) == 4
    assert error_code(XbusMessage(Mid.GOTO_CONFIG_ACK)) is None


@settings(max_examples=150)
@given(st.integers(0, 255), st.binary(max_size=120))
def test_decoders_raise_only_packet_error(mid: int, data: bytes) -> None:
    frame = XbusMessage(mid, data).encode()
    for raw in (frame, data):
        for decode in (XbusMessage.decode, MtData2.decode, OutputConfiguration.decode):
            with contextlib.suppress(PacketError):
                decode(raw)
    with contextlib.suppress(PacketError):
        decoded = MtData2.from_message(XbusMessage(Mid.MTDATA2, data))
        # every accessor works on whatever decoded
        for name in ("packet_counter", "sample_time_fine", "euler_deg", "quaternion",
                     "acceleration", "free_acceleration", "rate_of_turn"):  # fmt: skip
            getattr(decoded, name)
