//! The robot side of `awda-run`'s link for the integration tests: a process or a TCP
//! connection, frames read on a thread (so a silent runtime is a timeout, not a hang),
//! and the messages of an episode.
#![allow(dead_code)]

use awda_scene::{camera_pose, observation, render, Block};
use awda_schema::message::*;
use awda_schema::{
    decode_frame, encode_frame, AttributeMask, CameraMatrix, FrameReader, Message, Plan, Push,
    RobotProfile, Status, Waypoint, PROTOCOL_VERSION,
};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Duration;

/// The binary under test: this build's, or `AWDA_RUN_BIN` (to run these tests against
/// another build, e.g. an older commit's).
pub fn bin() -> String {
    std::env::var("AWDA_RUN_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_awda-run").into())
}

/// Longest wait for an answer the runtime owes.
pub const ANSWER: Duration = Duration::from_secs(20);

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn profile_path() -> PathBuf {
    root().join("profiles/metaworld-sawyer.toml")
}

pub fn profile() -> RobotProfile {
    toml::from_str(&std::fs::read_to_string(profile_path()).unwrap()).unwrap()
}

pub fn model_path() -> PathBuf {
    root().join("tests/models/tiny-random.onnx")
}

/// A fresh scratch folder for one test, inside the build's target folder: each run
/// empties it first, so runs do not pile folders up in the system's temp folder.
pub fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("awda-run-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The robot side of a link.
pub struct Robot<W: Write> {
    frames: Receiver<Vec<u8>>,
    pub tx: W,
}

/// Reads frames from `rx` on a thread until the stream ends.
pub fn frames(mut rx: impl Read + Send + 'static) -> Receiver<Vec<u8>> {
    let (tx, frames) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut reader =
            Box::new(FrameReader::<{ awda_schema::limits::MAX_FRAME_BYTES }>::default());
        let mut buf = [0u8; 4096];
        loop {
            let n = match rx.read(&mut buf) {
                Ok(0) | Err(_) => return,
                Ok(n) => n,
            };
            for &b in &buf[..n] {
                if let Push::Frame(len) = reader.push(b) {
                    if tx.send(reader.frame(len).to_vec()).is_err() {
                        return;
                    }
                }
            }
        }
    });
    frames
}

impl<W: Write> Robot<W> {
    pub fn new(rx: impl Read + Send + 'static, tx: W) -> Self {
        Self {
            frames: frames(rx),
            tx,
        }
    }

    pub fn send(&mut self, m: &Message) {
        let mut scratch = vec![0u8; awda_schema::limits::MAX_PAYLOAD_BYTES];
        let mut out = vec![0u8; awda_schema::limits::MAX_FRAME_BYTES];
        let n = encode_frame(m, &mut scratch, &mut out).unwrap();
        self.tx.write_all(&out[..n]).unwrap();
        self.tx.flush().unwrap();
    }

    /// The next frame's bytes, `None` at end of stream.
    pub fn next_frame(&mut self) -> Option<Vec<u8>> {
        match self.frames.recv_timeout(ANSWER) {
            Ok(f) => Some(f),
            Err(RecvTimeoutError::Disconnected) => None,
            Err(RecvTimeoutError::Timeout) => panic!("no frame within {ANSWER:?}"),
        }
    }

    /// The next frame within `timeout`: `Err(Timeout)` when nothing came.
    pub fn frame_within(&mut self, timeout: Duration) -> Result<Vec<u8>, RecvTimeoutError> {
        self.frames.recv_timeout(timeout)
    }

    /// Receives one message and gives it to `f` (messages borrow the frame).
    pub fn recv<T>(&mut self, f: impl FnOnce(Message) -> T) -> T {
        let mut frame = self.next_frame().expect("runtime closed the link");
        f(decode_frame(&mut frame).unwrap())
    }

    pub fn command(&mut self) -> Command {
        self.recv(|m| match m {
            Message::Command(c) => c,
            other => panic!("expected Command, got {other:?}"),
        })
    }

    pub fn hello(&mut self) -> HelloAck {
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

pub fn spawn(extra: &[&str]) -> (Child, Robot<std::process::ChildStdin>) {
    spawn_with(&profile_path(), extra)
}

/// `awda-run` on stdio with the profile at `profile`.
pub fn spawn_with(profile: &Path, extra: &[&str]) -> (Child, Robot<std::process::ChildStdin>) {
    let mut cmd = Process::new(bin());
    cmd.arg("--profile").arg(profile).args(extra);
    spawn_cmd(cmd)
}

/// Starts a prepared `awda-run` command on the stdio link (the caller sets arguments and
/// environment); its stderr is discarded.
pub fn spawn_cmd(mut cmd: Process) -> (Child, Robot<std::process::ChildStdin>) {
    let mut child = cmd
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let robot = Robot::new(child.stdout.take().unwrap(), child.stdin.take().unwrap());
    (child, robot)
}

pub fn camera() -> CameraMatrix {
    // the test model's camera: 1 m above (0, 0.7, 0), looking down
    CameraMatrix([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, -0.7],
        [0.0, 0.0, -1.0, 1.0],
        [0.0, 0.0, 0.0, 1.0],
    ])
}

pub fn start(robot: &mut Robot<impl Write>, episode: u32, demo_frames: u16) {
    robot.send(&Message::EpisodeStart(EpisodeStart {
        episode,
        seed: 11,
        camera: camera(),
        eye_in_hand: profile().eye_in_hand.intrinsics,
        demo_frames,
    }));
}

/// Steps a kinematic robot through the plan; sends depth when asked. Returns commands.
pub fn drive(robot: &mut Robot<impl Write>, steps: u32) -> Vec<Command> {
    let p = profile();
    let k = p.eye_in_hand.intrinsics;
    let mut tcp = [0.0f32, 0.6, 0.2];
    let mut want = false;
    let mut out = Vec::new();
    for step in 0..steps {
        let pose = camera_pose(tcp, &p.eye_in_hand.mount);
        let block = Block::on_table([0.02, 0.7], [0.02, 0.02], 0.04);
        let data = render(&k, &pose, &[block], Some(0.0));
        let depth = want.then_some(observation(&k, pose, &data));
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

pub fn end(robot: &mut Robot<impl Write>) -> EpisodeSummary {
    robot.send(&Message::EpisodeEnd(EpisodeEnd { success: true }));
    robot.recv(|m| match m {
        Message::EpisodeSummary(s) => s,
        other => panic!("expected EpisodeSummary, got {other:?}"),
    })
}

pub fn replay(file: &Path) -> (bool, String) {
    let out = Process::new(bin())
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

pub fn grasp_plan() -> Plan {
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

/// A state without depth.
pub fn state(step: u32, tcp: [f32; 3]) -> Message<'static> {
    Message::State(State {
        step,
        tcp,
        gripper: 1.0,
        depth: None,
    })
}

/// The shipped profile with `edit` applied to its text, written into `dir`.
pub fn edited_profile(dir: &Path, edit: impl FnOnce(String) -> String) -> PathBuf {
    let text = edit(std::fs::read_to_string(profile_path()).unwrap());
    let path = dir.join("profile.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// A child process killed when dropped (a failed test leaves no runtime behind).
pub struct Reaped(pub Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `awda-run --link tcp:127.0.0.1:PORT` with `profile`, its log in `log` when given;
/// returns it with the port once it accepts connections.
pub fn spawn_tcp(profile: &Path, extra: &[&str]) -> (Reaped, u16) {
    spawn_tcp_logged(profile, extra, None)
}

/// [`spawn_tcp`] with the runtime's stderr written to `log`.
///
/// The runtime binds port 0 and logs the port it got: a port picked here and handed
/// over can be taken meanwhile by a test running beside (seen as a reset connect).
pub fn spawn_tcp_logged(profile: &Path, extra: &[&str], log: Option<&Path>) -> (Reaped, u16) {
    static SPAWNED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = SPAWNED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let log = log.map_or_else(
        || scratch(&format!("tcp-{n}")).join("awda-run.log"),
        Path::to_path_buf,
    );
    let child = Process::new(bin())
        .arg("--profile")
        .arg(profile)
        .args(["--link", "tcp:127.0.0.1:0"])
        .args(extra)
        .stderr(Stdio::from(std::fs::File::create(&log).unwrap()))
        .spawn()
        .unwrap();
    let child = Reaped(child);
    for _ in 0..400 {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let port = text
            .lines()
            .find_map(|l| l.split("listening on 127.0.0.1:").nth(1))
            .and_then(|p| p.trim().parse().ok());
        if let Some(port) = port {
            return (child, port);
        }
        std::thread::sleep(Duration::from_millis(25));
    }
    panic!("awda-run does not listen (log {})", log.display());
}

/// A robot connected to the runtime on `port`.
pub fn connect(port: u16) -> Robot<std::net::TcpStream> {
    let stream = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    stream.set_nodelay(true).unwrap();
    Robot::new(stream.try_clone().unwrap(), stream)
}

/// The error a message is, or a panic naming what came instead.
pub fn error_of(m: Message) -> ErrorMessage {
    match m {
        Message::Error(e) => e,
        other => panic!("expected Error, got {other:?}"),
    }
}
