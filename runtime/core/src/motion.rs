//! The free-space move: a straight line towards a target.
//!
//! `a = gain · Δ`, then the whole vector is scaled so that its largest component is at
//! most `max_component`: scaling, not clipping each axis, keeps the line straight.

use awda_schema::profile::{ActionScale, MoveGains};
use awda_schema::Vec3;

/// Euclidean length.
#[inline]
pub fn norm(v: Vec3) -> f32 {
    libm::sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
}

/// `a - b`.
#[inline]
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The normalised delta that moves `tcp` towards `target`.
pub fn move_delta(tcp: Vec3, target: Vec3, gain: f32, scale: &ActionScale) -> Vec3 {
    let d = sub(target, tcp);
    let mut a = [gain * d[0], gain * d[1], gain * d[2]];
    let largest = a.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    if largest > scale.max_component && largest > 0.0 {
        let s = scale.max_component / largest;
        for x in a.iter_mut() {
            *x *= s;
        }
    }
    a
}

/// `scale` with its largest component lowered to `speed` (action units); 0 or a speed
/// above the limit leaves it as it is. The profile's lift and carry speeds use it.
pub fn capped(scale: ActionScale, speed: f32) -> ActionScale {
    let mut out = scale;
    if speed > 0.0 {
        out.max_component = out.max_component.min(speed);
    }
    out
}

/// What one step of a move produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MoveStep {
    /// Apply this delta.
    Delta(Vec3),
    /// Within tolerance of the target: done, no action needed.
    Reached,
    /// The step cap ran out before the target was reached.
    TimedOut,
}

/// A move towards one target, with its own step counter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoveTo {
    /// Target tool-centre point, robot frame.
    pub target: Vec3,
    /// Steps taken so far.
    pub steps: u16,
}

impl MoveTo {
    /// A fresh move towards `target`.
    pub fn new(target: Vec3) -> Self {
        Self { target, steps: 0 }
    }

    /// One control step from `tcp`.
    pub fn step(&mut self, tcp: Vec3, gains: &MoveGains, scale: &ActionScale) -> MoveStep {
        if norm(sub(self.target, tcp)) <= gains.tolerance {
            return MoveStep::Reached;
        }
        if self.steps >= gains.max_steps {
            return MoveStep::TimedOut;
        }
        self.steps += 1;
        MoveStep::Delta(move_delta(tcp, self.target, gains.gain, scale))
    }
}
