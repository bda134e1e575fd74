//! Serving one robot link: frames in, session, frames out, optional recording.

use crate::record::{Dir, Recorder};
use crate::session::Session;
use crate::{debug, error, info};
use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use awda_schema::{decode_frame, encode_frame, FrameReader, Message, Push};
use std::io::{self, Read, Write};
use std::time::Instant;

/// Error text for a frame longer than the largest message.
pub const OVERFLOW: &str = "frame exceeds the largest message";

/// Buffers for one link, allocated once.
pub struct Link {
    reader: Box<FrameReader<MAX_FRAME_BYTES>>,
    scratch: Vec<u8>,
    out: Vec<u8>,
    input: Vec<u8>,
}

impl Default for Link {
    fn default() -> Self {
        Self {
            reader: Box::default(),
            scratch: vec![0; MAX_PAYLOAD_BYTES],
            out: vec![0; MAX_FRAME_BYTES],
            input: vec![0; 64 * 1024],
        }
    }
}

/// Why a link ended.
#[derive(Debug, PartialEq, Eq)]
pub enum End {
    /// The robot closed the stream.
    Eof,
    /// The session asked to close (refused hello).
    Closed,
}

impl Link {
    /// Serves until the stream ends or the session closes it.
    pub fn serve<R: Read, W: Write, Rec: Write>(
        &mut self,
        session: &mut Session,
        mut rx: R,
        mut tx: W,
        mut record: Option<&mut Recorder<Rec>>,
        clock: Instant,
    ) -> io::Result<End> {
        loop {
            let n = match rx.read(&mut self.input) {
                Ok(0) => return Ok(End::Eof),
                Ok(n) => n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            for i in 0..n {
                let byte = self.input[i];
                let len = match self.reader.push(byte) {
                    Push::Pending => continue,
                    Push::Frame(len) => len,
                    Push::Overflow => {
                        let t = clock.elapsed().as_millis() as u64;
                        // an empty entry marks the overflow: real frames are never empty
                        if let Some(r) = record.as_deref_mut() {
                            r.frame(Dir::In, t, &[])?;
                        }
                        let replies = session.bad_frame(OVERFLOW);
                        self.send(&replies.messages, &mut tx, record.as_deref_mut(), t)?;
                        continue;
                    }
                };
                let t = clock.elapsed().as_millis() as u64;
                let frame = self.reader.frame(len);
                if let Some(r) = record.as_deref_mut() {
                    r.frame(Dir::In, t, frame)?;
                }
                let replies = match decode_frame(frame) {
                    Ok(msg) => session.handle(&msg, t),
                    Err(e) => {
                        error!("bad frame: {e}");
                        session.bad_frame(&e.to_string())
                    }
                };
                self.send(&replies.messages, &mut tx, record.as_deref_mut(), t)?;
                if replies.close {
                    info!("closing the link");
                    return Ok(End::Closed);
                }
            }
        }
    }

    fn send<W: Write, Rec: Write>(
        &mut self,
        messages: &[Message<'static>],
        tx: &mut W,
        mut record: Option<&mut Recorder<Rec>>,
        t: u64,
    ) -> io::Result<()> {
        for m in messages {
            let n = encode_frame(m, &mut self.scratch, &mut self.out)
                .map_err(|e| io::Error::other(format!("encoding a reply: {e}")))?;
            tx.write_all(&self.out[..n])?;
            if let Some(r) = record.as_deref_mut() {
                // recorded without the delimiter, like inbound frames
                r.frame(Dir::Out, t, &self.out[..n - 1])?;
            }
            debug!("sent {} bytes", n);
        }
        if !messages.is_empty() {
            tx.flush()?;
            if let Some(r) = record {
                r.flush()?;
            }
        }
        Ok(())
    }
}
