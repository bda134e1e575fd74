//! Test fixtures: the Sawyer profile, a synthetic eye-in-hand depth renderer and a
//! kinematic stand-in for the simulated robot.
#![allow(dead_code)]

use awda_core::{Executor, EyeInHand, Limits, TransitionTable};
use awda_schema::message::{Command, State};
use awda_schema::{DepthObservation, DepthUnit, DepthView, Intrinsics, Pose, RobotProfile, Vec3};

/// The shipped Meta-World Sawyer profile.
pub fn profile() -> RobotProfile {
    toml::from_str(include_str!("../../../../profiles/metaworld-sawyer.toml")).unwrap()
}

/// Profile numbers of the Sawyer.
pub fn limits() -> Limits {
    Limits::from_profile(&profile())
}

/// An executor for the Sawyer with the default one-attribute table.
pub fn executor() -> Executor {
    let p = profile();
    Executor::new(
        Limits::from_profile(&p),
        TransitionTable::object_in_gripper(1, 0),
        p.eye_in_hand.intrinsics,
    )
}

/// An axis-aligned box standing on the table.
#[derive(Clone, Copy, Debug)]
pub struct Block {
    /// Centre x, y.
    pub centre: [f32; 2],
    /// Half sizes in x, y.
    pub half: [f32; 2],
    /// Bottom height (0: standing on the table; above it: floating, like a finger).
    pub bottom: f32,
    /// Top height.
    pub top: f32,
}

/// Depth beyond the scene (MuJoCo's background reads ~113 m).
pub const BACKGROUND: f32 = 113.0;

/// The eye-in-hand pose for a tool centre point, from the profile's mount.
pub fn camera_pose(tcp: Vec3) -> Pose {
    let m = profile().eye_in_hand.mount;
    Pose {
        position: [
            tcp[0] + m.position[0],
            tcp[1] + m.position[1],
            tcp[2] + m.position[2],
        ],
        rotation: m.rotation,
    }
}

/// Renders z-depth (metres, f32 LE) of a table at z = `table` with boxes on it; rays
/// that miss everything within `horizon` read [`BACKGROUND`].
pub fn render(k: &Intrinsics, pose: &Pose, blocks: &[Block], table: Option<f32>) -> Vec<u8> {
    let mut out = Vec::with_capacity(k.width as usize * k.height as usize * 4);
    let camera = EyeInHand::new(pose);
    let o = camera.origin();
    for row in 0..k.height as usize {
        for col in 0..k.width as usize {
            let q = [
                (col as f32 + 0.5 - k.cx) / k.fx,
                (row as f32 + 0.5 - k.cy) / k.fy,
                1.0,
            ];
            // world direction per unit of z-depth
            let d: Vec3 = camera.rotate(q);
            let mut best = BACKGROUND;
            if let Some(z) = table {
                if d[2] < 0.0 {
                    best = best.min((z - o[2]) / d[2]);
                }
            }
            for b in blocks {
                let lo = [b.centre[0] - b.half[0], b.centre[1] - b.half[1], b.bottom];
                let hi = [b.centre[0] + b.half[0], b.centre[1] + b.half[1], b.top];
                let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
                let mut hit = true;
                for i in 0..3 {
                    if d[i].abs() < 1e-9 {
                        if o[i] < lo[i] || o[i] > hi[i] {
                            hit = false;
                        }
                        continue;
                    }
                    let (a, c) = ((lo[i] - o[i]) / d[i], (hi[i] - o[i]) / d[i]);
                    t0 = t0.max(a.min(c));
                    t1 = t1.min(a.max(c));
                }
                if hit && t0 <= t1 {
                    best = best.min(t0);
                }
            }
            out.extend_from_slice(&best.to_le_bytes());
        }
    }
    out
}

/// A depth observation borrowing `data`.
pub fn observation<'a>(k: &Intrinsics, pose: Pose, data: &'a [u8]) -> DepthObservation<'a> {
    DepthObservation {
        depth: DepthView {
            width: k.width,
            height: k.height,
            unit: DepthUnit::Metres,
            data,
        },
        pose,
    }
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
        for i in 0..3 {
            self.tcp[i] += c.action.delta[i] * scale;
        }
        self.tcp[2] = self.tcp[2].max(0.0);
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
