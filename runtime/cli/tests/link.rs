//! `awda-run` end to end over its real links: oracle and model episodes, recording and
//! bit-exact replay, protocol errors and the hold that follows, TCP.

use awda_run::scene::{camera_pose, render_box};
use awda_schema::message::*;
use awda_schema::{
    decode_frame, encode_frame, AttributeMask, CameraMatrix, DepthObservation, DepthUnit,
    DepthView, FrameReader, HoldReason, Message, Plan, Primitive, Push, RgbView, RobotProfile,
    Status, Waypoint, PROTOCOL_VERSION,
};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_awda-run");

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn profile_path() -> PathBuf {
    root().join("profiles/metaworld-sawyer.toml")
}

fn profile() -> RobotProfile {
    toml::from_str(&std::fs::read_to_string(profile_path()).unwrap()).unwrap()
}

fn model_path() -> PathBuf {
    root().join("tests/models/tiny-random.onnx")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("awda-run-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The robot side of a link.
struct Robot<R: Read, W: Write> {
    rx: R,
    tx: W,
    reader: Box<FrameReader<{ awda_schema::limits::MAX_FRAME_BYTES }>>,
    pending: Vec<Vec<u8>>,
}

impl<R: Read, W: Write> Robot<R, W> {
    fn new(rx: R, tx: W) -> Self {
        Self {
            rx,
            tx,
            reader: Box::default(),
            pending: Vec::new(),
        }
    }

    fn send(&mut self, m: &Message) {
        let mut scratch = vec![0u8; awda_schema::limits::MAX_PAYLOAD_BYTES];
        let mut out = vec![0u8; awda_schema::limits::MAX_FRAME_BYTES];
        let n = encode_frame(m, &mut scratch, &mut out).unwrap();
        self.tx.write_all(&out[..n]).unwrap();
        self.tx.flush().unwrap();
    }

    /// The next frame's bytes, `None` at end of stream.
    fn next_frame(&mut self) -> Option<Vec<u8>> {
        if !self.pending.is_empty() {
            return Some(self.pending.remove(0));
        }
        let mut buf = [0u8; 4096];
        loop {
            let n = self.rx.read(&mut buf).unwrap();
            if n == 0 {
                return None;
            }
            for &b in &buf[..n] {
                if let Push::Frame(len) = self.reader.push(b) {
                    self.pending.push(self.reader.frame(len).to_vec());
                }
            }
            if !self.pending.is_empty() {
                return Some(self.pending.remove(0));
            }
        }
    }

    /// Receives one message and gives it to `f` (messages borrow the frame).
    fn recv<T>(&mut self, f: impl FnOnce(Message) -> T) -> T {
        let mut frame = self.next_frame().expect("runtime closed the link");
        f(decode_frame(&mut frame).unwrap())
    }

    fn command(&mut self) -> Command {
        self.recv(|m| match m {
            Message::Command(c) => c,
            other => panic!("expected Command, got {other:?}"),
        })
    }

    fn hello(&mut self) -> HelloAck {
        self.send(&Message::Hello(Hello {
            protocol: PROTOCOL_VERSION,
            robot: profile().name,
        }));
        self.recv(|m| match m {
            Message::HelloAck(a) => a,
            other => panic!("expected HelloAck, got {other:?}"),
        })
    }
}

fn spawn(
    extra: &[&str],
) -> (
    Child,
    Robot<std::process::ChildStdout, std::process::ChildStdin>,
) {
    let mut child = Process::new(BIN)
        .arg("--profile")
        .arg(profile_path())
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let robot = Robot::new(child.stdout.take().unwrap(), child.stdin.take().unwrap());
    (child, robot)
}

fn camera() -> CameraMatrix {
    // the test model's camera: 1 m above (0, 0.7, 0), looking down
    CameraMatrix([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, -0.7],
        [0.0, 0.0, -1.0, 1.0],
        [0.0, 0.0, 0.0, 1.0],
    ])
}

fn start(robot: &mut Robot<impl Read, impl Write>, episode: u32, demo_frames: u16) {
    robot.send(&Message::EpisodeStart(EpisodeStart {
        episode,
        seed: 11,
        camera: camera(),
        eye_in_hand: profile().eye_in_hand.intrinsics,
        demo_frames,
    }));
}

/// Steps a kinematic robot through the plan; sends depth when asked. Returns commands.
fn drive(robot: &mut Robot<impl Read, impl Write>, steps: u32) -> Vec<Command> {
    let p = profile();
    let k = p.eye_in_hand.intrinsics;
    let mut tcp = [0.0f32, 0.6, 0.2];
    let mut want = false;
    let mut out = Vec::new();
    for step in 0..steps {
        let pose = camera_pose(tcp, &p.eye_in_hand.mount);
        let data = render_box(&k, &pose, [0.02, 0.7], [0.02, 0.02], 0.04);
        let depth = want.then_some(DepthObservation {
            depth: DepthView {
                width: k.width,
                height: k.height,
                unit: DepthUnit::Metres,
                data: &data,
            },
            pose,
        });
        robot.send(&Message::State(State {
            step,
            tcp,
            gripper: 0.5,
            depth,
        }));
        let c = robot.command();
        for (x, d) in tcp.iter_mut().zip(c.action.delta) {
            *x += d * p.action.metres_per_unit;
        }
        want = c.want_depth;
        let done = c.status == Status::PlanComplete;
        out.push(c);
        if done {
            break;
        }
    }
    out
}

fn end(robot: &mut Robot<impl Read, impl Write>) -> EpisodeSummary {
    robot.send(&Message::EpisodeEnd(EpisodeEnd { success: true }));
    robot.recv(|m| match m {
        Message::EpisodeSummary(s) => s,
        other => panic!("expected EpisodeSummary, got {other:?}"),
    })
}

fn replay(file: &Path) -> (bool, String) {
    let out = Process::new(BIN)
        .arg("replay")
        .arg(file)
        .stderr(Stdio::null())
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

fn grasp_plan() -> Plan {
    let mut p = Plan::default();
    for (position, a) in [
        ([0.0, 0.7, 0.05], 0u8),
        ([0.02, 0.7, 0.02], 1),
        ([0.1, 0.75, 0.15], 1),
        ([0.1, 0.75, 0.25], 0),
    ] {
        p.waypoints
            .push(Waypoint {
                position,
                attributes: AttributeMask(a),
            })
            .unwrap();
    }
    p
}

#[test]
fn oracle_episode_records_and_replays_bit_for_bit() {
    let dir = scratch("oracle");
    let rec = dir.join("episode.awdarec");
    let (mut child, mut robot) = spawn(&["--record", rec.to_str().unwrap()]);
    let ack = robot.hello();
    assert_eq!(
        (ack.model_id.as_str(), ack.frames),
        ("", 0),
        "no model: oracle mode"
    );
    start(&mut robot, 1, 0);
    robot.send(&Message::SetPlan(grasp_plan()));
    let report = robot.recv(|m| match m {
        Message::Plan(r) => r,
        other => panic!("expected Plan, got {other:?}"),
    });
    assert!(
        report.plan.waypoints[0].position[2] > 0.19,
        "raised before the grasp"
    );
    let cmds = drive(&mut robot, 400);
    assert!(cmds
        .iter()
        .any(|c| c.want_depth && c.primitive == Primitive::Grasp));
    assert!(cmds.iter().any(|c| c.primitive == Primitive::Carry));
    let s = end(&mut robot);
    assert_eq!(s.episode, 1);
    assert_eq!(s.steps as usize, cmds.len());
    drop(robot);
    assert!(child.wait().unwrap().success());
    let (ok, text) = replay(&rec);
    assert!(ok, "{text}");
    assert!(text.contains("identical"), "{text}");

    // a recording whose 30th outbound frame (a Command) was altered is caught
    let (header, mut entries) = awda_run::record::read(std::fs::File::open(&rec).unwrap()).unwrap();
    let out = entries
        .iter_mut()
        .filter(|e| e.dir == awda_run::record::Dir::Out)
        .nth(30)
        .unwrap();
    let last = out.bytes.len() - 3;
    out.bytes[last] ^= 0x55;
    let tampered = dir.join("tampered.awdarec");
    let mut w = awda_run::record::Recorder::new(std::fs::File::create(&tampered).unwrap(), &header)
        .unwrap();
    for e in &entries {
        w.frame(e.dir, e.t_ms, &e.bytes).unwrap();
    }
    w.flush().unwrap();
    let (ok, text) = replay(&tampered);
    assert!(!ok && text.contains("differs"), "{text}");
}

#[test]
fn model_episode_predicts_a_plan_and_replays() {
    let dir = scratch("model");
    let rec = dir.join("episode.awdarec");
    let (mut child, mut robot) = spawn(&[
        "--model",
        model_path().to_str().unwrap(),
        "--record",
        rec.to_str().unwrap(),
    ]);
    let ack = robot.hello();
    assert_eq!(
        (ack.model_id.as_str(), ack.frames, ack.width, ack.height),
        ("tiny-random", 4, 32, 32)
    );
    start(&mut robot, 2, 9);
    for i in 0..9u16 {
        let data = vec![(i * 25) as u8; 32 * 32 * 3];
        robot.send(&Message::DemoFrame(DemoFrame {
            index: i,
            rgb: RgbView {
                width: 32,
                height: 32,
                data: &data,
            },
        }));
    }
    let obs = vec![128u8; 32 * 32 * 3];
    robot.send(&Message::Observation(Observation {
        rgb: RgbView {
            width: 32,
            height: 32,
            data: &obs,
        },
    }));
    let report = robot.recv(|m| match m {
        Message::Plan(r) => r,
        other => panic!("expected Plan, got {other:?}"),
    });
    assert_eq!(report.plan.waypoints.len(), 5);
    let cmds = drive(&mut robot, 60);
    assert!(!cmds.is_empty());
    end(&mut robot);
    drop(robot);
    assert!(child.wait().unwrap().success());
    let (ok, text) = replay(&rec);
    assert!(ok && text.contains("identical"), "{text}");
}

#[test]
fn errors_are_answered_and_followed_by_holds_until_the_next_episode() {
    let (mut child, mut robot) = spawn(&["--model", model_path().to_str().unwrap()]);
    robot.hello();
    // a demo frame of the wrong size
    start(&mut robot, 3, 2);
    let data = vec![0u8; 16 * 16 * 3];
    robot.send(&Message::DemoFrame(DemoFrame {
        index: 0,
        rgb: RgbView {
            width: 16,
            height: 16,
            data: &data,
        },
    }));
    let code = robot.recv(|m| match m {
        Message::Error(e) => e.code,
        other => panic!("expected Error, got {other:?}"),
    });
    assert_eq!(code, ErrorCode::BadInput);
    robot.send(&Message::State(State {
        step: 0,
        tcp: [0.0, 0.7, 0.2],
        gripper: 1.0,
        depth: None,
    }));
    let c = robot.command();
    assert_eq!(c.status, Status::Holding(HoldReason::Error));
    assert_eq!(c.action.delta, [0.0; 3]);

    // a corrupted frame
    let mut scratch = vec![0u8; 1024];
    let mut out = vec![0u8; 1024];
    let state = Message::State(State {
        step: 1,
        tcp: [0.0, 0.7, 0.2],
        gripper: 1.0,
        depth: None,
    });
    let n = encode_frame(&state, &mut scratch, &mut out).unwrap();
    out[3] = out[3].wrapping_add(1).max(1);
    robot.tx.write_all(&out[..n]).unwrap();
    robot.tx.flush().unwrap();
    let code = robot.recv(|m| match m {
        Message::Error(e) => e.code,
        other => panic!("expected Error, got {other:?}"),
    });
    assert_eq!(code, ErrorCode::BadFrame);

    // the next episode runs normally (oracle plan even with a model loaded)
    start(&mut robot, 4, 0);
    robot.send(&Message::SetPlan(grasp_plan()));
    robot.recv(|m| assert!(matches!(m, Message::Plan(_)), "{m:?}"));
    robot.send(&Message::State(State {
        step: 0,
        tcp: [0.0, 0.6, 0.2],
        gripper: 1.0,
        depth: None,
    }));
    assert_eq!(robot.command().status, Status::Running);
    drop(robot);
    child.wait().unwrap();
}

/// Sends one Hello, expects an Error with `code` and the link closed after it.
fn refused_hello(protocol: u8, robot_name: &str, code: ErrorCode) {
    let (mut child, mut robot) = spawn(&[]);
    robot.send(&Message::Hello(Hello {
        protocol,
        robot: heapless::String::try_from(robot_name).unwrap(),
    }));
    robot.recv(|m| {
        assert!(
            matches!(m, Message::Error(ref e) if e.code == code),
            "{m:?}"
        )
    });
    assert!(robot.next_frame().is_none(), "closed after a refused hello");
    child.wait().unwrap();
}

#[test]
fn a_wrong_protocol_version_is_refused_and_closed() {
    // the right robot: only the version is wrong
    let name = profile().name;
    refused_hello(PROTOCOL_VERSION + 1, name.as_str(), ErrorCode::Version);
    refused_hello(
        PROTOCOL_VERSION.wrapping_sub(1),
        name.as_str(),
        ErrorCode::Version,
    );
}

#[test]
fn a_wrong_robot_is_refused_and_closed() {
    refused_hello(PROTOCOL_VERSION, "other-robot", ErrorCode::BadInput);
}

#[test]
fn tcp_link_on_loopback() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let link = format!("tcp:127.0.0.1:{port}");
    let mut child = Process::new(BIN)
        .arg("--profile")
        .arg(profile_path())
        .args(["--link", &link])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stream = (0..100)
        .find_map(|_| {
            std::thread::sleep(std::time::Duration::from_millis(50));
            std::net::TcpStream::connect(("127.0.0.1", port)).ok()
        })
        .expect("runtime listens");
    let mut robot = Robot::new(stream.try_clone().unwrap(), stream);
    let ack = robot.hello();
    assert_eq!(ack.protocol, PROTOCOL_VERSION);
    start(&mut robot, 5, 0);
    robot.send(&Message::SetPlan(grasp_plan()));
    robot.recv(|m| assert!(matches!(m, Message::Plan(_)), "{m:?}"));
    assert_eq!(end(&mut robot).episode, 5);
    child.kill().unwrap();
    child.wait().unwrap();
}
