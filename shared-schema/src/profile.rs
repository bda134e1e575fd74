//! The robot profile: everything robot-specific the runtime needs, read from TOML.
//!
//! Nothing robot-specific is hard-coded in the runtime; a second robot is a second file.

use crate::geometry::{Intrinsics, Pose, Vec3};
use crate::limits::MAX_NAME_LEN;
use heapless::String;
use serde::{Deserialize, Serialize};

/// How normalised actions map onto the robot.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct ActionScale {
    /// Metres of tool-centre-point motion per unit of `Action::delta`.
    pub metres_per_unit: f32,
    /// Largest action component (the move vector is scaled, not clipped, to it).
    pub max_component: f32,
}

/// Gripper commands and readings.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct GripperProfile {
    /// Command that opens.
    pub open: f32,
    /// Command that closes.
    pub close: f32,
    /// Opening reported when closed on nothing; above it while closed = holding.
    pub closed_on_nothing: f32,
    /// Steps a close or open takes to settle.
    pub settle_steps: u16,
    /// Release while already moving to the next waypoint (as Meta-World's experts let
    /// go of a swept puck at speed) instead of opening in place first. Off by default.
    #[serde(default)]
    pub release_on_the_move: bool,
    /// An object still held after the plan's last waypoint is let go once the hand has
    /// stood still (within 2 mm) this many steps: the plan ended short of the release
    /// its carry was heading for. 0 (the default, for profiles older than the field):
    /// held until the episode ends.
    #[serde(default)]
    pub release_idle_steps: u16,
}

/// Axis-aligned box the tool centre point must stay in, robot frame.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Workspace {
    /// Lower corner, metres.
    pub low: Vec3,
    /// Upper corner, metres.
    pub high: Vec3,
}

/// The eye-in-hand depth camera.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct EyeInHand {
    /// Expected intrinsics (the robot sends the real ones at episode start).
    pub intrinsics: Intrinsics,
    /// Camera pose relative to the tool centre point (informational; the robot sends
    /// the pose with every depth image).
    pub mount: Pose,
}

/// Free-space move gains.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct MoveGains {
    /// Action = gain · (target − tcp), before scaling to `max_component`.
    pub gain: f32,
    /// Reached within this distance, metres.
    pub tolerance: f32,
    /// Step cap per waypoint; then the move is aborted.
    pub max_steps: u16,
    /// The gain of an open-hand move in a plan that grasps nothing (a push or a
    /// press); 0 (the default, for profiles older than the field): `gain`.
    #[serde(default)]
    pub push_gain: f32,
}

/// Grasp primitive gains and limits.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct GraspGains {
    /// Height above the object to hover while centring, metres.
    pub hover_height: f32,
    /// Raise of the waypoint before a grasp waypoint, metres.
    pub approach_raise: f32,
    /// xy error under which the hand counts as centred, metres.
    pub centre_tolerance: f32,
    /// Consecutive centred steps before descending.
    pub centre_steps: u16,
    /// Descent target relative to the object's top, metres (negative = below it).
    pub descend_offset: f32,
    /// Height to lift after closing, metres.
    pub lift_height: f32,
    /// Step cap for the whole grasp; then it is aborted.
    pub max_steps: u16,
    /// Grasps redone per episode after one closed on nothing or the object slipped out
    /// during a carry (re-localised from where the hand is). 0 (the default, for
    /// profiles older than the field): none.
    #[serde(default)]
    pub retries: u16,
    /// Consecutive carry steps the gripper must read closed on nothing before the object
    /// counts as slipped (default 3: one noisy reading does not drop a held object).
    #[serde(default = "default_slip_steps")]
    pub slip_steps: u16,
    /// Largest action component while lifting after the close, in action units; 0 (the
    /// default, for profiles older than the field): the action's own `max_component`.
    /// A lift at full speed pulls a handle out of a half-closed hand (handle-pull-side).
    #[serde(default)]
    pub lift_speed: f32,
    /// A descent that goes no lower (by 1 mm) for this many consecutive steps is
    /// blocked, and the hand closes where it is; 0 (the default, for profiles older than
    /// the field): the descent runs until its target or the grasp's step limit.
    #[serde(default)]
    pub stall_steps: u16,
    /// Largest action component of a carry, in action units; 0 (the default): the
    /// action's own `max_component`. A carry slowed by it gets the move's step cap
    /// raised by the same factor.
    #[serde(default)]
    pub carry_speed: f32,
}

/// Limits of grasp localisation from depth.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct DepthLimits {
    /// Readings beyond this are background, metres.
    pub max_range: f32,
    /// Height of the table surface in the robot frame, metres.
    pub table_height: f32,
    /// Object pixels are at least this far above the table, metres.
    pub min_object_height: f32,
    /// Smallest object, pixels.
    pub min_component_pixels: u16,
    /// A support surface (a floor or table top other than `table_height`) is a pair of
    /// adjacent `support_band` height bands above the table holding at least this
    /// fraction of the image's pixels; objects must then stand `min_object_height`
    /// above its top. 0 (the default, for profiles older than the field): no estimate.
    #[serde(default)]
    pub support_fraction: f32,
    /// Height band of the support estimate, metres (default 0.01).
    #[serde(default = "default_support_band")]
    pub support_band: f32,
    /// Components covering more than this fraction of the image are a surface, not an
    /// object (default 1: no cap).
    #[serde(default = "default_max_component_fraction")]
    pub max_component_fraction: f32,
    /// Radius (metres, in x, y) around the plan's grasp point: the chosen component's
    /// position and top are taken from its points inside it, when it has at least
    /// `min_component_pixels` there. A handle on a housing is one component with the
    /// housing; its points near the plan's point are the handle. 0 (the default): the
    /// whole component.
    #[serde(default)]
    pub grasp_window: f32,
    /// With a grasp window: the fix is the top surface inside it, the highest pair of
    /// adjacent `support_band` height bands that holds at least this share of the
    /// window's points (their mean x, y and height). A can beside a taller box is one
    /// component whose window holds a sliver of the box: its highest point is the box's
    /// top. 0 (the default): the window's mean x, y and its highest point.
    #[serde(default)]
    pub surface_share: f32,
    /// With a grasp window and no `surface_share`: neighbouring points whose heights
    /// differ by at most this much (metres) form one surface, and the fix is the surface
    /// under the plan's grasp point, grown from the window's point nearest it. A cube
    /// against a bin's taller wall is one component with the wall; its top is a surface
    /// of its own. 0 (the default): the window's mean x, y and its highest point.
    #[serde(default)]
    pub local_step: f32,
    /// With `local_step`: that surface is the fix only when it holds at least this share
    /// of the window's points (it is the object, and the rest a wall beside it); else
    /// the whole window is (a handle's bar is a small part of its window). 0 (the
    /// default) with `local_step`: always the surface.
    #[serde(default)]
    pub local_share: f32,
    /// The open hand's footprint around the fix, metres: half its width along x and half
    /// the fingers' span along y, the axis they close on. Whatever stands
    /// `finger_clearance` above the fix's top inside it would stop a finger on the way
    /// down (a bin's wall beside a cube), so the fix moves along y until the span clears
    /// it, by at most `finger_shift`; not when both sides are blocked. `[0, 0]` (the
    /// default): no clearance.
    #[serde(default)]
    pub finger_reach: [f32; 2],
    /// Height above the fix's top that makes a point an obstacle to the fingers, metres.
    #[serde(default)]
    pub finger_clearance: f32,
    /// Largest shift of the fix that clears the fingers, metres.
    #[serde(default)]
    pub finger_shift: f32,
}

fn default_slip_steps() -> u16 {
    3
}

fn default_support_band() -> f32 {
    0.01
}

fn default_max_component_fraction() -> f32 {
    1.0
}

/// Watchdog and episode limits.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct SafetyLimits {
    /// Hold when no state arrives for this long, milliseconds.
    pub watchdog_ms: u32,
    /// Steps per episode; then hold.
    pub max_episode_steps: u32,
}

/// Timeouts and keep-alive of a TCP robot link (all optional in a profile file: an
/// older profile without a `[link]` section gets [`LinkLimits::default`]).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
#[serde(default)]
pub struct LinkLimits {
    /// A connection silent this long is stale: a robot connecting meanwhile replaces
    /// it (a reconnect after a half-open connection is served within this), ms.
    pub stale_ms: u32,
    /// A connection silent this long is closed even when no other robot waits, ms
    /// (0: never; the watchdog still holds a moving robot).
    pub idle_timeout_ms: u32,
    /// TCP keep-alive: idle seconds before the first probe (0: keep-alive off).
    pub keepalive_idle_s: u32,
    /// TCP keep-alive: seconds between probes.
    pub keepalive_interval_s: u32,
    /// TCP keep-alive: unanswered probes before the kernel drops the connection.
    pub keepalive_probes: u32,
}

impl Default for LinkLimits {
    fn default() -> Self {
        Self {
            stale_ms: 1000,
            idle_timeout_ms: 0,
            keepalive_idle_s: 5,
            keepalive_interval_s: 1,
            keepalive_probes: 3,
        }
    }
}

/// A robot, as the runtime sees it.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct RobotProfile {
    /// Robot name; must match `Hello::robot`.
    pub name: String<MAX_NAME_LEN>,
    /// Control rate, Hz.
    pub control_rate_hz: f32,
    /// Action scaling.
    pub action: ActionScale,
    /// Gripper.
    pub gripper: GripperProfile,
    /// Workspace bounds.
    pub workspace: Workspace,
    /// Eye-in-hand camera.
    pub eye_in_hand: EyeInHand,
    /// Free-space moves (and carries).
    #[serde(rename = "move")]
    pub motion: MoveGains,
    /// Grasps.
    pub grasp: GraspGains,
    /// Depth localisation.
    pub depth: DepthLimits,
    /// Watchdog and limits.
    pub safety: SafetyLimits,
    /// TCP link timeouts and keep-alive (defaults when the section is absent).
    #[serde(default)]
    pub link: LinkLimits,
}
