//! Safety rules: workspace clamping, finite checks, the safe hold, the watchdog.

use awda_schema::profile::Workspace;
use awda_schema::{Action, Vec3};

/// `p` clamped into the workspace box, and whether anything changed.
pub fn clamp_point(p: Vec3, ws: &Workspace) -> (Vec3, bool) {
    let mut out = p;
    for (i, x) in out.iter_mut().enumerate() {
        *x = x.clamp(ws.low[i], ws.high[i]);
    }
    (out, out != p)
}

/// True when every component is finite.
pub fn finite3(v: Vec3) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The safe action: hold position (zero delta), gripper command unchanged.
pub fn hold(gripper: f32) -> Action {
    Action {
        delta: [0.0; 3],
        gripper,
    }
}

/// An action made safe to send: each component within ±`max`, non-finite → hold.
pub fn sanitise(action: Action, max: f32, last_gripper: f32) -> (Action, bool) {
    if !finite3(action.delta) || !action.gripper.is_finite() {
        return (hold(last_gripper), false);
    }
    let mut a = action;
    for x in a.delta.iter_mut() {
        *x = x.clamp(-max, max);
    }
    a.gripper = a.gripper.clamp(-1.0, 1.0);
    (a, true)
}

/// Trips when the gap between two inputs exceeds the limit.
///
/// Time comes from the caller (milliseconds on any monotonic clock) so replays, which
/// feed recorded times, make the same decisions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Watchdog {
    last_ms: Option<u64>,
    limit_ms: u64,
}

impl Watchdog {
    /// A watchdog with the given limit; disarmed until the first feed.
    pub fn new(limit_ms: u32) -> Self {
        Self {
            last_ms: None,
            limit_ms: limit_ms as u64,
        }
    }

    /// Stops watching (between episodes).
    pub fn disarm(&mut self) {
        self.last_ms = None;
    }

    /// Records an input at `now_ms`; true when it came later than the limit after the
    /// previous one.
    pub fn feed(&mut self, now_ms: u64) -> bool {
        let late = self
            .last_ms
            .is_some_and(|t| now_ms.saturating_sub(t) > self.limit_ms);
        self.last_ms = Some(now_ms);
        late
    }

    /// Time since the last input, when armed.
    pub fn silence(&self, now_ms: u64) -> Option<u64> {
        self.last_ms.map(|t| now_ms.saturating_sub(t))
    }

    /// The first time at which [`Self::expired`] is true, when armed.
    pub fn deadline(&self) -> Option<u64> {
        self.last_ms
            .map(|t| t.saturating_add(self.limit_ms).saturating_add(1))
    }

    /// True when armed and nothing came for longer than the limit before `now_ms`.
    pub fn expired(&self, now_ms: u64) -> bool {
        self.last_ms
            .is_some_and(|t| now_ms.saturating_sub(t) > self.limit_ms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamps_and_reports() {
        let ws = Workspace {
            low: [-0.5, 0.35, 0.0],
            high: [0.5, 1.0, 0.45],
        };
        assert_eq!(clamp_point([0.0, 0.5, 0.1], &ws), ([0.0, 0.5, 0.1], false));
        assert_eq!(clamp_point([0.9, 0.1, -0.2], &ws), ([0.5, 0.35, 0.0], true));
    }

    #[test]
    fn sanitise_rejects_nan() {
        let bad = Action {
            delta: [f32::NAN, 0.0, 0.0],
            gripper: 1.0,
        };
        assert_eq!(sanitise(bad, 1.0, -1.0), (hold(-1.0), false));
        let big = Action {
            delta: [3.0, -2.0, 0.5],
            gripper: 4.0,
        };
        let (a, ok) = sanitise(big, 1.0, -1.0);
        assert!(ok);
        assert_eq!(a.delta, [1.0, -1.0, 0.5]);
        assert_eq!(a.gripper, 1.0);
    }

    #[test]
    fn watchdog_trips_on_gap() {
        let mut w = Watchdog::new(100);
        assert!(!w.feed(0));
        assert!(!w.feed(100));
        assert!(!w.expired(150));
        assert!(w.expired(201));
        assert_eq!(w.deadline(), Some(201));
        assert!(w.feed(250));
        w.disarm();
        assert!(!w.feed(10_000));
    }
}
