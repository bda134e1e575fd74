//! A synthetic eye-in-hand depth image (table and one box) for benchmarks and tests.

use awda_core::EyeInHand;
use awda_schema::{Intrinsics, Pose, Vec3};

/// Renders z-depth (f32 LE metres) of the table at z = 0 with a box of the given centre,
/// half sizes and top height; misses read 113 m like MuJoCo's background.
pub fn render_box(
    k: &Intrinsics,
    pose: &Pose,
    centre: [f32; 2],
    half: [f32; 2],
    top: f32,
) -> Vec<u8> {
    let camera = EyeInHand::new(pose);
    let o = camera.origin();
    let lo = [centre[0] - half[0], centre[1] - half[1], 0.0];
    let hi = [centre[0] + half[0], centre[1] + half[1], top];
    let mut out = Vec::with_capacity(k.width as usize * k.height as usize * 4);
    for row in 0..k.height as usize {
        for col in 0..k.width as usize {
            let q = [
                (col as f32 + 0.5 - k.cx) / k.fx,
                (row as f32 + 0.5 - k.cy) / k.fy,
                1.0,
            ];
            let d: Vec3 = camera.rotate(q);
            let mut best = 113.0f32;
            if d[2] < 0.0 {
                best = best.min(-o[2] / d[2]);
            }
            let (mut t0, mut t1, mut hit) = (0.0f32, f32::INFINITY, true);
            for i in 0..3 {
                if d[i].abs() < 1e-9 {
                    hit &= o[i] >= lo[i] && o[i] <= hi[i];
                    continue;
                }
                let (a, b) = ((lo[i] - o[i]) / d[i], (hi[i] - o[i]) / d[i]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            if hit && t0 <= t1 {
                best = best.min(t0);
            }
            out.extend_from_slice(&best.to_le_bytes());
        }
    }
    out
}

/// The eye-in-hand pose for a tool centre point, from a profile's mount offset.
pub fn camera_pose(tcp: Vec3, mount: &Pose) -> Pose {
    Pose {
        position: core::array::from_fn(|i| tcp[i] + mount.position[i]),
        rotation: mount.rotation,
    }
}
