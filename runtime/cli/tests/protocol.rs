//! Protocol state checks of a real `awda-run`: each out-of-sequence message gets a typed
//! error (and the episode holds), a refused `Hello` ends the process with a failure
//! status, the shared token, and recordings that are cut short or out of time order.

mod common;

use awda_schema::message::*;
use awda_schema::{HoldReason, Message, RgbView, Status, PROTOCOL_VERSION};
use common::*;
use std::process::Command as Process;

fn plan_running(robot: &mut Robot<impl std::io::Write>, episode: u32) {
    start(robot, episode, 0);
    robot.send(&Message::SetPlan(grasp_plan()));
    robot.recv(|m| assert!(matches!(m, Message::Plan(_)), "{m:?}"));
}

#[test]
fn a_second_hello_mid_episode_is_a_protocol_error() {
    let (mut child, mut robot) = spawn(&[]);
    robot.hello();
    plan_running(&mut robot, 1);
    robot.send(&Message::Hello(Hello {
        protocol: PROTOCOL_VERSION,
        robot: profile().name,
    }));
    let e = robot.recv(error_of);
    assert_eq!(e.code, ErrorCode::Protocol);
    assert!(e.text.contains("second Hello"), "{}", e.text);
    robot.send(&state(0, [0.0, 0.6, 0.2]));
    assert_eq!(robot.command().status, Status::Holding(HoldReason::Error));
    drop(robot);
    child.wait().unwrap();
}

#[test]
fn set_plan_without_episode_start_is_a_protocol_error() {
    let (mut child, mut robot) = spawn(&[]);
    robot.hello();
    robot.send(&Message::SetPlan(grasp_plan()));
    let e = robot.recv(error_of);
    assert_eq!(e.code, ErrorCode::Protocol);
    assert!(e.text.contains("EpisodeStart"), "{}", e.text);
    // nor after the episode ended
    plan_running(&mut robot, 1);
    end(&mut robot);
    robot.send(&Message::SetPlan(grasp_plan()));
    assert_eq!(robot.recv(error_of).code, ErrorCode::Protocol);
    drop(robot);
    child.wait().unwrap();
}

#[test]
fn state_steps_going_backwards_are_a_protocol_error_and_a_hold() {
    let (mut child, mut robot) = spawn(&[]);
    robot.hello();
    plan_running(&mut robot, 1);
    robot.send(&state(5, [0.0, 0.6, 0.2]));
    assert_eq!(robot.command().status, Status::Running);
    for back in [3, 5] {
        robot.send(&state(back, [0.0, 0.6, 0.2]));
        let c = robot.command();
        assert_eq!(c.status, Status::Holding(HoldReason::Error), "step {back}");
        let e = robot.recv(error_of);
        assert_eq!(e.code, ErrorCode::Protocol);
        assert!(e.text.contains("steps must increase"), "{}", e.text);
    }
    // a new episode counts from anywhere again
    plan_running(&mut robot, 2);
    robot.send(&state(0, [0.0, 0.6, 0.2]));
    assert_eq!(robot.command().status, Status::Running);
    drop(robot);
    child.wait().unwrap();
}

#[test]
fn a_demo_frame_past_the_announced_count_is_named_as_such() {
    let (mut child, mut robot) = spawn(&["--model", model_path().to_str().unwrap()]);
    robot.hello();
    start(&mut robot, 1, 2);
    let data = vec![7u8; 32 * 32 * 3];
    for index in 0..3u16 {
        robot.send(&Message::DemoFrame(DemoFrame {
            index,
            rgb: RgbView {
                width: 32,
                height: 32,
                data: &data,
            },
        }));
    }
    let e = robot.recv(error_of);
    assert_eq!(e.code, ErrorCode::Protocol);
    assert!(
        e.text.contains("one too many") && !e.text.contains("out of order"),
        "{}",
        e.text
    );
    drop(robot);
    child.wait().unwrap();
}

#[test]
fn a_refused_hello_ends_the_process_with_a_failure_status() {
    let (mut child, mut robot) = spawn(&[]);
    robot.send(&Message::Hello(Hello {
        protocol: PROTOCOL_VERSION,
        robot: heapless::String::try_from("other-robot").unwrap(),
    }));
    assert_eq!(robot.recv(error_of).code, ErrorCode::BadInput);
    assert!(robot.next_frame().is_none());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(3), "{status:?}");
}

fn hello_token(token: &str) -> Message<'static> {
    Message::HelloToken(HelloToken {
        protocol: PROTOCOL_VERSION,
        robot: profile().name,
        token: heapless::String::try_from(token).unwrap(),
    })
}

fn spawn_env(
    env: Option<&str>,
    extra: &[&str],
) -> (std::process::Child, Robot<std::process::ChildStdin>) {
    let mut cmd = Process::new(bin());
    cmd.arg("--profile").arg(profile_path()).args(extra);
    match env {
        Some(t) => cmd.env("AWDA_TOKEN", t),
        None => cmd.env_remove("AWDA_TOKEN"),
    };
    spawn_cmd(cmd)
}

#[test]
fn a_required_token_is_checked_and_a_wrong_one_refused() {
    // a plain Hello, then a wrong token: refused with a typed error, link closed
    for first in [None, Some("guess")] {
        let (mut child, mut robot) = spawn_env(Some("s3cret"), &[]);
        match first {
            None => robot.send(&Message::Hello(Hello {
                protocol: PROTOCOL_VERSION,
                robot: profile().name,
            })),
            Some(t) => robot.send(&hello_token(t)),
        }
        let e = robot.recv(error_of);
        assert_eq!(e.code, ErrorCode::Unauthorized, "{first:?}: {e:?}");
        assert!(robot.next_frame().is_none());
        assert_eq!(child.wait().unwrap().code(), Some(3));
    }
    // the right one, from the environment or a file (the file wins)
    let dir = scratch("token");
    let file = dir.join("token");
    std::fs::write(&file, "from-file\n").unwrap();
    for (env, extra, token) in [
        (Some("s3cret"), vec![], "s3cret"),
        (
            Some("s3cret"),
            vec!["--token-file", file.to_str().unwrap()],
            "from-file",
        ),
    ] {
        let (mut child, mut robot) = spawn_env(env, &extra);
        robot.send(&hello_token(token));
        robot.recv(|m| assert!(matches!(m, Message::HelloAck(_)), "{m:?}"));
        drop(robot);
        assert!(child.wait().unwrap().success());
    }
    // without a token configured, a HelloToken is accepted like a Hello
    let (mut child, mut robot) = spawn_env(None, &[]);
    robot.send(&hello_token("anything"));
    robot.recv(|m| assert!(matches!(m, Message::HelloAck(_)), "{m:?}"));
    drop(robot);
    assert!(child.wait().unwrap().success());
}

/// An oracle episode recorded to `dir/episode.awdarec`.
fn recorded(dir: &std::path::Path) -> std::path::PathBuf {
    let rec = dir.join("episode.awdarec");
    let (mut child, mut robot) = spawn(&["--record", rec.to_str().unwrap()]);
    robot.hello();
    plan_running(&mut robot, 1);
    drive(&mut robot, 20);
    end(&mut robot);
    drop(robot);
    assert!(child.wait().unwrap().success());
    rec
}

fn replay_stderr(file: &std::path::Path) -> (bool, String) {
    let out = Process::new(bin())
        .arg("replay")
        .arg(file)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_truncated_recording_is_reported_as_truncated() {
    let dir = scratch("truncated");
    let rec = recorded(&dir);
    let bytes = std::fs::read(&rec).unwrap();
    for cut in [bytes.len() - 7, bytes.len() / 2, 10, 30] {
        let short = dir.join("short.awdarec");
        std::fs::write(&short, &bytes[..cut]).unwrap();
        let (ok, text) = replay_stderr(&short);
        assert!(!ok, "cut at {cut}");
        assert!(
            text.contains("recording truncated") && !text.contains("failed to fill"),
            "cut at {cut}: {text}"
        );
    }
}

#[test]
fn a_recording_whose_time_goes_backwards_is_refused() {
    let dir = scratch("backwards");
    let rec = recorded(&dir);
    let (header, mut entries) = awda_run::record::read(std::fs::File::open(&rec).unwrap()).unwrap();
    let inbound: Vec<usize> = entries
        .iter()
        .enumerate()
        .filter(|(_, e)| e.dir == awda_run::record::Dir::In)
        .map(|(i, _)| i)
        .collect();
    let (a, b) = (inbound[10], inbound[11]);
    entries[a].t_ms = entries[b].t_ms + 50;
    let bad = dir.join("bad.awdarec");
    let mut w =
        awda_run::record::Recorder::new(std::fs::File::create(&bad).unwrap(), &header).unwrap();
    for e in &entries {
        w.frame(e.dir, e.t_ms, &e.bytes).unwrap();
    }
    w.flush().unwrap();
    let (ok, text) = replay_stderr(&bad);
    assert!(!ok && text.contains("time goes backwards"), "{text}");
}
