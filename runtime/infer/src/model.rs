//! Loading a model with tract, checking it, and running it once per episode.

use crate::error::InferError;
#[cfg(feature = "onnx")]
use crate::graph::onnx_declared;
use crate::graph::{match_specs, typed_declared};
use crate::manifest::{check_manifest, manifest_beside, parse_manifest};
use awda_core::{camera_differs, plan_from_output, CameraModel, PlanError};
#[cfg(feature = "onnx")]
use awda_schema::manifest::ONNX_METADATA_KEY;
use awda_schema::{CameraMatrix, Manifest, Plan};
use std::path::{Path, PathBuf};
use tract_core::prelude::*;
#[cfg(feature = "onnx")]
use tract_onnx::prelude::InferenceModelExt;
#[cfg(feature = "onnx")]
use tract_onnx_opl::WithOnnx;

/// How to load a model.
#[derive(Clone, Copy, Debug)]
pub struct LoadOptions {
    /// Threads for tract's matrix products (1 = single-threaded).
    pub threads: usize,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self { threads: 1 }
    }
}

/// A checked, optimised model ready to run.
pub struct Model {
    path: PathBuf,
    manifest: Manifest,
    state: TypedSimpleState,
    /// Position of `demo` and `obs` among the graph's inputs.
    slots: [usize; 2],
    /// tract's thread pool when it has more than one thread (see [`Model::with_state`]).
    #[cfg(feature = "threads")]
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
}

impl Model {
    /// Loads `path`: an ONNX file, or a tract NNEF archive (`.nnef.tgz`, `.nnef.tar` or
    /// a folder) whose manifest must lie beside it.
    pub fn load(path: &Path, opts: LoadOptions) -> Result<Self, InferError> {
        if !path.exists() {
            return Err(InferError::Io(
                path.to_path_buf(),
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            ));
        }
        #[cfg(feature = "threads")]
        let pool = thread_pool(opts.threads)?;
        #[cfg(not(feature = "threads"))]
        thread_pool(opts.threads)?;
        let name = path.to_string_lossy();
        let (manifest, typed, slots) =
            if name.ends_with(".nnef.tgz") || name.ends_with(".nnef.tar") || path.is_dir() {
                load_nnef(path)?
            } else {
                load_onnx(path)?
            };
        let plan = typed
            .into_optimized()
            .and_then(|m| m.into_runnable())
            .map_err(|e| InferError::Tract(format!("{e:#}")))?;
        let state =
            TypedSimpleState::new(&plan).map_err(|e| InferError::Tract(format!("{e:#}")))?;
        Ok(Self {
            path: path.to_path_buf(),
            manifest,
            state,
            slots,
            #[cfg(feature = "threads")]
            pool,
        })
    }

    /// The model's manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// Where it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes of one demo stack `[T, H, W, 3]` and of one observation `[H, W, 3]`.
    pub fn input_sizes(&self) -> (usize, usize) {
        let m = &self.manifest;
        let frame = m.height as usize * m.width as usize * 3;
        (frame * m.frames as usize, frame)
    }

    /// The graph's input tensors for `demo` and `obs`, in graph order.
    pub(crate) fn inputs(&self, demo: &[u8], obs: &[u8]) -> Result<TVec<TValue>, InferError> {
        let (demo_len, obs_len) = self.input_sizes();
        if demo.len() != demo_len || obs.len() != obs_len {
            return Err(InferError::BadInput(format!(
                "demo {} bytes (want {demo_len}), obs {} bytes (want {obs_len})",
                demo.len(),
                obs.len()
            )));
        }
        let m = &self.manifest;
        let (t, h, w) = (m.frames as usize, m.height as usize, m.width as usize);
        let tensor = |shape: &[usize], data: &[u8]| {
            Tensor::from_shape::<u8>(shape, data).map_err(|e| InferError::Tract(format!("{e:#}")))
        };
        let mut inputs: TVec<TValue> = tvec![TValue::from(Tensor::default()); 2];
        inputs[self.slots[0]] = tensor(&[1, t, h, w, 3], demo)?.into();
        inputs[self.slots[1]] = tensor(&[1, h, w, 3], obs)?.into();
        Ok(inputs)
    }

    /// Runs `f` on the tract state: inside this model's thread pool when it has one,
    /// with the pool as tract's executor for that run only. So the calling thread is one
    /// of the pool's workers; called from outside, the pool's threads spin beside the
    /// caller while it evaluates every operator between two products, three threads on
    /// two cores, and tract ran slower at two threads than at one (docs/BENCHMARKS.md,
    /// session 44). Models loaded with other thread counts do not change it.
    pub(crate) fn with_state<R: Send>(
        &mut self,
        f: impl FnOnce(&mut TypedSimpleState) -> R + Send,
    ) -> R {
        let state = &mut self.state;
        #[cfg(feature = "threads")]
        if let Some(pool) = &self.pool {
            use tract_linalg::multithread::{multithread_tract_scope, Executor};
            let executor = Executor::MultiThread(pool.clone());
            return pool.install(move || multithread_tract_scope(executor, || f(state)));
        }
        f(state)
    }

    /// Runs the graph on `demo` (T frames, H x W x 3 each, concatenated) and `obs`;
    /// returns the raw `waypoints` output, row-major `[n, 3 + k]`.
    pub fn run(&mut self, demo: &[u8], obs: &[u8]) -> Result<Vec<f32>, InferError> {
        let inputs = self.inputs(demo, obs)?;
        let out = self
            .with_state(move |state| state.run(inputs))
            .map_err(|e| InferError::Tract(format!("{e:#}")))?;
        let m = &self.manifest;
        let view = out[0]
            .to_plain_array_view::<f32>()
            .map_err(|e| InferError::Tract(format!("{e:#}")))?;
        let want = [1, m.exported_set as usize, 3 + m.attributes.len()];
        if view.shape() != want {
            return Err(InferError::Mismatch(format!(
                "output shape {:?}, manifest says {want:?}",
                view.shape()
            )));
        }
        Ok(view.iter().copied().collect())
    }

    /// Runs the model and back-projects its waypoints through the robot's camera.
    /// The second value is true when that camera differs from the trained one.
    pub fn predict(
        &mut self,
        demo: &[u8],
        obs: &[u8],
        camera: &CameraMatrix,
    ) -> Result<(Plan, bool), PredictError> {
        let raw = self.run(demo, obs).map_err(PredictError::Model)?;
        let cam = CameraModel::new(camera).ok_or(PredictError::Camera)?;
        let m = &self.manifest;
        let plan = plan_from_output(&raw, m.attributes.len(), m.attribute_threshold, &cam)
            .map_err(PredictError::Plan)?;
        Ok((plan, camera_differs(camera, &m.camera)))
    }
}

/// Why a prediction failed.
#[derive(Debug)]
pub enum PredictError {
    /// The model failed.
    Model(InferError),
    /// The robot's camera matrix is singular or not finite.
    Camera,
    /// The output does not make a plan.
    Plan(PlanError),
}

impl std::fmt::Display for PredictError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PredictError::Model(e) => write!(f, "{e}"),
            PredictError::Camera => write!(f, "camera matrix is singular or not finite"),
            PredictError::Plan(e) => write!(f, "model output refused: {e}"),
        }
    }
}

impl std::error::Error for PredictError {}

/// The pool of a model's runs when it has more than one thread (tract's default executor,
/// used outside [`Model::with_state`], stays single-threaded).
#[cfg(feature = "threads")]
fn thread_pool(threads: usize) -> Result<Option<std::sync::Arc<rayon::ThreadPool>>, InferError> {
    if threads <= 1 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("tract-{i}"))
        .build()
        .map(|pool| Some(std::sync::Arc::new(pool)))
        .map_err(|e| InferError::Tract(format!("a {threads}-thread pool: {e}")))
}

/// Without rayon tract runs on the calling thread only: more is refused, not ignored.
#[cfg(not(feature = "threads"))]
fn thread_pool(threads: usize) -> Result<(), InferError> {
    match threads {
        0 | 1 => Ok(()),
        n => Err(InferError::SingleThreaded(n)),
    }
}

type Loaded = (Manifest, TypedModel, [usize; 2]);

/// `TensorProto.DataLocation.EXTERNAL` of the ONNX protobuf.
#[cfg(feature = "onnx")]
const EXTERNAL_DATA: i32 = 1;

/// A build without the ONNX reader (the deploy build) takes NNEF archives only.
#[cfg(not(feature = "onnx"))]
fn load_onnx(path: &Path) -> Result<Loaded, InferError> {
    Err(InferError::NotAModel(
        path.to_path_buf(),
        "this awda-run reads tract NNEF archives only (.nnef.tar): convert the ONNX file once \
         with a full build, `awda-run convert MODEL.onnx MODEL.nnef.tar`"
            .into(),
    ))
}

#[cfg(feature = "onnx")]
fn load_onnx(path: &Path) -> Result<Loaded, InferError> {
    let onnx = tract_onnx::onnx();
    let proto = onnx
        .proto_model_for_path(path)
        .map_err(|e| InferError::NotAModel(path.to_path_buf(), format!("{e:#}")))?;
    let graph = proto.graph.as_ref().ok_or_else(|| {
        InferError::NotAModel(path.to_path_buf(), "the file holds no ONNX graph".into())
    })?;
    // Told apart before tract parses the graph, whose own messages would read as a
    // corrupt file or a manifest mismatch.
    let external = graph
        .initializer
        .iter()
        .filter(|t| t.data_location == Some(EXTERNAL_DATA) || !t.external_data.is_empty())
        .count();
    if external > 0 {
        return Err(InferError::ExternalData(path.to_path_buf(), external));
    }
    let mut unsupported: Vec<String> = graph
        .node
        .iter()
        .filter(|n| !onnx.op_register.0.contains_key(&n.op_type))
        .map(|n| n.op_type.clone())
        .collect();
    if !unsupported.is_empty() {
        unsupported.sort();
        unsupported.dedup();
        return Err(InferError::Unsupported(path.to_path_buf(), unsupported));
    }
    let embedded = proto
        .metadata_props
        .iter()
        .find(|p| p.key == ONNX_METADATA_KEY)
        .map(|p| parse_manifest(&p.value))
        .transpose()?;
    let beside = manifest_beside(path)
        .map(|p| {
            std::fs::read_to_string(&p)
                .map_err(|e| InferError::Io(p.clone(), e))
                .and_then(|t| parse_manifest(&t))
        })
        .transpose()?;
    let manifest = match (beside, embedded) {
        (Some(b), Some(e)) if b != e => {
            return Err(InferError::Mismatch(
                "the manifest beside the model differs from the one in its metadata".into(),
            ))
        }
        (Some(m), _) | (None, Some(m)) => m,
        (None, None) => return Err(InferError::NoManifest(path.to_path_buf())),
    };
    check_manifest(&manifest)?;
    let (inputs, outputs) = onnx_declared(graph);
    let slots = match_specs("input", &inputs, &manifest.inputs)?;
    match_specs("output", &outputs, &manifest.outputs)?;
    let mut model = onnx
        .model_for_proto_model(&proto)
        .map_err(|e| InferError::NotAModel(path.to_path_buf(), format!("{e:#}")))?;
    // Pin the inputs to the manifest's static shapes: tract then needs no inference of
    // symbolic dimensions, and a graph that disagrees fails here, not mid-episode.
    for (spec, &slot) in manifest.inputs.iter().zip(slots.iter()) {
        let shape: Vec<usize> = spec.shape.iter().map(|&n| n as usize).collect();
        model = model
            .with_input_fact(slot, u8::fact(shape).into())
            .map_err(|e| InferError::Tract(format!("{e:#}")))?;
    }
    let typed = model
        .into_typed()
        .map_err(|e| InferError::Mismatch(format!("graph does not type-check: {e:#}")))?;
    let slots = [
        slots[index_of(&manifest, "demo")],
        slots[index_of(&manifest, "obs")],
    ];
    Ok((manifest, typed, slots))
}

fn load_nnef(path: &Path) -> Result<Loaded, InferError> {
    let manifest_path =
        manifest_beside(path).ok_or_else(|| InferError::NoManifest(path.to_path_buf()))?;
    let text =
        std::fs::read_to_string(&manifest_path).map_err(|e| InferError::Io(manifest_path, e))?;
    let manifest = parse_manifest(&text)?;
    check_manifest(&manifest)?;
    let typed =
        read_nnef(path).map_err(|e| InferError::NotAModel(path.to_path_buf(), format!("{e:#}")))?;
    let (inputs, outputs) =
        typed_declared(&typed).map_err(|e| InferError::Tract(format!("{e:#}")))?;
    let slots = match_specs("input", &inputs, &manifest.inputs)?;
    match_specs("output", &outputs, &manifest.outputs)?;
    let slots = [
        slots[index_of(&manifest, "demo")],
        slots[index_of(&manifest, "obs")],
    ];
    Ok((manifest, typed, slots))
}

/// An NNEF archive or folder, read by the runtime's own reader ([`crate::nnef`]), which
/// knows the operators `awda-run convert` writes for the project's models. A compressed
/// archive (`.nnef.tgz`) goes to tract's full reader, which only a build with the ONNX
/// reader has.
fn read_nnef(path: &Path) -> TractResult<TypedModel> {
    if !path.to_string_lossy().ends_with(".nnef.tgz") {
        return crate::nnef::read(path);
    }
    #[cfg(feature = "onnx")]
    return tract_nnef::nnef().with_onnx().model_for_path(path);
    #[cfg(not(feature = "onnx"))]
    tract_core::internal::bail!(
        "this awda-run reads uncompressed archives only: unpack it, or convert the ONNX \
         model with `awda-run convert MODEL.onnx MODEL.nnef.tar`"
    )
}

/// Index of a named input in the (checked) manifest.
fn index_of(m: &Manifest, name: &str) -> usize {
    m.inputs
        .iter()
        .position(|s| s.name.as_str() == name)
        .unwrap_or(0)
}

/// Converts an ONNX model to a tract NNEF archive (`.nnef.tar`) with its manifest
/// beside it, so a deployed runtime needs only tract's NNEF reader.
#[cfg(feature = "onnx")]
pub fn convert_to_nnef(onnx: &Path, out: &Path) -> Result<(), InferError> {
    let (manifest, typed, _) = load_onnx(onnx)?;
    let typed = typed
        .into_decluttered()
        .map_err(|e| InferError::Tract(format!("{e:#}")))?;
    let file = std::fs::File::create(out).map_err(|e| InferError::Io(out.to_path_buf(), e))?;
    tract_nnef::nnef()
        .with_onnx()
        .write_to_tar_with_config(&typed, file, false, true)
        .map_err(|e| InferError::Tract(format!("{e:#}")))?;
    let mut beside = out.as_os_str().to_owned();
    beside.push(".manifest.json");
    let text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| InferError::BadManifest(e.to_string()))?;
    std::fs::write(PathBuf::from(&beside), text + "\n")
        .map_err(|e| InferError::Io(beside.into(), e))
}

#[cfg(all(test, feature = "threads", feature = "onnx"))]
mod tests {
    use super::*;

    fn tiny() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/models/tiny-random.onnx")
    }

    #[test]
    fn a_run_on_several_threads_is_one_of_the_pools_workers() {
        use tract_linalg::multithread::current_executor_threads;
        let inside = |threads| {
            let mut m = Model::load(&tiny(), LoadOptions { threads }).unwrap();
            m.with_state(|_| (rayon::current_thread_index(), current_executor_threads()))
        };
        let two = inside(2);
        assert_eq!(inside(1), (None, 1), "one thread: the caller's own");
        assert!(two.0.is_some(), "two threads: on one of the pool's workers");
        assert_eq!(two.1, 2, "with the pool as tract's executor");
        assert_eq!(
            current_executor_threads(),
            1,
            "outside a run, tract stays single"
        );
    }
}
