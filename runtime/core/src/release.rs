//! Release: open the gripper in place, wait for it to settle, then move on.

use crate::motion::{MoveStep, MoveTo};
use awda_schema::profile::{ActionScale, MoveGains};
use awda_schema::Vec3;

/// Release then move (attribute 1 → 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReleaseThenMove {
    /// Steps spent opening so far.
    pub opening_steps: u16,
    /// The move that follows the opening.
    pub then: MoveTo,
}

/// What one release step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReleaseStep {
    /// Still opening in place: zero delta, gripper open.
    Opening,
    /// Opened; the move produced this.
    Moving(MoveStep),
}

impl ReleaseThenMove {
    /// Release here, then move to `target`.
    pub fn new(target: Vec3) -> Self {
        Self {
            opening_steps: 0,
            then: MoveTo::new(target),
        }
    }

    /// One control step.
    pub fn step(
        &mut self,
        tcp: Vec3,
        settle_steps: u16,
        gains: &MoveGains,
        scale: &ActionScale,
    ) -> ReleaseStep {
        if self.opening_steps < settle_steps {
            self.opening_steps += 1;
            return ReleaseStep::Opening;
        }
        ReleaseStep::Moving(self.then.step(tcp, gains, scale))
    }
}
