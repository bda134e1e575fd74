//! The grasp primitive: hover above the object, centre on it by re-localising each
//! step, descend, close, lift. Aborts after the profile's step limit.
//!
//! Localisation itself runs in the executor (it owns the buffers); this state machine
//! only consumes its result, so it can be tested with scripted fixes.

use crate::localise::{LocaliseError, ObjectFix};
use crate::motion::{capped, move_delta, norm, sub};
use crate::safety::clamp_point;
use awda_schema::profile::{ActionScale, GraspGains, GripperProfile, MoveGains, Workspace};
use awda_schema::Vec3;

/// Where a grasp is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GraspPhase {
    /// Moving to and holding `hover_height` above the object, re-localising.
    Hover {
        /// Consecutive steps within the centring tolerance.
        centred: u16,
    },
    /// Going down to the grasp height, gripper open.
    Descend {
        /// Lowest hand height of the descent so far.
        lowest: f32,
        /// Consecutive steps that went no lower than `lowest` by `STALL_PROGRESS`.
        stalled: u16,
    },
    /// Closing in place.
    Close {
        /// Steps spent closing.
        steps: u16,
    },
    /// Lifting with the gripper closed.
    Lift,
}

/// Descent progress (metres per step) under which a descent step counts as stalled.
pub const STALL_PROGRESS: f32 = 0.001;

/// What one grasp step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GraspStep {
    /// Apply this action.
    Act {
        /// Normalised delta.
        delta: Vec3,
        /// Close (true) or open (false) the gripper.
        close: bool,
        /// Send depth with the next state.
        want_depth: bool,
    },
    /// Lifted; `held` says whether the jaws stopped on something.
    Done {
        /// The gripper opening stayed above the closed-on-nothing value.
        held: bool,
    },
    /// The step limit ran out.
    Aborted,
}

/// The profile numbers a grasp needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraspConfig {
    /// Grasp gains and limits.
    pub grasp: GraspGains,
    /// Move law used for every motion inside the grasp.
    pub motion: MoveGains,
    /// Action scaling.
    pub scale: ActionScale,
    /// Gripper values.
    pub gripper: GripperProfile,
    /// Every grasp target is kept inside it.
    pub workspace: Workspace,
}

/// A grasp in progress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grasp {
    /// Current phase.
    pub phase: GraspPhase,
    /// The plan's grasp point: the fallback when depth never shows an object.
    pub guess: Vec3,
    /// Latest localised object (mean x, y and top height), if any.
    pub object: Option<Vec3>,
    /// Target of the current motion (hover, descent or lift point).
    pub target: Vec3,
    /// Steps taken, all phases.
    pub steps: u16,
    /// Whether the close ended on something.
    pub held: bool,
    /// Started at its object (see [`Grasp::in_place`]): it ends at the close.
    pub in_place: bool,
}

impl Grasp {
    /// A grasp of the object expected at `guess` (the plan's grasp waypoint).
    pub fn new(guess: Vec3) -> Self {
        Self {
            phase: GraspPhase::Hover { centred: 0 },
            guess,
            object: None,
            target: guess,
            steps: 0,
            held: false,
            in_place: false,
        }
    }

    /// A grasp that starts with the hand already at its object (the raised approach was
    /// blocked, and the hand came down along the plan's own path instead): no hover and
    /// no localisation, a descent to `guess` itself, then the close, and no lift: what
    /// blocked the way down would block the lift too (the carry's waypoints say where
    /// the object goes).
    pub fn in_place(guess: Vec3) -> Self {
        Self {
            phase: GraspPhase::Descend {
                lowest: f32::INFINITY,
                stalled: 0,
            },
            in_place: true,
            ..Self::new(guess)
        }
    }

    /// True while the next step should bring a depth image.
    pub fn wants_depth(&self) -> bool {
        matches!(self.phase, GraspPhase::Hover { .. })
    }

    /// Counts a step on which the executor held (e.g. depth missing), so holds also
    /// run down the step limit.
    pub fn count_hold(&mut self) {
        self.steps = self.steps.saturating_add(1);
    }

    /// One control step. `fix` is this step's localisation: `None` when no depth came.
    pub fn step(
        &mut self,
        tcp: Vec3,
        gripper: f32,
        fix: Option<Result<ObjectFix, LocaliseError>>,
        cfg: &GraspConfig,
    ) -> GraspStep {
        if self.steps >= cfg.grasp.max_steps {
            return GraspStep::Aborted;
        }
        self.steps += 1;
        let g = &cfg.grasp;
        if let GraspPhase::Hover { centred } = self.phase {
            if let Some(Ok(f)) = fix {
                self.object = Some(f.position);
            }
            // Without a fix, centre over the plan's guess; descending then goes blind
            // to the guess itself, which is the model's grasp point.
            let (xy, hover_z, descent_z) = match self.object {
                Some(o) => (o, o[2] + g.hover_height, o[2] + g.descend_offset),
                None => (self.guess, self.guess[2] + g.hover_height, self.guess[2]),
            };
            self.target = clamp_point([xy[0], xy[1], hover_z], &cfg.workspace).0;
            let err = norm([tcp[0] - xy[0], tcp[1] - xy[1], 0.0]);
            let centred = if err < g.centre_tolerance {
                centred + 1
            } else {
                0
            };
            if centred < g.centre_steps {
                self.phase = GraspPhase::Hover { centred };
                return self.act(tcp, false, true, cfg);
            }
            self.phase = GraspPhase::Descend {
                lowest: tcp[2],
                stalled: 0,
            };
            self.target = clamp_point([xy[0], xy[1], descent_z], &cfg.workspace).0;
        }
        if let GraspPhase::Descend { lowest, stalled } = self.phase {
            // blocked on the way down (the fingers on a floor, a bin or the object):
            // close where the hand is instead of pushing until the step limit
            let stalled = if tcp[2] < lowest - STALL_PROGRESS {
                0
            } else {
                stalled + 1
            };
            let blocked = g.stall_steps > 0 && stalled >= g.stall_steps;
            if norm(sub(self.target, tcp)) > cfg.motion.tolerance && !blocked {
                self.phase = GraspPhase::Descend {
                    lowest: lowest.min(tcp[2]),
                    stalled,
                };
                return self.act(tcp, false, false, cfg);
            }
            self.phase = GraspPhase::Close { steps: 0 };
        }
        if let GraspPhase::Close { steps } = self.phase {
            if steps < cfg.gripper.settle_steps {
                self.phase = GraspPhase::Close { steps: steps + 1 };
                return GraspStep::Act {
                    delta: [0.0; 3],
                    close: true,
                    want_depth: false,
                };
            }
            self.held = gripper > cfg.gripper.closed_on_nothing;
            if self.in_place {
                return GraspStep::Done { held: self.held };
            }
            self.phase = GraspPhase::Lift;
            let lift = [tcp[0], tcp[1], tcp[2] + g.lift_height];
            self.target = clamp_point(lift, &cfg.workspace).0;
        }
        if norm(sub(self.target, tcp)) > cfg.motion.tolerance {
            let scale = capped(cfg.scale, g.lift_speed);
            return GraspStep::Act {
                delta: move_delta(tcp, self.target, cfg.motion.gain, &scale),
                close: true,
                want_depth: false,
            };
        }
        GraspStep::Done { held: self.held }
    }

    fn act(&self, tcp: Vec3, close: bool, want_depth: bool, cfg: &GraspConfig) -> GraspStep {
        GraspStep::Act {
            delta: move_delta(tcp, self.target, cfg.motion.gain, &cfg.scale),
            close,
            want_depth,
        }
    }
}
