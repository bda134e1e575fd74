//! The watchdog is driven by time, not by arrivals: a real `awda-run` and a robot that
//! falls silent mid-episode.

mod common;

use awda_schema::message::*;
use awda_schema::{decode_frame, HoldReason, Message, Status};
use common::*;
use std::time::{Duration, Instant};

const LIMIT_MS: u64 = 300;

#[test]
fn a_silent_peer_gets_a_hold_within_the_limit_and_the_episode_stops_for_good() {
    let dir = scratch("watchdog");
    let profile = edited_profile(&dir, |t| {
        t.replace("watchdog_ms = 2000", &format!("watchdog_ms = {LIMIT_MS}"))
    });
    let period_ms = 1e3 / f64::from(common::profile().control_rate_hz);
    let rec = dir.join("episode.awdarec");
    let (mut child, mut robot) = spawn_with(&profile, &["--record", rec.to_str().unwrap()]);
    robot.hello();
    start(&mut robot, 1, 0);
    robot.send(&Message::SetPlan(grasp_plan()));
    robot.recv(|m| assert!(matches!(m, Message::Plan(_)), "{m:?}"));
    // silence before the first state is not watched: nothing moves yet
    assert!(robot
        .frame_within(Duration::from_millis(2 * LIMIT_MS))
        .is_err());
    let mut gripper = 0.0;
    for step in 0..5 {
        robot.send(&state(step, [0.0, 0.6, 0.2]));
        let c = robot.command();
        assert_eq!(c.status, Status::Running);
        gripper = c.action.gripper;
    }
    let heard = Instant::now();
    // the robot falls silent: the hold comes by itself
    let mut frame = robot
        .frame_within(Duration::from_millis(LIMIT_MS + 5_000))
        .expect("a hold without any State arriving");
    let latency = heard.elapsed();
    let hold = match decode_frame(&mut frame).unwrap() {
        Message::Command(c) => c,
        other => panic!("expected the watchdog's Command, got {other:?}"),
    };
    assert_eq!(hold.status, Status::Holding(HoldReason::Watchdog));
    assert_eq!(hold.action.delta, [0.0; 3]);
    assert_eq!(hold.action.gripper, gripper, "gripper unchanged");
    let e = robot.recv(error_of);
    assert_eq!(e.code, ErrorCode::Timeout);
    assert!(e.text.contains("stopped by the watchdog"), "{}", e.text);
    // the runtime's own clock: from the last state it took to the hold it sent
    let silence: f64 = e
        .text
        .split("no valid State for ")
        .nth(1)
        .and_then(|t| t.split(" ms").next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no silence in {:?}", e.text));
    let ms = latency.as_secs_f64() * 1e3;
    eprintln!(
        "watchdog hold: {silence} ms after the last state by the runtime's clock, \
         {ms:.1} ms after the last command as the robot saw it (limit {LIMIT_MS} ms, period {period_ms} ms)"
    );
    assert!(
        silence > LIMIT_MS as f64 && silence <= LIMIT_MS as f64 + period_ms,
        "hold {silence} ms after the last state"
    );
    // the robot's view adds the two processes' scheduling (a loaded box: generous)
    assert!(
        ((LIMIT_MS - 5) as f64..(LIMIT_MS + 1_000) as f64).contains(&ms),
        "{ms:.1} ms"
    );
    // the stopped plan is never resumed, however timely the states are now
    for step in 5..10 {
        robot.send(&state(step, [0.0, 0.6, 0.2]));
        let c = robot.command();
        assert_eq!(c.status, Status::Holding(HoldReason::Watchdog), "{c:?}");
        assert_eq!(c.action.delta, [0.0; 3]);
    }
    let s = end(&mut robot);
    assert_eq!((s.episode, s.steps), (1, 10));
    assert_eq!(s.holds, 6, "the watchdog's hold and the five after it");
    // a new episode runs again
    start(&mut robot, 2, 0);
    robot.send(&Message::SetPlan(grasp_plan()));
    robot.recv(|m| assert!(matches!(m, Message::Plan(_)), "{m:?}"));
    robot.send(&state(0, [0.0, 0.6, 0.2]));
    assert_eq!(robot.command().status, Status::Running);
    end(&mut robot);
    drop(robot);
    assert!(child.wait().unwrap().success());
    // the stop is in the recording: the replay ticks at the same time, bit for bit
    let (ok, text) = replay(&rec);
    assert!(ok && text.contains("identical"), "{text}");
}
