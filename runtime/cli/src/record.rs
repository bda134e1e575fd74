//! Recording of every frame in and out, for `awda-run replay`.
//!
//! Layout: the magic `AWDAREC1`, a u32 LE length and a JSON header ([`Header`]), then
//! one entry per frame: direction (0 in, 1 out, 2 a watchdog tick), the time in
//! milliseconds (u64 LE) the runtime used for it, the length (u32 LE) and the frame's
//! bytes as on the wire (none for a tick: time passed without input and the watchdog
//! stopped the episode; a replay ticks the session at the same time).

use std::io::{self, Read, Write};

const MAGIC: &[u8; 8] = b"AWDAREC1";

/// What a replay needs to rebuild the runtime.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// The robot profile, TOML text.
    pub profile: String,
    /// The model path, if one was loaded.
    pub model: Option<String>,
    /// `--max-demo-frames`.
    pub max_demo_frames: u16,
    /// `--threads`.
    pub threads: usize,
}

/// Direction of a recorded frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dir {
    /// Robot to runtime.
    In,
    /// Runtime to robot.
    Out,
    /// No frame: the runtime's clock reached the watchdog deadline.
    Tick,
}

/// One recorded frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Direction.
    pub dir: Dir,
    /// Runtime clock, milliseconds.
    pub t_ms: u64,
    /// The frame (without its 0x00 delimiter).
    pub bytes: Vec<u8>,
}

/// Appends frames to a recording.
pub struct Recorder<W: Write> {
    out: W,
}

impl<W: Write> Recorder<W> {
    /// Starts a recording with its header.
    pub fn new(mut out: W, h: &Header) -> io::Result<Self> {
        let json = serde_json::json!({
            "profile": h.profile,
            "model": h.model,
            "max_demo_frames": h.max_demo_frames,
            "threads": h.threads,
        })
        .to_string();
        out.write_all(MAGIC)?;
        out.write_all(&(json.len() as u32).to_le_bytes())?;
        out.write_all(json.as_bytes())?;
        Ok(Self { out })
    }

    /// Records one frame.
    pub fn frame(&mut self, dir: Dir, t_ms: u64, bytes: &[u8]) -> io::Result<()> {
        self.out.write_all(&[dir as u8])?;
        self.out.write_all(&t_ms.to_le_bytes())?;
        self.out.write_all(&(bytes.len() as u32).to_le_bytes())?;
        self.out.write_all(bytes)
    }

    /// Flushes buffered entries.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

fn bad(what: &str) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, what.to_string())
}

/// `read_exact`, with a cut-short file named as such (where, and what was cut).
fn fill(r: &mut impl Read, buf: &mut [u8], what: &str) -> io::Result<()> {
    r.read_exact(buf).map_err(|e| match e.kind() {
        io::ErrorKind::UnexpectedEof => bad(&format!(
            "recording truncated: the file ends inside {what} (was awda-run killed while recording?)"
        )),
        _ => e,
    })
}

/// Reads a whole recording.
pub fn read(mut r: impl Read) -> io::Result<(Header, Vec<Entry>)> {
    let mut magic = [0u8; 8];
    fill(&mut r, &mut magic, "the magic")?;
    if &magic != MAGIC {
        return Err(bad("not an awda-run recording (bad magic)"));
    }
    let mut n = [0u8; 4];
    fill(&mut r, &mut n, "the header")?;
    let mut json = Vec::new();
    let len = u32::from_le_bytes(n) as u64;
    (&mut r).take(len).read_to_end(&mut json)?;
    if json.len() as u64 != len {
        return Err(bad(
            "recording truncated: the file ends inside the header (was awda-run killed while recording?)",
        ));
    }
    let v: serde_json::Value =
        serde_json::from_slice(&json).map_err(|_| bad("bad recording header"))?;
    let header = Header {
        profile: v["profile"]
            .as_str()
            .ok_or_else(|| bad("header has no profile"))?
            .to_string(),
        model: v["model"].as_str().map(str::to_string),
        max_demo_frames: v["max_demo_frames"].as_u64().unwrap_or(64) as u16,
        threads: v["threads"].as_u64().unwrap_or(1) as usize,
    };
    let mut entries = Vec::new();
    loop {
        let mut head = [0u8; 13];
        match r.read_exact(&mut head[..1]) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => break,
            Err(e) => return Err(e),
        }
        let what = format!("entry {}", entries.len() + 1);
        fill(&mut r, &mut head[1..], &what)?;
        let dir = match head[0] {
            0 => Dir::In,
            1 => Dir::Out,
            2 => Dir::Tick,
            b => return Err(bad(&format!("{what}: bad direction byte {b}"))),
        };
        let t_ms = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
        let len = u32::from_le_bytes(head[9..13].try_into().unwrap_or_default()) as u64;
        // read through `take`: a corrupt length cannot make us allocate gigabytes
        let mut bytes = Vec::new();
        (&mut r).take(len).read_to_end(&mut bytes)?;
        if bytes.len() as u64 != len {
            return Err(bad(&format!(
                "recording truncated: the file ends inside {what}'s frame ({} of {len} bytes; was awda-run killed while recording?)",
                bytes.len()
            )));
        }
        entries.push(Entry { dir, t_ms, bytes });
    }
    Ok((header, entries))
}
