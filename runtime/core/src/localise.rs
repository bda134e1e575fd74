//! Grasp localisation from one eye-in-hand depth image.
//!
//! The paper's recipe (background beyond a range, object pixels above the floor,
//! connected components, the one nearest the image centre) made robust the way
//! METAWORLD.md measured: pixels are back-projected into the robot frame first and
//! thresholded on world height, because the camera's tilt makes a depth threshold catch
//! a strip of floor. Buffers are fixed: images up to [`MAX_PIXELS`].

use crate::geometry::pixel_to_robot;
use awda_schema::image::ImageError;
use awda_schema::limits::MAX_DEPTH_PIXELS;
use awda_schema::profile::DepthLimits;
use awda_schema::{DepthObservation, Intrinsics, Vec3};

/// Largest depth image the localiser takes.
pub const MAX_PIXELS: usize = MAX_DEPTH_PIXELS;
// Pixel indices live in u16 on the fill stack.
const _: () = assert!(MAX_PIXELS <= u16::MAX as usize + 1);

const EMPTY: u8 = 0;
const OBJECT: u8 = 1;
const VISITED: u8 = 2;

/// Why no object position came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LocaliseError {
    /// The depth image is malformed or larger than [`MAX_PIXELS`].
    BadImage(ImageError),
    /// The image size differs from the intrinsics' size.
    IntrinsicsMismatch,
    /// The intrinsics or the pose are not finite and valid.
    BadCamera,
    /// No component of at least the profile's minimum size stands above the table.
    NoObject,
}

/// The object chosen for grasping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectFix {
    /// Mean x, y of the component's points and the height of its top, robot frame.
    pub position: Vec3,
    /// Pixels in the component.
    pub pixels: u32,
    /// Components of sufficient size seen in the image.
    pub components: u16,
}

/// Per-component sums gathered during the flood fill.
#[derive(Clone, Copy, Default)]
struct Component {
    pixels: u32,
    sum_col: f32,
    sum_row: f32,
    sum_x: f32,
    sum_y: f32,
    top: f32,
}

/// Connected-component localiser with its buffers (about 48 KiB; allocate it once).
pub struct Localiser {
    mask: [u8; MAX_PIXELS],
    stack: [u16; MAX_PIXELS],
}

impl Default for Localiser {
    fn default() -> Self {
        Self {
            mask: [EMPTY; MAX_PIXELS],
            stack: [0; MAX_PIXELS],
        }
    }
}

impl Localiser {
    /// Finds the object nearest the image centre.
    ///
    /// Object pixels have a reading within `limits.max_range` and a world height above
    /// `limits.table_height + limits.min_object_height` and below `ceiling` (pass the
    /// fingertip height less a margin: the fingers themselves are in view).
    pub fn locate(
        &mut self,
        obs: &DepthObservation,
        k: &Intrinsics,
        limits: &DepthLimits,
        ceiling: f32,
    ) -> Result<ObjectFix, LocaliseError> {
        let depth = &obs.depth;
        depth.validate().map_err(LocaliseError::BadImage)?;
        if (depth.width, depth.height) != (k.width, k.height) {
            return Err(LocaliseError::IntrinsicsMismatch);
        }
        if !k.is_valid() || !obs.pose.is_finite() || !ceiling.is_finite() {
            return Err(LocaliseError::BadCamera);
        }
        let (w, h) = (depth.width as usize, depth.height as usize);
        let floor = limits.table_height + limits.min_object_height;
        let height_at = |i: usize| -> Option<Vec3> {
            let (col, row) = (i % w, i / w);
            let d = depth.metres(col, row)?;
            if d > limits.max_range {
                return None;
            }
            let p = pixel_to_robot(k, &obs.pose, col, row, d);
            (p[2] > floor && p[2] < ceiling).then_some(p)
        };
        for i in 0..w * h {
            self.mask[i] = if height_at(i).is_some() {
                OBJECT
            } else {
                EMPTY
            };
        }

        let (centre_c, centre_r) = (w as f32 / 2.0, h as f32 / 2.0);
        let mut best: Option<(f32, Component)> = None;
        let mut components = 0u16;
        for seed in 0..w * h {
            if self.mask[seed] != OBJECT {
                continue;
            }
            let c = self.fill(seed, w, h, &height_at);
            if c.pixels < limits.min_component_pixels as u32 {
                continue;
            }
            components = components.saturating_add(1);
            let n = c.pixels as f32;
            let (dc, dr) = (c.sum_col / n - centre_c, c.sum_row / n - centre_r);
            let dist = dc * dc + dr * dr;
            if best.is_none_or(|(d, _)| dist < d) {
                best = Some((dist, c));
            }
        }
        let (_, c) = best.ok_or(LocaliseError::NoObject)?;
        let n = c.pixels as f32;
        Ok(ObjectFix {
            position: [c.sum_x / n, c.sum_y / n, c.top],
            pixels: c.pixels,
            components,
        })
    }

    /// 4-connected flood fill from `seed`, marking pixels visited.
    fn fill(
        &mut self,
        seed: usize,
        w: usize,
        h: usize,
        point: &impl Fn(usize) -> Option<Vec3>,
    ) -> Component {
        let mut c = Component {
            top: f32::NEG_INFINITY,
            ..Component::default()
        };
        let mut top = 0usize;
        self.mask[seed] = VISITED;
        self.stack[0] = seed as u16;
        top += 1;
        while top > 0 {
            top -= 1;
            let i = self.stack[top] as usize;
            let (col, row) = (i % w, i / w);
            // Every pushed pixel passed the mask test, so the point exists.
            if let Some(p) = point(i) {
                c.pixels += 1;
                c.sum_col += col as f32 + 0.5;
                c.sum_row += row as f32 + 0.5;
                c.sum_x += p[0];
                c.sum_y += p[1];
                c.top = c.top.max(p[2]);
            }
            let mut visit = |j: usize, mask: &mut [u8; MAX_PIXELS]| {
                if mask[j] == OBJECT {
                    mask[j] = VISITED;
                    // Each pixel is pushed at most once, so the stack never overflows.
                    self.stack[top] = j as u16;
                    top += 1;
                }
            };
            if col > 0 {
                visit(i - 1, &mut self.mask);
            }
            if col + 1 < w {
                visit(i + 1, &mut self.mask);
            }
            if row > 0 {
                visit(i - w, &mut self.mask);
            }
            if row + 1 < h {
                visit(i + w, &mut self.mask);
            }
        }
        c
    }
}
