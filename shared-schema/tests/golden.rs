//! Golden vectors: the Rust side writes `tests/golden/schema/` and both Rust and Python
//! check that encoding each described message gives exactly the stored bytes and that
//! decoding the bytes gives the message back.
//!
//! Regenerate on purpose with `AWDA_WRITE_GOLDEN=1 cargo test -p awda-schema --test golden`;
//! an existing file that would change is refused unless `AWDA_OVERWRITE_GOLDEN=1`.

mod golden_messages;

use awda_schema::limits::*;
use awda_schema::manifest::{
    AttributeTiming, DType, DataSummary, Manifest, Normalisation, TensorSpec, SCHEMA_VERSION,
};
use awda_schema::*;
use golden_messages::golden_messages;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/schema")
}

fn encode(msg: &Message) -> Vec<u8> {
    let mut scratch = vec![0u8; MAX_PAYLOAD_BYTES];
    let mut out = vec![0u8; MAX_FRAME_BYTES];
    let n = encode_frame(msg, &mut scratch, &mut out).expect("encodes");
    out.truncate(n);
    out
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A value as `serde_json::to_string` writes it: f32 fields in their shortest form
/// (`to_value` would widen them to f64 digits).
fn as_written<T: serde::Serialize>(value: &T) -> Value {
    serde_json::from_str(&serde_json::to_string(value).unwrap()).unwrap()
}

/// The readable description of every message, with its frame in hex.
fn description() -> Value {
    let messages: Vec<Value> = golden_messages()
        .iter()
        .map(|(name, msg)| {
            json!({"name": name, "file": format!("{name}.frame"), "message": as_written(msg), "frame_hex": hex(&encode(msg))})
        })
        .collect();
    json!({
        "protocol_version": PROTOCOL_VERSION,
        "limits": {
            "max_attributes": MAX_ATTRIBUTES, "max_plan_waypoints": MAX_PLAN_WAYPOINTS,
            "max_rgb_pixels": MAX_RGB_PIXELS, "max_depth_pixels": MAX_DEPTH_PIXELS,
            "max_name_len": MAX_NAME_LEN, "max_id_len": MAX_ID_LEN, "max_text_len": MAX_TEXT_LEN,
            "max_token_len": MAX_TOKEN_LEN,
            "max_message_bytes": MAX_MESSAGE_BYTES, "max_payload_bytes": MAX_PAYLOAD_BYTES,
            "max_frame_bytes": MAX_FRAME_BYTES, "message_kinds": message::MESSAGE_KINDS,
        },
        "messages": messages,
    })
}

/// An example manifest covering every field.
fn manifest() -> Manifest {
    let spec = |name: &str, dtype, shape: &[u32]| TensorSpec {
        name: name.try_into().unwrap(),
        dtype,
        shape: shape.iter().copied().collect(),
    };
    Manifest {
        schema_version: SCHEMA_VERSION,
        model_id: "awda-metaworld-cpu-0123abcd".try_into().unwrap(),
        preset: "cpu".try_into().unwrap(),
        inputs: [
            spec("demo", DType::U8, &[1, 10, 112, 112, 3]),
            spec("obs", DType::U8, &[1, 112, 112, 3]),
        ]
        .into_iter()
        .collect(),
        outputs: [spec("waypoints", DType::F32, &[1, 5, 4])]
            .into_iter()
            .collect(),
        normalisation: Normalisation {
            mean: [0.485, 0.456, 0.406],
            std: [0.229, 0.224, 0.225],
        },
        frames: 10,
        height: 112,
        width: 112,
        waypoint_sets: [1, 2, 3, 4, 5].into_iter().collect(),
        exported_set: 5,
        attributes: ["object_in_gripper".try_into().unwrap()]
            .into_iter()
            .collect(),
        attribute_threshold: 0.1,
        camera: [
            [
                -1.8660254037844386,
                -1.8660254037844386,
                0.0,
                1.306_217_782_649_107,
            ],
            [0.3, -0.3, -2.2, 0.77],
            [-0.6, 0.6, -0.5, 1.4],
            [0.0, 0.0, 0.0, 1.0],
        ],
        config_hash: "9f2c1e7d5b3a".try_into().unwrap(),
        data: DataSummary {
            tasks: 45,
            trajectories: 4500,
            synthesized: 4500,
            heldout_tasks: [
                "button-press-v3",
                "pick-place-wall-v3",
                "window-open-v3",
                "door-unlock-v3",
                "sweep-into-v3",
            ]
            .iter()
            .map(|t| (*t).try_into().unwrap())
            .collect(),
        },
        attributes_from: AttributeTiming::End,
    }
}

fn profile() -> RobotProfile {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../profiles/metaworld-sawyer.toml"),
    )
    .expect("shipped profile");
    toml::from_str(&text).expect("shipped profile parses")
}

/// Every golden file and its expected content.
fn expected_files() -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = golden_messages()
        .iter()
        .map(|(name, msg)| (format!("{name}.frame"), encode(msg)))
        .collect();
    let pretty = |v: &Value| (serde_json::to_string_pretty(v).unwrap() + "\n").into_bytes();
    files.push(("messages.json".into(), pretty(&description())));
    files.push(("manifest.json".into(), pretty(&as_written(&manifest()))));
    files.push((
        "robot_profile.toml".into(),
        toml::to_string(&profile()).unwrap().into_bytes(),
    ));
    files
}

#[test]
fn golden_files_match() {
    let write = std::env::var_os("AWDA_WRITE_GOLDEN").is_some();
    let overwrite = std::env::var_os("AWDA_OVERWRITE_GOLDEN").is_some();
    std::fs::create_dir_all(dir()).unwrap();
    for (name, bytes) in expected_files() {
        let path = dir().join(&name);
        let stored = std::fs::read(&path).ok();
        if stored.as_deref() == Some(&bytes[..]) {
            continue;
        }
        match (write, stored.is_some(), overwrite) {
            (true, false, _) | (true, true, true) => std::fs::write(&path, &bytes).unwrap(),
            (true, true, false) => {
                panic!("{name} would change; set AWDA_OVERWRITE_GOLDEN=1 to replace it")
            }
            (false, _, _) => {
                panic!("{name} differs from what awda-schema produces (or is missing)")
            }
        }
    }
}

#[test]
fn stored_frames_decode_to_the_messages() {
    for (name, msg) in golden_messages() {
        let mut bytes = std::fs::read(dir().join(format!("{name}.frame"))).expect("golden frame");
        assert_eq!(decode_frame(&mut bytes).as_ref(), Ok(&msg), "{name}");
    }
}

#[test]
fn stored_manifest_and_profile_parse_to_the_examples() {
    let text = std::fs::read_to_string(dir().join("manifest.json")).unwrap();
    assert_eq!(serde_json::from_str::<Manifest>(&text).unwrap(), manifest());
    let text = std::fs::read_to_string(dir().join("robot_profile.toml")).unwrap();
    assert_eq!(toml::from_str::<RobotProfile>(&text).unwrap(), profile());
}

#[test]
fn profiles_older_than_the_support_and_retry_fields_load_with_the_defaults() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../profiles/metaworld-sawyer.toml"),
    )
    .unwrap();
    let old: String = text
        .lines()
        .filter(|l| {
            ![
                "support_fraction",
                "support_band",
                "max_component_fraction",
                "grasp_window",
                "surface_share",
                "local_step",
                "local_share",
                "finger_",
                "push_gain",
                "release_idle_steps",
                "retries",
                "slip_steps",
                "lift_speed",
                "stall_steps",
                "carry_speed",
            ]
            .iter()
            .any(|k| l.starts_with(k))
        })
        .map(|l| format!("{l}\n"))
        .collect();
    let p: RobotProfile = toml::from_str(&old).expect("an old profile still parses");
    assert_eq!(p.depth.support_fraction, 0.0);
    assert_eq!(p.depth.support_band, 0.01);
    assert_eq!(p.depth.max_component_fraction, 1.0);
    let d = &p.depth;
    assert_eq!(
        (d.local_step, d.local_share, d.finger_reach, d.finger_shift),
        (0.0, 0.0, [0.0; 2], 0.0),
        "the window's own fix, fingers not cleared: as before"
    );
    assert_eq!(
        p.gripper.release_idle_steps, 0,
        "held to the end: as before"
    );
    assert_eq!(
        (
            p.grasp.retries,
            p.grasp.slip_steps,
            p.grasp.lift_speed,
            p.grasp.stall_steps,
            p.grasp.carry_speed
        ),
        (0, 3, 0.0, 0, 0.0),
        "no retries: as before"
    );
    assert_eq!(
        p.depth.min_component_pixels,
        profile().depth.min_component_pixels
    );
}

#[test]
fn a_manifest_from_before_attributes_from_reads_as_the_papers_timing() {
    let mut older = as_written(&manifest());
    older.as_object_mut().unwrap().remove("attributes_from");
    let read: Manifest = serde_json::from_value(older).unwrap();
    assert_eq!(read.attributes_from, AttributeTiming::End);
    let mut start = as_written(&manifest());
    start["attributes_from"] = json!("start");
    let read: Manifest = serde_json::from_value(start).unwrap();
    assert_eq!(read.attributes_from, AttributeTiming::Start);
}
