//! `awda-run replay FILE`: feeds a recording's inbound frames, at their recorded times,
//! to a fresh session and checks that every outbound frame comes out bit for bit.
//!
//! One exception: a plan the model predicts. tract picks its kernels by CPU (AVX2,
//! AVX-512, ...), so on another machine the model's waypoints may differ in the last
//! bits. Such a plan passes when it is within [`MODEL_TOLERANCE_M`] of the recorded one
//! with the same attributes; the recorded positions then replace it, so everything after
//! it is still compared bit for bit.

use crate::profile::parse_profile;
use crate::record::{read, Dir};
use crate::serve::OVERFLOW;
use crate::session::Session;
use crate::{info, warn};
use awda_infer::{LoadOptions, Model};
use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use awda_schema::{decode_frame, encode_frame, Message, Plan};
use std::path::Path;

/// How far (metres, any coordinate) a model's plan may be from the recorded one: the
/// bound the golden test puts on tract against onnxruntime.
pub const MODEL_TOLERANCE_M: f32 = 1e-5;

/// What a replay found.
#[derive(Debug, PartialEq)]
pub struct ReplayReport {
    /// Inbound frames fed.
    pub frames_in: usize,
    /// Outbound frames compared.
    pub frames_out: usize,
    /// First difference, if any.
    pub mismatch: Option<String>,
    /// Largest |difference| (m) of a model plan that was not bit for bit but within
    /// [`MODEL_TOLERANCE_M`]; `None` when every frame was identical.
    pub model_plan_diff_m: Option<f32>,
}

impl ReplayReport {
    /// The first difference, or "identical" (with the model plan's difference, if any).
    pub fn verdict(&self) -> String {
        match (&self.mismatch, self.model_plan_diff_m) {
            (Some(m), _) => m.clone(),
            (None, Some(d)) => {
                format!("identical (the model's plan within {d:.1e} m of the recorded one)")
            }
            (None, None) => "identical".into(),
        }
    }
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
    let with_model = model.is_some();
    let mut session = Session::new(profile, model, header.max_demo_frames);
    let (mut scratch, mut out) = (vec![0u8; MAX_PAYLOAD_BYTES], vec![0u8; MAX_FRAME_BYTES]);
    let mut expected = entries.iter().filter(|e| e.dir == Dir::Out);
    let mut report = ReplayReport {
        frames_in: 0,
        frames_out: 0,
        mismatch: None,
        model_plan_diff_m: None,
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
                Some(want) => {
                    // only a model's plan may differ (tract's kernels differ by CPU)
                    let close = with_model
                        .then(|| adopt_close_plan(&mut session, m, &want.bytes))
                        .flatten();
                    let Some(d) = close else {
                        report.mismatch = Some(format!(
                            "outbound frame {} differs (after inbound frame {}): {m:?}",
                            report.frames_out, report.frames_in
                        ));
                        return Ok(report);
                    };
                    report.model_plan_diff_m = Some(report.model_plan_diff_m.unwrap_or(0.0).max(d));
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
    let line = format!(
        "replay: {} frames in, {} out, {}",
        report.frames_in,
        report.frames_out,
        report.verdict()
    );
    match report.mismatch {
        None => info!("{line}"),
        Some(_) => warn!("{line}"),
    }
    Ok(report)
}

/// The recorded plan and its largest coordinate difference from the plan sent, when
/// `got` and the recorded frame are both plans clamped alike (whether the waypoints match
/// otherwise, the executor checks when it adopts them).
fn recorded_plan(got: &Message<'_>, want: &[u8]) -> Option<(f32, Plan)> {
    let Message::Plan(ours) = got else {
        return None;
    };
    let mut bytes = want.to_vec();
    let Ok(Message::Plan(theirs)) = decode_frame(&mut bytes) else {
        return None;
    };
    if ours.clamped != theirs.clamped {
        return None;
    }
    let (a, b) = (&ours.plan.waypoints, &theirs.plan.waypoints);
    let d = a
        .iter()
        .zip(b.iter())
        .flat_map(|(x, y)| {
            x.position
                .iter()
                .zip(&y.position)
                .map(|(p, q)| (p - q).abs())
        })
        .fold(0.0f32, f32::max);
    Some((d, theirs.plan))
}

/// A model plan within [`MODEL_TOLERANCE_M`] of the recorded one: the session takes the
/// recorded positions and the replay goes on. The difference, when it did.
fn adopt_close_plan(session: &mut Session, got: &Message<'_>, want: &[u8]) -> Option<f32> {
    let (d, plan) = recorded_plan(got, want)?;
    (d <= MODEL_TOLERANCE_M && session.adopt_recorded_plan(&plan)).then_some(d)
}
