//! `awda-run bench`: control-step latency with and without grasp localisation, tract
//! against onnxruntime on the same model and thread count, peak memory of a served
//! episode, binary size. Prints a JSON report (and writes it with `--json`).

use crate::scene::{camera_pose, render_box};
use crate::{info, warn};
use awda_core::{Executor, Limits, TransitionTable};
use awda_infer::{LoadOptions, Model};
use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use awda_schema::message::State;
use awda_schema::{
    decode_frame, encode_frame, AttributeMask, DepthObservation, DepthUnit, DepthView, Message,
    Plan, RobotProfile, Waypoint,
};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Benchmark settings.
pub struct BenchOptions {
    /// Profile used for the control loop.
    pub profile: RobotProfile,
    /// Profile file (for the served episode).
    pub profile_path: PathBuf,
    /// Model for the inference comparison and the served episode.
    pub model: Option<PathBuf>,
    /// Inference threads for both runtimes.
    pub threads: usize,
    /// Control steps timed per case.
    pub steps: usize,
    /// Inference runs timed per runtime.
    pub runs: usize,
    /// Python with onnxruntime.
    pub python: Option<PathBuf>,
}

/// Percentiles of a set of durations, microseconds.
fn stats(mut us: Vec<f64>) -> Value {
    us.sort_by(f64::total_cmp);
    let q = |p: f64| us[((us.len() - 1) as f64 * p).round() as usize];
    let mean = us.iter().sum::<f64>() / us.len() as f64;
    json!({"n": us.len(), "p50_us": q(0.5), "p99_us": q(0.99), "max_us": q(1.0), "mean_us": mean})
}

fn plan_of(points: &[([f32; 3], u8)]) -> Plan {
    let mut p = Plan::default();
    for &(position, a) in points {
        let _ = p.waypoints.push(Waypoint {
            position,
            attributes: AttributeMask(a),
        });
    }
    p
}

/// Times `steps` calls of the control step in one of two situations: a free-space move
/// (no depth) or a grasp centring on a 112 x 112 depth image (localisation every step).
fn control_steps(profile: &RobotProfile, steps: usize, localise: bool) -> (Value, Value) {
    let k = profile.eye_in_hand.intrinsics;
    let mut exec = Box::new(Executor::new(
        Limits::from_profile(profile),
        TransitionTable::object_in_gripper(1, 0),
        k,
    ));
    // The hand stays 3 cm off the object so the grasp keeps centring (and localising).
    let tcp = [0.0, 0.7, 0.17];
    let pose = camera_pose(tcp, &profile.eye_in_hand.mount);
    let object = [pose.position[0] + 0.03, pose.position[1]];
    let data = render_box(&k, &pose, object, [0.02, 0.02], 0.04);
    let plan = if localise {
        plan_of(&[([object[0], object[1], 0.02], 1)])
    } else {
        plan_of(&[([0.4, 0.9, 0.3], 0)])
    };
    let depth = localise.then_some(DepthObservation {
        depth: DepthView {
            width: k.width,
            height: k.height,
            unit: DepthUnit::Metres,
            data: &data,
        },
        pose,
    });
    let state = State {
        step: 0,
        tcp,
        gripper: 1.0,
        depth,
    };
    // Restart well before the primitive's step cap so every timed step does the work.
    let restart = (profile.motion.max_steps.min(profile.grasp.max_steps) / 2).max(1) as usize;
    let mut core_us = Vec::with_capacity(steps);
    let mut wire_us = Vec::with_capacity(steps);
    let (mut scratch, mut out) = (vec![0u8; MAX_PAYLOAD_BYTES], vec![0u8; MAX_FRAME_BYTES]);
    let n = encode_frame(&Message::State(state.clone()), &mut scratch, &mut out).unwrap_or(0);
    let encoded = out[..n].to_vec();
    let mut frame = encoded.clone();
    let mut t = 0u64;
    for i in 0..steps {
        if i % restart == 0 {
            exec.start_episode(1, k);
            let _ = exec.set_plan(&plan);
        }
        t += 12;
        let s = State {
            step: (i % restart) as u32,
            ..state.clone()
        };
        let start = Instant::now();
        let c = exec.step(&s, t);
        core_us.push(start.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(c);
        // The whole step as the link sees it: decode the State frame in place, step,
        // encode the Command frame (the copy restoring the frame is not timed).
        frame.copy_from_slice(&encoded);
        let start = Instant::now();
        if let Ok(Message::State(s)) = decode_frame(&mut frame) {
            let c = exec.step(&s, t);
            let _ = encode_frame(&Message::Command(c), &mut scratch, &mut out);
        }
        wire_us.push(start.elapsed().as_secs_f64() * 1e6);
    }
    (stats(core_us), stats(wire_us))
}

/// Deterministic pseudo-random bytes.
fn noise(n: usize, seed: u64) -> Vec<u8> {
    let mut rng = awda_core::sampling::SplitMix64::new(seed);
    (0..n).map(|_| rng.next_u64() as u8).collect()
}

/// tract's timings, its output, and the inputs it ran on (onnxruntime gets the same).
type TractRun = (Value, Vec<f32>, Vec<u8>, Vec<u8>);

fn tract_latency(model: &Path, threads: usize, runs: usize) -> Result<TractRun, String> {
    let started = Instant::now();
    let mut m = Model::load(model, LoadOptions { threads }).map_err(|e| e.to_string())?;
    let load_ms = started.elapsed().as_secs_f64() * 1e3;
    let (dn, on) = m.input_sizes();
    let (demo, obs) = (noise(dn, 1), noise(on, 2));
    let mut out = Vec::new();
    for _ in 0..3 {
        out = m.run(&demo, &obs).map_err(|e| e.to_string())?;
    }
    let mut us = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = Instant::now();
        out = m.run(&demo, &obs).map_err(|e| e.to_string())?;
        us.push(start.elapsed().as_secs_f64() * 1e6);
    }
    let mut v = stats(us);
    v["load_ms"] = json!(load_ms);
    // Where the time goes: the five costliest operator kinds, share of a run.
    let ops = m.profile(&demo, &obs, 5).map_err(|e| e.to_string())?;
    let total: f64 = ops.iter().map(|o| o.total_us).sum();
    v["profile"] = ops
        .iter()
        .take(6)
        .map(|o| json!({"op": o.op, "share": o.total_us / total, "calls_per_run": o.calls / 5}))
        .collect();
    Ok((v, out, demo, obs))
}

const ORT_SCRIPT: &str = r#"
import json, sys, time
import numpy as np, onnxruntime as ort
model, demo_f, obs_f, threads, runs, out_f = sys.argv[1:7]
o = ort.SessionOptions()
o.intra_op_num_threads = int(threads)
o.inter_op_num_threads = 1
o.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
s = ort.InferenceSession(model, o, providers=["CPUExecutionProvider"])
shapes = {i.name: i.shape for i in s.get_inputs()}
feed = {"demo": np.fromfile(demo_f, np.uint8).reshape(shapes["demo"]),
        "obs": np.fromfile(obs_f, np.uint8).reshape(shapes["obs"])}
for _ in range(3):
    out = s.run(["waypoints"], feed)[0]
ts = []
for _ in range(int(runs)):
    t = time.perf_counter(); out = s.run(["waypoints"], feed)[0]; ts.append((time.perf_counter() - t) * 1e6)
out.astype("<f4").tofile(out_f)
ts.sort()
print(json.dumps({"n": len(ts), "p50_us": ts[len(ts) // 2], "p99_us": ts[min(len(ts) - 1, round((len(ts) - 1) * 0.99))],
                  "mean_us": sum(ts) / len(ts), "onnxruntime": ort.__version__}))
"#;

fn ort_latency(
    python: &Path,
    model: &Path,
    demo: &[u8],
    obs: &[u8],
    threads: usize,
    runs: usize,
) -> Result<(Value, Vec<f32>), String> {
    let dir = std::env::temp_dir().join(format!("awda-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let (df, of, out) = (dir.join("demo.u8"), dir.join("obs.u8"), dir.join("out.f32"));
    std::fs::write(&df, demo).map_err(|e| e.to_string())?;
    std::fs::write(&of, obs).map_err(|e| e.to_string())?;
    let res = std::process::Command::new(python)
        .args(["-c", ORT_SCRIPT])
        .arg(model)
        .args([&df, &of])
        .args([threads.to_string(), runs.to_string()])
        .arg(&out)
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    if !res.status.success() {
        return Err(format!(
            "onnxruntime run failed: {}",
            String::from_utf8_lossy(&res.stderr)
        ));
    }
    let v: Value = serde_json::from_slice(&res.stdout).map_err(|e| e.to_string())?;
    let bytes = std::fs::read(&out).map_err(|e| e.to_string())?;
    let _ = std::fs::remove_dir_all(&dir);
    let outv = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    Ok((v, outv))
}

/// Serves one scripted episode with this binary and reads the peak memory it reports.
fn served_peak_memory(opts: &BenchOptions) -> Result<Value, String> {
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
    let data = render_box(
        &k,
        &pose,
        [pose.position[0], pose.position[1]],
        [0.02, 0.02],
        0.04,
    );
    for step in 0..200 {
        let depth = DepthObservation {
            depth: DepthView {
                width: k.width,
                height: k.height,
                unit: DepthUnit::Metres,
                data: &data,
            },
            pose,
        };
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

fn binary_size() -> Value {
    let Ok(exe) = std::env::current_exe() else {
        return Value::Null;
    };
    let size = std::fs::metadata(&exe).map(|m| m.len()).unwrap_or(0);
    let stripped_path =
        std::env::temp_dir().join(format!("awda-run-stripped-{}", std::process::id()));
    let stripped = std::process::Command::new("strip")
        .arg("-o")
        .arg(&stripped_path)
        .arg(&exe)
        .status()
        .ok()
        .filter(|s| s.success())
        .and_then(|_| std::fs::metadata(&stripped_path).ok())
        .map(|m| m.len());
    let _ = std::fs::remove_file(&stripped_path);
    json!({"bytes": size, "stripped_bytes": stripped})
}

/// Runs every benchmark and returns the report.
pub fn run(opts: &BenchOptions) -> Result<Value, String> {
    let mut report = json!({});
    info!(
        "bench: control step without localisation ({} steps)",
        opts.steps
    );
    let (core, wire) = control_steps(&opts.profile, opts.steps, false);
    report["control_step"] = json!({"move": {"core": core, "wire": wire}});
    let loc_steps = (opts.steps / 10).max(100);
    info!("bench: control step with localisation ({loc_steps} steps, 112x112 depth)");
    let (core, wire) = control_steps(&opts.profile, loc_steps, true);
    report["control_step"]["grasp_localisation"] = json!({"core": core, "wire": wire});
    if let Some(model) = &opts.model {
        info!("bench: tract, {} threads, {} runs", opts.threads, opts.runs);
        let (tract, tract_out, demo, obs) = tract_latency(model, opts.threads, opts.runs)?;
        let mut inference =
            json!({"model": model.display().to_string(), "threads": opts.threads, "tract": tract});
        match &opts.python {
            Some(py) => match ort_latency(py, model, &demo, &obs, opts.threads, opts.runs) {
                Ok((ort, ort_out)) => {
                    let diff = tract_out
                        .iter()
                        .zip(&ort_out)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0f32, f32::max);
                    let ratio = inference["tract"]["p50_us"].as_f64().unwrap_or(0.0)
                        / ort["p50_us"].as_f64().unwrap_or(1.0);
                    inference["onnxruntime"] = ort;
                    inference["tract_over_onnxruntime_p50"] = json!(ratio);
                    inference["max_abs_difference"] = json!(diff);
                }
                Err(e) => warn!("bench: onnxruntime skipped: {e}"),
            },
            None => warn!("bench: no python with onnxruntime given; tract only"),
        }
        report["inference"] = inference;
    }
    info!("bench: peak memory of a served episode");
    match served_peak_memory(opts) {
        Ok(v) => report["served_episode"] = v,
        Err(e) => warn!("bench: peak memory skipped: {e}"),
    }
    report["binary"] = binary_size();
    Ok(report)
}
