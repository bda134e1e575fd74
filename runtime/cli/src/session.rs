//! The protocol, runtime side: one decoded message in, the replies out.
//!
//! Independent of the transport and of the clock (time comes with each message), so
//! serving a robot and replaying a recording run exactly the same code.

use crate::{debug, info, warn};
use awda_core::{bracket_sample, Executor, ExecutorEvent, Limits, TransitionTable};
use awda_infer::Model;
use awda_schema::message::{
    truncated, DemoFrame, EpisodeStart, ErrorCode, ErrorMessage, Hello, HelloAck, Observation,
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
    greeted: bool,
    setup: Option<Setup>,
    /// T model frames, H x W x 3 each, filled as the chosen demo frames arrive.
    demo: Vec<u8>,
    obs: Vec<u8>,
}

impl Session {
    /// A session for `profile`, with a model or (oracle mode) without.
    pub fn new(profile: RobotProfile, model: Option<Model>, max_demo_frames: u16) -> Self {
        let attributes = model.as_ref().map_or(1, |m| m.manifest().attributes.len());
        // The grasp attribute is "object_in_gripper" wherever the model lists it.
        let bit = model
            .as_ref()
            .and_then(|m| {
                m.manifest()
                    .attributes
                    .iter()
                    .position(|a| a.as_str() == "object_in_gripper")
            })
            .unwrap_or(0);
        let table = TransitionTable::object_in_gripper(attributes, bit);
        let exec = Box::new(Executor::new(
            Limits::from_profile(&profile),
            table,
            profile.eye_in_hand.intrinsics,
        ));
        let (demo_len, obs_len) = model.as_ref().map_or((0, 0), |m| m.input_sizes());
        Self {
            profile,
            exec,
            model,
            max_demo_frames,
            greeted: false,
            setup: None,
            demo: vec![0; demo_len],
            obs: vec![0; obs_len],
        }
    }

    /// The executor (for tests and benchmarks).
    pub fn executor(&self) -> &Executor {
        &self.exec
    }

    /// Handles one message received at `now_ms`.
    pub fn handle(&mut self, msg: &Message<'_>, now_ms: u64) -> Replies {
        match msg {
            Message::Hello(h) => self.hello(h),
            _ if !self.greeted => self.error(ErrorCode::Protocol, "expected Hello first", true),
            Message::EpisodeStart(e) => self.episode_start(e),
            Message::DemoFrame(f) => self.demo_frame(f),
            Message::Observation(o) => self.observation(o),
            Message::SetPlan(p) => self.set_plan(p),
            Message::State(s) => {
                let c = self.exec.step(s, now_ms);
                self.log_events(s.step);
                Replies::one(Message::Command(c))
            }
            Message::EpisodeEnd(e) => {
                let s = self.exec.summary(e.success);
                info!(
                    "episode {} ended: success {}, {} steps, {} waypoints reached, {} aborts, {} holds",
                    s.episode, s.success, s.steps, s.waypoints_reached, s.aborts, s.holds
                );
                self.setup = None;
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

    fn hello(&mut self, h: &Hello) -> Replies {
        if h.protocol != PROTOCOL_VERSION {
            let text = format!(
                "protocol {} not supported, this runtime speaks {PROTOCOL_VERSION}",
                h.protocol
            );
            return self.error(ErrorCode::Version, &text, true);
        }
        if h.robot != self.profile.name {
            let text = format!(
                "robot `{}` does not match profile `{}`",
                h.robot, self.profile.name
            );
            return self.error(ErrorCode::BadInput, &text, true);
        }
        self.greeted = true;
        let (model_id, frames, height, width) = match &self.model {
            Some(m) => {
                let mf = m.manifest();
                (mf.model_id.clone(), mf.frames, mf.height, mf.width)
            }
            None => (Default::default(), 0, 0, 0),
        };
        info!("hello from `{}`; model `{}`", h.robot, model_id);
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
        if f.index != setup.received || f.index >= setup.expected {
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
                ExecutorEvent::NoObject => debug!("step {step}: no object under the gripper"),
                ExecutorEvent::BadInput(why) => warn!("step {step}: bad input: {why}; holding"),
                ExecutorEvent::Watchdog => warn!("step {step}: state came too late; holding"),
                ExecutorEvent::StepLimit => warn!("step {step}: episode step limit; holding"),
            }
        }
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
