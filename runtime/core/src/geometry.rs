//! Camera geometry: waypoint back-projection through `M`, and eye-in-hand depth pixels
//! to robot-frame points.

use awda_schema::{CameraMatrix, Intrinsics, Pose, Vec3};
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// Relative tolerance under which two camera matrices count as the same camera.
///
/// Files store `M` in f64 and the wire in f32, so equal cameras differ by ~1e-7; a
/// moved or re-zoomed camera differs by far more than 1e-3.
const CAMERA_TOLERANCE: f64 = 1e-3;

/// A pivot of `M`'s LU decomposition under this fraction of its largest entry makes `M`
/// count as singular.
const SINGULAR: f64 = 1e-12;

/// A third-person camera ready for back-projection: `M` and its inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraModel {
    matrix: Matrix4<f64>,
    inverse: Matrix4<f64>,
}

impl CameraModel {
    /// Inverts `M` once per episode (LU with partial pivoting); `None` when it is
    /// non-finite or (nearly) singular.
    pub fn new(m: &CameraMatrix) -> Option<Self> {
        if !m.is_finite() {
            return None;
        }
        // the wire's rows are nalgebra's columns: transpose to row-major meaning
        let matrix = Matrix4::from(m.0).transpose().cast::<f64>();
        let scale = matrix.amax();
        if scale == 0.0 {
            return None;
        }
        let lu = matrix.lu();
        if lu.u().diagonal().iter().any(|p| p.abs() < SINGULAR * scale) {
            return None;
        }
        let inverse = lu.try_inverse()?;
        Some(Self { matrix, inverse })
    }

    /// The robot-frame point whose image is `(u, v)` at homogeneous depth `w`:
    /// `M⁻¹ · [u·w, v·w, w, 1]`. `None` for non-finite input or `w ≤ 0` (behind the
    /// camera, which no real waypoint can be).
    pub fn back_project(&self, u: f32, v: f32, w: f32) -> Option<Vec3> {
        if !(u.is_finite() && v.is_finite() && w.is_finite()) || w <= 0.0 {
            return None;
        }
        let (u, v, w) = (u as f64, v as f64, w as f64);
        let h = self.inverse * Vector4::new(u * w, v * w, w, 1.0);
        // An affine M gives h[3] = 1; divide anyway so a projective M also works.
        if h.w.abs() < 1e-12 {
            return None;
        }
        let p: Vector3<f32> = (h.xyz() / h.w).cast();
        p.iter().all(|x| x.is_finite()).then_some(p.into())
    }

    /// `(u, v, w)` of a robot-frame point (the inverse of [`Self::back_project`]).
    pub fn project(&self, p: Vec3) -> Option<[f32; 3]> {
        let h = self.matrix * Vector3::from(p).cast::<f64>().push(1.0);
        let w = h.z / h.w;
        if !(w.is_finite() && w > 0.0) {
            return None;
        }
        Some([(h.x / h.w / w) as f32, (h.y / h.w / w) as f32, w as f32])
    }
}

/// True when the robot's camera differs from the one the model was trained with.
pub fn camera_differs(robot: &CameraMatrix, trained: &[[f64; 4]; 4]) -> bool {
    robot
        .0
        .iter()
        .flatten()
        .zip(trained.iter().flatten())
        .any(|(&a, &b)| {
            let a = a as f64;
            !a.is_finite() || (a - b).abs() > CAMERA_TOLERANCE * b.abs().max(1.0)
        })
}

/// An eye-in-hand camera's pose as a rigid transform, camera frame to robot frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyeInHand {
    rotation: Matrix3<f32>,
    position: Vector3<f32>,
}

impl EyeInHand {
    /// The transform of `pose` (`p = position + rotation · q`).
    #[inline]
    pub fn new(pose: &Pose) -> Self {
        Self {
            // `rotation` is row-major, nalgebra's arrays are columns
            rotation: Matrix3::from(pose.rotation).transpose(),
            position: Vector3::from(pose.position),
        }
    }

    /// The robot-frame point of camera-frame point `q`.
    #[inline]
    pub fn to_robot(&self, q: Vec3) -> Vec3 {
        (self.position + self.rotation * Vector3::from(q)).into()
    }

    /// The robot-frame direction of camera-frame direction `q` (rotation only).
    #[inline]
    pub fn rotate(&self, q: Vec3) -> Vec3 {
        (self.rotation * Vector3::from(q)).into()
    }

    /// The camera's origin in the robot frame.
    #[inline]
    pub fn origin(&self) -> Vec3 {
        self.position.into()
    }
}

/// Robot-frame point of eye-in-hand pixel `(col, row)` at z-depth `depth` (metres).
///
/// Camera axes are OpenCV's (x right, y down, z forward) and the pixel centre is
/// `(col + 0.5, row + 0.5)`; `camera` maps camera points into the robot frame.
#[inline]
pub fn pixel_to_robot(
    k: &Intrinsics,
    camera: &EyeInHand,
    col: usize,
    row: usize,
    depth: f32,
) -> Vec3 {
    camera.to_robot([
        (col as f32 + 0.5 - k.cx) / k.fx * depth,
        (row as f32 + 0.5 - k.cy) / k.fy * depth,
        depth,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera 1 m above the origin looking down, square 90° field of view.
    fn down_camera() -> CameraMatrix {
        // camera axes: x = world x, y = world -y, z = world -z; u = x/z, v = -y/z.
        CameraMatrix([
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 1.0],
            [0.0, 0.0, 0.0, 1.0],
        ])
    }

    #[test]
    fn back_projection_inverts_projection() {
        let cam = CameraModel::new(&down_camera()).unwrap();
        for p in [[0.1, 0.2, 0.0], [-0.3, 0.05, 0.4], [0.0, 0.0, 0.9]] {
            let [u, v, w] = cam.project(p).unwrap();
            let q = cam.back_project(u, v, w).unwrap();
            for i in 0..3 {
                assert!((p[i] - q[i]).abs() < 1e-6, "{p:?} vs {q:?}");
            }
        }
        // a point at the image centre, 1 m in front, is straight below the camera
        let q = cam.back_project(0.0, 0.0, 1.0).unwrap();
        assert_eq!(q, [0.0, 0.0, 0.0]);
    }

    #[test]
    fn rejects_bad_input() {
        let cam = CameraModel::new(&down_camera()).unwrap();
        assert!(cam.back_project(f32::NAN, 0.0, 1.0).is_none());
        assert!(cam.back_project(0.0, 0.0, -1.0).is_none());
        assert!(cam.back_project(0.0, f32::INFINITY, 1.0).is_none());
        assert!(CameraModel::new(&CameraMatrix([[0.0; 4]; 4])).is_none());
        let mut m = down_camera();
        m.0[1][1] = f32::NAN;
        assert!(CameraModel::new(&m).is_none());
    }

    #[test]
    fn camera_difference() {
        let m = down_camera();
        let mut trained = [[0.0f64; 4]; 4];
        for (t, r) in trained.iter_mut().zip(m.0.iter()) {
            for (x, &y) in t.iter_mut().zip(r.iter()) {
                *x = y as f64 + 1e-7;
            }
        }
        assert!(!camera_differs(&m, &trained));
        trained[0][3] += 0.05;
        assert!(camera_differs(&m, &trained));
    }

    #[test]
    fn depth_pixel_to_robot() {
        let k = Intrinsics {
            width: 112,
            height: 112,
            fx: 56.0,
            fy: 56.0,
            cx: 56.0,
            cy: 56.0,
        };
        let pose = Pose {
            position: [0.1, 0.6, 0.3],
            rotation: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        };
        // the pixel right of and below the centre: camera x > 0, y > 0 → world x up, y down
        let cam = EyeInHand::new(&pose);
        let p = pixel_to_robot(&k, &cam, 56, 56, 0.3);
        let off = 0.5 / 56.0 * 0.3;
        assert!((p[0] - (0.1 + off)).abs() < 1e-6);
        assert!((p[1] - (0.6 - off)).abs() < 1e-6);
        assert!(p[2].abs() < 1e-6);
        // the top-left corner pixel looks 45° to the left and forward (up the image)
        let p = pixel_to_robot(&k, &cam, 0, 0, 0.3);
        assert!((p[0] - (0.1 - 0.3 + 0.5 / 56.0 * 0.3)).abs() < 1e-5);
        assert!((p[1] - (0.6 + 0.3 - 0.5 / 56.0 * 0.3)).abs() < 1e-5);
    }
}
