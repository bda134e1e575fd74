//! The TCP link: a fresh session and frame reader per connection, and a reconnect
//! served while an old connection hangs half-open.

mod common;

use awda_schema::message::*;
use awda_schema::{encode_frame, HoldReason, Message, Status, PROTOCOL_VERSION};
use common::*;
use std::io::Write;
use std::time::{Duration, Instant};

#[test]
fn each_connection_starts_a_fresh_session_and_frame_reader() {
    let (child, port) = spawn_tcp(&profile_path(), &[]);
    // the first robot gets a plan moving, then goes away cleanly
    let mut a = connect(port);
    a.hello();
    start(&mut a, 1, 0);
    a.send(&Message::SetPlan(grasp_plan()));
    a.recv(|m| assert!(matches!(m, Message::Plan(_)), "{m:?}"));
    a.send(&state(0, [0.0, 0.6, 0.2]));
    assert_eq!(a.command().status, Status::Running);
    drop(a);
    // a newcomer without a Hello does not drive the previous robot's plan
    let mut b = connect(port);
    b.send(&state(1, [0.0, 0.6, 0.2]));
    let e = b.recv(error_of);
    assert_eq!(e.code, ErrorCode::Protocol, "{e:?}");
    assert!(e.text.contains("expected Hello first"), "{}", e.text);
    assert!(b.next_frame().is_none(), "closed after the refusal");
    // half a frame left by a dropped robot does not spoil the next one's Hello
    let mut c = connect(port);
    c.hello();
    let (mut scratch, mut out) = (vec![0u8; 1024], vec![0u8; 1024]);
    let n = encode_frame(&state(0, [0.0, 0.6, 0.2]), &mut scratch, &mut out).unwrap();
    c.tx.write_all(&out[..n / 2]).unwrap();
    c.tx.flush().unwrap();
    drop(c);
    let mut d = connect(port);
    assert_eq!(d.hello().protocol, PROTOCOL_VERSION);
    // and it starts without a plan
    d.send(&state(0, [0.0, 0.6, 0.2]));
    assert_eq!(d.command().status, Status::Holding(HoldReason::NoPlan));
    drop(d);
    drop(child);
}

#[test]
fn a_reconnect_after_a_half_open_connection_is_served_within_the_stale_time() {
    const STALE_MS: u64 = 400;
    let dir = scratch("reconnect");
    let profile = edited_profile(&dir, |t| {
        t.replace("stale_ms = 1000", &format!("stale_ms = {STALE_MS}"))
    });
    let log = dir.join("awda-run.log");
    let (child, port) = spawn_tcp_logged(&profile, &[], Some(&log));
    let mut a = connect(port);
    a.hello();
    start(&mut a, 1, 0);
    a.send(&Message::SetPlan(grasp_plan()));
    a.recv(|m| assert!(matches!(m, Message::Plan(_)), "{m:?}"));
    for step in 0..3 {
        a.send(&state(step, [0.0, 0.6, 0.2]));
        assert_eq!(a.command().status, Status::Running);
    }
    // `a` now hangs half-open: connected, silent. The robot reconnects.
    let connected = Instant::now();
    let mut b = connect(port);
    b.send(&Message::Hello(Hello {
        protocol: PROTOCOL_VERSION,
        robot: common::profile().name,
    }));
    let mut frame = b
        .frame_within(Duration::from_millis(STALE_MS + 5_000))
        .expect("the reconnect is served");
    let ms = connected.elapsed().as_secs_f64() * 1e3;
    assert!(
        matches!(
            awda_schema::decode_frame(&mut frame),
            Ok(Message::HelloAck(_))
        ),
        "HelloAck first"
    );
    // by the runtime's clock: the old connection's silence when it was replaced
    let text = std::fs::read_to_string(&log).unwrap();
    let silent: u64 = text
        .split("no byte for ")
        .nth(1)
        .and_then(|t| t.split(" ms").next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no takeover in the log:\n{text}"));
    eprintln!(
        "reconnect: the half-open connection was replaced after {silent} ms of silence \
         (stale_ms {STALE_MS}); the newcomer's HelloAck came {ms:.0} ms after it connected"
    );
    assert!(
        (STALE_MS..=STALE_MS + 50).contains(&silent),
        "replaced after {silent} ms"
    );
    // the newcomer's own wait adds both processes' scheduling (a loaded box: generous)
    assert!(ms <= STALE_MS as f64 + 1_000.0, "{ms:.0} ms");
    // the stale connection was closed, and the newcomer's session is fresh
    assert!(a.next_frame().is_none(), "stale connection closed");
    b.send(&state(0, [0.0, 0.6, 0.2]));
    assert_eq!(b.command().status, Status::Holding(HoldReason::NoPlan));
    start(&mut b, 2, 0);
    b.send(&Message::SetPlan(grasp_plan()));
    b.recv(|m| assert!(matches!(m, Message::Plan(_)), "{m:?}"));
    b.send(&state(0, [0.0, 0.6, 0.2]));
    assert_eq!(b.command().status, Status::Running);
    // a robot that keeps talking is not replaced by a newcomer
    let mut c = connect(port);
    c.send(&Message::Hello(Hello {
        protocol: PROTOCOL_VERSION,
        robot: common::profile().name,
    }));
    for step in 1..60 {
        b.send(&state(step, [0.0, 0.6, 0.2]));
        b.command();
        std::thread::sleep(Duration::from_millis(12));
        assert!(c.frame_within(Duration::ZERO).is_err(), "newcomer waits");
    }
    drop(b);
    c.recv(|m| assert!(matches!(m, Message::HelloAck(_)), "{m:?}"));
    drop(child);
}

#[test]
fn an_idle_connection_times_out_when_the_profile_says_so() {
    let dir = scratch("idle");
    let profile = edited_profile(&dir, |t| {
        t.replace("idle_timeout_ms = 0", "idle_timeout_ms = 300")
    });
    let (child, port) = spawn_tcp(&profile, &[]);
    let mut a = connect(port);
    a.hello();
    let t = Instant::now();
    assert!(a.next_frame().is_none(), "closed when idle");
    let ms = t.elapsed().as_millis();
    assert!((300..5_000).contains(&ms), "{ms} ms"); // a loaded box: generous above
    drop(child);
}
