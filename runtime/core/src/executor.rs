//! The plan executor: one control step in, one command out.
//!
//! It owns the plan, the running primitive, the localiser's buffers and the safety
//! state. Every path through [`Executor::step`] ends in a [`Command`]; bad input,
//! missing depth, a late state, a timed-out primitive or an earlier error all give the
//! safe hold (zero delta, gripper command unchanged) with the reason in the status. A
//! plan completed by a move or a grasp instead keeps servoing to its last waypoint.

use crate::grasp::Grasp;
use crate::localise::{LocaliseError, Localiser, ObjectFix, Reference};
use crate::motion::{move_delta, norm, sub};
use crate::plan::{prepare_plan, PlanError, PreparedPlan};
use crate::primitive::{Active, Hand, Limits, Outcome};
use crate::safety::{finite3, hold, sanitise, Watchdog};
use crate::table::{Transition, TransitionTable};
use awda_schema::manifest::AttributeTiming;
use awda_schema::message::{Command, EpisodeSummary, PlanReport, State};
use awda_schema::{HoldReason, Intrinsics, Plan, Primitive, Status, Vec3};
use heapless::Vec;

/// A hand that moves less than this (metres) after the plan's end stands still: an
/// object it still holds is let go after the profile's `release_idle_steps` of it.
pub const STILL: f32 = 0.002;

/// Most events kept per step.
pub const MAX_EVENTS: usize = 8;

/// Something worth a log line, produced by the last step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ExecutorEvent {
    /// Waypoint reached (index).
    Reached(u8),
    /// A primitive ran out of steps at this waypoint.
    Aborted(u8, Primitive),
    /// A grasp closed on nothing at this waypoint.
    GraspMissed(u8),
    /// The object slipped out of the gripper during the carry to this waypoint.
    Slipped(u8),
    /// The grasp of this waypoint starts again (re-localising from where the hand is).
    GraspRetry(u8),
    /// Localisation found the object here.
    Located(ObjectFix),
    /// Localisation found no object (the grasp falls back on the plan's point).
    NoObject,
    /// The input was refused; the text says why.
    BadInput(&'static str),
    /// The state came later than the watchdog allows.
    Watchdog,
    /// The episode's step limit is reached.
    StepLimit,
}

/// The executor. About 113 KiB (the localiser's buffers): create it once at start-up.
pub struct Executor {
    lim: Limits,
    table: TransitionTable,
    timing: AttributeTiming,
    localiser: Localiser,
    intrinsics: Intrinsics,
    plan: Option<PreparedPlan>,
    index: usize,
    active: Option<Active>,
    last_gripper: f32,
    asked_depth: bool,
    faulted: bool,
    /// The watchdog stopped this episode: holds until the next `start_episode`.
    stopped: bool,
    watchdog: Watchdog,
    episode: u32,
    steps: u32,
    reached: u8,
    aborts: u16,
    holds: u32,
    retries: u16,
    /// The waypoint of the grasp that holds the object now (a slip goes back to it).
    holding: Option<usize>,
    /// Consecutive carry steps the gripper has read closed on nothing.
    empty_steps: u16,
    /// Whether the plan's end is held by servoing to the last waypoint (see `settle`).
    settles: bool,
    /// Bit `i`: the grasp of waypoint `i` starts in place (see `detour`).
    in_place: u16,
    /// Steps since the plan's last waypoint that the hand stayed within [`STILL`] of
    /// `still_at` (see `lets_go`).
    idle_steps: u16,
    still_at: Vec3,
    events: Vec<ExecutorEvent, MAX_EVENTS>,
}

impl Executor {
    /// An executor for a robot; `intrinsics` are the expected eye-in-hand ones until an
    /// episode brings the real ones.
    pub fn new(lim: Limits, table: TransitionTable, intrinsics: Intrinsics) -> Self {
        Self {
            lim,
            table,
            timing: AttributeTiming::End,
            localiser: Localiser::default(),
            intrinsics,
            plan: None,
            index: 0,
            active: None,
            last_gripper: lim.gripper.open,
            asked_depth: false,
            faulted: false,
            stopped: false,
            watchdog: Watchdog::new(lim.safety.watchdog_ms),
            episode: 0,
            steps: 0,
            reached: 0,
            aborts: 0,
            holds: 0,
            retries: 0,
            holding: None,
            empty_steps: 0,
            settles: false,
            in_place: 0,
            idle_steps: 0,
            still_at: [0.0; 3],
            events: Vec::new(),
        }
    }

    /// Replaces the transition table (e.g. when a model brings another attribute list).
    pub fn set_table(&mut self, table: TransitionTable) {
        self.table = table;
    }

    /// The profile numbers in use.
    pub fn limits(&self) -> &Limits {
        &self.lim
    }

    /// Starts an episode: forgets the plan, the fault and the counters.
    pub fn start_episode(&mut self, episode: u32, eye_in_hand: Intrinsics) {
        self.episode = episode;
        self.intrinsics = eye_in_hand;
        self.plan = None;
        self.index = 0;
        self.active = None;
        self.last_gripper = self.lim.gripper.open;
        self.asked_depth = false;
        self.faulted = false;
        self.stopped = false;
        self.watchdog.disarm();
        self.steps = 0;
        self.reached = 0;
        self.aborts = 0;
        self.holds = 0;
        self.retries = 0;
        self.holding = None;
        self.empty_steps = 0;
        self.settles = false;
        self.in_place = 0;
        self.idle_steps = 0;
        self.events.clear();
    }

    /// Ends the episode: the plan is dropped, so later states are answered with a hold
    /// (no plan) until the next episode starts.
    pub fn end_episode(&mut self) {
        self.plan = None;
        self.active = None;
        self.asked_depth = false;
        self.watchdog.disarm();
    }

    /// Where later plans' grasps expect their objects: the model's training convention
    /// (its manifest's `attributes_from`); `End` until set.
    pub fn set_attribute_timing(&mut self, timing: AttributeTiming) {
        self.timing = timing;
    }

    /// Sets the plan to execute (raised before grasps, clamped) and reports it.
    pub fn set_plan(&mut self, plan: &Plan) -> Result<PlanReport, PlanError> {
        let prepared = prepare_plan(
            plan,
            &self.table,
            self.lim.grasp.approach_raise,
            &self.lim.workspace,
            self.timing,
        )?;
        let report = PlanReport {
            plan: prepared.plan.clone(),
            clamped: prepared.clamped,
        };
        self.active = Some(start_at(&prepared, 0, &self.lim, false));
        self.index = 0;
        self.settles = false;
        self.in_place = 0;
        self.idle_steps = 0;
        self.plan = Some(prepared);
        Ok(report)
    }

    /// Puts `recorded`'s waypoint positions into the plan just set, before its first
    /// waypoint is reached: for replaying a recording on a CPU whose model arithmetic
    /// differs in the last bits, so the execution that follows is compared bit for bit.
    /// Attributes, transitions and flags stay this plan's own. Refused (`false`) without
    /// a fresh plan, or when the waypoint count or any waypoint's attributes differ.
    pub fn adopt_positions(&mut self, recorded: &Plan) -> bool {
        let Some(prepared) = self.plan.as_mut() else {
            return false;
        };
        let ours = &mut prepared.plan.waypoints;
        let same = self.index == 0
            && ours.len() == recorded.waypoints.len()
            && ours
                .iter()
                .zip(&recorded.waypoints)
                .all(|(a, b)| a.attributes == b.attributes);
        if !same {
            return false;
        }
        let moved = ours
            .iter()
            .zip(&recorded.waypoints)
            .any(|(a, b)| a.position != b.position);
        for (a, b) in ours.iter_mut().zip(&recorded.waypoints) {
            a.position = b.position;
        }
        // The grasp points came from this CPU's model output too: derive them again from
        // the recorded positions (the raise taken off), or the grasps would differ.
        if moved {
            prepared.regrasp(
                self.lim.grasp.approach_raise,
                &self.lim.workspace,
                self.timing,
            );
        }
        self.active = Some(start_at(prepared, 0, &self.lim, false));
        true
    }

    /// The plan being executed.
    pub fn plan(&self) -> Option<&PreparedPlan> {
        self.plan.as_ref()
    }

    /// Enters the error state: every state is answered with a hold until the next
    /// episode.
    pub fn fault(&mut self) {
        self.faulted = true;
    }

    /// True after [`Self::fault`] in this episode.
    pub fn is_faulted(&self) -> bool {
        self.faulted
    }

    /// True when the watchdog has run out at `now_ms` (for a caller's log line; the
    /// next state is answered with a hold).
    pub fn watchdog_expired(&self, now_ms: u64) -> bool {
        self.watchdog.expired(now_ms)
    }

    /// When [`Self::tick`] will stop the episode if no valid state comes first: armed
    /// from the first valid state of an episode until it ends, a fault or a stop.
    pub fn watchdog_deadline(&self) -> Option<u64> {
        if self.faulted || self.stopped {
            return None;
        }
        self.watchdog.deadline()
    }

    /// Time since the last valid state at `now_ms`, while the watchdog is armed.
    pub fn watchdog_silence(&self, now_ms: u64) -> Option<u64> {
        self.watchdog.silence(now_ms)
    }

    /// True after the watchdog stopped this episode (until the next episode).
    pub fn watchdog_stopped(&self) -> bool {
        self.stopped
    }

    /// Time passing without input: when no valid state came within the watchdog limit,
    /// stops the episode and returns the hold to send now (gripper unchanged). Later
    /// states are answered with the same hold until the next episode: a stopped plan is
    /// never resumed.
    pub fn tick(&mut self, now_ms: u64) -> Option<Command> {
        if self.faulted || self.stopped || !self.watchdog.expired(now_ms) {
            return None;
        }
        self.events.clear();
        self.stop();
        Some(self.hold(HoldReason::Watchdog, false))
    }

    fn stop(&mut self) {
        self.stopped = true;
        self.watchdog.disarm();
        self.active = None;
        self.event(ExecutorEvent::Watchdog);
    }

    /// What the last step noticed.
    pub fn events(&self) -> &[ExecutorEvent] {
        &self.events
    }

    /// The episode's summary so far.
    pub fn summary(&self, success: bool) -> EpisodeSummary {
        EpisodeSummary {
            episode: self.episode,
            steps: self.steps,
            success,
            waypoints_reached: self.reached,
            aborts: self.aborts,
            holds: self.holds,
            retries: self.retries,
        }
    }

    /// One control step at time `now_ms` (any monotonic clock, milliseconds).
    pub fn step(&mut self, s: &State, now_ms: u64) -> Command {
        self.events.clear();
        self.steps = self.steps.saturating_add(1);
        if self.faulted {
            return self.hold(HoldReason::Error, false);
        }
        if self.stopped {
            return self.hold(HoldReason::Watchdog, false);
        }
        if !finite3(s.tcp) || !s.gripper.is_finite() {
            // not a valid state: it does not feed the watchdog
            self.event(ExecutorEvent::BadInput("state has NaN or Inf"));
            return self.hold(HoldReason::BadInput, self.asked_depth);
        }
        if self.watchdog.feed(now_ms) {
            // came too late (the link was not polled in time): the same stop as a tick
            self.stop();
            return self.hold(HoldReason::Watchdog, false);
        }
        if self.plan.is_none() {
            return self.hold(HoldReason::NoPlan, false);
        }
        if s.step >= self.lim.safety.max_episode_steps {
            self.event(ExecutorEvent::StepLimit);
            return self.hold(HoldReason::StepLimit, false);
        }
        let mut fix = None;
        if self.active.as_ref().is_some_and(|a| a.wants_depth()) {
            match self.localise(s) {
                Ok(f) => fix = f,
                Err(why) => {
                    self.event(ExecutorEvent::BadInput(why));
                    if let Some(a) = self.active.as_mut() {
                        a.count_hold();
                    }
                    return self.hold(HoldReason::BadInput, true);
                }
            }
        }
        self.run(s.tcp, s.gripper, fix)
    }

    /// Localises when depth came. `Ok(None)`: no depth and none was asked for.
    fn localise(
        &mut self,
        s: &State,
    ) -> Result<Option<Result<ObjectFix, LocaliseError>>, &'static str> {
        let Some(obs) = s.depth.as_ref() else {
            return if self.asked_depth {
                Err("depth image asked for but missing")
            } else {
                Ok(None)
            };
        };
        // Objects must stand clear of the fingertips: the fingers are in view.
        let ceiling = s.tcp[2] - self.lim.depth.min_object_height;
        // The grasp's object, not whatever lies under the image centre: in clutter the
        // centre shifts from one object to the next as the hand moves.
        // The window stays on the plan's point: centred on the last fix it would creep
        // along a large component, step by step.
        let reference = Reference {
            near: self.active.as_ref().and_then(|a| a.expected_object()),
            focus: self.active.as_ref().and_then(|a| a.grasp_point()),
        };
        match self
            .localiser
            .locate_near(obs, &self.intrinsics, &self.lim.depth, ceiling, reference)
        {
            Ok(f) => {
                self.event(ExecutorEvent::Located(f));
                Ok(Some(Ok(f)))
            }
            Err(LocaliseError::NoObject) => {
                self.event(ExecutorEvent::NoObject);
                Ok(Some(Err(LocaliseError::NoObject)))
            }
            Err(LocaliseError::BadImage(_)) => Err("depth image malformed or too large"),
            Err(LocaliseError::IntrinsicsMismatch) => {
                Err("depth image size differs from the eye-in-hand intrinsics")
            }
            Err(LocaliseError::BadCamera) => Err("eye-in-hand intrinsics or pose invalid"),
        }
    }

    /// Steps the active primitive, moving through reached waypoints in the same step.
    fn run(
        &mut self,
        tcp: Vec3,
        gripper: f32,
        mut fix: Option<Result<ObjectFix, LocaliseError>>,
    ) -> Command {
        loop {
            if self.slipped(gripper) {
                self.retry(tcp); // the grasp is redone, or forgotten if no retry is left
            }
            let Some(active) = self.active.as_mut() else {
                self.asked_depth = false;
                self.count_still(tcp);
                if self.lets_go(gripper) {
                    self.last_gripper = self.lim.gripper.open;
                }
                let action = self.settle(tcp);
                return self.command(action, Primitive::Hold, Status::PlanComplete);
            };
            let primitive = active.primitive();
            match active.step(tcp, gripper, fix.take(), &self.lim) {
                Outcome::Act { action, want_depth } => {
                    let (action, ok) =
                        sanitise(action, self.lim.action.max_component, self.last_gripper);
                    if !ok {
                        self.event(ExecutorEvent::BadInput("primitive produced NaN"));
                        return self.hold(HoldReason::BadInput, self.asked_depth);
                    }
                    self.last_gripper = action.gripper;
                    self.asked_depth = want_depth;
                    let mut c = self.command(action, primitive, Status::Running);
                    c.want_depth = want_depth;
                    return c;
                }
                Outcome::Done { held } => {
                    let i = self.index as u8;
                    if held == Some(false) {
                        self.event(ExecutorEvent::GraspMissed(i));
                        // only an object the grasp saw is worth finding again: a plan
                        // that closes the hand over nothing (a button) just goes on
                        if self.grasp_saw_object() {
                            self.holding = Some(self.index);
                            if self.retry(tcp) {
                                continue;
                            }
                        }
                    }
                    self.holding = (held == Some(true)).then_some(self.index);
                    self.reached = self.reached.saturating_add(1);
                    self.event(ExecutorEvent::Reached(i));
                    self.advance();
                    self.settles = primitive != Primitive::Carry;
                }
                Outcome::Aborted => {
                    self.aborts = self.aborts.saturating_add(1);
                    self.event(ExecutorEvent::Aborted(self.index as u8, primitive));
                    if !self.detour() {
                        self.advance();
                    }
                    self.settles = false;
                    // Hold this step (the safe action), asking for depth if the next
                    // primitive will want it.
                    let next_depth = self.active.as_ref().is_some_and(|a| a.wants_depth());
                    return self.hold(HoldReason::PrimitiveTimeout, next_depth);
                }
            }
        }
    }

    /// After the last waypoint: keep servoing to it with the hand as it is, where the
    /// last primitive was a move or a grasp. A move stops within its tolerance, and a
    /// grasp as the last waypoint ends lifted above it, while Meta-World's experts end
    /// there pressing, pulling or holding. A zero hold instead after a carry, whose
    /// loaded hand still catches up with the motion it was commanded, and after a
    /// primitive that ran out of steps, blocked by contact: the zero hold keeps the push
    /// built up against the obstacle (docs/BENCHMARKS.md: "the hand during free moves,
    /// and the plan's end").
    fn settle(&self, tcp: Vec3) -> awda_schema::Action {
        let mut action = hold(self.last_gripper);
        if !self.settles {
            return action;
        }
        if let Some(w) = self.plan.as_ref().and_then(|p| p.plan.waypoints.last()) {
            action.delta = move_delta(tcp, w.position, self.lim.motion.gain, &self.lim.action);
        }
        action
    }

    /// Counts the plan's end steps on which the hand stays within [`STILL`] of where the
    /// count began; a hand that moves further starts it again (a loaded hand still
    /// catching up with its carry may yet bring the object to its goal).
    fn count_still(&mut self, tcp: Vec3) {
        if self.idle_steps == 0 || norm(sub(tcp, self.still_at)) > STILL {
            self.still_at = tcp;
            self.idle_steps = 0;
        }
        self.idle_steps = self.idle_steps.saturating_add(1);
    }

    /// True when the plan is over and the hand, commanded closed, still holds something
    /// (the opening reads above closed-on-nothing) after standing still for the
    /// profile's `release_idle_steps`: the plan ended short of where its carry lets go.
    fn lets_go(&self, gripper: f32) -> bool {
        let g = &self.lim.gripper;
        let closed = self.last_gripper == g.close;
        g.release_idle_steps > 0
            && self.idle_steps >= g.release_idle_steps
            && closed
            && gripper > g.closed_on_nothing
    }

    /// True while the active grasp has localised an object at least once.
    fn grasp_saw_object(&self) -> bool {
        matches!(self.active, Some(Active::Grasp(g)) if g.object.is_some())
    }

    /// True when a carry's gripper has read closed on nothing for the profile's
    /// `slip_steps`: the object is gone. Said once per grasp (the grasp is then either
    /// redone or forgotten).
    fn slipped(&mut self, gripper: f32) -> bool {
        let carrying = matches!(
            self.active,
            Some(Active::Move {
                hand: Hand::Holding,
                ..
            })
        );
        let empty = gripper <= self.lim.gripper.closed_on_nothing;
        if !carrying || self.holding.is_none() || !empty {
            self.empty_steps = 0;
            return false;
        }
        self.empty_steps = self.empty_steps.saturating_add(1);
        if self.empty_steps < self.lim.grasp.slip_steps.max(1) {
            return false;
        }
        self.empty_steps = 0;
        self.event(ExecutorEvent::Slipped(self.index as u8));
        true
    }

    /// Starts the grasp of waypoint `holding` again if the profile's retries allow:
    /// centred over where the hand is now (the object fell, or was missed, below it) at
    /// the plan's grasp height; the grasp then re-localises. False (and the grasp is
    /// forgotten) when no retry is left.
    fn retry(&mut self, tcp: Vec3) -> bool {
        let (Some(at), Some(plan)) = (self.holding.take(), self.plan.as_ref()) else {
            return false;
        };
        if self.retries >= self.lim.grasp.retries {
            return false;
        }
        self.retries += 1;
        let z = plan.grasp_points[at][2];
        self.index = at;
        self.active = Some(Active::Grasp(Grasp::new([tcp[0], tcp[1], z])));
        self.event(ExecutorEvent::GraspRetry(at as u8));
        true
    }

    /// After the move to a waypoint raised for the grasp that follows ran out of steps,
    /// or that grasp did with nothing in the hand: the way down onto the object from
    /// above is blocked (coffee-pull's spout over the mug holds the hand on top of the
    /// machine). The plan's own path is taken instead, once per grasp: back to the
    /// waypoint before (when a free move reaches it), then to the raised waypoint as the
    /// plan gave it with the hand open, and the grasp starts there in place.
    /// False, and the plan goes on as before, for any other timeout.
    fn detour(&mut self) -> bool {
        // a grasp that timed out holding nothing was blocked from above the same way
        let empty = matches!(self.active, Some(Active::Grasp(Grasp { held: false, .. })));
        let i = match self.index.checked_sub(1) {
            Some(j) if empty => j,
            _ => self.index,
        };
        let Some(plan) = self.plan.as_mut() else {
            return false;
        };
        let raised = i < 16 && plan.raised & (1 << i) != 0;
        if !raised || plan.transitions.get(i + 1) != Some(&Transition::Grasp) {
            return false;
        }
        plan.raised &= !(1 << i);
        // down to the object with the hand open: the grasp closes it
        if plan.transitions[i] == Transition::MoveClosed {
            plan.transitions[i] = Transition::Move;
        }
        let w = &mut plan.plan.waypoints[i].position;
        w[2] -= self.lim.grasp.approach_raise;
        *w = crate::safety::clamp_point(*w, &self.lim.workspace).0;
        self.in_place |= 1 << (i + 1);
        let back = i.checked_sub(1).filter(|&j| {
            matches!(
                plan.transitions[j],
                Transition::Move | Transition::MoveClosed
            )
        });
        self.index = back.unwrap_or(i);
        self.active = Some(start_at(plan, self.index, &self.lim, false));
        true
    }

    /// Moves on to the next waypoint, or to plan complete.
    fn advance(&mut self) {
        self.index += 1;
        let i = self.index;
        let in_place = i < 16 && self.in_place & (1 << i) != 0;
        self.active = self
            .plan
            .as_ref()
            .filter(|p| i < p.transitions.len())
            .map(|p| start_at(p, i, &self.lim, in_place));
    }

    fn hold(&mut self, reason: HoldReason, want_depth: bool) -> Command {
        self.holds = self.holds.saturating_add(1);
        self.asked_depth = want_depth;
        let mut c = self.command(
            hold(self.last_gripper),
            Primitive::Hold,
            Status::Holding(reason),
        );
        c.want_depth = want_depth;
        c
    }

    fn command(
        &self,
        action: awda_schema::Action,
        primitive: Primitive,
        status: Status,
    ) -> Command {
        Command {
            action,
            primitive,
            waypoint: self.index.min(255) as u8,
            want_depth: false,
            status,
        }
    }

    fn event(&mut self, e: ExecutorEvent) {
        // Dropping an event past the capacity loses a log line, never a command.
        let _ = self.events.push(e);
    }
}

/// The primitive that reaches waypoint `i` of `plan` (`i` < its transitions' count); a
/// grasp `in_place` starts without its hover (see `Executor::detour`).
fn start_at(plan: &PreparedPlan, i: usize, lim: &Limits, in_place: bool) -> Active {
    let (t, next) = (plan.transitions[i], plan.transitions.get(i + 1).copied());
    let pushing = !plan.transitions.contains(&Transition::Grasp);
    match t {
        Transition::Grasp if in_place => Active::Grasp(Grasp::in_place(plan.grasp_points[i])),
        Transition::Grasp => Active::start(t, plan.grasp_points[i], next, pushing, lim),
        _ => Active::start(t, plan.plan.waypoints[i].position, next, pushing, lim),
    }
}
