"""Compile-time limits of `awda-schema` (`shared-schema/src/limits.rs`), mirrored; the
golden test checks them against the values Rust writes into `messages.json`."""

PROTOCOL_VERSION = 2
MAX_ATTRIBUTES = 8
MAX_PLAN_WAYPOINTS = 16
MAX_RGB_PIXELS = 320 * 240
MAX_DEPTH_PIXELS = 128 * 128
MAX_NAME_LEN = 32
MAX_ID_LEN = 64
MAX_TEXT_LEN = 128
MAX_TOKEN_LEN = 64
MAX_MESSAGE_BYTES = MAX_RGB_PIXELS * 3 + 256
MAX_PAYLOAD_BYTES = 1 + MAX_MESSAGE_BYTES + 4
# COBS adds one byte per 254 plus one; then the 0x00 delimiter.
MAX_FRAME_BYTES = MAX_PAYLOAD_BYTES + (MAX_PAYLOAD_BYTES + 253) // 254 + 1
