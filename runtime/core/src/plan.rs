//! From raw model output to an executable plan: back-projection, attribute
//! thresholding, the raise before each grasp, workspace clamping.

use crate::geometry::CameraModel;
use crate::safety::clamp_point;
use crate::table::{Transition, TransitionTable};
use awda_schema::limits::MAX_PLAN_WAYPOINTS;
use awda_schema::manifest::AttributeTiming;
use awda_schema::profile::Workspace;
use awda_schema::{AttributeMask, Plan, Vec3, Waypoint};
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
    /// Where the object of each waypoint's grasp is expected (the waypoint as planned,
    /// not raised, where no grasp reaches it); see [`grasp_point`].
    pub grasp_points: Vec<Vec3, MAX_PLAN_WAYPOINTS>,
}

impl PreparedPlan {
    /// Derives the grasp points again from the plan's positions as they are now, with
    /// the raise before each grasp taken off (for a replay that adopted a recording's
    /// positions; see `Executor::adopt_positions`).
    pub fn regrasp(&mut self, raise: f32, workspace: &Workspace, timing: AttributeTiming) {
        let at = |i: usize| {
            let mut p = self.plan.waypoints[i].position;
            if i < 16 && self.raised & (1 << i) != 0 {
                p[2] -= raise;
            }
            p
        };
        for i in 0..self.transitions.len().min(self.grasp_points.len()) {
            let object = expected_object(self.transitions[i], i, timing, at);
            self.grasp_points[i] = clamp_point(object, workspace).0;
        }
    }
}

/// Where a grasp that reaches waypoint `to` from waypoint `from` expects its object: in
/// x, y the middle of the segment, at the height of its lower end.
///
/// Plans are trained, and the oracle fitted, as polylines along which each attribute is
/// interpolated, so "object in gripper" turns on (crosses the threshold) half way along
/// the segment into the grasp's waypoint, not at it. Measured on oracle plans of 14
/// training tasks (docs/BENCHMARKS.md, session 28): the segment's middle lies 0.3-5.2 cm
/// (median over tasks 0.95) in the plane from where the expert's hold began, the waypoint
/// 0.2-9.7 cm (2.3). The lower end's height is the guess for a blind descent; with depth
/// the localiser gives the object's height.
pub fn grasp_point(from: Vec3, to: Vec3) -> Vec3 {
    [
        0.5 * (from[0] + to[0]),
        0.5 * (from[1] + to[1]),
        from[2].min(to[2]),
    ]
}

/// Where waypoint `i`'s object is expected, from the positions `at` gives: half way
/// into a grasp's waypoint for `End` timing ([`grasp_point`]), else the waypoint itself.
fn expected_object(
    t: Transition,
    i: usize,
    timing: AttributeTiming,
    at: impl Fn(usize) -> Vec3,
) -> Vec3 {
    match (t, i.checked_sub(1)) {
        (Transition::Grasp, Some(j)) if timing == AttributeTiming::End => grasp_point(at(j), at(i)),
        _ => at(i),
    }
}

/// How far the hand must rise from where it closed to the grasp's waypoint for the
/// closing to count as the grasp: the object came up with the hand. Measured on the
/// oracle plans of the 45 training tasks and the shipped model's plans for eight of them
/// (docs/BENCHMARKS.md, session 37): where moving the grasp back helped, the hand rose
/// 5.8-13 cm (peg-insert-side, hammer, box-close); where it hurt, it closed in the air
/// above the object (peg-unplug-side) or swept along the table closed (the model's
/// hand-insert plans).
pub const ROSE_WITH_THE_HAND: f32 = 0.05;

/// Moves each grasp back to where the hand first closed: when free moves with the hand
/// closed lead into a grasp, the expert closed on its object at the first of them, and
/// "object in gripper" turned on only later, as the object rose with the hand. The first
/// closed move becomes the grasp and the rest of the run carries. Left alone: a run from
/// the plan's first waypoint (no waypoint before it to come from above), and a run in
/// which the hand rises less than [`ROSE_WITH_THE_HAND`] to the grasp's waypoint. Such a
/// flat run of two or more moves runs with the hand open instead: closed, it took
/// sweep-into's cube early, the raise before the grasp lifted it and the grasp's hover
/// dropped it (held-out oracle 0.96 -> 0.98; docs/BENCHMARKS.md, session 38).
fn grasp_at_first_closing(t: &mut [Transition], waypoints: &[Waypoint]) {
    for i in 0..t.len() {
        if t[i] != Transition::Grasp {
            continue;
        }
        let mut j = i;
        while j > 0 && t[j - 1] == Transition::MoveClosed {
            j -= 1;
        }
        let z = |k: usize| waypoints[k].position[2];
        if j == i || j == 0 {
            continue;
        }
        if z(i) - z(j) < ROSE_WITH_THE_HAND {
            if i - j >= 2 {
                for x in &mut t[j..i] {
                    *x = Transition::Move;
                }
            }
            continue;
        }
        t[j] = Transition::Grasp;
        for x in &mut t[j + 1..=i] {
            *x = Transition::Carry;
        }
    }
}

/// Chooses each waypoint's transition (the robot starts with every attribute off),
/// raises the waypoint before each grasp by `raise`, then clamps everything into the
/// workspace. A grasp's object is expected where `timing` puts it: half way into the
/// grasp's waypoint ([`grasp_point`]) for `End`, at the waypoint for `Start`. Refuses
/// empty or non-finite plans.
pub fn prepare_plan(
    plan: &Plan,
    table: &TransitionTable,
    raise: f32,
    workspace: &Workspace,
    timing: AttributeTiming,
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
        grasp_points: Vec::new(),
    };
    let mut before = AttributeMask(0);
    for w in plan.waypoints.iter() {
        // same capacity as the plan's waypoints
        let _ = out.transitions.push(table.lookup(before, w.attributes));
        before = w.attributes;
    }
    grasp_at_first_closing(&mut out.transitions, &plan.waypoints);
    for i in 0..out.transitions.len() {
        let t = out.transitions[i];
        let object = expected_object(t, i, timing, |j| plan.waypoints[j].position);
        let _ = out.grasp_points.push(clamp_point(object, workspace).0);
        // METHOD.md: the hand must arrive above the object; the authors raised only
        // the first grasp's predecessor, here every grasp's is raised.
        if t == Transition::Grasp && i > 0 && out.raised & (1 << (i - 1)) == 0 {
            out.plan.waypoints[i - 1].position[2] += raise;
            out.raised |= 1 << (i - 1);
        }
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
