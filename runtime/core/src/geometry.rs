//! Camera geometry: waypoint back-projection through `M`, and eye-in-hand depth pixels
//! to robot-frame points.

use awda_schema::{CameraMatrix, Intrinsics, Pose, Vec3};

/// Relative tolerance under which two camera matrices count as the same camera.
///
/// Files store `M` in f64 and the wire in f32, so equal cameras differ by ~1e-7; a
/// moved or re-zoomed camera differs by far more than 1e-3.
const CAMERA_TOLERANCE: f64 = 1e-3;

/// A third-person camera ready for back-projection: `M` and its inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraModel {
    matrix: [[f64; 4]; 4],
    inverse: [[f64; 4]; 4],
}

impl CameraModel {
    /// Inverts `M` once per episode; `None` when it is non-finite or singular.
    pub fn new(m: &CameraMatrix) -> Option<Self> {
        if !m.is_finite() {
            return None;
        }
        let mut matrix = [[0.0f64; 4]; 4];
        for (row, src) in matrix.iter_mut().zip(m.0.iter()) {
            for (x, &s) in row.iter_mut().zip(src.iter()) {
                *x = s as f64;
            }
        }
        let inverse = invert4(&matrix)?;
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
        let h = mul4(&self.inverse, [u * w, v * w, w, 1.0]);
        // An affine M gives h[3] = 1; divide anyway so a projective M also works.
        if h[3].abs() < 1e-12 {
            return None;
        }
        let p = [
            (h[0] / h[3]) as f32,
            (h[1] / h[3]) as f32,
            (h[2] / h[3]) as f32,
        ];
        p.iter().all(|x| x.is_finite()).then_some(p)
    }

    /// `(u, v, w)` of a robot-frame point (the inverse of [`Self::back_project`]).
    pub fn project(&self, p: Vec3) -> Option<[f32; 3]> {
        let h = mul4(&self.matrix, [p[0] as f64, p[1] as f64, p[2] as f64, 1.0]);
        let w = h[2] / h[3];
        if !(w.is_finite() && w > 0.0) {
            return None;
        }
        Some([(h[0] / h[3] / w) as f32, (h[1] / h[3] / w) as f32, w as f32])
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

/// Robot-frame point of eye-in-hand pixel `(col, row)` at z-depth `depth` (metres).
///
/// Camera axes are OpenCV's (x right, y down, z forward) and the pixel centre is
/// `(col + 0.5, row + 0.5)`; `pose` maps camera points into the robot frame.
#[inline]
pub fn pixel_to_robot(k: &Intrinsics, pose: &Pose, col: usize, row: usize, depth: f32) -> Vec3 {
    let q = [
        (col as f32 + 0.5 - k.cx) / k.fx * depth,
        (row as f32 + 0.5 - k.cy) / k.fy * depth,
        depth,
    ];
    let r = &pose.rotation;
    let mut p = pose.position;
    for (i, pi) in p.iter_mut().enumerate() {
        *pi += r[i][0] * q[0] + r[i][1] * q[1] + r[i][2] * q[2];
    }
    p
}

fn mul4(m: &[[f64; 4]; 4], x: [f64; 4]) -> [f64; 4] {
    let mut y = [0.0; 4];
    for (yi, row) in y.iter_mut().zip(m.iter()) {
        *yi = row.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
    }
    y
}

/// Gauss-Jordan inversion with partial pivoting; `None` when (nearly) singular.
fn invert4(m: &[[f64; 4]; 4]) -> Option<[[f64; 4]; 4]> {
    let mut a = *m;
    let mut inv = [[0.0; 4]; 4];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let scale = m.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
    if scale == 0.0 {
        return None;
    }
    for col in 0..4 {
        let pivot = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 * scale {
            return None;
        }
        a.swap(col, pivot);
        inv.swap(col, pivot);
        let p = a[col][col];
        for j in 0..4 {
            a[col][j] /= p;
            inv[col][j] /= p;
        }
        for i in 0..4 {
            if i != col {
                let f = a[i][col];
                for j in 0..4 {
                    a[i][j] -= f * a[col][j];
                    inv[i][j] -= f * inv[col][j];
                }
            }
        }
    }
    Some(inv)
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
        let p = pixel_to_robot(&k, &pose, 56, 56, 0.3);
        let off = 0.5 / 56.0 * 0.3;
        assert!((p[0] - (0.1 + off)).abs() < 1e-6);
        assert!((p[1] - (0.6 - off)).abs() < 1e-6);
        assert!(p[2].abs() < 1e-6);
        // the top-left corner pixel looks 45° to the left and forward (up the image)
        let p = pixel_to_robot(&k, &pose, 0, 0, 0.3);
        assert!((p[0] - (0.1 - 0.3 + 0.5 / 56.0 * 0.3)).abs() < 1e-5);
        assert!((p[1] - (0.6 + 0.3 - 0.5 / 56.0 * 0.3)).abs() < 1e-5);
    }
}
