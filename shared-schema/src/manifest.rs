//! The model manifest: what a model file takes and gives, stored beside it as JSON and
//! in its ONNX metadata (key [`ONNX_METADATA_KEY`]). The runtime refuses a model whose
//! graph does not match it.

use crate::limits::{MAX_ATTRIBUTES, MAX_ID_LEN, MAX_NAME_LEN};
use heapless::{String, Vec};
use serde::{Deserialize, Serialize};

/// Version of the manifest layout.
pub const SCHEMA_VERSION: u16 = 1;
/// ONNX `metadata_props` key holding the manifest JSON.
pub const ONNX_METADATA_KEY: &str = "awda_manifest";
/// Most held-out task names listed in a data summary.
pub const MAX_HELDOUT_TASKS: usize = 8;

/// Element type of a tensor.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
pub enum DType {
    /// Unsigned 8-bit integers (images).
    #[serde(rename = "u8")]
    U8,
    /// 32-bit floats.
    #[serde(rename = "f32")]
    F32,
}

/// A named tensor with a static shape.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct TensorSpec {
    /// Graph input or output name.
    pub name: String<MAX_NAME_LEN>,
    /// Element type.
    pub dtype: DType,
    /// Static shape.
    pub shape: Vec<u32, 6>,
}

/// Per-channel normalisation applied inside the graph to `pixel / 255`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Normalisation {
    /// RGB mean.
    pub mean: [f32; 3],
    /// RGB standard deviation.
    pub std: [f32; 3],
}

/// Where the training data came from.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct DataSummary {
    /// Number of training tasks.
    pub tasks: u16,
    /// Task-driven (expert) trajectories used.
    pub trajectories: u32,
    /// Synthesized (TS) trajectories used.
    pub synthesized: u32,
    /// Tasks kept out of training.
    pub heldout_tasks: Vec<String<MAX_NAME_LEN>, MAX_HELDOUT_TASKS>,
}

/// Which waypoint's attributes the trained polyline's segments carry (the trainer's
/// `loss.attr_from`); it says where a grasp expects its object.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AttributeTiming {
    /// The segment into a waypoint carries that waypoint's attributes (the paper's): the
    /// object lies about half way along the segment into the first "on" waypoint.
    #[default]
    #[serde(rename = "end")]
    End,
    /// The segment out of a waypoint carries its attributes: the object is at the first
    /// "on" waypoint itself.
    #[serde(rename = "start")]
    Start,
}

/// Everything the runtime must know about a model file.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct Manifest {
    /// [`SCHEMA_VERSION`] of the writer.
    pub schema_version: u16,
    /// Model id, reported in `HelloAck`.
    pub model_id: String<MAX_ID_LEN>,
    /// Training preset (`quick`, `cpu`, `paper`, ...).
    pub preset: String<16>,
    /// Graph inputs: `demo` u8 `[1, T, H, W, 3]` and `obs` u8 `[1, H, W, 3]`.
    pub inputs: Vec<TensorSpec, 4>,
    /// Graph outputs: `waypoints` f32 `[1, 5, 3 + k]`.
    pub outputs: Vec<TensorSpec, 2>,
    /// Normalisation done inside the graph (informational).
    pub normalisation: Normalisation,
    /// Demo frames the model takes (T).
    pub frames: u16,
    /// Image height.
    pub height: u16,
    /// Image width.
    pub width: u16,
    /// Waypoint set sizes trained.
    pub waypoint_sets: Vec<u8, 8>,
    /// The set size the graph outputs.
    pub exported_set: u8,
    /// Attribute names, in output order.
    pub attributes: Vec<String<MAX_NAME_LEN>, MAX_ATTRIBUTES>,
    /// An attribute is on when its raw output exceeds this.
    pub attribute_threshold: f32,
    /// Third-person camera matrix `M` the model was trained with, row-major.
    pub camera: [[f64; 4]; 4],
    /// Hash of the resolved training configuration.
    pub config_hash: String<MAX_ID_LEN>,
    /// Training data summary.
    pub data: DataSummary,
    /// Attribute timing of the training targets; absent in older files (then `End`).
    #[serde(default)]
    pub attributes_from: AttributeTiming,
}
