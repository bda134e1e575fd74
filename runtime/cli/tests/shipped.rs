//! The shipped models' golden outputs (`models/golden/<model>/`, written on purpose by
//! `awda golden`): tract reproduces the stored waypoints, both recorded sessions replay
//! bit for bit (the model's plan within `MODEL_TOLERANCE_M`: tract's kernels differ by
//! CPU), and the oracle episode's primitive trace is the stored one.

use awda_infer::{LoadOptions, Model};
use awda_run::record::{self, Dir, Recorder};
use awda_run::replay::MODEL_TOLERANCE_M;
use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use awda_schema::{decode_frame, encode_frame, Message, Status};
use std::path::{Path, PathBuf};
use std::process::Command as Process;

const BIN: &str = env!("CARGO_BIN_EXE_awda-run");

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every golden folder with the model it belongs to (from its `golden.json`).
fn goldens() -> Vec<(PathBuf, PathBuf)> {
    let Ok(dirs) = std::fs::read_dir(root().join("models/golden")) else {
        return vec![];
    };
    let mut out: Vec<_> = dirs
        .map(|d| d.unwrap().path())
        .filter(|d| d.join("golden.json").is_file())
        .map(|d| {
            let about: serde_json::Value =
                serde_json::from_slice(&std::fs::read(d.join("golden.json")).unwrap()).unwrap();
            let model = root().join(
                about["model"]
                    .as_str()
                    .expect("golden.json names its model"),
            );
            (d, model)
        })
        .collect();
    out.sort();
    out
}

#[test]
fn a_shipped_model_has_goldens() {
    let found = goldens();
    assert!(!found.is_empty(), "no models/golden/*/golden.json");
    for (dir, model) in found {
        assert!(
            model.is_file(),
            "{}: model {} is missing",
            dir.display(),
            model.display()
        );
    }
}

#[test]
fn tract_reproduces_the_stored_waypoints() {
    for (dir, model) in goldens() {
        let read = |name: &str| std::fs::read(dir.join(name)).unwrap();
        let want: Vec<f32> = read("waypoints.f32")
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let mut m = Model::load(&model, LoadOptions { threads: 1 }).unwrap();
        let got = m.run(&read("demo.u8"), &read("obs.u8")).unwrap();
        assert_eq!(got.len(), want.len());
        let diff = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(
            diff <= 1e-5,
            "{}: tract differs from onnxruntime by {diff}",
            dir.display()
        );
    }
}

#[test]
fn two_threads_give_the_bits_of_one() {
    for (dir, model) in goldens() {
        let read = |name: &str| std::fs::read(dir.join(name)).unwrap();
        let (demo, obs) = (read("demo.u8"), read("obs.u8"));
        let run = |threads| {
            let mut m = Model::load(&model, LoadOptions { threads }).unwrap();
            m.run(&demo, &obs).unwrap()
        };
        assert_eq!(run(2), run(1), "{}", dir.display());
    }
}

#[test]
fn recorded_sessions_replay_bit_for_bit() {
    for (dir, model) in goldens() {
        for (file, with_model) in [("episode.awdarec", true), ("oracle.awdarec", false)] {
            let mut cmd = Process::new(BIN);
            cmd.arg("replay").arg(dir.join(file));
            if with_model {
                cmd.arg("--model").arg(&model);
            }
            let out = cmd.output().unwrap();
            let text = String::from_utf8_lossy(&out.stdout).into_owned()
                + &String::from_utf8_lossy(&out.stderr);
            assert!(
                out.status.success() && text.contains("identical"),
                "{}/{file}: {text}",
                dir.display()
            );
        }
    }
}

/// The golden model episode with its recorded plan's first coordinate moved by `by`
/// metres, written to a scratch file.
fn with_recorded_plan_moved(dir: &Path, by: f32) -> PathBuf {
    let (header, mut entries) =
        record::read(std::fs::File::open(dir.join("episode.awdarec")).unwrap()).unwrap();
    let plan = entries
        .iter_mut()
        .filter(|e| e.dir == Dir::Out)
        .find(|e| matches!(decode_frame(&mut e.bytes.clone()), Ok(Message::Plan(_))))
        .expect("the golden episode sends a plan");
    let Ok(Message::Plan(mut report)) = decode_frame(&mut plan.bytes.clone()) else {
        unreachable!()
    };
    report.plan.waypoints[0].position[0] += by;
    let (mut scratch, mut out) = (vec![0u8; MAX_PAYLOAD_BYTES], vec![0u8; MAX_FRAME_BYTES]);
    let n = encode_frame(&Message::Plan(report), &mut scratch, &mut out).unwrap();
    plan.bytes = out[..n - 1].to_vec();
    let path = std::env::temp_dir().join(format!("awda-moved-plan-{}.awdarec", std::process::id()));
    let mut rec = Recorder::new(std::fs::File::create(&path).unwrap(), &header).unwrap();
    for e in &entries {
        rec.frame(e.dir, e.t_ms, &e.bytes).unwrap();
    }
    rec.flush().unwrap();
    path
}

#[test]
fn a_model_plan_beyond_the_tolerance_is_a_mismatch() {
    for (dir, model) in goldens() {
        let path = with_recorded_plan_moved(&dir, 100.0 * MODEL_TOLERANCE_M);
        let report = awda_run::replay::replay(&path, Some(&model)).unwrap();
        let _ = std::fs::remove_file(&path);
        let why = report.mismatch.expect("a plan 1 mm away must not replay");
        assert!(why.contains("outbound frame"), "{why}");
    }
}

/// The eval bridge's trace form: runs of (primitive, waypoint, status) with their first
/// command index and length.
fn trace(recording: &Path) -> Vec<serde_json::Value> {
    let (_, entries) = record::read(std::fs::File::open(recording).unwrap()).unwrap();
    let mut runs: Vec<(String, u8, String, usize, usize)> = vec![];
    let commands = entries
        .into_iter()
        .filter(|e| e.dir == Dir::Out)
        .filter_map(|mut e| match decode_frame(&mut e.bytes) {
            Ok(Message::Command(c)) => {
                Some((format!("{:?}", c.primitive), c.waypoint, status(c.status)))
            }
            _ => None,
        });
    for (i, key) in commands.enumerate() {
        match runs.last_mut() {
            Some(r) if (&r.0, r.1, &r.2) == (&key.0, key.1, &key.2) => r.4 += 1,
            _ => runs.push((key.0, key.1, key.2, i, 1)),
        }
    }
    runs.into_iter()
        .map(|(p, w, s, first, n)| serde_json::json!([p, w, s, first, n]))
        .collect()
}

/// The status as the bridge names it (`Holding:<reason>`).
fn status(s: Status) -> String {
    match s {
        Status::Holding(r) => format!("Holding:{r:?}"),
        other => format!("{other:?}"),
    }
}

#[test]
fn the_oracle_episode_keeps_its_primitive_trace() {
    for (dir, _) in goldens() {
        let stored: Vec<serde_json::Value> =
            serde_json::from_slice(&std::fs::read(dir.join("trace.json")).unwrap()).unwrap();
        assert_eq!(
            trace(&dir.join("oracle.awdarec")),
            stored,
            "{}",
            dir.display()
        );
        assert!(
            stored.iter().any(|r| r[0] == "Grasp"),
            "{}: the oracle episode must grasp",
            dir.display()
        );
    }
}
