//! AWDA model loading and inference with tract.
//!
//! A model is an ONNX file (or a tract NNEF archive) with its [`Manifest`] beside it
//! (`<model>.manifest.json`, as `awda export` writes it) or in its ONNX metadata. The
//! graph is checked against the manifest (names, element types, static shapes, schema
//! version) before it is optimised, so a mismatched, truncated or foreign file is
//! refused with a message that says what is wrong. Inference runs once per episode.

pub mod error;
pub mod graph;
pub mod manifest;
pub mod model;
pub mod nnef;
pub mod profile;

pub use awda_schema::Manifest;
pub use error::InferError;
pub use manifest::{check_manifest, manifest_beside};
#[cfg(feature = "onnx")]
pub use model::convert_to_nnef;
pub use model::{LoadOptions, Model, PredictError};
pub use profile::OpTime;
