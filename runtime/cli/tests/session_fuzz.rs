//! The session fuzzer: random sequences of valid (well-formed) messages through a real
//! `awda-run` with a model. Every reply must decode, the process must never die of a
//! panic or a signal, and it exits 0 (or 3 after a refused `Hello`) when stdin closes.
//!
//! `AWDA_SESSION_FUZZ_MESSAGES` sets how many messages are sent (default 3000; `make
//! fuzz` sends 100 000 or more), `AWDA_SESSION_FUZZ_SEED` the seed.

mod common;

use awda_schema::message::*;
use awda_schema::{
    decode_frame, encode_frame, AttributeMask, CameraMatrix, DepthObservation, DepthUnit,
    DepthView, Intrinsics, Message, Plan, Pose, RgbView, Waypoint, PROTOCOL_VERSION,
};
use common::*;
use std::io::{Read, Write};
use std::process::{Command as Process, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// xorshift64*: small, deterministic, good enough to pick messages.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
    fn chance(&mut self, percent: u64) -> bool {
        self.below(100) < percent
    }
    /// A float, now and then a non-finite or extreme one.
    fn f32(&mut self, lo: f32, hi: f32) -> f32 {
        match self.below(40) {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => -1e30,
            _ => lo + (hi - lo) * (self.below(1 << 20) as f32 / (1 << 20) as f32),
        }
    }
    fn vec3(&mut self) -> [f32; 3] {
        [self.f32(-0.7, 0.7), self.f32(0.2, 1.1), self.f32(-0.1, 0.6)]
    }
}

/// Mostly the model's 32 x 32, sometimes another size.
fn side(rng: &mut Rng) -> u16 {
    if rng.chance(90) {
        32
    } else {
        [0, 1, 16, 31, 33, 64][rng.below(6) as usize]
    }
}

fn intrinsics(rng: &mut Rng) -> Intrinsics {
    let k = profile().eye_in_hand.intrinsics;
    if rng.chance(90) {
        k
    } else {
        Intrinsics {
            width: rng.below(200) as u16,
            fx: rng.f32(-10.0, 100.0),
            ..k
        }
    }
}

fn camera(rng: &mut Rng) -> CameraMatrix {
    let mut m = common::camera();
    if rng.chance(10) {
        m.0[rng.below(4) as usize][rng.below(4) as usize] = rng.f32(-5.0, 5.0);
    }
    m
}

fn plan(rng: &mut Rng) -> Plan {
    let mut p = Plan::default();
    for _ in 0..rng.below(17) {
        let _ = p.waypoints.push(Waypoint {
            position: rng.vec3(),
            attributes: AttributeMask(rng.below(4) as u8),
        });
    }
    p
}

/// One random message, encoded. `images` holds the pixels it borrows.
fn message(rng: &mut Rng, step: &mut u32, images: &mut Vec<u8>, out: &mut Vec<u8>) {
    let k = profile().eye_in_hand.intrinsics;
    let pick = rng.below(100);
    images.clear();
    let msg: Message = match pick {
        0..=1 => Message::Hello(Hello {
            protocol: if rng.chance(80) {
                PROTOCOL_VERSION
            } else {
                PROTOCOL_VERSION + 1
            },
            robot: profile().name,
        }),
        2 => Message::HelloToken(HelloToken {
            protocol: PROTOCOL_VERSION,
            robot: profile().name,
            token: heapless::String::try_from("tok").unwrap(),
        }),
        3..=7 => {
            *step = 0;
            Message::EpisodeStart(EpisodeStart {
                episode: rng.below(1000) as u32,
                seed: rng.next(),
                camera: camera(rng),
                eye_in_hand: intrinsics(rng),
                demo_frames: [0, 0, 1, 2, 4, 9, 65][rng.below(7) as usize],
            })
        }
        8..=17 => {
            let (w, h) = (side(rng), side(rng));
            images.resize(w as usize * h as usize * 3, rng.below(256) as u8);
            Message::DemoFrame(DemoFrame {
                index: if rng.chance(80) {
                    rng.below(10) as u16
                } else {
                    rng.below(70) as u16
                },
                rgb: RgbView {
                    width: w,
                    height: h,
                    data: images,
                },
            })
        }
        18..=20 => {
            let (w, h) = (side(rng), side(rng));
            images.resize(w as usize * h as usize * 3, rng.below(256) as u8);
            Message::Observation(Observation {
                rgb: RgbView {
                    width: w,
                    height: h,
                    data: images,
                },
            })
        }
        21..=25 => Message::SetPlan(plan(rng)),
        26..=92 => {
            *step = if rng.chance(97) {
                step.saturating_add(1)
            } else {
                rng.below(600) as u32
            };
            let depth = rng.chance(30).then(|| {
                let (w, h) = if rng.chance(90) {
                    (k.width, k.height)
                } else {
                    (rng.below(130) as u16, rng.below(130) as u16)
                };
                let unit = if rng.chance(50) {
                    DepthUnit::Metres
                } else {
                    DepthUnit::Millimetres
                };
                let bytes = if unit == DepthUnit::Metres { 4 } else { 2 };
                let n = w as usize * h as usize * bytes;
                images.extend((0..n).map(|i| (i as u64 ^ rng.next()) as u8));
                if rng.chance(10) {
                    images.truncate(images.len() / 2);
                }
                (w, h, unit)
            });
            Message::State(State {
                step: *step,
                tcp: rng.vec3(),
                gripper: rng.f32(0.0, 1.0),
                depth: depth.map(|(width, height, unit)| DepthObservation {
                    depth: DepthView {
                        width,
                        height,
                        unit,
                        data: images,
                    },
                    pose: Pose {
                        position: rng.vec3(),
                        rotation: profile().eye_in_hand.mount.rotation,
                    },
                }),
            })
        }
        93..=95 => Message::EpisodeEnd(EpisodeEnd {
            success: rng.chance(50),
        }),
        96 => Message::Error(ErrorMessage::new(ErrorCode::Internal, "robot fault")),
        97 => Message::Command(Command {
            action: awda_schema::Action::default(),
            primitive: awda_schema::Primitive::Hold,
            waypoint: 0,
            want_depth: false,
            status: awda_schema::Status::Running,
        }),
        _ => Message::EpisodeSummary(EpisodeSummary {
            episode: 0,
            steps: 0,
            success: false,
            waypoints_reached: 0,
            aborts: 0,
            holds: 0,
            retries: 0,
        }),
    };
    let mut scratch = vec![0u8; awda_schema::limits::MAX_PAYLOAD_BYTES];
    out.resize(awda_schema::limits::MAX_FRAME_BYTES, 0);
    let n = encode_frame(&msg, &mut scratch, out).expect("a valid message encodes");
    out.truncate(n);
}

#[test]
fn random_valid_message_sequences_never_crash_the_runtime() {
    let total: usize = std::env::var("AWDA_SESSION_FUZZ_MESSAGES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3000);
    let seed: u64 = std::env::var("AWDA_SESSION_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5eed);
    let mut rng = Rng(seed | 1);
    let (mut sent, mut sessions, mut replies) = (0usize, 0usize, 0usize);
    let started = std::time::Instant::now();
    let (mut images, mut frame) = (Vec::new(), Vec::new());
    while sent < total {
        sessions += 1;
        let mut child = Process::new(bin())
            .arg("--profile")
            .arg(profile_path())
            .args(["--model", model_path().to_str().unwrap(), "-q"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdout = child.stdout.take().unwrap();
        let decoded = Arc::new(AtomicUsize::new(0));
        let count = decoded.clone();
        let reader = std::thread::spawn(move || {
            let mut reader = Box::new(awda_schema::FrameReader::<
                { awda_schema::limits::MAX_FRAME_BYTES },
            >::default());
            let mut buf = [0u8; 4096];
            loop {
                let n = match stdout.read(&mut buf) {
                    Ok(0) | Err(_) => return,
                    Ok(n) => n,
                };
                for &b in &buf[..n] {
                    if let awda_schema::Push::Frame(len) = reader.push(b) {
                        if let Err(e) = decode_frame(reader.frame(len)) {
                            panic!("the runtime sent an undecodable frame: {e}");
                        }
                        count.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
        });
        let mut stderr = child.stderr.take().unwrap();
        let log = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = stderr.read_to_string(&mut s);
            s
        });
        let mut stdin = child.stdin.take().unwrap();
        let mut step = 0u32;
        // almost always a proper greeting first, so most messages reach a live session
        let mut first = true;
        while sent < total {
            if first && rng.chance(98) {
                let hello = Message::Hello(Hello {
                    protocol: PROTOCOL_VERSION,
                    robot: profile().name,
                });
                let mut scratch = vec![0u8; 256];
                frame.resize(256, 0);
                let n = encode_frame(&hello, &mut scratch, &mut frame).unwrap();
                frame.truncate(n);
            } else {
                message(&mut rng, &mut step, &mut images, &mut frame);
            }
            first = false;
            if stdin.write_all(&frame).is_err() {
                break; // the runtime closed the link (a refused or missing Hello)
            }
            sent += 1;
        }
        drop(stdin);
        let status = child.wait().unwrap();
        reader.join().expect("every reply decodes");
        let text = log.join().unwrap();
        replies += decoded.load(Ordering::Relaxed);
        assert!(!text.contains("panicked"), "awda-run panicked:\n{text}");
        assert!(
            matches!(status.code(), Some(0) | Some(3)),
            "awda-run ended with {status:?}:\n{text}"
        );
    }
    eprintln!(
        "session fuzz: {sent} messages, {replies} replies, {sessions} runtime processes, seed {seed:#x}, {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
