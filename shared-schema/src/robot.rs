//! Robot state, actions, and what the runtime reports about its primitives.

use crate::geometry::Vec3;
use serde::{Deserialize, Serialize};

/// What the robot reports each control step.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct RobotState {
    /// Control step counter since episode start.
    pub step: u32,
    /// Tool centre point (fingertip centre) in the robot frame, metres.
    pub tcp: Vec3,
    /// Gripper opening, 0 (closed) to 1 (fully open).
    pub gripper: f32,
}

/// A normalised 4-DOF action: end-effector delta and gripper command, each in [-1, 1].
///
/// The robot profile says how many metres one unit of `delta` is and which gripper
/// values open and close.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct Action {
    /// Tool-centre-point displacement command, normalised.
    pub delta: Vec3,
    /// Gripper command: the profile's close value closes, its open value opens.
    pub gripper: f32,
}

/// The motor primitive that produced a command.
///
/// `Press` is reserved for a "pressing" attribute; the table of primitives in the
/// runtime is indexed by (attributes before, attributes after).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Primitive {
    /// No motion: hold position, gripper unchanged.
    #[default]
    Hold,
    /// Free-space straight-line move.
    Move,
    /// Depth-based grasp: hover, centre, descend, close, lift.
    Grasp,
    /// Move while holding an object.
    Carry,
    /// Open the gripper in place.
    Release,
    /// Push against a surface (for a "pressing" attribute).
    Press,
}

/// Why the runtime is holding still.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum HoldReason {
    /// No plan has been set for this episode.
    NoPlan,
    /// The last input was invalid (NaN, wrong size, missing depth).
    BadInput,
    /// Input stopped arriving in time.
    Watchdog,
    /// A primitive ran out of steps and was aborted.
    PrimitiveTimeout,
    /// Grasp localisation found no object.
    NoObject,
    /// An error was sent or received; holding until the next episode.
    Error,
    /// The episode reached the profile's step limit.
    StepLimit,
}

/// Where the runtime is in the plan.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// Executing the plan.
    Running,
    /// Every waypoint has been visited; holding.
    PlanComplete,
    /// Holding still (position held, gripper unchanged) for the given reason.
    Holding(HoldReason),
}
