"""The robot link, mirrored from the Rust crate `awda-schema`: messages, framing, manifest
and robot profile. Byte-identical to Rust, proven by the golden vectors in
`tests/golden/schema/`."""

from awda.link.framing import (
    FrameError,
    FrameReader,
    FrameStream,
    decode_frame,
    encode_frame,
)
from awda.link.messages import *  # noqa: F403

__all__ = ["FrameError", "FrameReader", "FrameStream", "decode_frame", "encode_frame"]
