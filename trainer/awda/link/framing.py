"""Frames: COBS(version · postcard(message) · CRC-32 LE) · 0x00, as `awda_schema::frame`.

COBS comes from the `cobs` package and the CRC is zlib's CRC-32 (CRC-32/ISO-HDLC), the
same algorithms the Rust side uses. Every failure raises a `FrameError` subclass.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator
from typing import BinaryIO

from cobs import cobs

from awda.link.limits import MAX_FRAME_BYTES, PROTOCOL_VERSION
from awda.link.messages import MESSAGE, MESSAGE_TYPES, Message
from awda.link.wire import DecodeError, TruncatedError, read_varint


class FrameError(ValueError):
    """A frame could not be decoded (or encoded)."""


class TooLarge(FrameError):
    """The frame exceeds MAX_FRAME_BYTES."""


class Truncated(FrameError):
    """The frame ends before a whole message."""


class BadCobs(FrameError):
    """Invalid COBS encoding."""


class BadCrc(FrameError):
    """CRC mismatch."""


class WrongVersion(FrameError):
    """The frame's protocol version is not ours."""


class UnknownMessage(FrameError):
    """The message tag is not one of ours."""


class Malformed(FrameError):
    """The fields do not decode."""


def encode_frame(msg: Message) -> bytes:
    """One delimited frame for `msg`."""
    body = bytearray([PROTOCOL_VERSION])
    MESSAGE.encode(msg, body)
    body += zlib.crc32(body).to_bytes(4, "little")
    frame = cobs.encode(bytes(body)) + b"\x00"
    if len(frame) > MAX_FRAME_BYTES:
        raise TooLarge(f"frame of {len(frame)} bytes exceeds {MAX_FRAME_BYTES}")
    return frame


def decode_frame(frame: bytes) -> Message:
    """Decodes one frame, with or without its trailing 0x00."""
    if frame.endswith(b"\x00"):
        frame = frame[:-1]
    if len(frame) > MAX_FRAME_BYTES:
        raise TooLarge(f"frame of {len(frame)} bytes exceeds {MAX_FRAME_BYTES}")
    if not frame:
        raise Truncated("empty frame")
    try:
        payload = cobs.decode(frame)
    except cobs.DecodeError as e:
        raise (Truncated if _cobs_runs_past_end(frame) else BadCobs)(str(e)) from e
    if len(payload) < 6:
        raise Truncated(f"payload of {len(payload)} bytes")
    signed, crc = payload[:-4], payload[-4:]
    if zlib.crc32(signed).to_bytes(4, "little") != crc:
        raise BadCrc("CRC mismatch")
    if signed[0] != PROTOCOL_VERSION:
        raise WrongVersion(f"protocol version {signed[0]}, expected {PROTOCOL_VERSION}")
    return _decode_message(signed[1:])


def _cobs_runs_past_end(frame: bytes) -> bool:
    i = 0
    while i < len(frame):
        if frame[i] == 0:
            return False
        i += frame[i]
    return i > len(frame)


def _decode_message(body: bytes) -> Message:
    try:
        tag, _ = read_varint(body, 0, 32)
    except TruncatedError as e:
        raise Truncated(str(e)) from e
    except DecodeError as e:
        raise Malformed(str(e)) from e
    if tag >= len(MESSAGE_TYPES):
        raise UnknownMessage(f"unknown message tag {tag}")
    try:
        msg, end = MESSAGE.decode(body, 0)
    except TruncatedError as e:
        raise Truncated(str(e)) from e
    except DecodeError as e:
        raise Malformed(str(e)) from e
    if end != len(body):
        raise Malformed(f"{len(body) - end} trailing bytes")
    return msg


class FrameReader:
    """Splits a byte stream into frames; an oversized frame is dropped up to its
    delimiter and reported as `TooLarge`, so reading can go on."""

    def __init__(self, max_bytes: int = MAX_FRAME_BYTES) -> None:
        self.max_bytes = max_bytes
        self._buf = bytearray()
        self._overflow = False

    def feed(self, data: bytes) -> Iterator[bytes | FrameError]:
        """Yields each completed frame (without delimiter), or a TooLarge for a dropped one."""
        *complete, rest = data.split(b"\x00")
        for chunk in complete:
            yield from self._complete(chunk)
        self._append(rest)

    @property
    def pending(self) -> bool:
        """True while a frame has started but not ended."""
        return bool(self._buf) or self._overflow

    def _append(self, data: bytes) -> None:
        if len(self._buf) + len(data) > self.max_bytes:
            self._overflow = True
            self._buf.clear()
        elif not self._overflow:
            self._buf += data

    def _complete(self, chunk: bytes) -> Iterator[bytes | FrameError]:
        self._append(chunk)
        frame, overflow = bytes(self._buf), self._overflow
        self._buf.clear()
        self._overflow = False
        if overflow:
            yield TooLarge(f"frame exceeds {self.max_bytes} bytes; dropped")
        elif frame:
            yield frame


class FrameStream:
    """Reads frames from a blocking binary stream (a pipe or socket file)."""

    def __init__(self, stream: BinaryIO, max_bytes: int = MAX_FRAME_BYTES) -> None:
        self.stream = stream
        self.reader = FrameReader(max_bytes)
        self._ready: list[bytes | FrameError] = []

    def read_frame(self) -> bytes | None:
        """The next frame (without delimiter), None at a clean end of stream.

        Raises `Truncated` when the stream ends inside a frame and `TooLarge` for an
        oversized frame (skipped, so the next call goes on).
        """
        while not self._ready:
            read = getattr(self.stream, "read1", self.stream.read)
            data = read(1 << 16)
            if not data:
                if self.reader.pending:
                    raise Truncated("stream ended inside a frame")
                return None
            self._ready.extend(self.reader.feed(data))
        item = self._ready.pop(0)
        if isinstance(item, FrameError):
            raise item
        return item

    def read_message(self) -> Message | None:
        """The next decoded message, None at a clean end of stream."""
        frame = self.read_frame()
        return None if frame is None else decode_frame(frame)
