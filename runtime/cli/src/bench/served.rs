//! Peak memory of one scripted episode served by this binary.

use super::{noise, plan_of};
use awda_infer::{LoadOptions, Model};
use awda_scene::{camera_pose, observation, render, Block};
use awda_schema::encode_frame;
use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use serde_json::{json, Value};

use super::BenchOptions;

/// Serves one scripted episode with this binary and reads the peak memory it reports.
pub(super) fn served_peak_memory(opts: &BenchOptions) -> Result<Value, String> {
    use std::io::{Read, Write};
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut cmd = std::process::Command::new(exe);
    cmd.arg("--profile")
        .arg(&opts.profile_path)
        .args(["--threads", &opts.threads.to_string()]);
    if let Some(m) = &opts.model {
        cmd.arg("--model").arg(m);
    }
    let mut child = cmd
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let (frames, size) = match &opts.model {
        Some(m) => {
            let mf = Model::load(m, LoadOptions { threads: 1 })
                .map_err(|e| e.to_string())?
                .manifest()
                .clone();
            (mf.frames.max(1) * 3, (mf.width, mf.height, mf.camera))
        }
        None => (0, (0, 0, [[0.0; 4]; 4])),
    };
    let mut camera = [[0.0f32; 4]; 4];
    for (r, row) in size.2.iter().enumerate() {
        for (c, &x) in row.iter().enumerate() {
            camera[r][c] = x as f32;
        }
    }
    let profile = &opts.profile;
    let k = profile.eye_in_hand.intrinsics;
    let rgb = noise(size.0 as usize * size.1 as usize * 3, 3);
    let mut msgs: Vec<Vec<u8>> = Vec::new();
    let (mut scratch, mut out) = (vec![0u8; MAX_PAYLOAD_BYTES], vec![0u8; MAX_FRAME_BYTES]);
    let mut push = |m: &Message| {
        let n = encode_frame(m, &mut scratch, &mut out).unwrap_or(0);
        msgs.push(out[..n].to_vec());
    };
    use awda_schema::message::*;
    push(&Message::Hello(Hello {
        protocol: awda_schema::PROTOCOL_VERSION,
        robot: profile.name.clone(),
    }));
    push(&Message::EpisodeStart(EpisodeStart {
        episode: 0,
        seed: 7,
        camera: awda_schema::CameraMatrix(camera),
        eye_in_hand: k,
        demo_frames: frames,
    }));
    let view = awda_schema::RgbView {
        width: size.0,
        height: size.1,
        data: &rgb,
    };
    if frames > 0 {
        for i in 0..frames {
            push(&Message::DemoFrame(DemoFrame {
                index: i,
                rgb: view,
            }));
        }
        push(&Message::Observation(Observation { rgb: view }));
    } else {
        push(&Message::SetPlan(plan_of(&[
            ([0.0, 0.7, 0.02], 1),
            ([0.1, 0.7, 0.2], 1),
        ])));
    }
    let tcp = [0.0, 0.7, 0.2];
    let pose = camera_pose(tcp, &profile.eye_in_hand.mount);
    let under = Block::on_table([pose.position[0], pose.position[1]], [0.02, 0.02], 0.04);
    let data = render(&k, &pose, &[under], Some(0.0));
    for step in 0..200 {
        let depth = observation(&k, pose, &data);
        push(&Message::State(State {
            step,
            tcp,
            gripper: 1.0,
            depth: Some(depth),
        }));
    }
    push(&Message::EpisodeEnd(EpisodeEnd { success: false }));
    let mut stdin = child.stdin.take().ok_or("no stdin")?;
    let mut stdout = child.stdout.take().ok_or("no stdout")?;
    let drain = std::thread::spawn(move || {
        let mut sink = Vec::new();
        let _ = stdout.read_to_end(&mut sink);
        sink.len()
    });
    for m in &msgs {
        stdin.write_all(m).map_err(|e| e.to_string())?;
    }
    drop(stdin);
    let replied = drain.join().unwrap_or(0);
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut err);
    }
    let _ = child.wait();
    let kib = err
        .lines()
        .find_map(|l| l.split("peak_rss_kib=").nth(1))
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse::<u64>().ok())
        .ok_or_else(|| format!("no peak memory line in the served run's log:\n{err}"))?;
    Ok(json!({"peak_rss_kib": kib, "demo_frames": frames, "states": 200, "reply_bytes": replied}))
}
