//! `awda-run replay FILE`: feeds a recording's inbound frames, at their recorded times,
//! to a fresh session and checks that every outbound frame comes out bit for bit.

use crate::profile::parse_profile;
use crate::record::{read, Dir};
use crate::serve::OVERFLOW;
use crate::session::Session;
use crate::{info, warn};
use awda_infer::{LoadOptions, Model};
use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use awda_schema::{decode_frame, encode_frame};
use std::path::Path;

/// What a replay found.
#[derive(Debug, PartialEq, Eq)]
pub struct ReplayReport {
    /// Inbound frames fed.
    pub frames_in: usize,
    /// Outbound frames compared.
    pub frames_out: usize,
    /// First difference, if any.
    pub mismatch: Option<String>,
}

/// Replays `file`; `model` overrides the recorded model path.
pub fn replay(file: &Path, model: Option<&Path>) -> Result<ReplayReport, String> {
    let f = std::fs::File::open(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let (header, entries) =
        read(std::io::BufReader::new(f)).map_err(|e| format!("{}: {e}", file.display()))?;
    let profile = parse_profile(&header.profile).map_err(|e| format!("recorded profile: {e}"))?;
    let model_path = model
        .map(Path::to_path_buf)
        .or(header.model.map(Into::into));
    let model = match model_path {
        Some(p) => Some(
            Model::load(
                &p,
                LoadOptions {
                    threads: header.threads,
                },
            )
            .map_err(|e| format!("recorded model: {e}"))?,
        ),
        None => None,
    };
    let mut session = Session::new(profile, model, header.max_demo_frames);
    let (mut scratch, mut out) = (vec![0u8; MAX_PAYLOAD_BYTES], vec![0u8; MAX_FRAME_BYTES]);
    let mut expected = entries.iter().filter(|e| e.dir == Dir::Out);
    let mut report = ReplayReport {
        frames_in: 0,
        frames_out: 0,
        mismatch: None,
    };
    let mut last_t = 0u64;
    for (i, entry) in entries
        .iter()
        .enumerate()
        .filter(|(_, e)| e.dir != Dir::Out)
    {
        if entry.t_ms < last_t {
            return Err(format!(
                "{}: entry {}: time goes backwards ({} ms after {last_t} ms): not a recording awda-run wrote",
                file.display(),
                i + 1,
                entry.t_ms
            ));
        }
        last_t = entry.t_ms;
        let mut frame = entry.bytes.clone();
        let replies = if entry.dir == Dir::Tick {
            session.tick(entry.t_ms)
        } else if frame.is_empty() {
            report.frames_in += 1;
            session.bad_frame(OVERFLOW)
        } else {
            report.frames_in += 1;
            match decode_frame(&mut frame) {
                Ok(msg) => session.handle(&msg, entry.t_ms),
                Err(e) => session.bad_frame(&e.to_string()),
            }
        };
        for m in replies.messages.iter() {
            let n = encode_frame(m, &mut scratch, &mut out).map_err(|e| e.to_string())?;
            let got = &out[..n - 1];
            report.frames_out += 1;
            match expected.next() {
                Some(want) if want.bytes == got => {}
                Some(_) => {
                    report.mismatch = Some(format!(
                        "outbound frame {} differs (after inbound frame {}): {m:?}",
                        report.frames_out, report.frames_in
                    ));
                    return Ok(report);
                }
                None => {
                    report.mismatch =
                        Some(format!("extra outbound frame {}: {m:?}", report.frames_out));
                    return Ok(report);
                }
            }
        }
    }
    if expected.next().is_some() {
        report.mismatch = Some("the recording has more outbound frames than the replay".into());
    }
    match &report.mismatch {
        None => info!(
            "replay: {} frames in, {} out, identical",
            report.frames_in, report.frames_out
        ),
        Some(m) => warn!("replay: {m}"),
    }
    Ok(report)
}
