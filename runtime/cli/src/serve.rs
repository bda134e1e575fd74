//! Serving one robot link: frames in, session, frames out, optional recording, and the
//! watchdog driven by the clock (a silent link is noticed without any frame arriving).

use crate::input::{Input, Wait};
use crate::record::{Dir, Recorder};
use crate::session::{Replies, Session};
use crate::{debug, error, info};
use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use awda_schema::{decode_frame, encode_frame, FrameReader, Message, Push};
use std::io::{self, Write};
use std::time::{Duration, Instant};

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
    /// The caller's check ([`Watch`]) gave the link up: idle, or replaced by a newer
    /// connection.
    GivenUp,
}

/// What the serving loop asks its caller between reads.
pub trait Watch {
    /// Longest wait for input before asking again, after `silent` without a byte
    /// (`None`: wait for input or the watchdog only).
    fn every(&self, silent: Duration) -> Option<Duration>;
    /// True to give the link up, after `silent` without any byte from the robot.
    fn give_up(&mut self, silent: Duration) -> bool;
}

/// A link that is never given up (stdio).
pub struct Never;

impl Watch for Never {
    fn every(&self, _: Duration) -> Option<Duration> {
        None
    }
    fn give_up(&mut self, _: Duration) -> bool {
        false
    }
}

impl Link {
    /// Forgets any partial frame: the next connection starts on a frame boundary.
    pub fn reset(&mut self) {
        *self.reader = FrameReader::default();
    }

    /// Serves until the stream ends, the session closes it or `watch` gives it up.
    pub fn serve<I: Input, W: Write, Rec: Write>(
        &mut self,
        session: &mut Session,
        rx: &mut I,
        mut tx: W,
        mut record: Option<&mut Recorder<Rec>>,
        clock: Instant,
        watch: &mut dyn Watch,
    ) -> io::Result<End> {
        let ms = |clock: Instant| clock.elapsed().as_millis() as u64;
        let mut heard = Instant::now();
        loop {
            self.watchdog(session, &mut tx, record.as_deref_mut(), ms(clock))?;
            let until_deadline = session
                .deadline()
                .map(|d| Duration::from_millis(d.saturating_sub(ms(clock)).max(1)));
            let timeout = match (until_deadline, watch.every(heard.elapsed())) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            let n = match rx.wait(&mut self.input, timeout)? {
                Wait::Eof => return Ok(End::Eof),
                Wait::Timeout => 0,
                Wait::Data(n) => n,
            };
            for i in 0..n {
                let byte = self.input[i];
                let len = match self.reader.push(byte) {
                    Push::Pending => continue,
                    Push::Frame(len) => len,
                    Push::Overflow => {
                        let t = ms(clock);
                        self.watchdog(session, &mut tx, record.as_deref_mut(), t)?;
                        // an empty entry marks the overflow: real frames are never empty
                        if let Some(r) = record.as_deref_mut() {
                            r.frame(Dir::In, t, &[])?;
                        }
                        let replies = session.bad_frame(OVERFLOW);
                        self.send(&replies.messages, &mut tx, record.as_deref_mut(), t)?;
                        continue;
                    }
                };
                let t = ms(clock);
                // a deadline passed while the frame was on its way: the stop comes first
                self.watchdog(session, &mut tx, record.as_deref_mut(), t)?;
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
            if n > 0 {
                // silence counts from the end of handling (a model run is not silence)
                heard = Instant::now();
            }
            if watch.give_up(heard.elapsed()) {
                return Ok(End::GivenUp);
            }
        }
    }

    /// Ticks the session when its watchdog deadline has passed; sends what it says.
    fn watchdog<W: Write, Rec: Write>(
        &mut self,
        session: &mut Session,
        tx: &mut W,
        mut record: Option<&mut Recorder<Rec>>,
        t: u64,
    ) -> io::Result<()> {
        match session.deadline() {
            Some(d) if t >= d => {}
            _ => return Ok(()),
        }
        let Replies { messages, .. } = session.tick(t);
        if messages.is_empty() {
            return Ok(());
        }
        if let Some(r) = record.as_deref_mut() {
            r.frame(Dir::Tick, t, &[])?;
        }
        self.send(&messages, tx, record, t)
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
