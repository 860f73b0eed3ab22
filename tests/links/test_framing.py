"""The resynchronising stream framer, for every protocol's frame spec."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ssmr_cli.links.arcos.codec import ARCOS_FRAME, MAX_COUNT, SYNC0, ArcosPacket, Cmd, Command
from ssmr_cli.links.arcos.units import P3AT_SH, make_sip
from ssmr_cli.links.framing import FrameSpec, StreamFramer
from ssmr_cli.links.ubx.codec import MAX_PAYLOAD, UBX_FRAME, NavPvt, UbxFrame, cfg_msg, cfg_rate
from ssmr_cli.links.xbus.codec import (
    MAX_DATA,
    XBUS_FRAME,
    Mid,
    MtData2,
    XbusMessage,
    rover_output_configuration,
)


@dataclass(frozen=True)
class Protocol:
    spec: FrameSpec
    packets: st.SearchStrategy[bytes]
    max_frame: int  # the longest frame the spec accepts
    samples: tuple[bytes, bytes, bytes, bytes]  # four different valid frames

    def __str__(self) -> str:
        return self.spec.name


PROTOCOLS = [
    Protocol(
        ARCOS_FRAME,
        st.builds(ArcosPacket, st.integers(0, 255), st.binary(max_size=60)).map(ArcosPacket.encode),
        MAX_COUNT + 3,
        (
            SYNC0.encode(),
            Command(Cmd.ENABLE, 1).encode(),
            Command(Cmd.VEL, -100).encode(),
            make_sip(P3AT_SH, x_m=1, y_m=2, theta_rad=3, left_mps=0, right_mps=0).encode(),
        ),
    ),
    Protocol(
        XBUS_FRAME,
        # up to 300 data bytes: extended-length frames too
        st.builds(XbusMessage, st.integers(0, 255), st.binary(max_size=300)).map(
            XbusMessage.encode
        ),
        MAX_DATA + 7,
        (
            XbusMessage(Mid.GOTO_CONFIG_ACK).encode(),
            rover_output_configuration().encode(),
            XbusMessage(Mid.MTDATA2, bytes(300)).encode(),
            MtData2.build(packet_counter=1, euler_deg=(1.0, 2.0, 3.0)).encode(),
        ),
    ),
    Protocol(
        UBX_FRAME,
        st.builds(UbxFrame, st.integers(0, 255), st.integers(0, 255), st.binary(max_size=120)).map(
            UbxFrame.encode
        ),
        MAX_PAYLOAD + 8,
        (
            cfg_rate(5.0),
            cfg_msg(1, 7),
            NavPvt(1000, 47.0, 8.0, 500.0).encode(),
            UbxFrame(5, 1, b"\x06\x08").encode(),
        ),
    ),
]


def accounted(framer: StreamFramer, frames: list[bytes]) -> int:
    return sum(map(len, frames)) + framer.stats.bytes_skipped + framer.buffered


def is_subsequence(wanted: list[bytes], got: list[bytes]) -> bool:
    it = iter(got)
    return all(any(w == g for g in it) for w in wanted)


def chunked(data: bytes, cuts: list[int]) -> list[bytes]:
    points = sorted({c % (len(data) + 1) for c in cuts} | {0, len(data)})
    return [data[a:b] for a, b in itertools.pairwise(points)]


@pytest.mark.parametrize("proto", PROTOCOLS, ids=str)
def test_garbage_truncation_and_bad_checksum_are_skipped(proto: Protocol) -> None:
    good = list(proto.samples[1:])
    corrupt = bytearray(good[1])
    corrupt[-1] ^= 0xFF
    stream = b"WMS2\r" + good[0] + good[2][:-3] + good[1] + bytes(corrupt) + b"\x00" + good[2]
    framer = StreamFramer(proto.spec)
    frames = framer.feed(stream)
    assert frames == [good[0], good[1], good[2]]
    assert framer.stats.packets_ok == 3
    assert framer.stats.packets_dropped >= 2  # the truncated and the corrupted packet
    assert accounted(framer, frames) == len(stream)


@pytest.mark.parametrize("proto", PROTOCOLS, ids=str)
def test_byte_at_a_time_gives_the_same_frames(proto: Protocol) -> None:
    packets = list(proto.samples)
    stream = b"\x01\x02".join(packets)
    framer = StreamFramer(proto.spec)
    frames = [f for byte in stream for f in framer.feed(bytes([byte]))]
    assert frames == packets
    assert framer.stats.bytes_skipped == 2 * 3


@pytest.mark.parametrize("proto", PROTOCOLS, ids=str)
def test_a_partial_header_at_the_end_is_kept(proto: Protocol) -> None:
    packet = proto.samples[3]
    framer = StreamFramer(proto.spec)
    assert framer.feed(b"\x00\x00" + packet[:1]) == []
    assert framer.buffered == 1 and framer.stats.bytes_skipped == 2
    assert framer.feed(packet[1:]) == [packet]
    framer.feed(packet[:5])
    framer.reset()
    assert framer.buffered == 0 and framer.stats.bytes_skipped == 7


@pytest.mark.parametrize("proto", PROTOCOLS, ids=str)
@settings(
    max_examples=60, derandomize=True, deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)  # fmt: skip
@given(data=st.data())
def test_every_packet_in_random_noise_is_recovered(proto: Protocol, data: st.DataObject) -> None:
    packets = data.draw(st.lists(proto.packets, min_size=1, max_size=6))
    # noise: random bytes, or a packet cut short (its header claims bytes that follow)
    truncated = st.tuples(proto.packets, st.integers(1, 10**6)).map(
        lambda t: t[0][: t[1] % len(t[0])]
    )
    fragment = st.one_of(st.binary(max_size=40), truncated)
    noise = data.draw(st.lists(fragment, min_size=len(packets), max_size=len(packets)))
    # a false header in the noise may claim up to max_frame bytes; padding without header
    # bytes lets every such claim complete (and fail) before the stream ends
    pad = bytes([proto.spec.header[0] ^ 0xFF]) * proto.max_frame
    stream = b"".join(n + p for n, p in zip(noise, packets, strict=True)) + pad
    cuts = data.draw(st.lists(st.integers(0, len(stream)), max_size=20))
    framer = StreamFramer(proto.spec)
    frames = [f for chunk in chunked(stream, cuts) for f in framer.feed(chunk)]
    assert is_subsequence(packets, frames)
    assert accounted(framer, frames) == len(stream)


@pytest.mark.parametrize("proto", PROTOCOLS, ids=str)
@settings(max_examples=100, deadline=None)
@given(chunks=st.lists(st.binary(max_size=300), max_size=10))
def test_no_input_makes_the_framer_raise(proto: Protocol, chunks: list[bytes]) -> None:
    framer = StreamFramer(proto.spec)
    frames = [f for chunk in chunks for f in framer.feed(chunk)]
    assert all(proto.spec.is_valid(f) for f in frames)
    assert accounted(framer, frames) == sum(map(len, chunks))
    assert framer.stats.packets_ok == len(frames)
