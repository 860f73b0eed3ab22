"""UBX: golden configuration frames, byte-exact NAV encoders checked by pyubx2, fuzzing."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyubx2 import GET, SET, UBXMessage

from ssmr_cli.links.framing import PacketError
from ssmr_cli.links.ubx.codec import (
    NAV,
    NAV_HPPOSLLH,
    NAV_PVT,
    NAV_RELPOSNED,
    NavHpposllh,
    NavPvt,
    UbxFrame,
    cfg_msg,
    cfg_rate,
    encode_ack,
    fletcher,
    parse_ubx,
)

# sensors fact sheet §2 (✅: pyubx2 round-tripped)
CFG_RATE_5HZ = "B5 62 06 08 06 00 C8 00 01 00 01 00 DE 6A"
CFG_MSG_NAV_PVT = "B5 62 06 01 08 00 01 07 00 01 00 01 00 00 19 E4"


def test_cfg_rate_and_cfg_msg_golden_bytes() -> None:
    assert cfg_rate(5.0) == bytes.fromhex(CFG_RATE_5HZ)
    assert cfg_msg(NAV, NAV_PVT) == bytes.fromhex(CFG_MSG_NAV_PVT)
    parsed = parse_ubx(cfg_rate(5.0), msgmode=SET)
    assert (parsed.identity, parsed.measRate, parsed.navRate) == ("CFG-RATE", 200, 1)


def test_ack_is_what_pyubx2_generates() -> None:
    ours = encode_ack(0x06, 0x08)
    theirs = UBXMessage("ACK", "ACK-ACK", GET, clsID=0x06, msgID=0x08).serialize()
    assert ours == theirs
    nak = parse_ubx(encode_ack(0x06, 0x01, ok=False))
    assert nak.identity == "ACK-NAK" and nak.msgID == 0x01


def test_frame_round_trip_and_checksum() -> None:
    frame = UbxFrame(0x06, 0x08, bytes.fromhex("C8 00 01 00 01 00"))
    assert frame.encode() == bytes.fromhex(CFG_RATE_5HZ)
    assert fletcher(bytes.fromhex("06 08 06 00 C8 00 01 00 01 00")) == bytes.fromhex("DE 6A")
    assert UbxFrame.decode(frame.encode()) == frame


@pytest.mark.parametrize(
    ("frame", "match"),
    [
        ("B5 62 06 08 06", "not a UBX frame"),
        ("B5 63 06 08 00 00 0E 30", "not a UBX frame"),
        ("B5 62 06 08 01 00 0E 30", "does not match"),
        ("B5 62 06 08 00 00 0E 31", "checksum"),
    ],
)
def test_frame_decode_errors(frame: str, match: str) -> None:
    with pytest.raises(PacketError, match=match):
        UbxFrame.decode(bytes.fromhex(frame))


nav_values = {
    "itow_ms": st.integers(0, 604_799_999),
    "lat_deg": st.floats(-89.9, 89.9),
    "lon_deg": st.floats(-179.9, 179.9),
    "height_m": st.floats(-400.0, 9000.0),
    "h_msl_m": st.floats(-400.0, 9000.0),
    "h_acc_m": st.floats(0.0, 100.0),
    "v_acc_m": st.floats(0.0, 100.0),
}


@settings(max_examples=100)
@given(
    st.fixed_dictionaries(
        nav_values
        | {
            "vel_n_mps": st.floats(-50, 50),
            "vel_e_mps": st.floats(-50, 50),
            "head_mot_deg": st.floats(-180, 180),
            "carr_soln": st.integers(0, 2),
            "fix_type": st.integers(0, 5),
            "num_sv": st.integers(0, 60),
            "gnss_fix_ok": st.booleans(),
        }
    )
)
def test_nav_pvt_encoder_is_parsed_back_by_pyubx2(values: dict) -> None:
    pvt = NavPvt(**values)
    msg = parse_ubx(pvt.encode())
    assert msg.identity == "NAV-PVT" and msg.length == 92
    assert msg.iTOW == pvt.itow_ms
    assert (msg.fixType, msg.carrSoln, msg.numSV) == (pvt.fix_type, pvt.carr_soln, pvt.num_sv)
    assert (msg.gnssFixOk, msg.diffSoln) == (int(pvt.gnss_fix_ok), 1)
    # each value to the nearest LSB (pyubx2's own encoder truncates; ours rounds)
    np.testing.assert_allclose([msg.lat, msg.lon], [pvt.lat_deg, pvt.lon_deg], rtol=0, atol=0.5e-7)
    assert abs(msg.height - pvt.height_m * 1000.0) <= 0.5
    assert abs(msg.hAcc - pvt.h_acc_m * 1000.0) <= 0.5
    assert abs(msg.velE - pvt.vel_e_mps * 1000.0) <= 0.5
    assert abs(msg.gSpeed - math.hypot(pvt.vel_n_mps, pvt.vel_e_mps) * 1000.0) <= 0.5
    np.testing.assert_allclose(msg.headMot, pvt.head_mot_deg, rtol=0, atol=0.5e-5 + 1e-12)


@settings(max_examples=100)
@given(st.fixed_dictionaries(nav_values))
def test_nav_hpposllh_encoder_is_parsed_back_by_pyubx2(values: dict) -> None:
    hp = NavHpposllh(**values)
    payload = hp.payload()
    assert len(payload) == 36
    lon_hp, lat_hp, height_hp = payload[24], payload[25], payload[26]
    assert all(b < 100 or b > 256 - 100 for b in (lon_hp, lat_hp)), "HP parts within ±99"
    assert height_hp < 10 or height_hp > 256 - 10
    msg = parse_ubx(hp.encode())
    assert msg.identity == "NAV-HPPOSLLH" and msg.iTOW == hp.itow_ms
    # pyubx2 adds the HP parts: 1e-9 deg and 0.1 mm resolution
    np.testing.assert_allclose([msg.lat, msg.lon], [hp.lat_deg, hp.lon_deg], rtol=0, atol=0.6e-9)
    assert abs(msg.height - hp.height_m * 1000.0) <= 0.05 + 1e-6
    assert abs(msg.hAcc - hp.h_acc_m * 1000.0) <= 0.05 + 1e-6
    assert msg.invalidLlh == 0


def test_hp_split_keeps_the_sign_of_negative_coordinates() -> None:
    payload = NavHpposllh(0, -33.123456789, -70.000000051, -12.34567).payload()
    lon, lat, height = (
        int.from_bytes(payload[o : o + 4], "little", signed=True) for o in (8, 12, 16)
    )
    lon_hp, lat_hp, height_hp = (
        int.from_bytes(payload[o : o + 1], "little", signed=True) for o in (24, 25, 26)
    )
    assert (lat, lat_hp) == (-331234567, -89)
    assert (lon, lon_hp) == (-700000000, -51)
    assert (height, height_hp) == (-12345, -7)


def test_out_of_range_fields_are_packet_errors() -> None:
    with pytest.raises(PacketError, match="NAV-PVT field out of range"):
        NavPvt(-1, 0.0, 0.0, 0.0).encode()
    with pytest.raises(PacketError, match="NAV-HPPOSLLH field out of range"):
        NavHpposllh(0, 0.0, 0.0, 0.0, h_acc_m=-1.0).encode()


def test_relposned_v0_is_parsed_and_short_nav_payloads_are_refused() -> None:
    payload = bytearray(40)
    payload[8:12] = (1234).to_bytes(4, "little", signed=True)  # relPosN, cm
    payload[20] = 56  # relPosHPN, 0.1 mm
    payload[36] = 0b0001_0100  # relPosValid, carrSoln = 2 (fixed)
    msg = parse_ubx(UbxFrame(NAV, NAV_RELPOSNED, bytes(payload)).encode())
    assert msg.identity == "NAV-RELPOSNED" and msg.version == 0
    assert (msg.relPosValid, msg.carrSoln) == (1, 2)
    np.testing.assert_allclose(msg.relPosN, 1234.56, atol=1e-9)  # cm, HP part added
    for msg_id, n in ((NAV_PVT, 91), (NAV_HPPOSLLH, 3), (NAV_RELPOSNED, 0)):
        with pytest.raises(PacketError, match="expected"):
            parse_ubx(UbxFrame(NAV, msg_id, bytes(n)).encode())


def test_parse_errors_are_packet_errors() -> None:
    with pytest.raises(PacketError, match="not understood"):
        parse_ubx(bytes.fromhex("B5 62 06 08 00 00 0E 31"))


@settings(max_examples=150)
@given(st.integers(0, 255), st.integers(0, 255), st.binary(max_size=120))
def test_decoders_raise_only_packet_error(cls_id: int, msg_id: int, payload: bytes) -> None:
    frame = UbxFrame(cls_id, msg_id, payload).encode()
    for raw in (frame, payload):
        with contextlib.suppress(PacketError):
            UbxFrame.decode(raw)
        for mode in (GET, SET):
            with contextlib.suppress(PacketError):
                parse_ubx(raw, msgmode=mode)
