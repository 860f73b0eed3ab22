"""What the three device servers share: frames in, answers out."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from ssmr_cli.links.framing import PacketError, StreamFramer

T = TypeVar("T")


def answer_frames(
    framer: StreamFramer, data: bytes, decode: Callable[[bytes], T], answer: Callable[[T], bytes]
) -> bytes:
    """Feed ``data`` to ``framer``, decode each complete frame and join the answers. A frame
    that frames but does not decode is ignored, as a device ignores what it cannot parse."""
    out = bytearray()
    for frame in framer.feed(data):
        try:
            message = decode(frame)
        except PacketError:
            continue
        out += answer(message)
    return bytes(out)
