//! From raw model output to an executable plan: back-projection, attribute
//! thresholding, the raise before each grasp, workspace clamping.

use crate::geometry::CameraModel;
use crate::safety::clamp_point;
use crate::table::{Transition, TransitionTable};
use awda_schema::limits::MAX_PLAN_WAYPOINTS;
use awda_schema::profile::Workspace;
use awda_schema::{AttributeMask, Plan, Waypoint};
use heapless::Vec;

/// Why a plan was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanError {
    /// No waypoints.
    Empty,
    /// More waypoints than [`MAX_PLAN_WAYPOINTS`] or more attributes than 8.
    TooLarge,
    /// The output length is not a multiple of `3 + k`.
    WrongShape,
    /// Waypoint `index` has a NaN or infinite coordinate or attribute.
    NonFinite {
        /// Offending waypoint.
        index: u8,
    },
    /// Waypoint `index` back-projects behind the camera (`w ≤ 0`).
    BehindCamera {
        /// Offending waypoint.
        index: u8,
    },
}

impl core::fmt::Display for PlanError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            PlanError::Empty => write!(f, "plan has no waypoints"),
            PlanError::TooLarge => write!(
                f,
                "plan exceeds {MAX_PLAN_WAYPOINTS} waypoints or 8 attributes"
            ),
            PlanError::WrongShape => write!(f, "model output is not n x (3 + k)"),
            PlanError::NonFinite { index } => write!(f, "waypoint {index} is not finite"),
            PlanError::BehindCamera { index } => {
                write!(f, "waypoint {index} is behind the camera (w <= 0)")
            }
        }
    }
}

/// Turns the model's `n x (3 + k)` output `(u, v, w, a_1..a_k)` into a robot-frame plan:
/// points through `M⁻¹`, attribute `i` on when `a_i > threshold`.
pub fn plan_from_output(
    raw: &[f32],
    k: usize,
    threshold: f32,
    camera: &CameraModel,
) -> Result<Plan, PlanError> {
    if k > 8 {
        return Err(PlanError::TooLarge);
    }
    let width = 3 + k;
    if raw.is_empty() {
        return Err(PlanError::Empty);
    }
    if !raw.len().is_multiple_of(width) {
        return Err(PlanError::WrongShape);
    }
    let mut plan = Plan::default();
    for (i, row) in raw.chunks_exact(width).enumerate() {
        let index = i.min(255) as u8;
        if !row.iter().all(|x| x.is_finite()) {
            return Err(PlanError::NonFinite { index });
        }
        let position = camera
            .back_project(row[0], row[1], row[2])
            .ok_or(PlanError::BehindCamera { index })?;
        let mut attributes = AttributeMask(0);
        for (j, &a) in row[3..].iter().enumerate() {
            attributes = attributes.with(j, a > threshold);
        }
        plan.waypoints
            .push(Waypoint {
                position,
                attributes,
            })
            .map_err(|_| PlanError::TooLarge)?;
    }
    Ok(plan)
}

/// A plan ready to execute.
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedPlan {
    /// Waypoints as they will be visited: raised where needed, clamped.
    pub plan: Plan,
    /// The transition that reaches each waypoint.
    pub transitions: Vec<Transition, MAX_PLAN_WAYPOINTS>,
    /// Bit `i`: waypoint `i` was clamped into the workspace.
    pub clamped: u16,
    /// Bit `i`: waypoint `i` was raised because a grasp follows it.
    pub raised: u16,
}

/// Chooses each waypoint's transition (the robot starts with every attribute off),
/// raises the waypoint before each grasp by `raise`, then clamps everything into the
/// workspace. Refuses empty or non-finite plans.
pub fn prepare_plan(
    plan: &Plan,
    table: &TransitionTable,
    raise: f32,
    workspace: &Workspace,
) -> Result<PreparedPlan, PlanError> {
    if plan.waypoints.is_empty() {
        return Err(PlanError::Empty);
    }
    if let Some(i) = plan
        .waypoints
        .iter()
        .position(|w| !w.position.iter().all(|x| x.is_finite()))
    {
        return Err(PlanError::NonFinite { index: i as u8 });
    }
    let mut out = PreparedPlan {
        plan: plan.clone(),
        transitions: Vec::new(),
        clamped: 0,
        raised: 0,
    };
    let mut before = AttributeMask(0);
    for (i, w) in plan.waypoints.iter().enumerate() {
        let t = table.lookup(before, w.attributes);
        // same capacity as the plan's waypoints
        let _ = out.transitions.push(t);
        // METHOD.md: the hand must arrive above the object; the authors raised only
        // the first grasp's predecessor, here every grasp's is raised.
        if t == Transition::Grasp && i > 0 && out.raised & (1 << (i - 1)) == 0 {
            out.plan.waypoints[i - 1].position[2] += raise;
            out.raised |= 1 << (i - 1);
        }
        before = w.attributes;
    }
    for (i, w) in out.plan.waypoints.iter_mut().enumerate() {
        let (p, changed) = clamp_point(w.position, workspace);
        w.position = p;
        if changed {
            out.clamped |= 1 << i;
        }
    }
    Ok(out)
}
