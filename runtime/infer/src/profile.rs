//! Where tract's time goes: per-operator totals over a few runs.

use crate::error::InferError;
use crate::model::Model;
use std::collections::HashMap;
use std::time::Instant;
use tract_core::ops::OpState;
use tract_core::plan::{eval, EvalContext};
use tract_core::prelude::*;

/// Time spent in one kind of operator.
#[derive(Clone, Debug, PartialEq)]
pub struct OpTime {
    /// Operator name (tract's).
    pub op: String,
    /// Total over all runs, microseconds.
    pub total_us: f64,
    /// Node evaluations counted.
    pub calls: usize,
}

impl Model {
    /// Runs `runs` times, timing every node; returns operators by total time, largest
    /// first.
    pub fn profile(
        &mut self,
        demo: &[u8],
        obs: &[u8],
        runs: usize,
    ) -> Result<Vec<OpTime>, InferError> {
        self.profile_by(demo, obs, runs, |node| node.op().name().to_string())
    }

    /// As [`Model::profile`], with the nodes grouped by `key` (an operator's name, a
    /// node's name, a layer's prefix) instead of by operator.
    pub fn profile_by(
        &mut self,
        demo: &[u8],
        obs: &[u8],
        runs: usize,
        key: impl Fn(&TypedNode) -> String + Sync,
    ) -> Result<Vec<OpTime>, InferError> {
        let inputs = self.inputs(demo, obs)?;
        let mut totals: HashMap<String, (f64, usize)> = HashMap::new();
        for _ in 0..runs {
            let mut timed = |ctx: &EvalContext,
                             st: Option<&mut (dyn OpState + 'static)>,
                             node: &TypedNode,
                             input: TVec<TValue>|
             -> TractResult<TVec<TValue>> {
                let start = Instant::now();
                let out = eval(ctx, st, node, input);
                let e = totals.entry(key(node)).or_default();
                e.0 += start.elapsed().as_secs_f64() * 1e6;
                e.1 += 1;
                out
            };
            let inputs = inputs.clone();
            self.with_state(move |state| state.run_plan_with_eval(inputs, &mut timed))
                .map_err(|e| InferError::Tract(format!("{e:#}")))?;
        }
        let mut ops: Vec<OpTime> = totals
            .into_iter()
            .map(|(op, (total_us, calls))| OpTime {
                op,
                total_us,
                calls,
            })
            .collect();
        ops.sort_by(|a, b| b.total_us.total_cmp(&a.total_us));
        Ok(ops)
    }
}
