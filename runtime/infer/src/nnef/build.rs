//! Wires a parsed graph into a tract `TypedModel`, operator by operator, with the
//! meaning NNEF and tract's converter give them. Only the operators that the project's
//! converted models use are known; any other is refused by name.

use super::syntax::{Call, Expr, Graph};
use std::collections::HashMap;
use tract_core::internal::*;
use tract_core::ops;
use tract_core::ops::array::{MultiBroadcastTo, Slice, TypedConcat};
use tract_core::ops::binary::{BinMiniOp, TypedBinOp};
use tract_core::ops::cast::cast;
use tract_core::ops::cnn::{Conv, KernelFormat, PaddingSpec, PoolSpec};
use tract_core::ops::downsample::Downsample;
use tract_core::ops::einsum::EinSum;
use tract_core::ops::element_wise::ElementWiseOp;
use tract_core::ops::konst::Const;
use tract_core::ops::nn::{
    CoordTransformer, DataFormat, Interpolator, Nearest, Reduce, Reducer, Resize, Softmax,
    SoftmaxKind,
};

/// The NNEF and tract-core operators this reader wires: those `awda-run convert` writes
/// for the project's models and for `tests/models/tiny-random.onnx`. Each one links its
/// kernels for every element type (a comparison costs ~100 kB of the deploy binary), so
/// none is here that no model uses.
pub const KNOWN: &[&str] = &[
    "tract_core_external",
    "variable",
    "tract_core_cast",
    "tract_core_broadcast",
    "tract_core_downsample",
    "tract_core_resize",
    "conv",
    "matmul",
    "reshape",
    "transpose",
    "squeeze",
    "unsqueeze",
    "slice",
    "concat",
    "softmax",
    "sum_reduce",
    "max_reduce",
    "add",
    "sub",
    "mul",
    "div",
    "min",
    "max",
    "gt",
    "sigmoid",
    "tanh",
    "neg",
    "recip",
    "sqrt",
    "square",
    "exp",
];

/// Builds the model; `tensors` maps a variable's label to its data.
pub fn build(graph: &Graph, tensors: &HashMap<String, Arc<Tensor>>) -> TractResult<TypedModel> {
    let mut b = Builder {
        model: TypedModel::default(),
        scope: HashMap::new(),
        tensors,
        name: String::new(),
        serial: 0,
    };
    for a in &graph.body {
        b.name = a.name.clone();
        let wire = b
            .value(&a.value)
            .with_context(|| format!("wiring `{}`", a.name))?;
        b.scope.insert(a.name.clone(), wire);
    }
    let outputs = graph
        .outputs
        .iter()
        .map(|n| b.lookup(n))
        .collect::<TractResult<TVec<_>>>()?;
    b.model.select_output_outlets(&outputs)?;
    for (o, n) in outputs.iter().zip(&graph.outputs) {
        b.model.set_outlet_label(*o, n.clone())?;
    }
    Ok(b.model)
}

struct Builder<'a> {
    model: TypedModel,
    scope: HashMap<String, OutletId>,
    tensors: &'a HashMap<String, Arc<Tensor>>,
    /// The assignment being wired: its nodes take this name with a serial number, a
    /// source takes it as it is (the manifest names the inputs).
    name: String,
    serial: usize,
}

/// An invocation's arguments, found by name or by position.
struct Args<'c> {
    call: &'c Call,
    params: &'static [&'static str],
}

fn args<'c>(call: &'c Call, params: &'static [&'static str]) -> Args<'c> {
    Args { call, params }
}

impl<'c> Args<'c> {
    fn get(&self, name: &str) -> Option<&'c Expr> {
        if let Some((_, e)) = self
            .call
            .args
            .iter()
            .find(|(n, _)| n.as_deref() == Some(name))
        {
            return Some(e);
        }
        let pos = self.params.iter().position(|p| *p == name)?;
        match self.call.args.get(pos) {
            Some((None, e)) => Some(e),
            _ => None,
        }
    }

    fn need(&self, name: &str) -> TractResult<&'c Expr> {
        self.get(name)
            .with_context(|| format!("`{}` needs its `{name}` argument", self.call.op))
    }
}

fn int(e: &Expr) -> TractResult<i64> {
    match e {
        Expr::Number(s) => s
            .parse()
            .with_context(|| format!("`{s}` is not an integer")),
        Expr::Tuple(t) if t.len() == 1 => int(&t[0]),
        other => bail!("expected an integer, found {other:?}"),
    }
}

fn ints(e: &Expr) -> TractResult<Vec<i64>> {
    match e {
        Expr::Array(items) => items.iter().map(int).collect(),
        other => bail!("expected an array of integers, found {other:?}"),
    }
}

/// A non-negative integer: an axis, a size, a stride.
fn index(e: &Expr) -> TractResult<usize> {
    let i = int(e)?;
    usize::try_from(i).with_context(|| format!("{i} is negative"))
}

fn usizes(e: &Expr) -> TractResult<TVec<usize>> {
    match e {
        Expr::Array(items) => items.iter().map(index).collect(),
        other => bail!("expected an array of integers, found {other:?}"),
    }
}

fn string(e: &Expr) -> TractResult<&str> {
    match e {
        Expr::Str(s) => Ok(s),
        other => bail!("expected a string, found {other:?}"),
    }
}

fn boolean(e: &Expr) -> TractResult<bool> {
    match e {
        Expr::Bool(b) => Ok(*b),
        other => bail!("expected true or false, found {other:?}"),
    }
}

/// A float literal in NNEF's sense: it has a point or an exponent.
fn is_float(s: &str) -> bool {
    s.contains(['.', 'e', 'E']) || s.ends_with("inf")
}

/// A literal (number or nested array of numbers) as a tensor: f32 where the numbers
/// are floats, i32 where they are integers, as tract reads them.
fn literal(e: &Expr) -> TractResult<Tensor> {
    match e {
        Expr::Number(s) if is_float(s) => Ok(tensor0(
            s.parse::<f32>()
                .with_context(|| format!("`{s}` is not a number"))?,
        )),
        Expr::Number(s) => Ok(tensor0(i32::try_from(int(e)?).with_context(|| s.clone())?)),
        Expr::Bool(b) => Ok(tensor0(*b)),
        Expr::Tuple(t) if t.len() == 1 => literal(&t[0]),
        Expr::Array(items) => {
            let mut parts = items
                .iter()
                .map(|i| {
                    let mut t = literal(i)?;
                    t.insert_axis(0)?;
                    Ok(t)
                })
                .collect::<TractResult<Vec<_>>>()?;
            ensure!(!parts.is_empty(), "an empty array literal");
            if parts
                .iter()
                .any(|t| t.datum_type() != parts[0].datum_type())
            {
                parts = parts
                    .into_iter()
                    .map(|t| Ok(t.cast_to::<f32>()?.into_owned()))
                    .collect::<TractResult<_>>()?;
            }
            Tensor::stack_tensors(0, &parts)
        }
        other => bail!("expected a literal, found {other:?}"),
    }
}

impl Builder<'_> {
    fn lookup(&self, name: &str) -> TractResult<OutletId> {
        self.scope
            .get(name)
            .copied()
            .with_context(|| format!("`{name}` is used before it is defined"))
    }

    fn node_name(&mut self) -> String {
        self.serial += 1;
        format!("{}.{}", self.name, self.serial)
    }

    fn wire(
        &mut self,
        op: impl Into<Box<dyn TypedOp>>,
        inputs: &[OutletId],
    ) -> TractResult<OutletId> {
        let name = self.node_name();
        Ok(self.model.wire_node(name, op, inputs)?[0])
    }

    fn konst(&mut self, t: Tensor) -> TractResult<OutletId> {
        self.wire(Const::new(t.into_arc_tensor())?, &[])
    }

    fn dt(&self, o: OutletId) -> TractResult<DatumType> {
        Ok(self.model.outlet_fact(o)?.datum_type)
    }

    fn shape(&self, o: OutletId) -> TractResult<TVec<TDim>> {
        Ok(self.model.outlet_fact(o)?.shape.to_tvec())
    }

    fn rank(&self, o: OutletId) -> TractResult<usize> {
        Ok(self.model.outlet_fact(o)?.rank())
    }

    /// Refuses axes outside `o`'s rank (tract would index past its shape).
    fn check_axes(&self, o: OutletId, axes: &[usize]) -> TractResult<()> {
        let rank = self.rank(o)?;
        match axes.iter().find(|&&a| a >= rank) {
            Some(a) => bail!("axis {a} of a rank-{rank} tensor"),
            None => Ok(()),
        }
    }

    fn cast_to(&mut self, o: OutletId, dt: DatumType) -> TractResult<OutletId> {
        if self.dt(o)? == dt {
            Ok(o)
        } else {
            self.wire(cast(dt), &[o])
        }
    }

    /// An expression as a wire: a name, a literal (a constant), or an invocation.
    fn value(&mut self, e: &Expr) -> TractResult<OutletId> {
        match e {
            Expr::Ident(n) => self.lookup(n),
            Expr::Call(c) => self.call(c),
            Expr::Tuple(t) if t.len() == 1 => self.value(&t[0]),
            Expr::Array(items)
                if items
                    .iter()
                    .any(|i| matches!(i, Expr::Ident(_) | Expr::Call(_))) =>
            {
                bail!("an array of wires is only taken by `concat`")
            }
            lit => {
                let t = literal(lit)?;
                self.konst(t)
            }
        }
    }

    fn call(&mut self, c: &Call) -> TractResult<OutletId> {
        let op = c.op.as_str();
        if let Some(bin) = binary(op) {
            return self.binary(c, bin);
        }
        if let Some(ew) = unary(op) {
            let a = args(c, &["x"]);
            let x = self.value(a.need("x")?)?;
            return self.wire(ew, &[x]);
        }
        match op {
            "tract_core_external" => self.external(c),
            "variable" => self.variable(c),
            "tract_core_cast" => self.cast(c),
            "tract_core_broadcast" => self.broadcast(c),
            "tract_core_downsample" => self.downsample(c),
            "tract_core_resize" => self.resize(c),
            "conv" => self.conv(c),
            "matmul" => self.matmul(c),
            "reshape" => self.reshape(c),
            "transpose" => self.transpose(c),
            "squeeze" | "unsqueeze" => self.squeeze(c),
            "slice" => self.slice(c),
            "concat" => self.concat(c),
            "softmax" => self.softmax(c),
            "sum_reduce" | "max_reduce" => self.reduce(c),
            _ => bail!(
                "operator `{op}` is not one this deploy reader knows ({}); load the model with \
                 a full build of awda-run",
                KNOWN.join(", ")
            ),
        }
    }

    fn external(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &[]);
        let shape = usizes(a.need("shape")?)?;
        let dt: DatumType = match a.get("datum_type") {
            Some(e) => string(e)?.parse()?,
            None => f32::datum_type(),
        };
        let name = self.name.clone();
        self.model.add_source(name, dt.fact(&*shape))
    }

    fn variable(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &[]);
        let label = string(a.need("label")?)?;
        let shape = usizes(a.need("shape")?)?;
        let t = self
            .tensors
            .get(label)
            .or_else(|| self.tensors.get(label.trim_start_matches('/')))
            .with_context(|| format!("the archive has no tensor file for `{label}`"))?
            .clone();
        ensure!(
            t.shape() == &*shape,
            "tensor `{label}` is {:?} in its file, {shape:?} in the graph",
            t.shape()
        );
        self.wire(Const::new(t)?, &[])
    }

    fn cast(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input"]);
        let x = self.value(a.need("input")?)?;
        let to: DatumType = string(a.need("to")?)?.parse()?;
        self.wire(cast(to), &[x])
    }

    fn broadcast(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input"]);
        let x = self.value(a.need("input")?)?;
        let shape: TVec<TDim> = ints(a.need("shape")?)?
            .into_iter()
            .map(TDim::from)
            .collect();
        self.wire(
            MultiBroadcastTo {
                shape: shape.into(),
            },
            &[x],
        )
    }

    fn downsample(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input"]);
        let x = self.value(a.need("input")?)?;
        let axis = index(a.need("axis")?)?;
        self.check_axes(x, &[axis])?;
        let stride = int(a.need("stride")?)? as isize;
        ensure!(stride != 0, "a downsampling stride of 0");
        let modulo = index(a.need("modulo")?)?;
        self.wire(
            Downsample {
                axis,
                stride,
                modulo,
            },
            &[x],
        )
    }

    fn resize(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input"]);
        let x = self.value(a.need("input")?)?;
        let (aux, scales, sizes) = match (a.get("scales"), a.get("sizes")) {
            (Some(s), None) => (s, Some(1), None),
            (None, Some(s)) => (s, None, Some(1)),
            _ => bail!("`tract_core_resize` needs either `scales` or `sizes`"),
        };
        let aux = self.value(aux)?;
        let op = Resize {
            coord_transformer: CoordTransformer::parse(string(a.need("coord_transformer")?)?)?,
            interpolator: Interpolator::parse(string(a.need("interpolator")?)?)?,
            nearest: Nearest::parse(string(a.need("nearest_mode")?)?)?,
            optional_scales_input: scales,
            optional_sizes_input: sizes,
        };
        self.wire(op, &[x, aux])
    }

    fn conv(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input", "filter", "bias"]);
        let x = self.value(a.need("input")?)?;
        let kernel = self.value(a.need("filter")?)?;
        let mut bias = match a.get("bias") {
            Some(e) => self.value(e)?,
            None => self.konst(tensor0(0f32))?,
        };
        // The bias goes in without its unit axes, in the input's type.
        while let Some(axis) = self.shape(bias)?.iter().rposition(|d| d.is_one()) {
            bias = self.wire(AxisOp::Rm(axis), &[bias])?;
        }
        let dt = self.dt(x)?;
        ensure!(
            dt.is_float(),
            "only float convolutions are read, this one takes {dt:?}"
        );
        bias = self.cast_to(bias, dt)?;
        let ks: TVec<usize> = self
            .model
            .outlet_fact(kernel)?
            .shape
            .as_concrete()
            .context("a kernel of unknown shape")?
            .into();
        let mut group = a.get("groups").map(index).transpose()?.unwrap_or(1);
        if group == 0 {
            group = ks[0];
        }
        let in_shape = self.shape(x)?;
        ensure!(
            ks.len() >= 3 && in_shape.len() == ks.len() && group > 0 && ks[0].is_multiple_of(group),
            "a convolution of a {in_shape:?} input by a {ks:?} kernel in {group} groups"
        );
        ensure!(
            in_shape[1] == (ks[1] * group).to_dim(),
            "convolution input has {} channels, its kernel {:?} with {group} groups",
            in_shape[1],
            ks
        );
        let list = |name: &str| -> TractResult<Option<TVec<usize>>> {
            Ok(a.get(name)
                .map(usizes)
                .transpose()?
                .filter(|v| !v.is_empty()))
        };
        let padding = match a.get("padding") {
            Some(Expr::Array(p)) if !p.is_empty() => {
                let pairs = p
                    .iter()
                    .map(|t| match t {
                        Expr::Tuple(v) if v.len() == 2 => Ok((index(&v[0])?, index(&v[1])?)),
                        other => bail!("a padding entry {other:?}, not a pair"),
                    })
                    .collect::<TractResult<Vec<_>>>()?;
                PaddingSpec::Explicit(
                    pairs.iter().map(|p| p.0).collect(),
                    pairs.iter().map(|p| p.1).collect(),
                )
            }
            _ => PaddingSpec::SameUpper,
        };
        if let Some(border) = a.get("border") {
            ensure!(
                string(border)? == "constant",
                "only `constant` borders are read"
            );
        }
        let (dilation, stride) = (list("dilation")?, list("stride")?);
        let spatial = ks.len() - 2;
        for v in [&dilation, &stride].into_iter().flatten() {
            ensure!(
                v.len() == spatial && !v.contains(&0),
                "a convolution's strides and dilations are {spatial} positive numbers, not {v:?}"
            );
        }
        if let PaddingSpec::Explicit(before, _) = &padding {
            ensure!(
                before.len() == spatial,
                "{} padding pairs for {spatial} axes",
                before.len()
            );
        }
        let spec = PoolSpec::new(
            DataFormat::NCHW,
            ks[2..].into(),
            padding,
            dilation,
            stride,
            ks[1] * group,
            ks[0],
        );
        self.wire(
            Conv::new(spec, KernelFormat::OIHW, group, None),
            &[x, kernel, bias],
        )
    }

    fn matmul(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["A", "B"]);
        let (x, y) = (self.value(a.need("A")?)?, self.value(a.need("B")?)?);
        let flag = |n: &str| {
            a.get(n)
                .map(boolean)
                .transpose()
                .map(|b| b.unwrap_or(false))
        };
        let rank = self.model.outlet_fact(x)?.rank();
        ensure!(
            rank >= 2 && rank == self.model.outlet_fact(y)?.rank(),
            "`matmul` of tensors of different ranks"
        );
        let axes =
            AxesMapping::for_numpy_matmul(rank, flag("transposeA")?, flag("transposeB")?, false)?;
        let dt = self.dt(x)?;
        self.wire(
            EinSum {
                axes,
                operating_dt: dt,
                q_params: None,
            },
            &[x, y],
        )
    }

    fn reshape(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input"]);
        let x = self.value(a.need("input")?)?;
        let shape = self.shape(x)?;
        let start = a.get("axis_start").map(index).transpose()?.unwrap_or(0);
        ensure!(
            start <= shape.len(),
            "`reshape` from axis {start} of a rank-{}",
            shape.len()
        );
        let count = a.get("axis_count").map(int).transpose()?.unwrap_or(-1);
        let count = if count < 0 {
            shape.len() - start
        } else {
            count as usize
        };
        ensure!(
            start + count <= shape.len(),
            "`reshape` of axes beyond the input's rank"
        );
        let from: TVec<TDim> = shape[start..start + count].into();
        let mut to: TVec<TDim> = ints(a.need("shape")?)?
            .into_iter()
            .map(TDim::from)
            .collect();
        for (i, d) in to.iter_mut().enumerate() {
            if *d == 0.to_dim() {
                *d = shape
                    .get(start + i)
                    .context("`reshape` with 0 past the input's rank")?
                    .clone();
            }
        }
        if let Some(pos) = to.iter().position(|d| *d == (-1).to_dim()) {
            let known: TDim = to.iter().filter(|d| **d != (-1).to_dim()).product();
            ensure!(known != 0.to_dim(), "`reshape` to a zero size beside a -1");
            let total: TDim = from.iter().product();
            to[pos] = total.maybe_div(&known)?.0;
        }
        self.wire(AxisOp::Reshape(start, from, to), &[x])
    }

    fn transpose(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input"]);
        let mut x = self.value(a.need("input")?)?;
        let perm = usizes(a.need("axes")?)?;
        let mut sorted = perm.clone();
        sorted.sort();
        ensure!(
            sorted.iter().copied().eq(0..self.rank(x)?),
            "`transpose` by {perm:?}, not a permutation of the input's axes"
        );
        for op in ops::change_axes::perm_to_ops(&perm) {
            x = self.wire(op, &[x])?;
        }
        Ok(x)
    }

    fn squeeze(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input"]);
        let mut x = self.value(a.need("input")?)?;
        let mut axes = usizes(a.need("axes")?)?;
        axes.sort();
        if c.op == "squeeze" {
            self.check_axes(x, &axes)?;
            for &axis in axes.iter().rev() {
                x = self.wire(AxisOp::Rm(axis), &[x])?;
            }
        } else {
            for &axis in &axes {
                x = self.wire(AxisOp::Add(axis), &[x])?;
            }
        }
        Ok(x)
    }

    fn slice(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input"]);
        let mut x = self.value(a.need("input")?)?;
        let axes = usizes(a.need("axes")?)?;
        let (begin, end) = (ints(a.need("begin")?)?, ints(a.need("end")?)?);
        let stride = match a.get("stride") {
            Some(e) => ints(e)?,
            None => vec![1; axes.len()],
        };
        ensure!(
            begin.len() == axes.len() && end.len() == axes.len() && stride.len() == axes.len(),
            "`slice` with axes, begins, ends and strides of different lengths"
        );
        ensure!(!stride.contains(&0), "a `slice` stride of 0");
        for (i, &axis) in axes.iter().enumerate() {
            let len = self
                .shape(x)?
                .get(axis)
                .context("`slice` past the input's rank")?
                .to_i64()
                .context("`slice` of a symbolic axis")?;
            // Negative begins count from the end; an end of 0 or less too ("up to the end").
            let b = begin[i].min(len);
            let b = if b < 0 { len + b } else { b }.clamp(0, len);
            let e = end[i].min(len);
            let e = if e <= 0 { len + e } else { e }.clamp(b, len);
            x = self.wire(Slice::new(axis, b as usize, e as usize), &[x])?;
            if stride[i] != 1 {
                x = self.wire(Downsample::new(axis, stride[i] as isize, 0), &[x])?;
            }
        }
        Ok(x)
    }

    fn concat(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["values"]);
        let axis = index(a.need("axis")?)?;
        let Expr::Array(items) = a.need("values")? else {
            bail!("`concat` takes an array of values");
        };
        let mut values = items
            .iter()
            .map(|i| self.value(i))
            .collect::<TractResult<Vec<_>>>()?;
        ensure!(!values.is_empty(), "`concat` of nothing");
        self.check_axes(values[0], &[axis])?;
        let dt = self.dt(values[0])?;
        for v in &mut values {
            *v = self.cast_to(*v, dt)?;
        }
        self.wire(TypedConcat::new(axis), &values)
    }

    fn softmax(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["x"]);
        let x = self.value(a.need("x")?)?;
        let axes = usizes(a.need("axes")?)?;
        self.check_axes(x, &axes)?;
        self.wire(
            Softmax {
                axes,
                quant_output_dt: None,
                kind: SoftmaxKind::default(),
            },
            &[x],
        )
    }

    fn reduce(&mut self, c: &Call) -> TractResult<OutletId> {
        let a = args(c, &["input"]);
        let x = self.value(a.need("input")?)?;
        let axes = usizes(a.need("axes")?)?;
        self.check_axes(x, &axes)?;
        let reducer = if c.op == "sum_reduce" {
            Reducer::Sum
        } else {
            Reducer::Max
        };
        let y = self.wire(Reduce::new(axes.clone(), reducer), &[x])?;
        let normalize = a.get("normalize").map(boolean).transpose()?;
        if reducer != Reducer::Sum || normalize != Some(true) {
            return Ok(y);
        }
        // A mean: the sum divided by how many items each output gathered.
        let shape = self.shape(x)?;
        let n: TDim = axes.iter().map(|&ax| shape[ax].clone()).product();
        let rank = self.model.outlet_fact(y)?.rank();
        let n = self.konst(tensor0(n).broadcast_into_rank(rank)?)?;
        let dt = self.dt(y)?;
        let n = self.wire(cast(dt), &[n])?;
        self.wire(ops::math::div(), &[y, n])
    }

    fn binary(&mut self, c: &Call, op: Box<dyn BinMiniOp>) -> TractResult<OutletId> {
        let a = args(c, &["x", "y"]);
        let (x, y) = (self.value(a.need("x")?)?, self.value(a.need("y")?)?);
        let dt = self.operating_dt(x, y, &*op)?;
        let (x, y) = (self.cast_to(x, dt)?, self.cast_to(y, dt)?);
        // NNEF broadcasts by aligning leading axes: the lower-ranked side gets trailing ones.
        let (rx, ry) = (
            self.model.outlet_fact(x)?.rank(),
            self.model.outlet_fact(y)?.rank(),
        );
        let mut wires = [x, y];
        for (w, r) in wires.iter_mut().zip([rx, ry]) {
            for axis in r..rx.max(ry) {
                *w = self.wire(AxisOp::Add(axis), &[*w])?;
            }
        }
        self.wire(TypedBinOp(op, None), &wires)
    }

    /// The type both operands are cast to: theirs when they agree, else the one that is
    /// not an inline constant (a literal's type is not to be trusted).
    fn operating_dt(&self, x: OutletId, y: OutletId, op: &dyn BinMiniOp) -> TractResult<DatumType> {
        let (fx, fy) = (self.model.outlet_fact(x)?, self.model.outlet_fact(y)?);
        let (dx, dy) = (fx.datum_type, fy.datum_type);
        let is_const = |o: OutletId| self.model.node(o.node).op_is::<Const>();
        Ok(
            if dx == dy
                && op
                    .operating_datum_type(dx, dy)
                    .map(|d| d == dx)
                    .unwrap_or(false)
            {
                dx
            } else if fx.konst.is_some() && fx.shape.volume().is_one() {
                dy
            } else if fy.konst.is_some() && fy.shape.volume().is_one() {
                dx
            } else if is_const(x) {
                dy
            } else if is_const(y) {
                dx
            } else {
                op.operating_datum_type(dx, dy)?
            },
        )
    }
}

fn binary(op: &str) -> Option<Box<dyn BinMiniOp>> {
    use ops::math::{Add, Div, Max, Min, Mul, Sub};
    Some(match op {
        "add" => Box::new(Add),
        "sub" => Box::new(Sub),
        "mul" => Box::new(Mul),
        "div" => Box::new(Div),
        "min" => Box::new(Min),
        "max" => Box::new(Max),
        "gt" => Box::new(ops::logic::CompGT),
        _ => return None,
    })
}

fn unary(op: &str) -> Option<ElementWiseOp> {
    use ops::math::{exp, neg, recip, sqrt, square, tanh};
    Some(match op {
        "sigmoid" => ops::nn::sigmoid(),
        "tanh" => tanh(),
        "neg" => neg(),
        "recip" => recip(),
        "sqrt" => sqrt(),
        "square" => square(),
        "exp" => exp(),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wire(op: &str) -> String {
        let graph = Graph {
            extensions: vec![],
            inputs: vec![],
            outputs: vec!["y".into()],
            body: vec![super::super::syntax::Assignment {
                name: "y".into(),
                value: Expr::Call(Call {
                    op: op.into(),
                    args: vec![],
                }),
            }],
        };
        format!("{:#}", build(&graph, &HashMap::new()).unwrap_err())
    }

    #[test]
    fn every_known_operator_is_wired_and_no_other() {
        for op in KNOWN {
            let e = wire(op);
            assert!(!e.contains("not one this deploy reader knows"), "{op}: {e}");
            assert!(e.contains("needs its"), "{op} without arguments: {e}");
        }
        assert!(wire("deconv").contains("`deconv` is not one this deploy reader knows"));
    }
}
