//! The tract model path: equality with onnxruntime on a stored input, plans from the
//! output, NNEF round trip, and refusal of corrupt, mismatched or foreign files.
//!
//! The model is `tests/models/tiny-random.onnx`, written with its golden input and
//! onnxruntime's output by `tests/models/make_test_model.py`.

use awda_infer::{convert_to_nnef, InferError, LoadOptions, Model};
use awda_schema::CameraMatrix;
use prost::Message;
use std::path::{Path, PathBuf};

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/models")
}

fn tiny() -> PathBuf {
    models().join("tiny-random.onnx")
}

fn golden() -> (Vec<u8>, Vec<u8>, Vec<f32>) {
    let read = |ext: &str| std::fs::read(models().join(format!("tiny-random.{ext}"))).unwrap();
    let out = read("waypoints.f32")
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    (read("demo.u8"), read("obs.u8"), out)
}

/// A fresh scratch folder for one test, inside the build's target folder (emptied by
/// the next run, not left in the system's temp folder).
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("awda-infer-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn tract_matches_onnxruntime_on_the_stored_input() {
    let (demo, obs, want) = golden();
    for threads in [1, 2] {
        let mut m = Model::load(&tiny(), LoadOptions { threads }).unwrap();
        let got = m.run(&demo, &obs).unwrap();
        let d = max_diff(&got, &want);
        assert!(d <= 1e-5, "threads {threads}: max difference {d}");
        // a second run on the reused state gives the same bits
        assert_eq!(m.run(&demo, &obs).unwrap(), got);
    }
}

#[test]
fn prediction_is_a_plan_in_the_robot_frame() {
    let (demo, obs, _) = golden();
    let mut m = Model::load(&tiny(), LoadOptions::default()).unwrap();
    let mut cam = [[0.0f32; 4]; 4];
    for (r, row) in m.manifest().camera.iter().enumerate() {
        for (c, &x) in row.iter().enumerate() {
            cam[r][c] = x as f32;
        }
    }
    let (plan, differs) = m.predict(&demo, &obs, &CameraMatrix(cam)).unwrap();
    assert!(!differs);
    assert_eq!(plan.waypoints.len(), 5);
    for w in &plan.waypoints {
        // the test model keeps w in [0.6, 1] under a camera 1 m above the table
        assert!((-0.01..0.41).contains(&w.position[2]), "{w:?}");
    }
    cam[0][3] += 0.1;
    assert!(
        m.predict(&demo, &obs, &CameraMatrix(cam)).unwrap().1,
        "moved camera noticed"
    );
    let err = m.run(&demo[1..], &obs).unwrap_err();
    assert!(matches!(err, InferError::BadInput(_)), "{err}");
}

#[test]
fn nnef_round_trip_gives_the_same_output() {
    let dir = scratch("nnef");
    let out = dir.join("tiny.nnef.tar");
    convert_to_nnef(&tiny(), &out).unwrap();
    let (demo, obs, want) = golden();
    let mut m = Model::load(&out, LoadOptions::default()).unwrap();
    assert!(max_diff(&m.run(&demo, &obs).unwrap(), &want) <= 1e-5);
}

fn refusal(path: &Path) -> String {
    match Model::load(path, LoadOptions::default()) {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn corrupt_truncated_and_foreign_files_are_refused() {
    let dir = scratch("corrupt");
    let bytes = std::fs::read(tiny()).unwrap();
    let truncated = dir.join("truncated.onnx");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let msg = refusal(&truncated);
    assert!(msg.contains("not a readable ONNX/NNEF model"), "{msg}");

    let garbage = dir.join("garbage.onnx");
    std::fs::write(
        &garbage,
        b"\x08\x07this is not a protobuf model at all\xff\xff",
    )
    .unwrap();
    let msg = refusal(&garbage);
    assert!(
        msg.contains("not a readable") || msg.contains("no ONNX graph"),
        "{msg}"
    );

    let empty = dir.join("empty.onnx");
    std::fs::write(&empty, b"").unwrap();
    assert!(refusal(&empty).contains("no ONNX graph"));

    let msg = refusal(&dir.join("missing.onnx"));
    assert!(msg.contains("no such file"), "{msg}");
}

/// The tiny model with its metadata rewritten by `edit` (None removes it).
fn with_metadata(name: &str, edit: impl Fn(&str) -> Option<String>) -> PathBuf {
    let dir = scratch(name);
    let mut proto =
        tract_onnx::pb::ModelProto::decode(std::fs::read(tiny()).unwrap().as_slice()).unwrap();
    let text = proto.metadata_props[0].value.clone();
    proto.metadata_props.clear();
    if let Some(t) = edit(&text) {
        proto
            .metadata_props
            .push(tract_onnx::pb::StringStringEntryProto {
                key: "awda_manifest".into(),
                value: t,
            });
    }
    let path = dir.join("model.onnx");
    std::fs::write(&path, proto.encode_to_vec()).unwrap();
    path
}

#[test]
fn models_without_or_with_a_mismatched_manifest_are_refused() {
    let msg = refusal(&with_metadata("nometa", |_| None));
    assert!(msg.contains("no manifest"), "{msg}");

    let msg = refusal(&with_metadata("schema", |t| {
        Some(t.replace("\"schema_version\": 1", "\"schema_version\": 9"))
    }));
    assert!(msg.contains("schema version 9"), "{msg}");

    // a manifest that claims 8 frames for a graph that takes 4
    let msg = refusal(&with_metadata("frames", |t| {
        Some(
            t.replace("[\n        1,\n        4,", "[\n        1,\n        8,")
                .replace("\"frames\": 4", "\"frames\": 8"),
        )
    }));
    assert!(msg.contains("does not match its manifest"), "{msg}");
    assert!(msg.contains("demo"), "{msg}");

    // inconsistent manifest: 2 attributes listed, output has room for 1
    let msg = refusal(&with_metadata("attrs", |t| {
        Some(t.replace(
            "\"object_in_gripper\"",
            "\"object_in_gripper\", \"pressing\"",
        ))
    }));
    assert!(msg.contains("waypoints"), "{msg}");

    // an input renamed in the manifest
    let msg = refusal(&with_metadata("names", |t| {
        Some(t.replace("\"obs\"", "\"image\""))
    }));
    assert!(msg.contains("obs") || msg.contains("image"), "{msg}");

    // not JSON
    let msg = refusal(&with_metadata("json", |_| Some("{ nope".into())));
    assert!(msg.starts_with("manifest:"), "{msg}");

    // a manifest beside the model that disagrees with the embedded one
    let path = with_metadata("beside", |t| Some(t.to_string()));
    let text = std::fs::read_to_string(models().join("tiny-random.onnx.manifest.json")).unwrap();
    std::fs::write(
        format!("{}.manifest.json", path.display()),
        text.replace("tiny-random", "another-model"),
    )
    .unwrap();
    let msg = refusal(&path);
    assert!(msg.contains("differs"), "{msg}");
}

/// The tiny model with its protobuf changed by `edit`, written into a scratch folder.
fn edited(name: &str, edit: impl Fn(&mut tract_onnx::pb::ModelProto, &Path)) -> PathBuf {
    let dir = scratch(name);
    let mut proto =
        tract_onnx::pb::ModelProto::decode(std::fs::read(tiny()).unwrap().as_slice()).unwrap();
    edit(&mut proto, &dir);
    let path = dir.join("model.onnx");
    std::fs::write(&path, proto.encode_to_vec()).unwrap();
    path
}

#[test]
fn an_unsupported_operator_is_named_as_such() {
    let path = edited("unsupported", |p, _| {
        let graph = p.graph.as_mut().unwrap();
        graph.node[1].op_type = "NoSuchOperator".into();
    });
    let msg = refusal(&path);
    assert!(
        msg.contains("does not implement") && msg.contains("NoSuchOperator"),
        "{msg}"
    );
    assert!(!msg.contains("does not match its manifest"), "{msg}");
}

#[test]
fn weights_in_external_data_are_refused_with_their_own_reason() {
    let path = edited("external", |p, dir| {
        let graph = p.graph.as_mut().unwrap();
        let t = graph
            .initializer
            .iter_mut()
            .find(|t| !t.raw_data.is_empty())
            .expect("an initializer with raw data");
        std::fs::write(dir.join("weights.bin"), &t.raw_data).unwrap();
        let len = t.raw_data.len();
        t.raw_data.clear();
        t.data_location = Some(1);
        for (key, value) in [
            ("location", "weights.bin".to_string()),
            ("offset", "0".to_string()),
            ("length", len.to_string()),
        ] {
            t.external_data
                .push(tract_onnx::pb::StringStringEntryProto {
                    key: key.into(),
                    value,
                });
        }
    });
    let msg = refusal(&path);
    assert!(msg.contains("external data"), "{msg}");
    assert!(!msg.contains("truncated, corrupt"), "{msg}");
}
