//! The NNEF reader of the deploy build: the NNEF standard operators plus the five
//! `tract_core` extensions that awda's converted networks declare.
//!
//! tract's own `tract_core` registry holds a loader and a dumper for every tract-core
//! operator (FFT, scan, einsum, scatter, top-k, ...), so link-time optimisation keeps all
//! of them, and rustfft with them, in any binary that can read NNEF. This registry has
//! loaders only, for `tract_core_external`, `_cast`, `_broadcast`, `_downsample` and
//! `_resize`; the rest of each operator's code is dropped at link time. An archive that
//! names another `tract_core` operator fails to load with tract's "unknown" error.

use tract_nnef::internal::*;
use tract_nnef::tract_core::ops::array::MultiBroadcastTo;
use tract_nnef::tract_core::ops::cast::Cast;
use tract_nnef::tract_core::ops::nn::resize::{CoordTransformer, Interpolator, Nearest, Resize};
use tract_nnef::tract_core::ops::Downsample;

/// The reader: NNEF's standard library and operators, this module's `tract_core`, and
/// the two resource loaders an archive of ours holds (`graph.nnef`, `.dat` tensors).
pub(crate) fn reader() -> Nnef {
    Nnef {
        stdlib: tract_nnef::framework::stdlib(),
        registries: vec![tract_nnef::ops::tract_nnef(), registry()],
        resource_loaders: vec![GraphNnefLoader.into_boxed(), DatLoader.into_boxed()],
        allow_extended_identifier_syntax: false,
        extern_all_constants: false,
    }
}

fn registry() -> Registry {
    let mut r = Registry::new("tract_core");
    let any = [("output", TypeName::Any.tensor())];
    let out = [("output", TypeName::Scalar.tensor())];
    let input = || TypeName::Scalar.tensor().named("input");
    r.register_primitive(
        "tract_core_external",
        &[
            TypeName::String.named("datum_type"),
            TypeName::Integer.array().named("shape"),
        ],
        &any,
        external,
    );
    r.register_primitive(
        "tract_core_cast",
        &[input(), TypeName::String.named("to")],
        &out,
        cast,
    );
    r.register_primitive(
        "tract_core_broadcast",
        &[input(), TypeName::Integer.array().named("shape")],
        &out,
        broadcast,
    );
    r.register_primitive(
        "tract_core_downsample",
        &[
            input(),
            TypeName::Integer.named("axis"),
            TypeName::Integer.named("stride"),
            TypeName::Integer.named("modulo").default(0),
        ],
        &out,
        downsample,
    );
    r.register_primitive(
        "tract_core_resize",
        &[
            input(),
            TypeName::Scalar.tensor().named("scales").default(false),
            TypeName::Scalar.tensor().named("sizes").default(false),
            TypeName::String
                .named("coord_transformer")
                .default("half_pixel"),
            TypeName::String.named("interpolator").default("nearest"),
            TypeName::String.named("nearest_mode").default("floor"),
        ],
        &out,
        resize,
    );
    r
}

/// A graph input of a fixed type and shape (quantised archives are not ours).
fn external(b: &mut ModelBuilder, call: &ResolvedInvocation) -> TractResult<Value> {
    let shape: TVec<TDim> = b.allowing_new_symbols(|b| call.named_arg_as(b, "shape"))?;
    let dt: DatumType = call.named_arg_as::<String>(b, "datum_type")?.parse()?;
    Ok(Value::Wire(b.model.add_source("", dt.fact(&*shape))?))
}

fn cast(b: &mut ModelBuilder, call: &ResolvedInvocation) -> TractResult<Value> {
    let input = call.named_arg_as(b, "input")?;
    let to: DatumType = call.named_arg_as::<String>(b, "to")?.parse()?;
    b.wire(Cast { to }, &[input])
}

fn broadcast(b: &mut ModelBuilder, call: &ResolvedInvocation) -> TractResult<Value> {
    let input = call.named_arg_as(b, "input")?;
    let shape: TVec<TDim> = b.allowing_new_symbols(|b| call.named_arg_as(b, "shape"))?;
    b.wire(
        MultiBroadcastTo {
            shape: shape.into(),
        },
        &[input],
    )
}

fn downsample(b: &mut ModelBuilder, call: &ResolvedInvocation) -> TractResult<Value> {
    let input = call.named_arg_as(b, "input")?;
    let op = Downsample {
        axis: call.named_arg_as(b, "axis")?,
        stride: call.named_arg_as::<i64>(b, "stride")? as isize,
        modulo: call.named_arg_as(b, "modulo")?,
    };
    b.wire(op, &[input])
}

/// Resize by a second input: its `scales` or its `sizes`, exactly one of them.
fn resize(b: &mut ModelBuilder, call: &ResolvedInvocation) -> TractResult<Value> {
    let input = call.named_arg_as(b, "input")?;
    let scales = call.optional_named_arg_as::<OutletId>(b, "scales")?;
    let sizes = call.optional_named_arg_as::<OutletId>(b, "sizes")?;
    let (by, scales_at, sizes_at) = match (scales, sizes) {
        (Some(s), None) => (s, Some(1), None),
        (None, Some(s)) => (s, None, Some(1)),
        _ => bail!("tract_core_resize takes exactly one of scales and sizes"),
    };
    let text = |b: &mut ModelBuilder, name: &str| call.named_arg_as::<String>(b, name);
    let op = Resize {
        coord_transformer: CoordTransformer::parse(&text(b, "coord_transformer")?)?,
        interpolator: Interpolator::parse(&text(b, "interpolator")?)?,
        nearest: Nearest::parse(&text(b, "nearest_mode")?)?,
        optional_scales_input: scales_at,
        optional_sizes_input: sizes_at,
    };
    b.wire(op, &[input, by])
}

#[cfg(all(test, feature = "onnx"))]
mod tests {
    use super::*;
    use std::path::{Path, PathBuf};

    /// Runs a model read from `archive` by `nnef` on fixed u8 inputs of its own shapes.
    fn outputs(nnef: &Nnef, archive: &Path) -> Vec<Vec<f32>> {
        let typed = nnef.model_for_path(archive).unwrap();
        let inputs: TVec<TValue> = typed
            .input_outlets()
            .unwrap()
            .iter()
            .map(|&o| {
                let fact = typed.outlet_fact(o).unwrap();
                let shape: Vec<usize> = fact.shape.as_concrete().unwrap().to_vec();
                let n: usize = shape.iter().product();
                let bytes: Vec<u8> = (0..n).map(|i| (i * 37 % 251) as u8).collect();
                Tensor::from_shape(&shape, &bytes).unwrap().into()
            })
            .collect();
        let plan = typed.into_optimized().unwrap().into_runnable().unwrap();
        plan.run(inputs)
            .unwrap()
            .iter()
            .map(|t| {
                t.to_plain_array_view::<f32>()
                    .unwrap()
                    .iter()
                    .copied()
                    .collect()
            })
            .collect()
    }

    /// Both shipped networks read with the five operators give tract's full reader's
    /// outputs exactly, so the deploy build serves the same plans.
    #[test]
    fn the_shipped_models_read_as_with_every_operator() {
        let dir = std::env::temp_dir().join(format!("awda-deploy-ops-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let full = tract_nnef::nnef();
        for name in ["metaworld-cpu", "pick-place-cpu"] {
            let archive: PathBuf = dir.join(format!("{name}.nnef.tar"));
            crate::convert_to_nnef(&models.join(format!("{name}.onnx")), &archive).unwrap();
            let want = outputs(&full, &archive);
            assert!(!want.is_empty() && want[0].iter().all(|x| x.is_finite()));
            assert_eq!(outputs(&reader(), &archive), want, "{name}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_operator_left_out_is_refused() {
        let graph = "version 1.0;\nextension tract_registry tract_core;\n\
            graph g(x) -> (y) {\n  x = tract_core_external(shape = [4], datum_type = \"F32\");\n  \
            y = tract_core_cumsum(x, axis = 0, exclusive = false, reverse = false);\n}\n";
        let proto = tract_nnef::ast::parse::parse_document(graph).unwrap();
        let model = tract_nnef::ProtoModel {
            doc: proto,
            tensors: Default::default(),
            quantization: None,
            resources: Default::default(),
        };
        assert!(tract_nnef::nnef().model_for_proto_model(&model).is_ok());
        let e = reader().model_for_proto_model(&model).unwrap_err();
        assert!(format!("{e:#}").contains("tract_core_cumsum"), "{e:#}");
    }
}
