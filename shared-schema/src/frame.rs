//! Framing: `COBS(version · postcard(message) · CRC-32 LE) · 0x00`.
//!
//! The version byte lets a peer tell a wrong protocol from corruption; the CRC is
//! CRC-32/ISO-HDLC (zlib's `crc32`); COBS removes zeros so that 0x00 delimits frames on
//! any byte stream (pipe, TCP, serial). Every failure is a typed [`FrameError`].

use crate::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES, PROTOCOL_VERSION};
use crate::message::{Message, MESSAGE_KINDS};

// Slice-by-16 (16 KiB of tables in read-only memory): the same checksum as the bytewise
// table at several times its speed over a depth image (docs/BENCHMARKS.md, "Control step").
const CRC: crc::Crc<u32, crc::Table<16>> =
    crc::Crc::<u32, crc::Table<16>>::new(&crc::CRC_32_ISO_HDLC);
const CRC_BYTES: usize = 4;

/// Why a frame could not be encoded or decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// The frame exceeds [`MAX_FRAME_BYTES`] (or a buffer given to encode is too small).
    TooLarge,
    /// The frame ends before a whole message.
    Truncated,
    /// The COBS encoding is invalid.
    BadCobs,
    /// The CRC does not match the payload.
    BadCrc,
    /// The frame's protocol version is not ours.
    WrongVersion {
        /// The version the frame carried.
        got: u8,
    },
    /// The message tag is not one of ours.
    UnknownMessage {
        /// The tag the frame carried.
        tag: u32,
    },
    /// The message fields do not decode (bad varint, bad UTF-8, trailing bytes).
    Malformed,
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FrameError::TooLarge => write!(f, "frame too large (max {MAX_FRAME_BYTES} bytes)"),
            FrameError::Truncated => write!(f, "frame truncated"),
            FrameError::BadCobs => write!(f, "invalid COBS encoding"),
            FrameError::BadCrc => write!(f, "CRC mismatch"),
            FrameError::WrongVersion { got } => {
                write!(f, "protocol version {got}, expected {PROTOCOL_VERSION}")
            }
            FrameError::UnknownMessage { tag } => write!(f, "unknown message tag {tag}"),
            FrameError::Malformed => write!(f, "malformed message"),
        }
    }
}

/// Encodes `msg` into `out` as one delimited frame; returns the frame length.
///
/// `scratch` holds the unframed payload; [`MAX_PAYLOAD_BYTES`] is always enough, and
/// `out` needs [`MAX_FRAME_BYTES`] for the largest message.
pub fn encode_frame(
    msg: &Message,
    scratch: &mut [u8],
    out: &mut [u8],
) -> Result<usize, FrameError> {
    let scratch = match scratch.len() {
        0 => return Err(FrameError::TooLarge),
        n => &mut scratch[..n.min(MAX_PAYLOAD_BYTES)],
    };
    scratch[0] = PROTOCOL_VERSION;
    let body = postcard::to_slice(msg, &mut scratch[1..]).map_err(|_| FrameError::TooLarge)?;
    let end = 1 + body.len();
    if end + CRC_BYTES > scratch.len() {
        return Err(FrameError::TooLarge);
    }
    let crc = CRC.checksum(&scratch[..end]);
    scratch[end..end + CRC_BYTES].copy_from_slice(&crc.to_le_bytes());
    let payload = &scratch[..end + CRC_BYTES];
    let n = cobs::try_encode(payload, out).map_err(|_| FrameError::TooLarge)?;
    *out.get_mut(n).ok_or(FrameError::TooLarge)? = 0;
    Ok(n + 1)
}

/// Decodes one frame (with or without its trailing 0x00) in place.
///
/// The returned message borrows its images from `frame`.
pub fn decode_frame(frame: &mut [u8]) -> Result<Message<'_>, FrameError> {
    let len = frame.len() - usize::from(frame.last() == Some(&0));
    let frame = &mut frame[..len];
    if frame.len() > MAX_FRAME_BYTES {
        return Err(FrameError::TooLarge);
    }
    if frame.is_empty() {
        return Err(FrameError::Truncated);
    }
    let n = cobs::decode_in_place(frame).map_err(|_| cobs_failure(frame))?;
    let frame: &[u8] = frame;
    let payload = &frame[..n];
    if payload.len() < 1 + 1 + CRC_BYTES {
        return Err(FrameError::Truncated);
    }
    let (signed, crc) = payload.split_at(payload.len() - CRC_BYTES);
    if CRC.checksum(signed).to_le_bytes() != crc {
        return Err(FrameError::BadCrc);
    }
    if signed[0] != PROTOCOL_VERSION {
        return Err(FrameError::WrongVersion { got: signed[0] });
    }
    decode_message(&signed[1..])
}

/// Tells a frame cut short (a COBS block runs past the end) from a corrupt one.
fn cobs_failure(frame: &[u8]) -> FrameError {
    let mut i = 0;
    while let Some(&code) = frame.get(i) {
        if code == 0 {
            return FrameError::BadCobs;
        }
        i += code as usize;
    }
    if i > frame.len() {
        FrameError::Truncated
    } else {
        FrameError::BadCobs
    }
}

fn decode_message(body: &[u8]) -> Result<Message<'_>, FrameError> {
    let tag = read_varint(body)?;
    if tag >= MESSAGE_KINDS {
        return Err(FrameError::UnknownMessage { tag });
    }
    match postcard::take_from_bytes::<Message>(body) {
        Ok((msg, [])) => Ok(msg),
        Ok(_) => Err(FrameError::Malformed),
        Err(postcard::Error::DeserializeUnexpectedEnd) => Err(FrameError::Truncated),
        Err(_) => Err(FrameError::Malformed),
    }
}

/// The leading LEB128 varint (postcard's enum tag).
fn read_varint(bytes: &[u8]) -> Result<u32, FrameError> {
    let mut value: u32 = 0;
    for (i, &b) in bytes.iter().take(5).enumerate() {
        value |= ((b & 0x7f) as u32).checked_shl(7 * i as u32).unwrap_or(0);
        if b & 0x80 == 0 {
            return Ok(value);
        }
    }
    if bytes.len() < 5 {
        Err(FrameError::Truncated)
    } else {
        Err(FrameError::Malformed)
    }
}

/// What feeding one byte to a [`FrameReader`] produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Push {
    /// No complete frame yet.
    Pending,
    /// A frame of this many bytes is ready in [`FrameReader::frame`].
    Frame(usize),
    /// A frame exceeded the buffer and was dropped; reading resumed at its delimiter.
    Overflow,
}

/// Splits a byte stream into frames with a fixed buffer of `N` bytes.
pub struct FrameReader<const N: usize> {
    buf: [u8; N],
    len: usize,
    overflow: bool,
}

impl<const N: usize> Default for FrameReader<N> {
    fn default() -> Self {
        Self {
            buf: [0; N],
            len: 0,
            overflow: false,
        }
    }
}

impl<const N: usize> FrameReader<N> {
    /// Feeds one byte from the stream.
    pub fn push(&mut self, byte: u8) -> Push {
        if byte != 0 {
            match self.buf.get_mut(self.len) {
                Some(slot) => {
                    *slot = byte;
                    self.len += 1;
                }
                None => self.overflow = true,
            }
            return Push::Pending;
        }
        let len = core::mem::take(&mut self.len);
        if core::mem::take(&mut self.overflow) {
            Push::Overflow
        } else if len == 0 {
            Push::Pending
        } else {
            Push::Frame(len)
        }
    }

    /// The bytes of the frame just completed (`len` from [`Push::Frame`]), for
    /// [`decode_frame`].
    pub fn frame(&mut self, len: usize) -> &mut [u8] {
        let len = len.min(N);
        &mut self.buf[..len]
    }
}
