//! `awda-run bench`: control-step latency with and without grasp localisation, tract
//! against onnxruntime on the same model and thread count, peak memory of a served
//! episode, binary size. Prints a JSON report (and writes it with `--json`). One file per
//! measurement; the synthetic depth scene is `awda-scene`'s, shared with the tests.

mod control;
mod inference;
mod served;
mod size;

use crate::{info, warn};
use awda_schema::{AttributeMask, DepthUnit, Plan, RobotProfile, Waypoint};
use serde_json::{json, Value};
use std::path::PathBuf;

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
pub(crate) fn stats(mut us: Vec<f64>) -> Value {
    us.sort_by(f64::total_cmp);
    let q = |p: f64| quantile(&us, p);
    let mean = us.iter().sum::<f64>() / us.len() as f64;
    json!({"n": us.len(), "p50_us": q(0.5), "p99_us": q(0.99), "max_us": q(1.0), "mean_us": mean})
}

/// The `p` quantile of sorted values (the nearest rank).
pub(crate) fn quantile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

pub(crate) fn plan_of(points: &[([f32; 3], u8)]) -> Plan {
    let mut p = Plan::default();
    for &(position, a) in points {
        let _ = p.waypoints.push(Waypoint {
            position,
            attributes: AttributeMask(a),
        });
    }
    p
}

/// Deterministic pseudo-random bytes.
pub(crate) fn noise(n: usize, seed: u64) -> Vec<u8> {
    let mut rng = awda_core::sampling::SplitMix64::new(seed);
    (0..n).map(|_| rng.next_u64() as u8).collect()
}

/// Runs every benchmark and returns the report.
pub fn run(opts: &BenchOptions) -> Result<Value, String> {
    let mut report = json!({});
    info!(
        "bench: control step without localisation ({} steps)",
        opts.steps
    );
    let (core, wire) = control::control_steps(&opts.profile, opts.steps, None);
    report["control_step"] = json!({"move": {"core": core, "wire": wire}});
    let loc_steps = (opts.steps / 10).max(100);
    info!("bench: control step with localisation ({loc_steps} steps, 112x112 depth)");
    for (name, unit) in [
        ("grasp_localisation", DepthUnit::Metres),
        ("grasp_localisation_mm", DepthUnit::Millimetres),
    ] {
        let (core, wire) = control::control_steps(&opts.profile, loc_steps, Some(unit));
        report["control_step"][name] = json!({"core": core, "wire": wire});
    }
    if let Some(model) = &opts.model {
        info!(
            "bench: tract and onnxruntime in turn, {} threads, {} runs each",
            opts.threads, opts.runs
        );
        report["inference"] =
            inference::compare(model, opts.python.as_deref(), opts.threads, opts.runs)?;
    }
    info!("bench: peak memory of a served episode");
    match served::served_peak_memory(opts) {
        Ok(v) => report["served_episode"] = v,
        Err(e) => warn!("bench: peak memory skipped: {e}"),
    }
    report["binary"] = size::binary_size();
    Ok(report)
}
