//! Inference latency: tract in-process, onnxruntime through a python on the same inputs.

use super::{noise, stats};
use awda_infer::{LoadOptions, Model};
use serde_json::{json, Value};
use std::path::Path;
use std::time::Instant;

/// tract's timings, its output, and the inputs it ran on (onnxruntime gets the same).
type TractRun = (Value, Vec<f32>, Vec<u8>, Vec<u8>);

pub(super) fn tract_latency(model: &Path, threads: usize, runs: usize) -> Result<TractRun, String> {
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

/// The onnxruntime side (its own file, so it reads as Python).
const ORT_SCRIPT: &str = include_str!("ort_latency.py");

pub(super) fn ort_latency(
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
