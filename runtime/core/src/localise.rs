//! Grasp localisation from one eye-in-hand depth image.
//!
//! The paper's recipe (background beyond a range, object pixels above the floor,
//! connected components, the one nearest the image centre) made robust the way
//! METAWORLD.md measured: pixels are back-projected into the robot frame first and
//! thresholded on world height, because the camera's tilt makes a depth threshold catch
//! a strip of floor. Buffers are fixed: images up to [`MAX_PIXELS`].
//!
//! Two additions hold it on flat scenes and in clutter. A support surface above the
//! profile's table (sweep-into's table top stands ~5 cm above z = 0 and fills ~80 % of
//! the hover image) is estimated from the image itself: the densest pair of
//! `support_band` height bands, when it holds `support_fraction` of the pixels, is a
//! surface and objects must stand `min_object_height` above its top (a cap on component
//! size alone does not work there: the object touches the surface, so the two form one
//! component and the cap rejects both). Only the component that carries the surface (at
//! least half its pixels) is cut at that height: a component apart from it keeps the
//! table's threshold, so an object sunk below the surface (pick-out-of-hole's peg, whose
//! top is 1 cm under the table top around its hole) is still found. And the component chosen is the one nearest a
//! reference point in the robot frame when the caller has one (the grasp's last fix, or
//! the plan's grasp point) rather than the one nearest the image centre. Within the
//! grasp window, a profile's `surface_share` takes the object's top surface (the highest
//! well-filled pair of height bands) rather than its highest point: a can touching a
//! taller box shares the box's component, and a sliver of the box in the window is higher.
//! A profile's `local_step` takes the surface under the plan's grasp point instead (a cube
//! against a bin's taller wall), and its `finger_reach` moves the fix off whatever would
//! stop a finger on the way down.

use crate::geometry::{pixel_to_robot, EyeInHand};
use awda_schema::image::{DepthView, ImageError};
use awda_schema::limits::MAX_DEPTH_PIXELS;
use awda_schema::profile::DepthLimits;
use awda_schema::{DepthObservation, Intrinsics, Vec3};

/// Largest depth image the localiser takes.
pub const MAX_PIXELS: usize = MAX_DEPTH_PIXELS;
// Pixel indices live in u16 on the fill stack.
const _: () = assert!(MAX_PIXELS <= u16::MAX as usize + 1);
/// Height bands of the support-surface histogram (`support_band` each, from the floor).
pub const SUPPORT_BANDS: usize = 64;

const EMPTY: u8 = 0;
const OBJECT: u8 = 1;
const VISITED: u8 = 2;
/// Visited by the support pass and kept: a candidate again for the component pass.
const KEPT: u8 = 3;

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
    /// Mean x, y of the component's points and the height of its top, robot frame (with
    /// `surface_share`: the mean x, y and height of its top surface in the grasp window).
    pub position: Vec3,
    /// Pixels in the component.
    pub pixels: u32,
    /// Components of sufficient size seen in the image.
    pub components: u16,
}

/// Where a grasp expects its object, robot frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference {
    /// The component nearest this point in x, y wins (`None`: the one nearest the image
    /// centre).
    pub near: Option<Vec3>,
    /// The plan's grasp point: with a profile `grasp_window`, the chosen component's
    /// position and top come from its points within the window around it (see
    /// [`DepthLimits::grasp_window`]).
    pub focus: Option<Vec3>,
}

/// Per-component sums gathered during the flood fill.
#[derive(Clone, Copy, Default)]
struct Component {
    /// The pixel the fill started from: collecting from it again gives the component.
    seed: u32,
    pixels: u32,
    sum_col: f32,
    sum_row: f32,
    sum_x: f32,
    sum_y: f32,
    top: f32,
    /// The same sums over the points inside the grasp window.
    window: Window,
}

/// Sums over a component's points within `grasp_window` of the focus.
#[derive(Clone, Copy, Default)]
struct Window {
    pixels: u32,
    sum_x: f32,
    sum_y: f32,
    top: f32,
    /// The point nearest the focus in x, y: its squared distance and pixel.
    nearest: (f32, u32),
}

/// A depth image's pixels as robot-frame points, kept when they are candidates: a reading
/// within `max_range` and a height strictly between `floor` and `ceiling`.
struct Candidates<'a> {
    k: &'a Intrinsics,
    camera: EyeInHand,
    depth: &'a DepthView<'a>,
    max_range: f32,
    floor: f32,
    ceiling: f32,
}

impl Candidates<'_> {
    #[inline(always)]
    fn at(&self, col: usize, row: usize) -> Option<Vec3> {
        let d = self.depth.metres(col, row)?;
        if d > self.max_range {
            return None;
        }
        let p = pixel_to_robot(self.k, &self.camera, col, row, d);
        (p[2] > self.floor && p[2] < self.ceiling).then_some(p)
    }
}

/// Connected-component localiser with its buffers (about 112 KiB for 128 x 128 images;
/// allocate it once).
pub struct Localiser {
    mask: [u8; MAX_PIXELS],
    stack: [u16; MAX_PIXELS],
    /// Each candidate's height from pass 1: the surface and finger passes compare
    /// heights of many pixels and back-project only those they keep.
    heights: [f32; MAX_PIXELS],
    bands: [u16; SUPPORT_BANDS],
}

impl Default for Localiser {
    fn default() -> Self {
        Self {
            mask: [EMPTY; MAX_PIXELS],
            stack: [0; MAX_PIXELS],
            heights: [0.0; MAX_PIXELS],
            bands: [0; SUPPORT_BANDS],
        }
    }
}

impl Localiser {
    /// Finds the object nearest the image centre.
    ///
    /// Object pixels have a reading within `limits.max_range` and a world height above
    /// `limits.table_height + limits.min_object_height` and below `ceiling` (pass the
    /// fingertip height less a margin: the fingers themselves are in view), and above a
    /// support surface found in the image (see the module documentation).
    pub fn locate(
        &mut self,
        obs: &DepthObservation,
        k: &Intrinsics,
        limits: &DepthLimits,
        ceiling: f32,
    ) -> Result<ObjectFix, LocaliseError> {
        self.locate_near(obs, k, limits, ceiling, Reference::default())
    }

    /// As [`Localiser::locate`], with the grasp's [`Reference`]: the object nearest
    /// `near` wins, and its fix is read within the grasp window around `focus`.
    pub fn locate_near(
        &mut self,
        obs: &DepthObservation,
        k: &Intrinsics,
        limits: &DepthLimits,
        ceiling: f32,
        Reference { near, focus }: Reference,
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
        let table_floor = limits.table_height + limits.min_object_height;
        let points = Candidates {
            k,
            camera: EyeInHand::new(&obs.pose),
            depth: &obs.depth,
            max_range: limits.max_range,
            floor: table_floor,
            ceiling,
        };
        let point_at = |i: usize| points.at(i % w, i / w);
        // Pass 1: the candidates, and their height histogram for the support. Rows and
        // columns are walked, not indices divided: this pass visits every pixel.
        self.bands = [0; SUPPORT_BANDS];
        let band = limits.support_band;
        let estimate = limits.support_fraction > 0.0 && band > 0.0 && band.is_finite();
        let mut highest = f32::NEG_INFINITY;
        for row in 0..h {
            for col in 0..w {
                self.mask[row * w + col] = match points.at(col, row) {
                    Some(p) => {
                        self.heights[row * w + col] = p[2];
                        highest = highest.max(p[2]);
                        if estimate {
                            let b = (p[2] - table_floor) / band;
                            if b < SUPPORT_BANDS as f32 {
                                // b >= 0: the point is above the floor
                                self.bands[b as usize] = self.bands[b as usize].saturating_add(1);
                            }
                        }
                        OBJECT
                    }
                    None => EMPTY,
                };
            }
        }
        if let Some((top, count)) = estimate.then(|| self.support(limits, w * h)).flatten() {
            let floor = table_floor.max(top + limits.min_object_height);
            if floor > table_floor {
                self.cut_support(w, h, count, |i| point_at(i).is_some_and(|p| p[2] > floor));
            }
        }

        let r = limits.grasp_window;
        let window = focus
            .filter(|f| r > 0.0 && r.is_finite() && f[0].is_finite() && f[1].is_finite())
            .map(|f| ([f[0], f[1]], r * r));
        let (centre_c, centre_r) = (w as f32 / 2.0, h as f32 / 2.0);
        let max_pixels = limits.max_component_fraction * (w * h) as f32;
        let mut best: Option<(f32, Component)> = None;
        let mut components = 0u16;
        for seed in 0..w * h {
            if self.mask[seed] != OBJECT {
                continue;
            }
            let c = self.fill(seed, w, h, &point_at, window);
            if c.pixels < limits.min_component_pixels as u32 || c.pixels as f32 > max_pixels {
                continue;
            }
            components = components.saturating_add(1);
            let n = c.pixels as f32;
            let (d0, d1) = match near {
                Some(p) if p[0].is_finite() && p[1].is_finite() => {
                    (c.sum_x / n - p[0], c.sum_y / n - p[1])
                }
                _ => (c.sum_col / n - centre_c, c.sum_row / n - centre_r),
            };
            let dist = d0 * d0 + d1 * d1;
            if best.is_none_or(|(d, _)| dist < d) {
                best = Some((dist, c));
            }
        }
        let (_, c) = best.ok_or(LocaliseError::NoObject)?;
        let v = c.window;
        let position = if v.pixels >= (limits.min_component_pixels as u32).max(1) {
            let n = v.pixels as f32;
            let whole = [v.sum_x / n, v.sum_y / n, v.top];
            match window {
                Some(win) if limits.surface_share > 0.0 => self
                    .surface(c.seed, w, h, &point_at, win, limits, v.pixels)
                    .unwrap_or(whole),
                Some(win) if limits.local_step > 0.0 && limits.local_step.is_finite() => {
                    self.local(w, h, &point_at, win, limits, v).unwrap_or(whole)
                }
                _ => whole,
            }
        } else {
            let n = c.pixels as f32;
            [c.sum_x / n, c.sum_y / n, c.top]
        };
        let position = self.clear_fingers(position, w * h, highest, &point_at, limits);
        Ok(ObjectFix {
            position,
            pixels: c.pixels,
            components,
        })
    }

    /// The fix moved along y so that the open fingers' footprint clears every candidate
    /// standing `finger_clearance` above its top (see [`DepthLimits::finger_reach`]).
    /// Candidates are the pixels the passes above left marked, and only those above the
    /// fix's top are back-projected again; none are when the `highest` candidate is not.
    fn clear_fingers(
        &self,
        fix: Vec3,
        pixels: usize,
        highest: f32,
        point: &impl Fn(usize) -> Option<Vec3>,
        limits: &DepthLimits,
    ) -> Vec3 {
        let [rx, ry] = limits.finger_reach;
        let max_shift = limits.finger_shift;
        let above = fix[2] + limits.finger_clearance;
        let reach = rx > 0.0 && ry > 0.0 && rx.is_finite() && ry.is_finite();
        if !(reach && max_shift > 0.0 && highest > above) {
            return fix;
        }
        // the shift each side's obstacles need: up (+y) for those below the fix, down
        // for those above it
        let (mut up, mut down) = (0.0f32, 0.0f32);
        for i in 0..pixels {
            if self.mask[i] == EMPTY || self.heights[i] <= above {
                continue;
            }
            let Some(p) = point(i) else { continue };
            let (dx, dy) = (p[0] - fix[0], p[1] - fix[1]);
            if dx.abs() > rx || dy.abs() > ry {
                continue;
            }
            if dy < 0.0 {
                up = up.max(dy + ry);
            } else {
                down = down.max(ry - dy);
            }
        }
        let shift = match (up > 0.0, down > 0.0) {
            (true, false) => up.min(max_shift),
            (false, true) => -down.min(max_shift),
            _ => 0.0,
        };
        [fix[0], fix[1] + shift, fix[2]]
    }

    /// Pass 2, with a support of `count` pixels: in every component that holds at least
    /// half that many, only the pixels `above` the support stay candidates; other
    /// components stay whole. `above` tells a pixel's side of the support.
    fn cut_support(&mut self, w: usize, h: usize, count: u32, above: impl Fn(usize) -> bool) {
        for seed in 0..w * h {
            if self.mask[seed] != OBJECT {
                continue;
            }
            let n = self.collect(seed, w, h);
            let carries = 2 * n as u32 >= count;
            for k in 0..n {
                let i = self.stack[k] as usize;
                self.mask[i] = if carries && !above(i) { EMPTY } else { KEPT };
            }
        }
        for m in self.mask[..w * h].iter_mut() {
            if *m == KEPT {
                *m = OBJECT;
            }
        }
    }

    /// The top surface of the component grown from `seed` inside the window `(f, r2)`:
    /// the highest pair of adjacent `support_band` bands holding `surface_share` of its
    /// `pixels` window points, as the mean x, y and height of the points in that pair.
    /// The component is collected again (every visited pixel is a candidate once more),
    /// so fixed memory stays the mask, the fill stack and the band histogram.
    #[allow(clippy::too_many_arguments)]
    fn surface(
        &mut self,
        seed: u32,
        w: usize,
        h: usize,
        point: &impl Fn(usize) -> Option<Vec3>,
        (f, r2): ([f32; 2], f32),
        limits: &DepthLimits,
        pixels: u32,
    ) -> Option<Vec3> {
        let band = limits.support_band;
        if !(band > 0.0 && band.is_finite()) {
            return None;
        }
        for m in self.mask[..w * h].iter_mut() {
            if *m == VISITED {
                *m = OBJECT;
            }
        }
        let n = self.collect(seed as usize, w, h);
        let floor = limits.table_height + limits.min_object_height;
        let inside = |p: &Vec3| xy_dist2(p, f) <= r2;
        let band_of = |z: f32| ((z - floor) / band) as usize; // z > floor: a candidate
        self.bands = [0; SUPPORT_BANDS];
        for k in 0..n {
            if let Some(p) = point(self.stack[k] as usize).filter(inside) {
                if let Some(b) = self.bands.get_mut(band_of(p[2])) {
                    *b = b.saturating_add(1);
                }
            }
        }
        let need = limits.surface_share * pixels as f32;
        let top = (1..SUPPORT_BANDS)
            .rev()
            .find(|&b| (u32::from(self.bands[b]) + u32::from(self.bands[b - 1])) as f32 >= need)?;
        let (mut count, mut sx, mut sy, mut sz) = (0u32, 0.0f32, 0.0f32, 0.0f32);
        for k in 0..n {
            if let Some(p) = point(self.stack[k] as usize).filter(inside) {
                if (top - 1..=top).contains(&band_of(p[2])) {
                    count += 1;
                    (sx, sy, sz) = (sx + p[0], sy + p[1], sz + p[2]);
                }
            }
        }
        let c = count as f32;
        (count > 0).then(|| [sx / c, sy / c, sz / c])
    }

    /// The surface under the focus `f` inside the window `(f, r2)`: grown from the
    /// component's window point nearest `f` through 4-neighbours whose heights differ by
    /// at most `local_step`, as its mean x, y and highest point; `None` when it is smaller
    /// than the minimum component, holds less than `local_share` of the `whole` window's
    /// points, or holds the window's highest point (the window's fix then stands: a
    /// smaller surface would move it by a few edge pixels). The fill left the chosen
    /// component's pixels visited, and no other component touches them, so the growth
    /// walks visited pixels: fixed memory stays the mask and the stack.
    fn local(
        &mut self,
        w: usize,
        h: usize,
        point: &impl Fn(usize) -> Option<Vec3>,
        (f, r2): ([f32; 2], f32),
        limits: &DepthLimits,
        whole: Window,
    ) -> Option<Vec3> {
        let start = whole.nearest.1 as usize;
        // the surface holds its start, so a start this high holds the window's top
        if !whole.nearest.0.is_finite() || self.heights[start] >= whole.top - limits.local_step {
            return None;
        }
        self.mask[start] = KEPT;
        self.stack[0] = start as u16;
        // queued: joined by its height step; kept (summed and grown from): also inside
        // the window
        let (mut head, mut tail, mut kept) = (0usize, 1usize, 0usize);
        let (mut sx, mut sy, mut top) = (0.0f32, 0.0f32, f32::NEG_INFINITY);
        while head < tail {
            let i = self.stack[head] as usize;
            head += 1;
            let Some(p) = point(i).filter(|p| xy_dist2(p, f) <= r2) else {
                continue;
            };
            kept += 1;
            (sx, sy, top) = (sx + p[0], sy + p[1], top.max(p[2]));
            for j in neighbours(i, w, h).into_iter().flatten() {
                if self.mask[j] == VISITED && (self.heights[j] - p[2]).abs() <= limits.local_step {
                    self.mask[j] = KEPT;
                    self.stack[tail] = j as u16;
                    tail += 1;
                }
            }
        }
        let share = kept as f32 / whole.pixels.max(1) as f32;
        let small = kept < (limits.min_component_pixels as usize).max(1);
        // the window's highest point on this surface: the whole window is the same fix
        let on_top = top >= whole.top - limits.local_step;
        if small || on_top || share < limits.local_share {
            return None;
        }
        let c = kept as f32;
        Some([sx / c, sy / c, top])
    }

    /// Breadth-first fill from `seed` over candidate pixels, marking them visited: the
    /// component's pixels are `stack[..n]` afterwards (each is pushed once).
    fn collect(&mut self, seed: usize, w: usize, h: usize) -> usize {
        self.mask[seed] = VISITED;
        self.stack[0] = seed as u16;
        let (mut head, mut tail) = (0usize, 1usize);
        while head < tail {
            let i = self.stack[head] as usize;
            head += 1;
            for j in neighbours(i, w, h).into_iter().flatten() {
                if self.mask[j] == OBJECT {
                    self.mask[j] = VISITED;
                    self.stack[tail] = j as u16;
                    tail += 1;
                }
            }
        }
        tail
    }

    /// Top of the support surface and its pixel count, from the band histogram: the
    /// densest pair of adjacent bands, when it holds `support_fraction` of the `pixels`.
    fn support(&self, limits: &DepthLimits, pixels: usize) -> Option<(f32, u32)> {
        let mut best = (0u32, 0usize);
        for b in 0..SUPPORT_BANDS - 1 {
            let n = self.bands[b] as u32 + self.bands[b + 1] as u32;
            if n > best.0 {
                best = (n, b);
            }
        }
        let (n, b) = best;
        if n == 0 || (n as f32) < limits.support_fraction * pixels as f32 {
            return None;
        }
        // the pair's top: the upper band if it holds points, else the lower one
        let top_band = if self.bands[b + 1] > 0 { b + 2 } else { b + 1 };
        let top =
            limits.table_height + limits.min_object_height + top_band as f32 * limits.support_band;
        Some((top, n))
    }

    /// 4-connected flood fill from `seed`, marking pixels visited.
    fn fill(
        &mut self,
        seed: usize,
        w: usize,
        h: usize,
        point: &impl Fn(usize) -> Option<Vec3>,
        window: Option<([f32; 2], f32)>,
    ) -> Component {
        let mut c = Component {
            seed: seed as u32,
            top: f32::NEG_INFINITY,
            window: Window {
                top: f32::NEG_INFINITY,
                nearest: (f32::INFINITY, 0),
                ..Window::default()
            },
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
                if let Some((f, r2)) = window {
                    let d = xy_dist2(&p, f);
                    if d <= r2 {
                        let v = &mut c.window;
                        v.pixels += 1;
                        v.sum_x += p[0];
                        v.sum_y += p[1];
                        v.top = v.top.max(p[2]);
                        if d < v.nearest.0 {
                            v.nearest = (d, i as u32);
                        }
                    }
                }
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

/// Squared distance of `p` from `f` in x, y.
#[inline(always)]
fn xy_dist2(p: &Vec3, f: [f32; 2]) -> f32 {
    let (dx, dy) = (p[0] - f[0], p[1] - f[1]);
    dx * dx + dy * dy
}

/// The 4-neighbours of pixel `i` in a `w` x `h` image (`None` past an edge).
#[inline(always)]
fn neighbours(i: usize, w: usize, h: usize) -> [Option<usize>; 4] {
    let (col, row) = (i % w, i / w);
    [
        (col > 0).then(|| i - 1),
        (col + 1 < w).then(|| i + 1),
        (row > 0).then(|| i - w),
        (row + 1 < h).then(|| i + w),
    ]
}
