"""Incremental packet framing shared by the ARCOS, Xbus and UBX links (pure, no I/O).

All three protocols frame packets the same way: a two-byte header, a length that can be read
from the first few bytes, a checksum at the end. A :class:`StreamFramer` is fed arbitrary byte
chunks (a serial read returns whatever arrived) and returns the complete packets whose checksum
is valid. It resynchronises after garbage, truncation or a bad checksum by dropping one byte of
the failed header and hunting for the next header, so a real packet that a false header (from
line noise) seemed to swallow is still found. Nothing it is fed can make it raise.
"""

from __future__ import annotations

from typing import Protocol

from ssmr_cli.errors import SsmrError
from ssmr_cli.types import LinkStats


class PacketError(SsmrError, ValueError):
    """Bytes that do not form a valid packet of the expected kind (framing, checksum, length,
    field layout). The pure decoders raise only this; the stream framers never raise."""


class FrameSpec(Protocol):
    """How one protocol frames its packets."""

    #: protocol name for messages ("ARCOS", "Xbus", "UBX")
    name: str
    #: the bytes every frame starts with
    header: bytes

    def frame_length(self, buf: bytes | bytearray) -> int | None:
        """Total length of the frame at the start of ``buf`` (which starts with ``header``).

        When ``buf`` is too short to tell, return a number larger than ``len(buf)`` (the framer
        waits for that many bytes and asks again). Return None when the length field is
        impossible (the header was a false one)."""
        ...

    def is_valid(self, frame: bytes) -> bool:
        """Whether a complete frame's checksum is right."""
        ...


class StreamFramer:
    """Turns a byte stream into checksum-valid frames of one protocol.

    ``stats.packets_ok`` counts frames returned, ``stats.packets_dropped`` headers that did
    not lead to a valid frame (bad checksum, impossible length), ``stats.bytes_skipped`` every
    byte discarded. Every byte fed ends up in exactly one of: a returned frame, the skipped
    count, or :attr:`buffered`.
    """

    def __init__(self, spec: FrameSpec, stats: LinkStats | None = None) -> None:
        self.spec = spec
        self.stats = stats if stats is not None else LinkStats()
        self._buf = bytearray()

    @property
    def buffered(self) -> int:
        """Bytes held back: a partial frame or a partial header at the end of the stream."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget buffered bytes (counted as skipped), e.g. after a deliberate input flush."""
        self._skip(len(self._buf))

    def feed(self, data: bytes | bytearray) -> list[bytes]:
        """Add ``data`` to the stream and return the frames it completed, in stream order."""
        buf = self._buf
        buf += data
        header = self.spec.header
        frames: list[bytes] = []
        while buf:
            start = buf.find(header)
            if start < 0:
                self._skip(len(buf) - _partial_header_len(buf, header))
                break
            self._skip(start)
            length = self.spec.frame_length(buf)
            if length is None:
                self._reject()
                continue
            if length > len(buf):
                break
            frame = bytes(buf[:length])
            if self.spec.is_valid(frame):
                del buf[:length]
                self.stats.packets_ok += 1
                frames.append(frame)
            else:
                self._reject()
        return frames

    def _reject(self) -> None:
        # Drop only the first header byte: a real frame may start inside the rejected one.
        self.stats.packets_dropped += 1
        self._skip(1)

    def _skip(self, n: int) -> None:
        if n > 0:
            del self._buf[:n]
            self.stats.bytes_skipped += n


def _partial_header_len(buf: bytearray, header: bytes) -> int:
    """Length of the longest proper prefix of ``header`` that ``buf`` ends with."""
    for k in range(len(header) - 1, 0, -1):
        if buf.endswith(header[:k]):
            return k
    return 0
