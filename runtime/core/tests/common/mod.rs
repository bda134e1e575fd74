//! Test fixtures: the Sawyer profile, the synthetic eye-in-hand depth scene (`awda-scene`)
//! and a kinematic stand-in for the simulated robot.
#![allow(dead_code)]

use awda_core::{Executor, Limits, TransitionTable};
use awda_schema::message::{Command, State};
use awda_schema::{AttributeMask, Plan, Pose, RobotProfile, Vec3, Waypoint};

/// A plan of `(position, attribute bits)` waypoints.
pub fn plan(points: &[([f32; 3], u8)]) -> Plan {
    let mut p = Plan::default();
    for &(position, a) in points {
        p.waypoints
            .push(Waypoint {
                position,
                attributes: AttributeMask(a),
            })
            .unwrap();
    }
    p
}

/// The shipped Meta-World Sawyer profile.
pub fn profile() -> RobotProfile {
    toml::from_str(include_str!("../../../../profiles/metaworld-sawyer.toml")).unwrap()
}

/// The shipped robosuite Panda profile.
pub fn panda_profile() -> RobotProfile {
    toml::from_str(include_str!("../../../../profiles/robosuite-panda.toml")).unwrap()
}

/// Profile numbers of the Sawyer.
pub fn limits() -> Limits {
    Limits::from_profile(&profile())
}

/// An executor for the Sawyer with the default one-attribute table.
pub fn executor() -> Executor {
    executor_for(profile())
}

/// An executor for the Sawyer that redoes up to `n` grasps per episode.
pub fn executor_with_retries(n: u16) -> Executor {
    let mut p = profile();
    p.grasp.retries = n;
    executor_for(p)
}

/// An executor for the Sawyer with every attribute the runtime knows
/// ("object_in_gripper", "hand_closed").
pub fn executor_with_hand() -> Executor {
    executor_with_hand_for(profile())
}

/// [`executor_with_hand`] for another profile.
pub fn executor_with_hand_for(p: RobotProfile) -> Executor {
    Executor::new(
        Limits::from_profile(&p),
        TransitionTable::for_attributes([
            awda_core::table::OBJECT_IN_GRIPPER,
            awda_core::table::HAND_CLOSED,
        ]),
        p.eye_in_hand.intrinsics,
    )
}

fn executor_for(p: RobotProfile) -> Executor {
    Executor::new(
        Limits::from_profile(&p),
        TransitionTable::object_in_gripper(1, 0),
        p.eye_in_hand.intrinsics,
    )
}

#[allow(unused_imports)] // each test binary uses its own share of the fixtures
pub use awda_scene::{observation, render, Block, BACKGROUND};

/// The eye-in-hand pose for a tool centre point, from the profile's mount.
pub fn camera_pose(tcp: Vec3) -> Pose {
    awda_scene::camera_pose(tcp, &profile().eye_in_hand.mount)
}

/// A kinematic robot: the tool centre point moves by the commanded delta times the
/// action scale, the gripper closes towards 0.30 (0.40 with a block between the jaws)
/// and a held block moves with the hand.
pub struct SimRobot {
    /// Tool centre point.
    pub tcp: Vec3,
    /// Gripper opening.
    pub gripper: f32,
    /// Blocks in the scene.
    pub blocks: Vec<Block>,
    /// Index of the held block.
    pub held: Option<usize>,
    /// Steps taken.
    pub step: u32,
    /// Last depth image rendered.
    pub depth: Vec<u8>,
    /// A slab `[y, bottom, top]` beyond `y` (a machine's spout): the hand passes under
    /// or over it, never through.
    pub slab: Option<[f32; 3]>,
}

impl SimRobot {
    /// A robot at `tcp` with the gripper open.
    pub fn new(tcp: Vec3, blocks: Vec<Block>) -> Self {
        Self {
            tcp,
            gripper: 1.0,
            blocks,
            held: None,
            step: 0,
            depth: Vec::new(),
            slab: None,
        }
    }

    /// Renders depth into `self.depth` when asked and returns the state.
    pub fn state(&mut self, want_depth: bool) -> State<'_> {
        let k = profile().eye_in_hand.intrinsics;
        let pose = camera_pose(self.tcp);
        let depth = if want_depth {
            self.depth = render(&k, &pose, &self.blocks, Some(0.0));
            Some(observation(&k, pose, &self.depth))
        } else {
            None
        };
        State {
            step: self.step,
            tcp: self.tcp,
            gripper: self.gripper,
            depth,
        }
    }

    /// Applies a command.
    pub fn apply(&mut self, c: &Command) {
        let scale = profile().action.metres_per_unit;
        let was = self.tcp;
        for i in 0..3 {
            self.tcp[i] += c.action.delta[i] * scale;
        }
        self.tcp[2] = self.tcp[2].max(0.0);
        if let Some([y, bottom, top]) = self.slab.filter(|s| self.tcp[1] > s[0]) {
            self.tcp[2] = if was[2] <= bottom || was[1] <= y && was[2] < top {
                self.tcp[2].min(bottom)
            } else {
                self.tcp[2].max(top)
            };
        }
        let between = self.blocks.iter().position(|b| {
            (self.tcp[0] - b.centre[0]).abs() < 0.01
                && (self.tcp[1] - b.centre[1]).abs() < 0.02
                && self.tcp[2] < b.top
        });
        if c.action.gripper > 0.04 {
            let floor = if between.is_some() || self.held.is_some() {
                0.40
            } else {
                0.30
            };
            self.gripper = (self.gripper - 0.06).max(floor);
            if self.gripper <= 0.40 && self.held.is_none() {
                self.held = between;
            }
        } else if c.action.gripper <= 0.0 {
            self.gripper = (self.gripper + 0.06).min(1.0);
            if self.gripper > 0.45 {
                self.held = None;
            }
        }
        if let Some(i) = self.held {
            // xy follows the hand; the height is not modelled
            self.blocks[i].centre = [self.tcp[0], self.tcp[1]];
        }
        self.step += 1;
    }
}
