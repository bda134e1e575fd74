//! Inference latency: tract in-process against onnxruntime in a python child, on the same
//! inputs, in alternating blocks of runs. Blocks a second apart share the machine's state,
//! so the ratio holds on a box whose speed drifts between seconds (a shared VM); each
//! block starts with an untimed run, so neither runtime is timed on the other's cache.

use super::{noise, quantile, stats};
use awda_infer::{LoadOptions, Model};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Instant;

/// Timed runs per block; alternating single runs cost each runtime ~25 % (cold caches).
const BLOCK: usize = 5;

/// The onnxruntime side (its own file, so it reads as Python).
const ORT_SCRIPT: &str = include_str!("ort_latency.py");

/// tract against onnxruntime (when `python` has it): timings, their ratio, and the largest
/// difference between the two outputs.
pub(super) fn compare(
    model: &Path,
    python: Option<&Path>,
    threads: usize,
    runs: usize,
) -> Result<Value, String> {
    let started = Instant::now();
    let mut m = Model::load(model, LoadOptions { threads }).map_err(|e| e.to_string())?;
    let load_ms = started.elapsed().as_secs_f64() * 1e3;
    let (dn, on) = m.input_sizes();
    let (demo, obs) = (noise(dn, 1), noise(on, 2));
    for _ in 0..3 {
        m.run(&demo, &obs).map_err(|e| e.to_string())?;
    }
    let mut peer = match python.map(|py| OrtPeer::start(py, model, &demo, &obs, threads)) {
        Some(Ok(p)) => Some(p),
        Some(Err(e)) => {
            crate::warn!("bench: onnxruntime skipped: {e}");
            None
        }
        None => {
            crate::warn!("bench: no python with onnxruntime given; tract only");
            None
        }
    };
    let t = timed_blocks(&mut m, &demo, &obs, runs, &mut peer)?;
    let mut tract = stats(t.tract);
    tract["load_ms"] = json!(load_ms);
    tract["profile"] = profile(&mut m, &demo, &obs)?;
    let mut v = json!({"model": model.display().to_string(), "threads": threads, "tract": tract});
    let finished = peer.map(OrtPeer::finish);
    if let Some(Err(e)) = &finished {
        crate::warn!("bench: onnxruntime skipped: {e}");
    }
    if let Some(Ok((version, ort_out))) = finished {
        let mut ort = stats(t.ort);
        ort["onnxruntime"] = json!(version);
        let ratio =
            v["tract"]["p50_us"].as_f64().unwrap_or(0.0) / ort["p50_us"].as_f64().unwrap_or(1.0);
        v["onnxruntime"] = ort;
        v["tract_over_onnxruntime_p50"] = json!(ratio);
        // the median over blocks of the ratio of their medians
        v["tract_over_onnxruntime_blocks_p50"] = json!(median(&t.ratios));
        v["max_abs_difference"] = json!(max_abs_difference(&t.out, &ort_out));
    }
    Ok(v)
}

/// Run times of both runtimes, microseconds, the ratio of each block's medians, and
/// tract's last output.
struct Timings {
    tract: Vec<f64>,
    ort: Vec<f64>,
    ratios: Vec<f64>,
    out: Vec<f32>,
}

/// `runs` timed runs of tract in blocks of `BLOCK`, each block followed by as many of
/// onnxruntime's; a peer that stops is warned about and dropped.
fn timed_blocks(
    m: &mut Model,
    demo: &[u8],
    obs: &[u8],
    runs: usize,
    peer: &mut Option<OrtPeer>,
) -> Result<Timings, String> {
    let mut t = Timings {
        tract: vec![],
        ort: vec![],
        ratios: vec![],
        out: vec![],
    };
    let mut left = runs;
    while left > 0 {
        let n = left.min(BLOCK);
        left -= n;
        m.run(demo, obs).map_err(|e| e.to_string())?;
        let first = t.tract.len();
        for _ in 0..n {
            let start = Instant::now();
            t.out = m.run(demo, obs).map_err(|e| e.to_string())?;
            t.tract.push(start.elapsed().as_secs_f64() * 1e6);
        }
        if let Some(p) = peer.as_mut() {
            match p.block(n) {
                Ok(us) => {
                    t.ratios.push(median(&t.tract[first..]) / median(&us));
                    t.ort.extend(us);
                }
                Err(e) => {
                    crate::warn!("bench: onnxruntime stopped: {e}");
                    *peer = None;
                }
            }
        }
    }
    Ok(t)
}

/// Where the time goes: the six costliest operator kinds, share of a run.
fn profile(m: &mut Model, demo: &[u8], obs: &[u8]) -> Result<Value, String> {
    let ops = m.profile(demo, obs, 5).map_err(|e| e.to_string())?;
    let total: f64 = ops.iter().map(|o| o.total_us).sum();
    Ok(ops
        .iter()
        .take(6)
        .map(|o| json!({"op": o.op, "share": o.total_us / total, "calls_per_run": o.calls / 5}))
        .collect())
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    quantile(&v, 0.5)
}

fn max_abs_difference(a: &[f32], b: &[f32]) -> f32 {
    if a.len() != b.len() {
        return f32::INFINITY;
    }
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// onnxruntime in a python child that times one run per line it reads. Dropping it stops
/// the child and removes its scratch folder.
struct OrtPeer {
    child: Child,
    tx: Option<ChildStdin>,
    rx: BufReader<ChildStdout>,
    version: String,
    dir: PathBuf,
}

impl OrtPeer {
    /// Writes the inputs to a scratch folder, starts the child, waits for its warm-up.
    fn start(
        python: &Path,
        model: &Path,
        demo: &[u8],
        obs: &[u8],
        threads: usize,
    ) -> Result<Self, String> {
        let dir = std::env::temp_dir().join(format!("awda-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        std::fs::write(dir.join("demo.u8"), demo).map_err(|e| e.to_string())?;
        std::fs::write(dir.join("obs.u8"), obs).map_err(|e| e.to_string())?;
        let mut child = Command::new(python)
            .args(["-c", ORT_SCRIPT])
            .arg(model)
            .args([dir.join("demo.u8"), dir.join("obs.u8")])
            .arg(threads.to_string())
            .arg(dir.join("out.f32"))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            // a file, not a pipe: a chatty child must never block on a pipe nobody reads
            .stderr(std::fs::File::create(dir.join("stderr.txt")).map_err(|e| e.to_string())?)
            .spawn()
            .map_err(|e| {
                let _ = std::fs::remove_dir_all(&dir);
                format!("{}: {e}", python.display())
            })?;
        let (tx, rx) = (child.stdin.take(), child.stdout.take());
        let Some(rx) = rx else {
            return Err("onnxruntime child without pipes".into());
        };
        let mut peer = OrtPeer {
            child,
            tx,
            rx: BufReader::new(rx),
            version: String::new(),
            dir,
        };
        let hello: Value = serde_json::from_str(&peer.line()?).map_err(|e| e.to_string())?;
        peer.version = hello["onnxruntime"].as_str().unwrap_or("?").to_string();
        Ok(peer)
    }

    /// One line from the child; its stderr as the error when it has stopped.
    fn line(&mut self) -> Result<String, String> {
        let mut s = String::new();
        match self.rx.read_line(&mut s) {
            Ok(n) if n > 0 => Ok(s),
            _ => {
                let _ = self.child.kill();
                let _ = self.child.wait();
                let err = std::fs::read_to_string(self.dir.join("stderr.txt")).unwrap_or_default();
                Err(format!("onnxruntime run failed: {}", err.trim_end()))
            }
        }
    }

    /// An untimed run, then `n` timed ones: their times, microseconds.
    fn block(&mut self, n: usize) -> Result<Vec<f64>, String> {
        self.time_one()?;
        (0..n).map(|_| self.time_one()).collect()
    }

    /// Asks for one run and returns its time, microseconds.
    fn time_one(&mut self) -> Result<f64, String> {
        let tx = self.tx.as_mut().ok_or("onnxruntime's input is closed")?;
        writeln!(tx, "r")
            .and_then(|_| tx.flush())
            .map_err(|e| e.to_string())?;
        let s = self.line()?;
        s.trim()
            .parse()
            .map_err(|e| format!("onnxruntime sent {s:?}: {e}"))
    }

    /// Closes the child's input, waits for it and reads its last output.
    fn finish(mut self) -> Result<(String, Vec<f32>), String> {
        self.tx = None;
        let status = self.child.wait().map_err(|e| e.to_string())?;
        let bytes = std::fs::read(self.dir.join("out.f32"));
        let stderr = std::fs::read_to_string(self.dir.join("stderr.txt")).unwrap_or_default();
        if !status.success() {
            return Err(format!(
                "onnxruntime exited with {status}: {}",
                stderr.trim_end()
            ));
        }
        let bytes = bytes.map_err(|e| e.to_string())?;
        let out = bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        Ok((std::mem::take(&mut self.version), out))
    }
}

impl Drop for OrtPeer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
