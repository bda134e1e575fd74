"""Hostile bytes give typed FrameErrors, never anything else; messages round-trip."""

import contextlib
import zlib

import pytest
from cobs import cobs
from hypothesis import given, settings
from hypothesis import strategies as st

from awda.link import FrameReader, FrameStream, decode_frame, encode_frame, framing
from awda.link.messages import (
    Action,
    AttributeMask,
    Command,
    EpisodeEnd,
    Error,
    ErrorCode,
    Hello,
    Holding,
    HoldReason,
    Primitive,
    SetPlan,
    Waypoint,
)


def raw(payload: bytes) -> bytes:
    return cobs.encode(payload + zlib.crc32(payload).to_bytes(4, "little")) + b"\x00"


@settings(max_examples=500, deadline=None)
@given(st.binary(max_size=2048))
def test_arbitrary_bytes_raise_only_frame_errors(data):
    with contextlib.suppress(framing.FrameError):
        decode_frame(data)


@settings(max_examples=500, deadline=None)
@given(st.binary(max_size=512))
def test_arbitrary_payloads_with_good_crc_raise_only_frame_errors(tail):
    with contextlib.suppress(framing.FrameError):
        decode_frame(raw(bytes([1]) + tail))


f32s = st.floats(width=32, allow_nan=False)
vec3 = st.tuples(f32s, f32s, f32s)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(vec3, st.integers(0, 255)), max_size=16),
    vec3,
    st.sampled_from(list(Primitive)),
    st.sampled_from(list(HoldReason)),
    st.text(max_size=40),
)
def test_messages_round_trip(points, delta, primitive, reason, text):
    for msg in (
        SetPlan(tuple(Waypoint(p, AttributeMask(a)) for p, a in points)),
        Command(Action(delta, 1.0), primitive, 3, True, Holding(reason)),
        Error(ErrorCode.MODEL, text[: 128 // 4]),
    ):
        assert decode_frame(encode_frame(msg)) == msg


def test_damage_gives_typed_errors():
    V = framing.PROTOCOL_VERSION  # every payload starts with it
    good = encode_frame(EpisodeEnd(True))
    bad = bytearray(raw(bytes([V, 9, 1, 0xAA])))
    bad[2] ^= 0x40
    cases = [
        (bytes(bad), framing.BadCrc),
        (raw(bytes([V + 5, 9, 1])), framing.WrongVersion),
        (raw(bytes([V, 13])), framing.UnknownMessage),  # 13: the first tag past HelloToken
        (raw(bytes([V, 0x80])), framing.Truncated),
        (raw(bytes([V, 0, 1, 30, ord("a")])), framing.Truncated),
        (raw(bytes([V, 9, 1, 0])), framing.Malformed),
        (raw(bytes([V, 9, 2])), framing.Malformed),
        (good[:3], framing.Truncated),
        (b"", framing.Truncated),
        (b"\x01" * (framing.MAX_FRAME_BYTES + 1), framing.TooLarge),
    ]
    for data, error in cases:
        with pytest.raises(error):
            decode_frame(data)


def test_reader_drops_oversized_frames_and_resumes():
    reader = FrameReader(max_bytes=64)
    stream = b"\x01" * 100 + b"\x00" + encode_frame(Hello(1, "x"))
    events = list(reader.feed(stream[:50])) + list(reader.feed(stream[50:]))
    assert isinstance(events[0], framing.TooLarge)
    assert decode_frame(events[1]) == Hello(1, "x")


def test_stream_reports_a_peer_that_dies_mid_frame(tmp_path):
    path = tmp_path / "log"
    path.write_bytes(encode_frame(Hello(1, "x")) + encode_frame(EpisodeEnd(False))[:5])
    with path.open("rb") as f:
        stream = FrameStream(f)
        assert stream.read_message() == Hello(1, "x")
        with pytest.raises(framing.Truncated):
            stream.read_message()
