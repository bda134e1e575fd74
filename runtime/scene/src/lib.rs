//! A synthetic eye-in-hand depth scene: a table plane and axis-aligned boxes, ray-cast
//! through the profile's camera model. The runtime's tests (core and cli) and
//! `awda-run bench` render with it, so they all see the same scene.

use awda_core::EyeInHand;
use awda_schema::{DepthObservation, DepthUnit, DepthView, Intrinsics, Pose, Vec3};

/// Depth beyond the scene (MuJoCo's background reads ~113 m).
pub const BACKGROUND: f32 = 113.0;

/// An axis-aligned box.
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

impl Block {
    /// A box standing on a table at z = 0.
    pub fn on_table(centre: [f32; 2], half: [f32; 2], top: f32) -> Self {
        Self {
            centre,
            half,
            bottom: 0.0,
            top,
        }
    }
}

/// A depth observation (metres) of a `k`-sized image borrowing `data`, seen from `pose`.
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

/// The same image as `u16` millimetres (0 = no reading), the wire's compact depth unit.
pub fn to_millimetres(metres: &[u8]) -> Vec<u8> {
    metres
        .chunks_exact(4)
        .flat_map(|b| {
            let d = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            let mm = if d.is_finite() && d > 0.0 {
                (d * 1000.0).round().min(u16::MAX as f32) as u16
            } else {
                0
            };
            mm.to_le_bytes()
        })
        .collect()
}

/// The eye-in-hand pose for a tool centre point, from a profile's mount offset.
pub fn camera_pose(tcp: Vec3, mount: &Pose) -> Pose {
    Pose {
        position: core::array::from_fn(|i| tcp[i] + mount.position[i]),
        rotation: mount.rotation,
    }
}

/// Renders z-depth (metres, f32 LE) of a table at z = `table` with `blocks` on it; rays
/// that miss everything read [`BACKGROUND`].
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
                best = best.min(hit(b, o, d).unwrap_or(BACKGROUND));
            }
            out.extend_from_slice(&best.to_le_bytes());
        }
    }
    out
}

/// The depth at which the ray o + t d enters `b` (slab test), if it does.
fn hit(b: &Block, o: Vec3, d: Vec3) -> Option<f32> {
    let lo = [b.centre[0] - b.half[0], b.centre[1] - b.half[1], b.bottom];
    let hi = [b.centre[0] + b.half[0], b.centre[1] + b.half[1], b.top];
    let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
    for i in 0..3 {
        if d[i].abs() < 1e-9 {
            if o[i] < lo[i] || o[i] > hi[i] {
                return None;
            }
            continue;
        }
        let (a, c) = ((lo[i] - o[i]) / d[i], (hi[i] - o[i]) / d[i]);
        t0 = t0.max(a.min(c));
        t1 = t1.min(a.max(c));
    }
    (t0 <= t1).then_some(t0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn looking_down() -> (Intrinsics, Pose) {
        let k = Intrinsics {
            width: 8,
            height: 8,
            fx: 8.0,
            fy: 8.0,
            cx: 4.0,
            cy: 4.0,
        };
        // camera 0.5 m above the origin, optical axis pointing down (-z)
        let pose = Pose {
            position: [0.0, 0.0, 0.5],
            rotation: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        };
        (k, pose)
    }

    fn depth_at(img: &[u8], k: &Intrinsics, row: usize, col: usize) -> f32 {
        let i = (row * k.width as usize + col) * 4;
        f32::from_le_bytes([img[i], img[i + 1], img[i + 2], img[i + 3]])
    }

    #[test]
    fn a_box_under_the_camera_is_nearer_than_the_table() {
        let (k, pose) = looking_down();
        let block = Block::on_table([0.0, 0.0], [0.1, 0.1], 0.1);
        let img = render(&k, &pose, &[block], Some(0.0));
        assert!((depth_at(&img, &k, 4, 4) - 0.4).abs() < 1e-5); // the box top
        assert!((depth_at(&img, &k, 0, 0) - 0.5).abs() < 1e-5); // the table
        let empty = render(&k, &pose, &[], None);
        assert_eq!(depth_at(&empty, &k, 4, 4), BACKGROUND);
    }
}
