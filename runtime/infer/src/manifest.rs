//! Finding a model's manifest and checking that it is self-consistent.

use crate::error::InferError;
use awda_schema::manifest::{DType, TensorSpec, SCHEMA_VERSION};
use awda_schema::Manifest;
use std::path::{Path, PathBuf};

/// Where a manifest beside `model` may be: `<model>.manifest.json` (what `awda export`
/// writes), then `<model stem>.manifest.json`.
pub fn manifest_beside(model: &Path) -> Option<PathBuf> {
    let mut beside = model.as_os_str().to_owned();
    beside.push(".manifest.json");
    let candidates = [PathBuf::from(beside), model.with_extension("manifest.json")];
    candidates.into_iter().find(|p| p.is_file())
}

/// Parses manifest JSON.
pub fn parse_manifest(text: &str) -> Result<Manifest, InferError> {
    serde_json::from_str(text).map_err(|e| InferError::BadManifest(e.to_string()))
}

/// Checks the manifest against DESIGN.md's model tensors: `demo` u8 `[1, T, H, W, 3]`,
/// `obs` u8 `[1, H, W, 3]`, `waypoints` f32 `[1, exported_set, 3 + k]`.
pub fn check_manifest(m: &Manifest) -> Result<(), InferError> {
    if m.schema_version != SCHEMA_VERSION {
        return Err(InferError::SchemaVersion {
            got: m.schema_version,
            want: SCHEMA_VERSION,
        });
    }
    let (t, h, w) = (m.frames as u32, m.height as u32, m.width as u32);
    let k = m.attributes.len() as u32;
    if t == 0 || h == 0 || w == 0 {
        return Err(InferError::BadManifest(format!(
            "frames {t}, height {h}, width {w} must be positive"
        )));
    }
    if t as usize > awda_core::sampling::MAX_MODEL_FRAMES {
        return Err(InferError::BadManifest(format!(
            "{t} frames, the runtime takes at most {}",
            awda_core::sampling::MAX_MODEL_FRAMES
        )));
    }
    if (h * w) as usize > awda_schema::limits::MAX_RGB_PIXELS {
        return Err(InferError::BadManifest(format!(
            "{w} x {h} images exceed the protocol's maximum"
        )));
    }
    let want = |name: &str, dtype: DType, shape: &[u32]| (name.to_string(), dtype, shape.to_vec());
    let inputs = [
        want("demo", DType::U8, &[1, t, h, w, 3]),
        want("obs", DType::U8, &[1, h, w, 3]),
    ];
    let outputs = [want(
        "waypoints",
        DType::F32,
        &[1, m.exported_set as u32, 3 + k],
    )];
    expect_specs("input", &m.inputs, &inputs)?;
    expect_specs("output", &m.outputs, &outputs)?;
    if !m.attribute_threshold.is_finite() {
        return Err(InferError::BadManifest(
            "attribute threshold is not finite".into(),
        ));
    }
    if !m.camera.iter().flatten().all(|x| x.is_finite()) {
        return Err(InferError::BadManifest(
            "camera matrix is not finite".into(),
        ));
    }
    Ok(())
}

fn expect_specs(
    what: &str,
    got: &[TensorSpec],
    want: &[(String, DType, Vec<u32>)],
) -> Result<(), InferError> {
    if got.len() != want.len() {
        return Err(InferError::BadManifest(format!(
            "{} {what}s listed, expected {}",
            got.len(),
            want.len()
        )));
    }
    for (name, dtype, shape) in want {
        let spec = got
            .iter()
            .find(|s| s.name.as_str() == name)
            .ok_or_else(|| InferError::BadManifest(format!("no {what} named `{name}`")))?;
        if spec.dtype != *dtype || spec.shape.as_slice() != shape.as_slice() {
            return Err(InferError::BadManifest(format!(
                "{what} `{name}` is {:?} {:?}, expected {dtype:?} {shape:?} (frames, height, width, attributes)",
                spec.dtype,
                spec.shape.as_slice()
            )));
        }
    }
    Ok(())
}
