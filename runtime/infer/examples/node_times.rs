//! Where tract's time goes, node by node, for graph work on an exported model:
//!
//! ```text
//! cargo run --release -p awda-infer --example node_times -- MODEL.onnx [RUNS] [TOP] [--shapes] [--threads=N]
//! ```
//!
//! Nodes are grouped by operator and name, with frame, member and attention-block numbers
//! folded to `#` (layer numbers stay), and printed by total time; `--shapes` adds each
//! group's operator details and output shape; `--threads=N` runs tract on N threads (default
//! 1). `awda-run bench` gives the operator totals.

use awda_infer::{LoadOptions, Model};
use std::path::Path;
use std::process::ExitCode;
use tract_core::prelude::TypedNode;

/// The node name with the numbers after "frame", "heads." and "blocks" folded.
fn fold(name: &str) -> String {
    let mut out = String::new();
    let mut rest = name;
    while let Some(i) = rest.find(|c: char| c.is_ascii_digit()) {
        let (head, tail) = rest.split_at(i);
        let n = tail
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(tail.len());
        out.push_str(head);
        let folds = ["frame", "heads.", "blocks"]
            .iter()
            .any(|p| head.ends_with(p));
        out.push_str(if folds { "#" } else { &tail[..n] });
        rest = &tail[n..];
    }
    out + rest
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let shapes = args.iter().any(|a| a == "--shapes");
    let threads: usize = args
        .iter()
        .find_map(|a| a.strip_prefix("--threads="))
        .and_then(|t| t.parse().ok())
        .unwrap_or(1);
    let plain: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let Some(path) = plain.first() else {
        eprintln!("usage: node_times MODEL.onnx [RUNS] [TOP] [--shapes] [--threads=N]");
        return ExitCode::FAILURE;
    };
    let runs: usize = plain
        .get(1)
        .and_then(|r| r.parse().ok())
        .unwrap_or(10)
        .max(1);
    let top: usize = plain.get(2).and_then(|r| r.parse().ok()).unwrap_or(60);
    match report(Path::new(path.as_str()), runs, top, shapes, threads) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("node_times: {e}");
            ExitCode::FAILURE
        }
    }
}

fn report(
    path: &Path,
    runs: usize,
    top: usize,
    shapes: bool,
    threads: usize,
) -> Result<(), String> {
    let mut m = Model::load(path, LoadOptions { threads }).map_err(|e| e.to_string())?;
    let (dn, on) = m.input_sizes();
    let demo: Vec<u8> = (0..dn).map(|i| (i * 7919 % 251) as u8).collect();
    let obs: Vec<u8> = (0..on).map(|i| (i * 104_729 % 241) as u8).collect();
    for _ in 0..3 {
        m.run(&demo, &obs).map_err(|e| e.to_string())?;
    }
    let key = |n: &TypedNode| {
        let mut key = format!("{} {}", n.op().name(), fold(&n.name));
        if shapes {
            let info = n.op().info().unwrap_or_default().join(" ");
            key += &format!(" [{info}] {:?}", n.outputs[0].fact.shape);
        }
        key
    };
    let ops = m
        .profile_by(&demo, &obs, runs, key)
        .map_err(|e| e.to_string())?;
    let total: f64 = ops.iter().map(|o| o.total_us).sum();
    println!("total {:.2} ms per run", total / runs as f64 / 1e3);
    for o in ops.iter().take(top) {
        let (share, ms) = (100.0 * o.total_us / total, o.total_us / runs as f64 / 1e3);
        println!("{share:5.1}% {ms:7.2} ms x{:<4} {}", o.calls / runs, o.op);
    }
    Ok(())
}
