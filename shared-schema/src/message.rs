//! The wire messages, in the order of DESIGN.md's message sequence.
//!
//! The robot speaks first. The enum's variant order is the wire tag: append new
//! variants at the end, never reorder.

use crate::geometry::{CameraMatrix, Intrinsics, Vec3};
use crate::image::{DepthObservation, RgbView};
use crate::limits::{MAX_ID_LEN, MAX_NAME_LEN, MAX_TEXT_LEN, MAX_TOKEN_LEN};
use crate::robot::{Action, Primitive, Status};
use crate::waypoint::Plan;
use heapless::String;
use serde::{Deserialize, Serialize};

/// Number of message kinds; a tag at or above this is an unknown message.
pub const MESSAGE_KINDS: u32 = 13;

/// Every message of the protocol.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub enum Message<'a> {
    /// Robot → runtime: opens the session.
    Hello(Hello),
    /// Runtime → robot: accepts the session and says what the model needs.
    HelloAck(HelloAck),
    /// Robot → runtime: a new episode with its cameras.
    EpisodeStart(EpisodeStart),
    /// Robot → runtime: one frame of the demonstration video.
    #[serde(borrow)]
    DemoFrame(DemoFrame<'a>),
    /// Robot → runtime: the current scene image `o1`.
    #[serde(borrow)]
    Observation(Observation<'a>),
    /// Robot → runtime: a plan from elsewhere, instead of demo and observation.
    SetPlan(Plan),
    /// Runtime → robot: the plan it will execute, in the robot frame.
    Plan(PlanReport),
    /// Robot → runtime: the state of one control step.
    #[serde(borrow)]
    State(State<'a>),
    /// Runtime → robot: the action for this step.
    Command(Command),
    /// Robot → runtime: the episode is over.
    EpisodeEnd(EpisodeEnd),
    /// Runtime → robot: what happened in the episode.
    EpisodeSummary(EpisodeSummary),
    /// Either way: something went wrong.
    Error(ErrorMessage),
    /// Robot → runtime: opens the session like [`Message::Hello`], with the shared
    /// token a runtime started with a token requires (links that leave loopback
    /// through a tunnel).
    HelloToken(HelloToken),
}

/// Opens a session.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct Hello {
    /// The sender's [`crate::PROTOCOL_VERSION`].
    pub protocol: u8,
    /// Robot name, matching its profile.
    pub robot: String<MAX_NAME_LEN>,
}

/// Opens a session with a shared token.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct HelloToken {
    /// The sender's [`crate::PROTOCOL_VERSION`].
    pub protocol: u8,
    /// Robot name, matching its profile.
    pub robot: String<MAX_NAME_LEN>,
    /// The shared token.
    pub token: String<MAX_TOKEN_LEN>,
}

/// Accepts a session.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct HelloAck {
    /// The runtime's protocol version.
    pub protocol: u8,
    /// The loaded model's id (empty without a model: plans must come by `SetPlan`).
    pub model_id: String<MAX_ID_LEN>,
    /// Demo frames the model takes (T).
    pub frames: u16,
    /// Image height the model takes.
    pub height: u16,
    /// Image width the model takes.
    pub width: u16,
    /// Most demo frames the runtime accepts per episode.
    pub max_demo_frames: u16,
}

/// Starts an episode.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct EpisodeStart {
    /// Episode id, echoed in the summary.
    pub episode: u32,
    /// Seed for the runtime's random choices (demo frame sampling).
    pub seed: u64,
    /// Third-person camera matrix `M` of this scene.
    pub camera: CameraMatrix,
    /// Eye-in-hand camera intrinsics.
    pub eye_in_hand: Intrinsics,
    /// Number of `DemoFrame`s that follow (0 when a `SetPlan` follows).
    pub demo_frames: u16,
}

/// One demonstration frame.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct DemoFrame<'a> {
    /// Frame index, 0-based, in order.
    pub index: u16,
    /// The frame at the model's size.
    #[serde(borrow)]
    pub rgb: RgbView<'a>,
}

/// The current scene from the third-person camera.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct Observation<'a> {
    /// The image at the model's size.
    #[serde(borrow)]
    pub rgb: RgbView<'a>,
}

/// The plan the runtime will execute.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct PlanReport {
    /// Waypoints in the robot frame, after clamping.
    pub plan: Plan,
    /// Bit `i` set: waypoint `i` was clamped into the workspace.
    pub clamped: u16,
}

/// The robot's state at one control step.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct State<'a> {
    /// Control step since episode start.
    pub step: u32,
    /// Tool centre point in the robot frame, metres.
    pub tcp: Vec3,
    /// Gripper opening, 0 closed to 1 open.
    pub gripper: f32,
    /// Eye-in-hand depth, sent when the last command asked for it.
    #[serde(borrow)]
    pub depth: Option<DepthObservation<'a>>,
}

/// The runtime's answer to a state.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct Command {
    /// The action to apply.
    pub action: Action,
    /// The primitive that produced it.
    pub primitive: Primitive,
    /// Index of the plan waypoint being worked towards.
    pub waypoint: u8,
    /// Send an eye-in-hand depth image with the next state.
    pub want_depth: bool,
    /// Where the runtime is.
    pub status: Status,
}

/// Ends an episode.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct EpisodeEnd {
    /// The robot's (or simulator's) verdict.
    pub success: bool,
}

/// What happened in an episode.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct EpisodeSummary {
    /// Episode id from `EpisodeStart`.
    pub episode: u32,
    /// Control steps answered.
    pub steps: u32,
    /// The robot's verdict, echoed.
    pub success: bool,
    /// Waypoints reached.
    pub waypoints_reached: u8,
    /// Primitives aborted after running out of steps.
    pub aborts: u16,
    /// Steps answered with a hold because of bad or missing input.
    pub holds: u32,
    /// Grasps redone (closed on nothing, or the object slipped during a carry).
    pub retries: u16,
}

/// Error classes.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorCode {
    /// Message out of sequence.
    Protocol,
    /// Protocol versions differ.
    Version,
    /// A frame failed to decode.
    BadFrame,
    /// A message's content was invalid (size, NaN, range).
    BadInput,
    /// The model failed to load or run.
    Model,
    /// The peer timed out.
    Timeout,
    /// Anything else.
    Internal,
    /// The `Hello` lacked the shared token the runtime requires, or had a wrong one.
    Unauthorized,
}

/// An error, either way.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct ErrorMessage {
    /// Class of error.
    pub code: ErrorCode,
    /// Human-readable detail, truncated to fit.
    pub text: String<MAX_TEXT_LEN>,
}

impl ErrorMessage {
    /// An error with `text` truncated to the maximum length at a character boundary.
    pub fn new(code: ErrorCode, text: &str) -> Self {
        Self {
            code,
            text: truncated(text),
        }
    }
}

/// `text` cut to at most `N` bytes at a character boundary.
pub fn truncated<const N: usize>(text: &str) -> String<N> {
    let mut out = String::new();
    for c in text.chars() {
        if out.push(c).is_err() {
            break;
        }
    }
    out
}
