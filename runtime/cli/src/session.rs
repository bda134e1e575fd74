//! The protocol, runtime side: one decoded message in, the replies out.
//!
//! Independent of the transport and of the clock (time comes with each message and
//! with each [`Session::tick`]), so serving a robot and replaying a recording run
//! exactly the same code. One session serves one connection: [`Session::reset`]
//! before the next.

use crate::{debug, info, warn};
use awda_core::table::{HAND_CLOSED, OBJECT_IN_GRIPPER};
use awda_core::{bracket_sample, Executor, ExecutorEvent, Limits, TransitionTable};
use awda_infer::Model;
use awda_schema::message::{
    truncated, DemoFrame, EpisodeStart, ErrorCode, ErrorMessage, HelloAck, Observation, State,
};
use awda_schema::{CameraMatrix, Message, Plan, RobotProfile, PROTOCOL_VERSION};
use heapless::Vec as HVec;

/// Replies to one message (never more than two) and whether to close the link.
#[derive(Debug, Default)]
pub struct Replies {
    /// Messages to send, in order.
    pub messages: HVec<Message<'static>, 2>,
    /// Close the connection after sending.
    pub close: bool,
}

impl Replies {
    fn one(m: Message<'static>) -> Self {
        let mut r = Self::default();
        let _ = r.messages.push(m);
        r
    }

    /// These replies followed by `m` (dropped past two: never the case here).
    fn then(mut self, m: Message<'static>) -> Self {
        let _ = self.messages.push(m);
        self
    }
}

/// The demo and observation of the episode being set up.
struct Setup {
    camera: CameraMatrix,
    /// Demo frame chosen for each model slot.
    picks: HVec<u16, { awda_core::sampling::MAX_MODEL_FRAMES }>,
    expected: u16,
    received: u16,
}

/// Session state and the buffers allocated once at start-up.
pub struct Session {
    profile: RobotProfile,
    exec: Box<Executor>,
    model: Option<Model>,
    max_demo_frames: u16,
    /// The shared token a `HelloToken` must carry (`None`: no token needed).
    token: Option<String>,
    greeted: bool,
    /// A `Hello` was refused on this connection (the binary's exit status says so).
    refused: bool,
    /// The open episode (between `EpisodeStart` and `EpisodeEnd`).
    episode: Option<u32>,
    /// The last `State::step` of the open episode.
    last_step: Option<u32>,
    setup: Option<Setup>,
    /// T model frames, H x W x 3 each, filled as the chosen demo frames arrive.
    demo: Vec<u8>,
    obs: Vec<u8>,
}

impl Session {
    /// A session for `profile`, with a model or (oracle mode) without.
    pub fn new(profile: RobotProfile, model: Option<Model>, max_demo_frames: u16) -> Self {
        let exec = Box::new(fresh_executor(&profile, model.as_ref()));
        let (demo_len, obs_len) = model.as_ref().map_or((0, 0), |m| m.input_sizes());
        Self {
            profile,
            exec,
            model,
            max_demo_frames,
            token: None,
            greeted: false,
            refused: false,
            episode: None,
            last_step: None,
            setup: None,
            demo: vec![0; demo_len],
            obs: vec![0; obs_len],
        }
    }

    /// Requires `token` in every `Hello` (a `HelloToken`); `None` requires none.
    pub fn set_token(&mut self, token: Option<String>) {
        self.token = token;
    }

    /// Forgets everything about the connection served so far (greeting, episode, plan,
    /// demo): the next connection starts as on a fresh session. The model stays loaded.
    pub fn reset(&mut self) {
        *self.exec = fresh_executor(&self.profile, self.model.as_ref());
        self.greeted = false;
        self.refused = false;
        self.episode = None;
        self.last_step = None;
        self.setup = None;
    }

    /// True when this connection's `Hello` was refused (wrong version, robot or token).
    pub fn refused(&self) -> bool {
        self.refused
    }

    /// The executor (for tests and benchmarks).
    pub fn executor(&self) -> &Executor {
        &self.exec
    }

    /// When the next [`Session::tick`] can stop the episode (runtime clock, ms).
    pub fn deadline(&self) -> Option<u64> {
        self.exec.watchdog_deadline()
    }

    /// Time passing at `now_ms` without a message: when no valid `State` came within
    /// the profile's watchdog limit, the hold to send now and an `Error` (`Timeout`)
    /// saying the episode was stopped. Later states get the same hold until the next
    /// `EpisodeStart`.
    pub fn tick(&mut self, now_ms: u64) -> Replies {
        let silence = self.exec.watchdog_silence(now_ms).unwrap_or_default();
        let Some(hold) = self.exec.tick(now_ms) else {
            return Replies::default();
        };
        let episode = self.episode.unwrap_or_default();
        let text = format!(
            "no valid State for {silence} ms (limit {} ms): episode {episode} stopped by the watchdog; holding until the next EpisodeStart",
            self.profile.safety.watchdog_ms
        );
        warn!("{text}");
        Replies::one(Message::Command(hold)).then(Message::Error(ErrorMessage {
            code: ErrorCode::Timeout,
            text: truncated(&text),
        }))
    }

    /// Handles one message received at `now_ms`.
    pub fn handle(&mut self, msg: &Message<'_>, now_ms: u64) -> Replies {
        match msg {
            Message::Hello(h) => self.hello(h.protocol, &h.robot, None),
            Message::HelloToken(h) => self.hello(h.protocol, &h.robot, Some(&h.token)),
            _ if !self.greeted => self.error(ErrorCode::Protocol, "expected Hello first", true),
            Message::EpisodeStart(e) => self.episode_start(e),
            Message::DemoFrame(f) => self.demo_frame(f),
            Message::Observation(o) => self.observation(o),
            Message::SetPlan(_) if self.episode.is_none() => self.error(
                ErrorCode::Protocol,
                "SetPlan outside an episode: send EpisodeStart first",
                false,
            ),
            Message::SetPlan(p) => self.set_plan(p),
            Message::State(s) => self.state(s, now_ms),
            Message::EpisodeEnd(e) => {
                let s = self.exec.summary(e.success);
                let how = if self.exec.watchdog_stopped() {
                    " (stopped by the watchdog)"
                } else {
                    ""
                };
                info!(
                    "episode {} ended{how}: success {}, {} steps, {} waypoints reached, {} aborts, {} holds, {} grasps redone",
                    s.episode, s.success, s.steps, s.waypoints_reached, s.aborts, s.holds, s.retries
                );
                self.setup = None;
                self.episode = None;
                self.last_step = None;
                self.exec.end_episode();
                Replies::one(Message::EpisodeSummary(s))
            }
            Message::Error(e) => {
                warn!(
                    "robot sent error {:?}: {}; holding until the next episode",
                    e.code, e.text
                );
                self.exec.fault();
                Replies::default()
            }
            Message::HelloAck(_)
            | Message::Plan(_)
            | Message::Command(_)
            | Message::EpisodeSummary(_) => self.error(
                ErrorCode::Protocol,
                "received a message only the runtime sends",
                false,
            ),
        }
    }

    /// A frame that failed to decode: an error reply, and holds until the next episode.
    pub fn bad_frame(&mut self, why: &str) -> Replies {
        self.error(ErrorCode::BadFrame, why, false)
    }

    fn hello(&mut self, protocol: u8, robot: &str, token: Option<&str>) -> Replies {
        if self.greeted {
            let text = match self.episode {
                Some(e) => format!("a second Hello on this connection, in episode {e}"),
                None => "a second Hello on this connection".to_string(),
            };
            return self.error(ErrorCode::Protocol, &text, false);
        }
        if protocol != PROTOCOL_VERSION {
            let text = format!(
                "protocol {protocol} not supported, this runtime speaks {PROTOCOL_VERSION}"
            );
            return self.refuse(ErrorCode::Version, &text);
        }
        if robot != self.profile.name.as_str() {
            let text = format!(
                "robot `{robot}` does not match profile `{}`",
                self.profile.name
            );
            return self.refuse(ErrorCode::BadInput, &text);
        }
        if let Some(want) = self.token.as_deref() {
            match token {
                None => {
                    return self.refuse(
                        ErrorCode::Unauthorized,
                        "this runtime requires a token: send HelloToken",
                    )
                }
                Some(t) if !crate::token::same(t, want) => {
                    return self.refuse(ErrorCode::Unauthorized, "wrong token")
                }
                Some(_) => {}
            }
        }
        self.greeted = true;
        let (model_id, frames, height, width) = match &self.model {
            Some(m) => {
                let mf = m.manifest();
                (mf.model_id.clone(), mf.frames, mf.height, mf.width)
            }
            None => (Default::default(), 0, 0, 0),
        };
        info!("hello from `{robot}`; model `{model_id}`");
        Replies::one(Message::HelloAck(HelloAck {
            protocol: PROTOCOL_VERSION,
            model_id,
            frames,
            height,
            width,
            max_demo_frames: self.max_demo_frames,
        }))
    }

    fn episode_start(&mut self, e: &EpisodeStart) -> Replies {
        self.exec.start_episode(e.episode, e.eye_in_hand);
        self.setup = None;
        self.episode = Some(e.episode);
        self.last_step = None;
        if !e.camera.is_finite() || !e.eye_in_hand.is_valid() {
            return self.error(
                ErrorCode::BadInput,
                "camera matrix or eye-in-hand intrinsics invalid",
                false,
            );
        }
        if e.demo_frames > 0 {
            let Some(model) = &self.model else {
                return self.error(
                    ErrorCode::Model,
                    "no model loaded: send SetPlan instead of a demo",
                    false,
                );
            };
            if e.demo_frames > self.max_demo_frames {
                let text = format!(
                    "{} demo frames, at most {}",
                    e.demo_frames, self.max_demo_frames
                );
                return self.error(ErrorCode::BadInput, &text, false);
            }
            let mf = model.manifest();
            if awda_core::camera_differs(&e.camera, &mf.camera) {
                warn!("episode {}: the third-person camera differs from the one the model was trained with", e.episode);
            }
            // bracket_sample only fails for zero counts, excluded above and by the manifest check
            let picks = bracket_sample(e.demo_frames, mf.frames, e.seed).unwrap_or_default();
            debug!("episode {}: demo frames {:?}", e.episode, picks.as_slice());
            self.setup = Some(Setup {
                camera: e.camera,
                picks,
                expected: e.demo_frames,
                received: 0,
            });
        }
        info!(
            "episode {} started (seed {}, {} demo frames)",
            e.episode, e.seed, e.demo_frames
        );
        Replies::default()
    }

    fn demo_frame(&mut self, f: &DemoFrame) -> Replies {
        let (Some(setup), Some(model)) = (self.setup.as_mut(), self.model.as_ref()) else {
            return self.error(
                ErrorCode::Protocol,
                "DemoFrame outside an episode with a demo",
                false,
            );
        };
        if f.index >= setup.expected {
            let text = format!(
                "demo frame {} is one too many: EpisodeStart announced {}",
                f.index, setup.expected
            );
            return self.error(ErrorCode::Protocol, &text, false);
        }
        if f.index != setup.received {
            let text = format!(
                "demo frame {} out of order (expected {})",
                f.index, setup.received
            );
            return self.error(ErrorCode::Protocol, &text, false);
        }
        let mf = model.manifest();
        if let Err(e) = f.rgb.validate_size(mf.width, mf.height) {
            let text = format!(
                "demo frame {} is {}x{} ({e:?}), the model takes {}x{}",
                f.index, f.rgb.width, f.rgb.height, mf.width, mf.height
            );
            return self.error(ErrorCode::BadInput, &text, false);
        }
        let n = f.rgb.data.len();
        for (slot, _) in setup
            .picks
            .iter()
            .enumerate()
            .filter(|(_, &p)| p == f.index)
        {
            self.demo[slot * n..(slot + 1) * n].copy_from_slice(f.rgb.data);
        }
        setup.received += 1;
        Replies::default()
    }

    fn observation(&mut self, o: &Observation) -> Replies {
        let (Some(setup), Some(model)) = (self.setup.as_ref(), self.model.as_mut()) else {
            return self.error(
                ErrorCode::Protocol,
                "Observation outside an episode with a demo",
                false,
            );
        };
        if setup.received != setup.expected {
            let text = format!(
                "observation after {} of {} demo frames",
                setup.received, setup.expected
            );
            return self.error(ErrorCode::Protocol, &text, false);
        }
        let mf = model.manifest();
        if let Err(e) = o.rgb.validate_size(mf.width, mf.height) {
            let text = format!(
                "observation is {}x{} ({e:?}), the model takes {}x{}",
                o.rgb.width, o.rgb.height, mf.width, mf.height
            );
            return self.error(ErrorCode::BadInput, &text, false);
        }
        self.obs.copy_from_slice(o.rgb.data);
        let started = std::time::Instant::now();
        let camera = setup.camera;
        match model.predict(&self.demo, &self.obs, &camera) {
            Ok((plan, _)) => {
                info!(
                    "model ran in {:.1} ms",
                    started.elapsed().as_secs_f64() * 1e3
                );
                self.set_plan(&plan)
            }
            Err(e) => self.error(ErrorCode::Model, &e.to_string(), false),
        }
    }

    fn set_plan(&mut self, plan: &Plan) -> Replies {
        match self.exec.set_plan(plan) {
            Ok(report) => {
                if report.clamped != 0 {
                    warn!(
                        "waypoints clamped into the workspace: mask {:#b}",
                        report.clamped
                    );
                }
                for (i, w) in report.plan.waypoints.iter().enumerate() {
                    info!(
                        "waypoint {i}: {:?} attributes {:#b}",
                        w.position, w.attributes.0
                    );
                }
                Replies::one(Message::Plan(report))
            }
            Err(e) => self.error(ErrorCode::BadInput, &format!("plan refused: {e}"), false),
        }
    }

    /// Replay only: the recorded plan's positions replace the model's (see
    /// [`Executor::adopt_positions`]); `false` when they cannot.
    pub fn adopt_recorded_plan(&mut self, recorded: &Plan) -> bool {
        self.exec.adopt_positions(recorded)
    }

    /// One control step. Steps must increase within an episode: a repeated or earlier
    /// one is answered with the hold and a protocol error (the episode holds from then).
    fn state(&mut self, s: &State, now_ms: u64) -> Replies {
        if let Some(last) = self.last_step.filter(|&last| s.step <= last) {
            let text = format!(
                "state step {} after step {last}: steps must increase",
                s.step
            );
            let r = self.error(ErrorCode::Protocol, &text, false);
            let hold = self.exec.step(s, now_ms);
            let mut replies = Replies::one(Message::Command(hold));
            replies.messages.extend(r.messages);
            return replies;
        }
        if self.episode.is_some() {
            self.last_step = Some(s.step);
        }
        let c = self.exec.step(s, now_ms);
        self.log_events(s.step);
        Replies::one(Message::Command(c))
    }

    fn log_events(&self, step: u32) {
        for e in self.exec.events() {
            match e {
                ExecutorEvent::Located(f) => {
                    debug!("step {step}: object at {:?} ({} px)", f.position, f.pixels)
                }
                ExecutorEvent::Reached(i) => info!("step {step}: waypoint {i} reached"),
                ExecutorEvent::Aborted(i, p) => {
                    warn!("step {step}: {p:?} towards waypoint {i} ran out of steps; aborted")
                }
                ExecutorEvent::GraspMissed(i) => {
                    warn!("step {step}: grasp at waypoint {i} closed on nothing")
                }
                ExecutorEvent::Slipped(i) => {
                    warn!("step {step}: the object slipped during the carry to waypoint {i}")
                }
                ExecutorEvent::GraspRetry(i) => {
                    info!("step {step}: grasp at waypoint {i} starts again")
                }
                ExecutorEvent::NoObject => debug!("step {step}: no object under the gripper"),
                ExecutorEvent::BadInput(why) => warn!("step {step}: bad input: {why}; holding"),
                ExecutorEvent::Watchdog => {
                    warn!("step {step}: state came too late: episode stopped by the watchdog")
                }
                ExecutorEvent::StepLimit => warn!("step {step}: episode step limit; holding"),
            }
        }
    }

    /// Refuses a `Hello`: an error, and the link closes.
    fn refuse(&mut self, code: ErrorCode, text: &str) -> Replies {
        self.refused = true;
        self.error(code, text, true)
    }

    /// Logs and answers an error; the executor holds until the next episode.
    fn error(&mut self, code: ErrorCode, text: &str, close: bool) -> Replies {
        warn!("error {code:?}: {text}");
        self.exec.fault();
        let mut r = Replies::one(Message::Error(ErrorMessage {
            code,
            text: truncated(text),
        }));
        r.close = close;
        r
    }
}

/// A fresh executor for `profile` with the transition table of `model`'s attributes;
/// without a model (plans sent by SetPlan) every attribute the runtime knows.
fn fresh_executor(profile: &RobotProfile, model: Option<&Model>) -> Executor {
    let table = match model {
        Some(m) => {
            TransitionTable::for_attributes(m.manifest().attributes.iter().map(|a| a.as_str()))
        }
        None => TransitionTable::for_attributes([OBJECT_IN_GRIPPER, HAND_CLOSED]),
    };
    let mut exec = Executor::new(
        Limits::from_profile(profile),
        table,
        profile.eye_in_hand.intrinsics,
    );
    if let Some(m) = model {
        exec.set_attribute_timing(m.manifest().attributes_from);
    }
    exec
}
