//! Compile-time maximum sizes. Anything larger is refused, never allocated.

/// Version of the wire protocol; carried in every frame header and in `Hello`.
/// 2: `EpisodeSummary` says how many grasps were redone.
pub const PROTOCOL_VERSION: u8 = 2;
/// Most attributes a waypoint can carry (bits of [`crate::AttributeMask`]).
pub const MAX_ATTRIBUTES: usize = 8;
/// Most waypoints in a plan.
pub const MAX_PLAN_WAYPOINTS: usize = 16;
/// Largest RGB image side product: 320 x 240 pixels (the robosuite preset's size).
pub const MAX_RGB_PIXELS: usize = 320 * 240;
/// Largest RGB payload in bytes (3 bytes per pixel).
pub const MAX_RGB_BYTES: usize = MAX_RGB_PIXELS * 3;
/// Largest eye-in-hand depth image: 128 x 128 pixels.
pub const MAX_DEPTH_PIXELS: usize = 128 * 128;
/// Largest depth payload in bytes (f32 metres, the widest unit).
pub const MAX_DEPTH_BYTES: usize = MAX_DEPTH_PIXELS * 4;
/// Longest short name (robot, tensor, attribute, task).
pub const MAX_NAME_LEN: usize = 32;
/// Longest model id or hash.
pub const MAX_ID_LEN: usize = 64;
/// Longest shared token in [`crate::message::HelloToken`].
pub const MAX_TOKEN_LEN: usize = 64;
/// Longest error text.
pub const MAX_TEXT_LEN: usize = 128;
/// Room for a message's fields around its largest image.
const HEADROOM: usize = 256;
/// Largest postcard-encoded message.
pub const MAX_MESSAGE_BYTES: usize = MAX_RGB_BYTES + HEADROOM;
/// Largest unframed payload: version byte, message, CRC-32.
pub const MAX_PAYLOAD_BYTES: usize = 1 + MAX_MESSAGE_BYTES + 4;
/// Largest frame on the wire: COBS-encoded payload plus the 0x00 delimiter.
pub const MAX_FRAME_BYTES: usize = cobs::max_encoding_length(MAX_PAYLOAD_BYTES) + 1;
