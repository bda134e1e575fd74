//! The runtime's own NNEF reader against tract-nnef's, on the archives `convert_to_nnef`
//! writes for the test model and both shipped models: the same outputs, bit for bit,
//! after tract's optimisation; and clear refusals of damaged archives.

use awda_infer::{convert_to_nnef, nnef, InferError, LoadOptions, Model};
use std::path::{Path, PathBuf};
use tract_nnef::prelude::*;
use tract_onnx_opl::WithOnnx;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("awda-nnef-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Inputs of every declared shape, filled from a fixed xorshift sequence.
fn inputs(m: &TypedModel) -> TVec<TValue> {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 32) as u8
    };
    m.input_outlets()
        .unwrap()
        .iter()
        .map(|&o| {
            let fact = m.outlet_fact(o).unwrap();
            let shape: Vec<usize> = fact.shape.as_concrete().unwrap().into();
            let n = shape.iter().product::<usize>();
            let data: Vec<u8> = (0..n).map(|_| next()).collect();
            tract_ndarray::ArrayD::from_shape_vec(shape, data)
                .unwrap()
                .into_tvalue()
        })
        .collect()
}

fn run(m: TypedModel) -> Vec<Vec<u32>> {
    let x = inputs(&m);
    let plan = m.into_optimized().unwrap().into_runnable().unwrap();
    plan.run(x)
        .unwrap()
        .iter()
        .map(|t| {
            t.to_plain_array_view::<f32>()
                .unwrap()
                .iter()
                .map(|v| v.to_bits())
                .collect()
        })
        .collect()
}

fn same_as_tract(onnx: &Path, name: &str) {
    let dir = scratch(name);
    let tar = dir.join("m.nnef.tar");
    convert_to_nnef(onnx, &tar).unwrap();
    let ours = nnef::read(&tar).unwrap();
    let theirs = tract_nnef::nnef().with_onnx().model_for_path(&tar).unwrap();
    let (a, b) = (run(ours), run(theirs));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!(!x.is_empty());
        assert_eq!(x, y, "{name}: outputs differ");
    }
    // the unpacked folder reads the same
    let unpacked = dir.join("unpacked");
    std::fs::create_dir_all(&unpacked).unwrap();
    tar::Archive::new(std::fs::File::open(&tar).unwrap())
        .unpack(&unpacked)
        .unwrap();
    assert_eq!(run(nnef::read(&unpacked).unwrap()), b);
}

#[test]
fn reads_the_test_model_as_tract_does() {
    same_as_tract(&root().join("tests/models/tiny-random.onnx"), "tiny");
}

#[test]
fn reads_the_shipped_meta_world_model_as_tract_does() {
    same_as_tract(&root().join("models/metaworld-cpu.onnx"), "metaworld");
}

#[test]
fn reads_the_shipped_pick_place_model_as_tract_does() {
    same_as_tract(&root().join("models/pick-place-cpu.onnx"), "pick-place");
}

fn refusal(path: &Path) -> String {
    match Model::load(path, LoadOptions::default()) {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => {
            assert!(matches!(e, InferError::NotAModel(..)), "{e}");
            e.to_string()
        }
    }
}

#[test]
fn damaged_archives_are_refused_with_a_reason() {
    let dir = scratch("damaged");
    let good = dir.join("good.nnef.tar");
    convert_to_nnef(&root().join("tests/models/tiny-random.onnx"), &good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let manifest = std::fs::read(dir.join("good.nnef.tar.manifest.json")).unwrap();
    let write = |name: &str, data: &[u8]| {
        let p = dir.join(format!("{name}.nnef.tar"));
        std::fs::write(&p, data).unwrap();
        std::fs::write(
            dir.join(format!("{name}.nnef.tar.manifest.json")),
            &manifest,
        )
        .unwrap();
        p
    };
    let cut = refusal(&write("cut", &bytes[..bytes.len() * 2 / 3]));
    assert!(
        cut.contains("truncated") || cut.contains("tensor") || cut.contains("graph"),
        "{cut}"
    );
    let msg = refusal(&write("empty", b""));
    assert!(msg.contains("no graph.nnef"), "{msg}");

    // an operator the reader does not know is named
    let unpacked = dir.join("foreign.nnef");
    std::fs::create_dir_all(&unpacked).unwrap();
    tar::Archive::new(&bytes[..]).unpack(&unpacked).unwrap();
    let graph = unpacked.join("graph.nnef");
    let text = std::fs::read_to_string(&graph).unwrap();
    let first = text
        .find("conv(")
        .expect("the test model has a convolution");
    std::fs::write(
        &graph,
        format!("{}deconv({}", &text[..first], &text[first + 5..]),
    )
    .unwrap();
    let e = nnef::read(&unpacked).unwrap_err().to_string();
    let e = format!("{e:#}");
    assert!(e.contains("wiring"), "{e}");
    let deep = format!("{:#}", nnef::read(&unpacked).unwrap_err());
    assert!(
        deep.contains("`deconv` is not one this deploy reader knows"),
        "{deep}"
    );
}

/// Every number of the test model's graph text, replaced in turn by values a damaged or
/// hostile file might hold, is read, optimised and run, or refused: never a panic.
#[test]
fn edited_numbers_are_refused_or_read_never_a_panic() {
    let dir = scratch("edited");
    let tar = dir.join("m.nnef.tar");
    convert_to_nnef(&root().join("tests/models/tiny-random.onnx"), &tar).unwrap();
    let unpacked = dir.join("m.nnef");
    std::fs::create_dir_all(&unpacked).unwrap();
    tar::Archive::new(std::fs::File::open(&tar).unwrap())
        .unpack(&unpacked)
        .unwrap();
    let graph = unpacked.join("graph.nnef");
    let text = std::fs::read_to_string(&graph).unwrap();
    let body = text.find("graph network").unwrap();
    // the integers of the body (axes, shapes, strides, padding), not the float constants
    let bytes = text.as_bytes();
    let numbers: Vec<(usize, usize)> = (body..bytes.len())
        .filter(|&i| {
            bytes[i].is_ascii_digit()
                && !bytes[i - 1].is_ascii_alphanumeric()
                && bytes[i - 1] != b'.'
                && bytes[i - 1] != b'_'
        })
        .map(|i| {
            (
                i,
                i + bytes[i..].iter().take_while(|b| b.is_ascii_digit()).count(),
            )
        })
        .filter(|&(_, j)| bytes[j] != b'.' && bytes[j] != b'e')
        .collect();
    assert!(numbers.len() > 50, "{} integers", numbers.len());
    let (mut read, mut refused) = (0, 0);
    for &(i, j) in &numbers {
        for v in ["-7", "0", "5", "100000"] {
            std::fs::write(&graph, format!("{}{v}{}", &text[..i], &text[j..])).unwrap();
            match nnef::read(&unpacked).and_then(|m| m.into_optimized()) {
                Ok(m) => {
                    read += 1;
                    let _ = m.into_runnable().and_then(|p| p.run(inputs(p.model())));
                }
                Err(_) => refused += 1,
            }
        }
    }
    assert!(refused > 0 && read > 0, "read {read}, refused {refused}");
}
