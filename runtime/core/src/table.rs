//! Which primitive reaches a waypoint: a table keyed by (attributes before, attributes
//! after), generic over the number of attributes.
//!
//! With k attributes a dense table has 2^k × 2^k cells; most attributes do not change
//! the primitive, so the table stores rules with a "care" mask instead: a rule matches
//! when the cared-for bits of both masks equal its own. The first match wins, and a
//! pair no rule covers is a free-space move.

use awda_schema::{AttributeMask, Primitive};
use heapless::Vec;

/// The attribute that selects grasp, carry and release.
pub const OBJECT_IN_GRIPPER: &str = "object_in_gripper";
/// The attribute that closes the hand during a free move.
pub const HAND_CLOSED: &str = "hand_closed";

/// Most rules a table holds.
pub const MAX_RULES: usize = 32;

/// The primitive (or sequence) that takes the robot to the next waypoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transition {
    /// Free-space straight-line move, gripper open.
    Move,
    /// Free-space straight-line move with the hand closed on nothing (pushing, pulling
    /// or pressing with the fingertips); no slip is watched for.
    MoveClosed,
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
            Transition::Move | Transition::MoveClosed => Primitive::Move,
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

    /// The table for a model's attribute names: METHOD.md's four primitives on
    /// "object_in_gripper" (bit 0 when absent), and where "hand_closed" is listed, a
    /// free move towards a waypoint that has it on runs with the hand closed.
    pub fn for_attributes<'a>(names: impl IntoIterator<Item = &'a str>) -> Self {
        let (mut k, mut grasp, mut hand) = (0, None, None);
        for (i, name) in names.into_iter().enumerate() {
            k = i + 1;
            match name {
                OBJECT_IN_GRIPPER => grasp = grasp.or(Some(i)),
                HAND_CLOSED => hand = hand.or(Some(i)),
                _ => {}
            }
        }
        let grasp = grasp.unwrap_or(0);
        let base = Self::object_in_gripper(k.max(1), grasp);
        let Some(hand) = hand.filter(|&h| h != grasp && h < 8) else {
            return base;
        };
        let (g, h) = (
            AttributeMask(0).with(grasp, true),
            AttributeMask(0).with(hand, true),
        );
        let mut t = Self::new(base.attributes());
        // in front of the object rules, whose 0 -> 0 "move" would match first: no object
        // before (hand either way), no object and the hand closed after
        for before in [AttributeMask(0), h] {
            let _ = t.push(Rule {
                care: AttributeMask(g.0 | h.0),
                before,
                after: h,
                transition: Transition::MoveClosed,
            });
        }
        for r in base.rules.iter() {
            let _ = t.push(*r);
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

    #[test]
    fn hand_closed_closes_free_moves_only() {
        let t = TransitionTable::for_attributes([OBJECT_IN_GRIPPER, HAND_CLOSED]);
        let (free, hand, obj, both) = (
            AttributeMask(0b00),
            AttributeMask(0b10),
            AttributeMask(0b01),
            AttributeMask(0b11),
        );
        assert_eq!(t.lookup(free, hand), Transition::MoveClosed);
        assert_eq!(t.lookup(hand, hand), Transition::MoveClosed);
        assert_eq!(t.lookup(hand, free), Transition::Move);
        assert_eq!(t.lookup(free, free), Transition::Move);
        // the object attribute rules whatever the hand bit says
        assert_eq!(t.lookup(hand, both), Transition::Grasp);
        assert_eq!(t.lookup(both, both), Transition::Carry);
        assert_eq!(t.lookup(obj, hand), Transition::ReleaseThenMove);
        assert_eq!(t.lookup(both, hand), Transition::ReleaseThenMove);
    }

    #[test]
    fn names_pick_the_bits() {
        // a k = 1 model: the paper's table, no closed-hand moves
        let one = TransitionTable::for_attributes([OBJECT_IN_GRIPPER]);
        assert_eq!(one, TransitionTable::object_in_gripper(1, 0));
        // listed in another order, or beside an attribute without rules
        let t = TransitionTable::for_attributes(["pressing", HAND_CLOSED, OBJECT_IN_GRIPPER]);
        assert_eq!(t.attributes(), 3);
        for (after, want) in [
            (0b010, Transition::MoveClosed),
            (0b100, Transition::Grasp),
            (0b001, Transition::Move),
        ] {
            assert_eq!(t.lookup(AttributeMask(0), AttributeMask(after)), want);
        }
    }
}
