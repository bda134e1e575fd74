//! `awda-run bench --model`: tract and onnxruntime in alternating blocks on the same
//! inputs, and tract alone (with a warning) when the python cannot run onnxruntime or
//! stops on the way.

mod common;

use common::{bin, model_path, profile_path, root, scratch};
use serde_json::Value;
use std::process::Command;

/// Runs the bench on the test model with `python`; its JSON report.
fn bench(name: &str, python: &str) -> Value {
    let json = scratch(name).join("bench.json");
    let out = Command::new(bin())
        .args(["bench", "--model"])
        .arg(model_path())
        .arg("--profile")
        .arg(profile_path())
        .args(["--threads", "1", "--runs", "7", "--steps", "100", "-q"])
        .args(["--python", python, "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap()
}

#[test]
fn both_runtimes_are_timed_in_blocks_on_the_same_inputs() {
    let py = root().join(".venv/bin/python");
    assert!(
        py.is_file(),
        "make setup first: {} is missing",
        py.display()
    );
    let r = &bench("bench-ort", py.to_str().unwrap())["inference"];
    assert_eq!(r["tract"]["n"], 7);
    assert_eq!(r["onnxruntime"]["n"], 7);
    let diff = r["max_abs_difference"].as_f64().unwrap();
    assert!(diff < 1e-5, "tract and onnxruntime differ by {diff}");
    for key in [
        "tract_over_onnxruntime_p50",
        "tract_over_onnxruntime_blocks_p50",
    ] {
        let ratio = r[key].as_f64().unwrap();
        assert!(ratio.is_finite() && ratio > 0.0, "{key} = {ratio}");
    }
}

#[test]
fn a_python_without_onnxruntime_leaves_tract_alone() {
    let r = &bench("bench-no-ort", "/bin/false")["inference"];
    assert_eq!(r["tract"]["n"], 7);
    assert!(r.get("onnxruntime").is_none(), "{r}");
}

#[test]
fn an_onnxruntime_that_stops_midway_leaves_tract_alone() {
    let fake = root().join("runtime/cli/tests/fixtures/python-that-stops");
    let r = &bench("bench-ort-stops", fake.to_str().unwrap())["inference"];
    assert_eq!(r["tract"]["n"], 7);
    assert!(r.get("onnxruntime").is_none(), "{r}");
}
