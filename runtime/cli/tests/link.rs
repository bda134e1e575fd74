//! `awda-run` end to end over its real links: oracle and model episodes, recording and
//! bit-exact replay, protocol errors and the hold that follows, TCP.

mod common;

use awda_schema::message::*;
use awda_schema::{
    encode_frame, HoldReason, Message, Primitive, RgbView, Status, PROTOCOL_VERSION,
};
use common::*;
use std::io::Write;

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
    let (child, port) = spawn_tcp(&profile_path(), &[]);
    let stream = std::net::TcpStream::connect(("127.0.0.1", port)).expect("runtime listens");
    let mut robot = Robot::new(stream.try_clone().unwrap(), stream);
    let ack = robot.hello();
    assert_eq!(ack.protocol, PROTOCOL_VERSION);
    start(&mut robot, 5, 0);
    robot.send(&Message::SetPlan(grasp_plan()));
    robot.recv(|m| assert!(matches!(m, Message::Plan(_)), "{m:?}"));
    assert_eq!(end(&mut robot).episode, 5);
    drop(child);
}
