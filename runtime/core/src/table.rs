//! Which primitive reaches a waypoint: a table keyed by (attributes before, attributes
//! after), generic over the number of attributes.
//!
//! With k attributes a dense table has 2^k × 2^k cells; most attributes do not change
//! the primitive, so the table stores rules with a "care" mask instead: a rule matches
//! when the cared-for bits of both masks equal its own. The first match wins, and a
//! pair no rule covers is a free-space move.

use awda_schema::{AttributeMask, Primitive};
use heapless::Vec;

/// Most rules a table holds.
pub const MAX_RULES: usize = 32;

/// The primitive (or sequence) that takes the robot to the next waypoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transition {
    /// Free-space straight-line move, gripper open.
    Move,
    /// Grasp the object at the waypoint (which ends lifted above it).
    Grasp,
    /// Straight-line move with the gripper closed.
    Carry,
    /// Open the gripper in place, then move with it open.
    ReleaseThenMove,
}

impl Transition {
    /// The primitive reported on the wire.
    pub fn primitive(self) -> Primitive {
        match self {
            Transition::Move => Primitive::Move,
            Transition::Grasp => Primitive::Grasp,
            Transition::Carry => Primitive::Carry,
            Transition::ReleaseThenMove => Primitive::Release,
        }
    }
}

/// One row: `(before & care, after & care) == (before, after)` selects `transition`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rule {
    /// Bits this rule looks at.
    pub care: AttributeMask,
    /// Required value of the cared-for bits before.
    pub before: AttributeMask,
    /// Required value of the cared-for bits after.
    pub after: AttributeMask,
    /// What runs.
    pub transition: Transition,
}

/// The table; see the module documentation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TransitionTable {
    attributes: u8,
    rules: Vec<Rule, MAX_RULES>,
}

impl TransitionTable {
    /// An empty table for `k` attributes (every pair a move).
    pub fn new(k: usize) -> Self {
        Self {
            attributes: k.min(8) as u8,
            rules: Vec::new(),
        }
    }

    /// METHOD.md's four primitives on the "object in gripper" attribute at bit `bit`:
    /// 0→0 move, 0→1 grasp, 1→1 carry, 1→0 release then move. Other attributes do not
    /// change the primitive.
    pub fn object_in_gripper(k: usize, bit: usize) -> Self {
        let mut t = Self::new(k);
        let m = AttributeMask(0).with(bit, true);
        let z = AttributeMask(0);
        for (before, after, transition) in [
            (z, z, Transition::Move),
            (z, m, Transition::Grasp),
            (m, m, Transition::Carry),
            (m, z, Transition::ReleaseThenMove),
        ] {
            // four rules always fit
            let _ = t.push(Rule {
                care: m,
                before,
                after,
                transition,
            });
        }
        t
    }

    /// Number of attributes the table is for.
    pub fn attributes(&self) -> usize {
        self.attributes as usize
    }

    /// Appends a rule (lower priority than the existing ones); gives it back when full.
    pub fn push(&mut self, rule: Rule) -> Result<(), Rule> {
        self.rules.push(rule)
    }

    /// The transition from `before` to `after`; bits at or above k are ignored.
    pub fn lookup(&self, before: AttributeMask, after: AttributeMask) -> Transition {
        let valid = if self.attributes >= 8 {
            0xff
        } else {
            (1u8 << self.attributes) - 1
        };
        let (b, a) = (before.0 & valid, after.0 & valid);
        self.rules
            .iter()
            .find(|r| b & r.care.0 == r.before.0 && a & r.care.0 == r.after.0)
            .map_or(Transition::Move, |r| r.transition)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_primitives_for_one_attribute() {
        let t = TransitionTable::object_in_gripper(1, 0);
        let (off, on) = (AttributeMask(0), AttributeMask(1));
        assert_eq!(t.lookup(off, off), Transition::Move);
        assert_eq!(t.lookup(off, on), Transition::Grasp);
        assert_eq!(t.lookup(on, on), Transition::Carry);
        assert_eq!(t.lookup(on, off), Transition::ReleaseThenMove);
    }

    #[test]
    fn other_attributes_are_ignored_unless_ruled() {
        // k = 2: bit 1 ("pressing") has no rule, so it never changes the primitive
        let mut t = TransitionTable::object_in_gripper(2, 0);
        assert_eq!(
            t.lookup(AttributeMask(0b10), AttributeMask(0b11)),
            Transition::Grasp
        );
        assert_eq!(
            t.lookup(AttributeMask(0b00), AttributeMask(0b10)),
            Transition::Move
        );
        // bits beyond k are masked off
        assert_eq!(
            t.lookup(AttributeMask(0), AttributeMask(0b100)),
            Transition::Move
        );
        // a rule inserted in front overrides
        let mut front = TransitionTable::new(2);
        front
            .push(Rule {
                care: AttributeMask(0b11),
                before: AttributeMask(0b00),
                after: AttributeMask(0b11),
                transition: Transition::Carry,
            })
            .unwrap();
        for r in t.rules.iter() {
            front.push(*r).unwrap();
        }
        t = front;
        assert_eq!(
            t.lookup(AttributeMask(0), AttributeMask(0b11)),
            Transition::Carry
        );
        assert_eq!(
            t.lookup(AttributeMask(0), AttributeMask(0b01)),
            Transition::Grasp
        );
    }
}
