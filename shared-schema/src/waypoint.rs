//! Attributed waypoints and plans.

use crate::geometry::Vec3;
use crate::limits::MAX_PLAN_WAYPOINTS;
use heapless::Vec;
use serde::{Deserialize, Serialize};

/// Which attributes are on: bit `i` is attribute `i` of the manifest's attribute list
/// (e.g. bit 0 "object in gripper", bit 1 "pressing"). Up to eight attributes.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct AttributeMask(pub u8);

impl AttributeMask {
    /// Whether attribute `i` is on (false for `i >= 8`).
    pub fn get(self, i: usize) -> bool {
        i < 8 && self.0 & (1 << i) != 0
    }

    /// The mask with attribute `i` set to `on` (unchanged for `i >= 8`).
    pub fn with(self, i: usize, on: bool) -> Self {
        if i >= 8 {
            return self;
        }
        let bit = 1u8 << i;
        Self(if on { self.0 | bit } else { self.0 & !bit })
    }
}

/// A 3-D point in the robot frame with the attributes that hold on arrival.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct Waypoint {
    /// Tool-centre-point target in the robot frame, metres.
    pub position: Vec3,
    /// Attributes on at this waypoint.
    pub attributes: AttributeMask,
}

/// A plan: the waypoints to visit in order.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct Plan {
    /// Waypoints, first to last.
    pub waypoints: Vec<Waypoint, MAX_PLAN_WAYPOINTS>,
}

impl Plan {
    /// True when every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.waypoints
            .iter()
            .all(|w| w.position.iter().all(|x| x.is_finite()))
    }
}
