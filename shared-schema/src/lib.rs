//! The contract between the AWDA trainer, the runtime and the robot.
//!
//! Everything that crosses a boundary is defined here once: waypoints and plans, robot
//! state and actions, cameras and image views, the model manifest, the robot profile,
//! the wire messages and their framing. The crate is `#![no_std]` without `alloc`:
//! every size has a compile-time maximum ([`limits`]) and images are borrowed views into
//! the receive buffer, so a microcontroller can speak the same protocol.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod frame;
pub mod geometry;
pub mod image;
pub mod limits;
pub mod manifest;
pub mod message;
pub mod profile;
pub mod robot;
pub mod waypoint;

pub use frame::{decode_frame, encode_frame, FrameError, FrameReader, Push};
pub use geometry::{CameraMatrix, Intrinsics, Pose, Vec3};
pub use image::{DepthObservation, DepthUnit, DepthView, ImageError, RgbView};
pub use limits::PROTOCOL_VERSION;
pub use manifest::Manifest;
pub use message::Message;
pub use profile::RobotProfile;
pub use robot::{Action, HoldReason, Primitive, RobotState, Status};
pub use waypoint::{AttributeMask, Plan, Waypoint};
