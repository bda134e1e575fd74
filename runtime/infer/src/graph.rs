//! The graph's declared inputs and outputs, read from the ONNX proto or a typed model,
//! compared with the manifest.

use crate::error::InferError;
use awda_schema::manifest::{DType, TensorSpec};
use tract_core::prelude::*;
#[cfg(feature = "onnx")]
use tract_onnx::pb::tensor_shape_proto::dimension::Value as DimValue;
#[cfg(feature = "onnx")]
use tract_onnx::pb::type_proto::Value as TypeValue;
#[cfg(feature = "onnx")]
use tract_onnx::pb::{GraphProto, ValueInfoProto};

/// One declared tensor: name, element type (as text), shape (`None` for a symbolic
/// dimension).
#[derive(Clone, Debug, PartialEq)]
pub struct Declared {
    /// Name in the graph.
    pub name: String,
    /// `u8`, `f32`, or what the graph says.
    pub dtype: String,
    /// Dimensions; `None` where not a constant.
    pub shape: Vec<Option<i64>>,
}

fn dtype_name(d: DType) -> &'static str {
    match d {
        DType::U8 => "u8",
        DType::F32 => "f32",
    }
}

/// Declared inputs (initializers excluded) and outputs of an ONNX graph.
#[cfg(feature = "onnx")]
pub fn onnx_declared(g: &GraphProto) -> (Vec<Declared>, Vec<Declared>) {
    let init: std::collections::HashSet<&str> =
        g.initializer.iter().map(|t| t.name.as_str()).collect();
    let declared = |v: &ValueInfoProto| {
        let (dtype, shape) = match v.r#type.as_ref().and_then(|t| t.value.as_ref()) {
            Some(TypeValue::TensorType(t)) => {
                let dtype = match t.elem_type {
                    1 => "f32".to_string(),
                    2 => "u8".to_string(),
                    other => format!("onnx type {other}"),
                };
                let shape = t.shape.as_ref().map_or(Vec::new(), |s| {
                    s.dim
                        .iter()
                        .map(|d| match d.value {
                            Some(DimValue::DimValue(n)) => Some(n),
                            _ => None,
                        })
                        .collect()
                });
                (dtype, shape)
            }
            None => ("untyped".to_string(), Vec::new()),
        };
        Declared {
            name: v.name.clone(),
            dtype,
            shape,
        }
    };
    let inputs = g
        .input
        .iter()
        .filter(|v| !init.contains(v.name.as_str()))
        .map(declared)
        .collect();
    (inputs, g.output.iter().map(declared).collect())
}

/// Declared inputs and outputs of a typed (NNEF) model.
pub fn typed_declared(m: &TypedModel) -> TractResult<(Vec<Declared>, Vec<Declared>)> {
    let one = |outlet: OutletId| -> TractResult<Declared> {
        let fact = m.outlet_fact(outlet)?;
        let dtype = match fact.datum_type {
            DatumType::U8 => "u8".to_string(),
            DatumType::F32 => "f32".to_string(),
            other => format!("{other:?}"),
        };
        let shape = fact.shape.iter().map(|d| d.to_i64().ok()).collect();
        // After decluttering, an output's graph name survives as its outlet label.
        let name = m.outlet_label(outlet).unwrap_or(&m.node(outlet.node).name);
        Ok(Declared {
            name: name.to_string(),
            dtype,
            shape,
        })
    };
    let inputs = m
        .input_outlets()?
        .iter()
        .map(|&o| one(o))
        .collect::<TractResult<_>>()?;
    let outputs = m
        .output_outlets()?
        .iter()
        .map(|&o| one(o))
        .collect::<TractResult<_>>()?;
    Ok((inputs, outputs))
}

/// Requires the graph to declare exactly the manifest's tensors. Returns, for each
/// manifest tensor, its position in the graph's list.
pub fn match_specs(
    what: &str,
    declared: &[Declared],
    specs: &[TensorSpec],
) -> Result<Vec<usize>, InferError> {
    if declared.len() != specs.len() {
        let names: Vec<&str> = declared.iter().map(|d| d.name.as_str()).collect();
        return Err(InferError::Mismatch(format!(
            "graph has {} {what}s {names:?}, manifest lists {}",
            declared.len(),
            specs.len()
        )));
    }
    specs
        .iter()
        .map(|spec| {
            let i = declared
                .iter()
                .position(|d| d.name == spec.name.as_str())
                .ok_or_else(|| {
                    InferError::Mismatch(format!("graph has no {what} named `{}`", spec.name))
                })?;
            let d = &declared[i];
            if d.dtype != dtype_name(spec.dtype) {
                return Err(InferError::Mismatch(format!(
                    "{what} `{}` is {} in the graph, {} in the manifest",
                    spec.name,
                    d.dtype,
                    dtype_name(spec.dtype)
                )));
            }
            let want: Vec<Option<i64>> = spec.shape.iter().map(|&n| Some(n as i64)).collect();
            // A graph may leave shapes undeclared (tract infers them); a declared shape
            // must match, and a symbolic dimension is refused: the model must be static.
            if !d.shape.is_empty() && d.shape != want {
                return Err(InferError::Mismatch(format!(
                    "{what} `{}` has shape {:?} in the graph (None = symbolic), {:?} in the manifest",
                    spec.name,
                    d.shape,
                    spec.shape.as_slice()
                )));
            }
            Ok(i)
        })
        .collect()
}
