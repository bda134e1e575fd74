//! What can go wrong when loading or running a model.

use std::fmt;
use std::path::PathBuf;

/// A model refused or failed, with enough detail to fix it.
#[derive(Debug)]
pub enum InferError {
    /// The file could not be read.
    Io(PathBuf, std::io::Error),
    /// The file is not a model tract can read (truncated, corrupt or foreign).
    NotAModel(PathBuf, String),
    /// Neither a manifest beside the model nor one in its metadata.
    NoManifest(PathBuf),
    /// The manifest does not parse or is inconsistent.
    BadManifest(String),
    /// The manifest's schema version is not this runtime's.
    SchemaVersion {
        /// Version in the manifest.
        got: u16,
        /// Version this runtime reads.
        want: u16,
    },
    /// The graph does not match its manifest.
    Mismatch(String),
    /// The graph uses operators this runtime's tract does not implement (listed).
    Unsupported(PathBuf, Vec<String>),
    /// This many tensors are stored as ONNX external data (the runtime loads one
    /// self-contained file).
    ExternalData(PathBuf, usize),
    /// Inputs given to [`crate::Model::run`] have the wrong size.
    BadInput(String),
    /// tract failed to optimise or run the graph.
    Tract(String),
    /// This many threads were asked of a build without the `threads` feature.
    SingleThreaded(usize),
}

impl fmt::Display for InferError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InferError::Io(p, e) => write!(f, "{}: {e}", p.display()),
            InferError::NotAModel(p, e) => write!(
                f,
                "{}: not a readable ONNX/NNEF model (truncated, corrupt or another format): {e}",
                p.display()
            ),
            InferError::NoManifest(p) => write!(
                f,
                "{}: no manifest (expected {}.manifest.json beside it or `awda_manifest` in its ONNX metadata)",
                p.display(),
                p.display()
            ),
            InferError::BadManifest(e) => write!(f, "manifest: {e}"),
            InferError::SchemaVersion { got, want } => {
                write!(f, "manifest schema version {got}, this runtime reads {want}")
            }
            InferError::Mismatch(e) => write!(f, "model does not match its manifest: {e}"),
            InferError::Unsupported(p, ops) => write!(
                f,
                "{}: uses operators this runtime does not implement: {}; export with ONNX opset 9 to 18 operators",
                p.display(),
                ops.join(", ")
            ),
            InferError::ExternalData(p, n) => write!(
                f,
                "{}: {n} weight tensors are stored as ONNX external data in other files; awda-run loads one self-contained .onnx (export again with the weights inside)",
                p.display()
            ),
            InferError::BadInput(e) => write!(f, "model input: {e}"),
            InferError::Tract(e) => write!(f, "tract: {e}"),
            InferError::SingleThreaded(n) => write!(
                f,
                "{n} inference threads asked, but this awda-run was built without the `threads` feature (the deploy build runs tract on 1 thread)"
            ),
        }
    }
}

impl std::error::Error for InferError {}
