//! The AWDA runtime core: everything between a plan and the robot's actions.
//!
//! Geometry (camera back-projection, depth pixels to robot-frame points), grasp
//! localisation from eye-in-hand depth, the motor primitives as explicit state
//! machines, the plan executor with its (attributes before, attributes after) table,
//! demo frame sampling and the safety rules of DESIGN.md. `#![no_std]` without `alloc`:
//! every buffer has a compile-time size, so the control step never allocates and the
//! crate links into firmware (see `runtime/probe`).
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod executor;
pub mod geometry;
pub mod grasp;
pub mod localise;
pub mod motion;
pub mod plan;
pub mod primitive;
pub mod release;
pub mod safety;
pub mod sampling;
pub mod table;

pub use executor::{Executor, ExecutorEvent};
pub use geometry::{camera_differs, pixel_to_robot, CameraModel, EyeInHand};
pub use localise::{LocaliseError, Localiser, ObjectFix, Reference};
pub use plan::{plan_from_output, prepare_plan, PlanError, PreparedPlan};
pub use primitive::Limits;
pub use sampling::bracket_sample;
pub use table::{Transition, TransitionTable};
