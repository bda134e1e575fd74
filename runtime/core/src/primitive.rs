//! The running primitive: one enum over the state machines, one step function.

use crate::grasp::{Grasp, GraspConfig, GraspStep};
use crate::localise::{LocaliseError, ObjectFix};
use crate::motion::{capped, MoveStep, MoveTo};
use crate::release::{ReleaseStep, ReleaseThenMove};
use crate::table::Transition;
use awda_schema::profile::{
    ActionScale, DepthLimits, GraspGains, GripperProfile, MoveGains, SafetyLimits, Workspace,
};
use awda_schema::{Action, Primitive, RobotProfile, Vec3};

/// The profile numbers the core uses (all `Copy`, taken once at start-up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Action scaling.
    pub action: ActionScale,
    /// Gripper values.
    pub gripper: GripperProfile,
    /// Workspace box.
    pub workspace: Workspace,
    /// Move law.
    pub motion: MoveGains,
    /// Grasp numbers.
    pub grasp: GraspGains,
    /// Depth localisation limits.
    pub depth: DepthLimits,
    /// Watchdog and episode limits.
    pub safety: SafetyLimits,
}

impl Limits {
    /// The numbers of a profile.
    pub fn from_profile(p: &RobotProfile) -> Self {
        Self {
            action: p.action,
            gripper: p.gripper,
            workspace: p.workspace,
            motion: p.motion,
            grasp: p.grasp,
            depth: p.depth,
            safety: p.safety,
        }
    }

    /// What a grasp needs.
    pub fn grasp_config(&self) -> GraspConfig {
        GraspConfig {
            grasp: self.grasp,
            motion: self.motion,
            scale: self.action,
            gripper: self.gripper,
            workspace: self.workspace,
        }
    }

    /// The action scaling of a straight-line move with `hand`: a carry runs at most at
    /// the profile's `grasp.carry_speed` (0: the action's own limit).
    pub fn move_scale(&self, hand: Hand) -> ActionScale {
        match hand {
            Hand::Holding => capped(self.action, self.grasp.carry_speed),
            Hand::Open | Hand::Closed => self.action,
        }
    }

    /// The move law of a straight-line move with `hand`: a carry slowed by
    /// `grasp.carry_speed` gets its step cap raised by the same factor, so a long carry
    /// is not cut short for going slowly (sweep's 40 cm carry timed out at 100 steps).
    pub fn move_gains(&self, hand: Hand) -> MoveGains {
        let full = self.action.max_component;
        let speed = self.move_scale(hand).max_component;
        let mut gains = self.motion;
        if speed > 0.0 && speed < full {
            let steps = f32::from(gains.max_steps) * full / speed;
            gains.max_steps = steps.min(f32::from(u16::MAX)) as u16;
        }
        gains
    }

    /// The move law of a carry through its waypoint into a release on the move: the
    /// action's own speed limit, and a gain at which that speed still holds at the
    /// tolerance (`max_component / tolerance`), so the hand arrives at speed.
    pub fn through_move(&self) -> (MoveGains, ActionScale) {
        let mut gains = self.motion;
        if gains.tolerance > 0.0 {
            gains.gain = gains.gain.max(self.action.max_component / gains.tolerance);
        }
        (gains, self.action)
    }

    /// The gripper command for closed (true) or open.
    pub fn gripper_command(&self, close: bool) -> f32 {
        if close {
            self.gripper.close
        } else {
            self.gripper.open
        }
    }
}

/// The hand during a straight-line move.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hand {
    /// Open (a free move).
    Open,
    /// Closed on nothing, as for pushing or pulling with the fingertips.
    Closed,
    /// Closed on the grasped object (a carry: a slip is watched for).
    Holding,
}

impl Hand {
    fn closed(self) -> bool {
        self != Hand::Open
    }
}

/// A primitive in progress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Active {
    /// Straight-line move.
    Move {
        /// The move.
        mv: MoveTo,
        /// The hand while moving.
        hand: Hand,
        /// A carry into a release on the move: at full speed through its waypoint
        /// (see [`Active::start`]).
        through: bool,
        /// An open-hand move of a plan that grasps nothing: at `move.push_gain` (see
        /// [`Active::start`]).
        push: bool,
    },
    /// Grasp.
    Grasp(Grasp),
    /// Release then move.
    Release(ReleaseThenMove),
}

/// What one primitive step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// Apply this action.
    Act {
        /// The action.
        action: Action,
        /// Send depth with the next state.
        want_depth: bool,
    },
    /// The waypoint is reached; for a grasp, whether it holds something.
    Done {
        /// `Some(held)` after a grasp.
        held: Option<bool>,
    },
    /// Ran out of steps.
    Aborted,
}

impl Active {
    /// Starts the primitive of `t` towards `target`; `next` is the transition after it,
    /// and `pushing` says the plan grasps nothing.
    ///
    /// An open-hand move of such a plan runs at `move.push_gain`: the hand slows into
    /// its waypoints only within `max_component / push_gain` of them, as the experts push
    /// at speed (plate-slide-back's plate stopped 8-10 cm short of its goal when every
    /// push slowed from 10 cm out; docs/BENCHMARKS.md, session 45).
    ///
    /// A carry followed by a release on the move (`gripper.release_on_the_move`) goes
    /// through its waypoint at full speed instead of slowing down into it, so the object
    /// leaves the hand moving, as the experts let it go: sweep's puck, released at rest
    /// 10 cm before the goal, stopped short of it (docs/BENCHMARKS.md, session 28).
    pub fn start(
        t: Transition,
        target: Vec3,
        next: Option<Transition>,
        pushing: bool,
        lim: &Limits,
    ) -> Self {
        let mv = MoveTo::new(target);
        match t {
            Transition::Move => Active::Move {
                mv,
                hand: Hand::Open,
                through: false,
                push: pushing,
            },
            Transition::MoveClosed => Active::Move {
                mv,
                hand: Hand::Closed,
                through: false,
                push: false,
            },
            Transition::Carry => Active::Move {
                mv,
                hand: Hand::Holding,
                through: lim.gripper.release_on_the_move
                    && next == Some(Transition::ReleaseThenMove),
                push: false,
            },
            Transition::Grasp => Active::Grasp(Grasp::new(target)),
            Transition::ReleaseThenMove => Active::Release(ReleaseThenMove::new(target)),
        }
    }

    /// The primitive as reported on the wire.
    pub fn primitive(&self) -> Primitive {
        match self {
            Active::Move {
                hand: Hand::Holding,
                ..
            } => Primitive::Carry,
            Active::Move { .. } => Primitive::Move,
            Active::Grasp(_) => Primitive::Grasp,
            Active::Release(_) => Primitive::Release,
        }
    }

    /// True when this step's input should carry depth.
    pub fn wants_depth(&self) -> bool {
        matches!(self, Active::Grasp(g) if g.wants_depth())
    }

    /// Where a grasp expects its object, robot frame: its latest fix, else the plan's
    /// grasp point. `None` for the other primitives.
    pub fn expected_object(&self) -> Option<Vec3> {
        match self {
            Active::Grasp(g) => Some(g.object.unwrap_or(g.guess)),
            _ => None,
        }
    }

    /// The plan's grasp point while grasping.
    pub fn grasp_point(&self) -> Option<Vec3> {
        match self {
            Active::Grasp(g) => Some(g.guess),
            _ => None,
        }
    }

    /// Counts a held step against the primitive's step limit.
    pub fn count_hold(&mut self) {
        if let Active::Grasp(g) = self {
            g.count_hold();
        }
    }

    /// One control step.
    pub fn step(
        &mut self,
        tcp: Vec3,
        gripper: f32,
        fix: Option<Result<ObjectFix, LocaliseError>>,
        lim: &Limits,
    ) -> Outcome {
        let act = |delta: Vec3, close: bool, want_depth: bool| Outcome::Act {
            action: Action {
                delta,
                gripper: lim.gripper_command(close),
            },
            want_depth,
        };
        match self {
            Active::Move {
                mv,
                hand,
                through,
                push,
            } => {
                let (mut gains, scale) = if *through {
                    lim.through_move()
                } else {
                    (lim.move_gains(*hand), lim.move_scale(*hand))
                };
                if *push && gains.push_gain > 0.0 {
                    gains.gain = gains.push_gain;
                }
                match mv.step(tcp, &gains, &scale) {
                    MoveStep::Delta(d) => act(d, hand.closed(), false),
                    MoveStep::Reached => Outcome::Done { held: None },
                    MoveStep::TimedOut => Outcome::Aborted,
                }
            }
            Active::Grasp(g) => match g.step(tcp, gripper, fix, &lim.grasp_config()) {
                GraspStep::Act {
                    delta,
                    close,
                    want_depth,
                } => act(delta, close, want_depth),
                GraspStep::Done { held } => Outcome::Done { held: Some(held) },
                GraspStep::Aborted => Outcome::Aborted,
            },
            Active::Release(r) => {
                // on the move: no wait in place, the hand opens while it moves on
                let wait = if lim.gripper.release_on_the_move {
                    0
                } else {
                    lim.gripper.settle_steps
                };
                match r.step(tcp, wait, &lim.motion, &lim.action) {
                    ReleaseStep::Opening => act([0.0; 3], false, false),
                    ReleaseStep::Moving(MoveStep::Delta(d)) => act(d, false, false),
                    ReleaseStep::Moving(MoveStep::Reached) => Outcome::Done { held: None },
                    ReleaseStep::Moving(MoveStep::TimedOut) => Outcome::Aborted,
                }
            }
        }
    }
}
