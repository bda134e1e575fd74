//! Reading the link with a timeout, so the serving loop wakes up for the watchdog and
//! for new connections even when the robot sends nothing.

use std::io::{self, Read};
use std::net::TcpStream;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender};
use std::time::Duration;

/// What one wait for input gave.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wait {
    /// This many bytes are at the start of the buffer.
    Data(usize),
    /// Nothing came within the timeout.
    Timeout,
    /// The stream ended.
    Eof,
}

/// A byte stream that can be read with a timeout.
pub trait Input {
    /// Reads into `buf`, waiting at most `timeout` (`None`: until input or end).
    fn wait(&mut self, buf: &mut [u8], timeout: Option<Duration>) -> io::Result<Wait>;
}

impl Input for TcpStream {
    fn wait(&mut self, buf: &mut [u8], timeout: Option<Duration>) -> io::Result<Wait> {
        // a zero duration means "no timeout" to the socket: wait at least 1 ms
        self.set_read_timeout(timeout.map(|t| t.max(Duration::from_millis(1))))?;
        loop {
            return match self.read(buf) {
                Ok(0) => Ok(Wait::Eof),
                Ok(n) => Ok(Wait::Data(n)),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
                {
                    Ok(Wait::Timeout)
                }
                // a reset connection (keep-alive gave up, the peer vanished) ends it
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::ConnectionReset | io::ErrorKind::ConnectionAborted
                    ) =>
                {
                    Ok(Wait::Eof)
                }
                Err(e) => Err(e),
            };
        }
    }
}

/// Chunk size of [`Threaded`].
const CHUNK: usize = 64 * 1024;

/// Any blocking reader (stdin) read on its own thread: two buffers go back and forth
/// between the threads, so reading allocates nothing after start-up.
pub struct Threaded {
    full: Receiver<io::Result<(Vec<u8>, usize)>>,
    empty: SyncSender<Vec<u8>>,
    /// A chunk only partly handed out (the caller's buffer was smaller).
    pending: Option<(Vec<u8>, usize, usize)>,
    ended: bool,
}

impl Threaded {
    /// Starts the reading thread.
    pub fn new<R: Read + Send + 'static>(mut r: R) -> Self {
        let (full_tx, full) = mpsc::sync_channel::<io::Result<(Vec<u8>, usize)>>(2);
        let (empty, empty_rx) = mpsc::sync_channel::<Vec<u8>>(2);
        for _ in 0..2 {
            let _ = empty.send(vec![0u8; CHUNK]);
        }
        std::thread::spawn(move || {
            while let Ok(mut buf) = empty_rx.recv() {
                let got = loop {
                    match r.read(&mut buf) {
                        Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                        other => break other,
                    }
                };
                let end = !matches!(got, Ok(n) if n > 0);
                if full_tx.send(got.map(|n| (buf, n))).is_err() || end {
                    return;
                }
            }
        });
        Self {
            full,
            empty,
            pending: None,
            ended: false,
        }
    }
}

impl Input for Threaded {
    fn wait(&mut self, buf: &mut [u8], timeout: Option<Duration>) -> io::Result<Wait> {
        if self.ended {
            return Ok(Wait::Eof);
        }
        let (chunk, start, len) = match self.pending.take() {
            Some(p) => p,
            None => {
                let got = match timeout {
                    Some(t) => match self.full.recv_timeout(t) {
                        Ok(got) => got,
                        Err(RecvTimeoutError::Timeout) => return Ok(Wait::Timeout),
                        Err(RecvTimeoutError::Disconnected) => Ok((Vec::new(), 0)),
                    },
                    None => self.full.recv().unwrap_or(Ok((Vec::new(), 0))),
                };
                let (chunk, len) = got?;
                if len == 0 {
                    self.ended = true;
                    return Ok(Wait::Eof);
                }
                (chunk, 0, len)
            }
        };
        let n = (len - start).min(buf.len());
        buf[..n].copy_from_slice(&chunk[start..start + n]);
        if start + n < len {
            self.pending = Some((chunk, start + n, len));
        } else {
            let _ = self.empty.send(chunk);
        }
        Ok(Wait::Data(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threaded_input_times_out_then_reads_then_ends() {
        let (mut w, r) = std::os::unix::net::UnixStream::pair().unwrap();
        let mut input = Threaded::new(r);
        let mut buf = [0u8; 4];
        let short = Some(Duration::from_millis(20));
        assert_eq!(input.wait(&mut buf, short).unwrap(), Wait::Timeout);
        std::io::Write::write_all(&mut w, b"abcdef").unwrap();
        let long = Some(Duration::from_secs(5));
        assert_eq!(input.wait(&mut buf, long).unwrap(), Wait::Data(4));
        assert_eq!(&buf, b"abcd");
        assert_eq!(input.wait(&mut buf, long).unwrap(), Wait::Data(2));
        assert_eq!(&buf[..2], b"ef");
        drop(w);
        assert_eq!(input.wait(&mut buf, long).unwrap(), Wait::Eof);
        assert_eq!(input.wait(&mut buf, long).unwrap(), Wait::Eof);
    }
}
