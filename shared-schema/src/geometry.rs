//! Frames and cameras, as DESIGN.md's Interfaces fix them.
//!
//! Every position is in the robot frame (the frame of robot state and actions). The
//! end-effector point is the tool centre point (fingertip centre).

use serde::{Deserialize, Serialize};

/// A point or vector in the robot frame, metres.
pub type Vec3 = [f32; 3];

/// The third-person camera matrix `M`, 4x4 row-major.
///
/// `M · [x, y, z, 1]ᵀ = [u·w, v·w, w, 1]ᵀ` for a robot-frame point: `w` is the depth along
/// the optical axis (> 0 in front), `u` runs from -1 (left edge) to +1 (right edge), `v`
/// from +1 (top) to -1 (bottom) of the image as stored (row 0 at the top). Crops and
/// flips of the stored image are part of `M`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct CameraMatrix(pub [[f32; 4]; 4]);

impl CameraMatrix {
    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.0.iter().flatten().all(|x| x.is_finite())
    }
}

/// Pinhole intrinsics of a camera, in pixels of the image as sent.
///
/// Camera axes follow the OpenCV convention: x right, y down, z forward (the viewing
/// direction). Pixel `(c, r)` has its centre at `(c + 0.5, r + 0.5)`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u16,
    /// Image height in pixels.
    pub height: u16,
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point x, pixels.
    pub cx: f32,
    /// Principal point y, pixels.
    pub cy: f32,
}

impl Intrinsics {
    /// True when the sizes are positive and the focal lengths finite and positive.
    pub fn is_valid(&self) -> bool {
        self.width > 0
            && self.height > 0
            && self.fx.is_finite()
            && self.fy.is_finite()
            && self.fx > 0.0
            && self.fy > 0.0
            && self.cx.is_finite()
            && self.cy.is_finite()
    }
}

/// A rigid pose: maps camera-frame points to the robot frame, `p = position + rotation · q`.
///
/// `rotation` is row-major; its columns are the camera's x, y, z axes in the robot frame.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Camera origin in the robot frame, metres.
    pub position: Vec3,
    /// Camera-to-robot rotation, row-major.
    pub rotation: [[f32; 3]; 3],
}

impl Pose {
    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.position
            .iter()
            .chain(self.rotation.iter().flatten())
            .all(|x| x.is_finite())
    }
}
