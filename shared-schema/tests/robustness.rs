//! Property tests: arbitrary bytes never make the decoder panic, every message
//! round-trips, and each kind of damage gives its typed error.

mod golden_messages;

use awda_schema::limits::*;
use awda_schema::message::*;
use awda_schema::*;
use proptest::prelude::*;

fn encode(msg: &Message) -> Vec<u8> {
    let mut scratch = vec![0u8; MAX_PAYLOAD_BYTES];
    let mut out = vec![0u8; MAX_FRAME_BYTES];
    let n = encode_frame(msg, &mut scratch, &mut out).expect("encodes");
    out.truncate(n);
    out
}

/// Frames `payload` (version byte + body) with a correct CRC, as a hostile peer could.
fn frame_raw(payload: &[u8]) -> Vec<u8> {
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(payload);
    let mut raw = payload.to_vec();
    raw.extend_from_slice(&crc.to_le_bytes());
    let mut out = vec![0u8; cobs::max_encoding_length(raw.len()) + 1];
    let n = cobs::encode(&raw, &mut out);
    out.truncate(n);
    out.push(0);
    out
}

fn vec3() -> impl Strategy<Value = [f32; 3]> {
    prop::array::uniform3(any::<f32>())
}

fn name<const N: usize>() -> impl Strategy<Value = heapless::String<N>> {
    "\\PC{0,12}".prop_map(|s: String| truncated(&s))
}

fn plan() -> impl Strategy<Value = Plan> {
    prop::collection::vec((vec3(), any::<u8>()), 0..=MAX_PLAN_WAYPOINTS).prop_map(|v| Plan {
        waypoints: v
            .into_iter()
            .map(|(position, a)| Waypoint {
                position,
                attributes: AttributeMask(a),
            })
            .collect(),
    })
}

fn status() -> impl Strategy<Value = Status> {
    let reasons = [
        HoldReason::NoPlan,
        HoldReason::BadInput,
        HoldReason::Watchdog,
        HoldReason::PrimitiveTimeout,
        HoldReason::NoObject,
        HoldReason::Error,
        HoldReason::StepLimit,
    ];
    prop_oneof![
        Just(Status::Running),
        Just(Status::PlanComplete),
        prop::sample::select(reasons.to_vec()).prop_map(Status::Holding)
    ]
}

fn primitive() -> impl Strategy<Value = Primitive> {
    use Primitive::*;
    prop::sample::select(vec![Hold, Move, Grasp, Carry, Release, Press])
}

fn intrinsics() -> impl Strategy<Value = Intrinsics> {
    (
        any::<u16>(),
        any::<u16>(),
        prop::array::uniform4(any::<f32>()),
    )
        .prop_map(|(width, height, [fx, fy, cx, cy])| Intrinsics {
            width,
            height,
            fx,
            fy,
            cx,
            cy,
        })
}

/// Owned parts of a message whose images borrow from `bytes`.
fn message(bytes: &'static [u8]) -> impl Strategy<Value = Message<'static>> {
    let w = (bytes.len() / 3) as u16;
    prop_oneof![
        (any::<u8>(), name())
            .prop_map(|(protocol, robot)| Message::Hello(Hello { protocol, robot })),
        (name(), any::<[u16; 4]>()).prop_map(
            |(model_id, [frames, height, width, max_demo_frames])| {
                Message::HelloAck(HelloAck {
                    protocol: 1,
                    model_id,
                    frames,
                    height,
                    width,
                    max_demo_frames,
                })
            }
        ),
        (
            any::<u32>(),
            any::<u64>(),
            prop::array::uniform4(prop::array::uniform4(any::<f32>())),
            intrinsics(),
            any::<u16>()
        )
            .prop_map(
                |(episode, seed, m, eye_in_hand, demo_frames)| Message::EpisodeStart(
                    EpisodeStart {
                        episode,
                        seed,
                        camera: CameraMatrix(m),
                        eye_in_hand,
                        demo_frames
                    }
                )
            ),
        any::<u16>().prop_map(move |index| Message::DemoFrame(DemoFrame {
            index,
            rgb: RgbView {
                width: w,
                height: 1,
                data: bytes
            }
        })),
        Just(Message::Observation(Observation {
            rgb: RgbView {
                width: w,
                height: 1,
                data: bytes
            }
        })),
        plan().prop_map(Message::SetPlan),
        (plan(), any::<u16>())
            .prop_map(|(plan, clamped)| Message::Plan(PlanReport { plan, clamped })),
        (any::<u32>(), vec3(), any::<f32>(), any::<bool>(), vec3()).prop_map(
            move |(step, tcp, gripper, with, position)| {
                let depth = with.then_some(DepthObservation {
                    depth: DepthView {
                        width: 1,
                        height: 1,
                        unit: DepthUnit::Millimetres,
                        data: &bytes[..2.min(bytes.len())],
                    },
                    pose: Pose {
                        position,
                        rotation: [position; 3],
                    },
                });
                Message::State(State {
                    step,
                    tcp,
                    gripper,
                    depth,
                })
            }
        ),
        (
            vec3(),
            any::<f32>(),
            primitive(),
            any::<u8>(),
            any::<bool>(),
            status()
        )
            .prop_map(
                |(delta, gripper, primitive, waypoint, want_depth, status)| Message::Command(
                    Command {
                        action: Action { delta, gripper },
                        primitive,
                        waypoint,
                        want_depth,
                        status
                    }
                )
            ),
        any::<bool>().prop_map(|success| Message::EpisodeEnd(EpisodeEnd { success })),
        (
            any::<u32>(),
            any::<u32>(),
            any::<bool>(),
            any::<u8>(),
            any::<u16>(),
            any::<u32>(),
            any::<u16>()
        )
            .prop_map(
                |(episode, steps, success, waypoints_reached, aborts, holds, retries)| {
                    Message::EpisodeSummary(EpisodeSummary {
                        episode,
                        steps,
                        success,
                        waypoints_reached,
                        aborts,
                        holds,
                        retries,
                    })
                }
            ),
        "\\PC{0,200}".prop_map(|t: String| Message::Error(ErrorMessage::new(ErrorCode::Model, &t))),
    ]
}

static IMAGE: [u8; 600] = {
    let mut a = [0u8; 600];
    let mut i = 0;
    while i < 600 {
        a[i] = (i * 7 % 256) as u8;
        i += 1;
    }
    a
};

/// Bit-exact comparison: NaN payloads must survive too.
fn same(a: &Message, b: &Message) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes_never_panic(mut bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        let _ = decode_frame(&mut bytes);
    }

    #[test]
    fn arbitrary_payloads_with_good_crc_never_panic(tail in prop::collection::vec(any::<u8>(), 0..512)) {
        let mut payload = vec![PROTOCOL_VERSION];
        payload.extend_from_slice(&tail);
        let mut frame = frame_raw(&payload);
        let _ = decode_frame(&mut frame);
    }

    #[test]
    fn the_stream_reader_never_panics(stream in prop::collection::vec(any::<u8>(), 0..4096)) {
        let mut reader = FrameReader::<256>::default();
        for b in stream {
            if let Push::Frame(n) = reader.push(b) {
                let _ = decode_frame(reader.frame(n));
            }
        }
    }

    #[test]
    fn every_message_round_trips(msg in message(&IMAGE[..])) {
        let mut frame = encode(&msg);
        prop_assert_eq!(frame.iter().filter(|&&b| b == 0).count(), 1);
        let back = decode_frame(&mut frame).expect("decodes");
        prop_assert!(same(&back, &msg), "{:?} != {:?}", back, msg);
    }

    #[test]
    fn a_flipped_byte_is_an_error_not_a_panic(index in any::<prop::sample::Index>(), bit in 0u8..8) {
        for (_, msg) in golden_messages::golden_messages() {
            let mut frame = encode(&msg);
            let i = index.index(frame.len() - 1);
            frame[i] ^= 1 << bit;
            prop_assert!(decode_frame(&mut frame).is_err());
        }
    }
}

#[test]
fn damage_gives_typed_errors() {
    let msg = Message::EpisodeEnd(EpisodeEnd { success: true });
    let good = encode(&msg);
    let mut bad_crc = frame_raw(&[PROTOCOL_VERSION, 9, 1, 0xaa]);
    bad_crc[2] ^= 0x40;
    assert_eq!(decode_frame(&mut bad_crc), Err(FrameError::BadCrc));
    assert_eq!(
        decode_frame(&mut frame_raw(&[7, 9, 1])),
        Err(FrameError::WrongVersion { got: 7 })
    );
    assert_eq!(
        decode_frame(&mut frame_raw(&[PROTOCOL_VERSION, 13])),
        Err(FrameError::UnknownMessage { tag: 13 })
    );
    assert_eq!(
        decode_frame(&mut frame_raw(&[PROTOCOL_VERSION, 0x80])),
        Err(FrameError::Truncated)
    );
    // A Hello whose name length runs past the end.
    assert_eq!(
        decode_frame(&mut frame_raw(&[PROTOCOL_VERSION, 0, 1, 30, b'a'])),
        Err(FrameError::Truncated)
    );
    assert_eq!(
        decode_frame(&mut frame_raw(&[PROTOCOL_VERSION, 9, 1, 0])),
        Err(FrameError::Malformed)
    );
    assert_eq!(
        decode_frame(&mut frame_raw(&[PROTOCOL_VERSION, 9, 2])),
        Err(FrameError::Malformed)
    );
    assert_eq!(
        decode_frame(&mut good[..3].to_vec()),
        Err(FrameError::Truncated)
    );
    assert_eq!(decode_frame(&mut []), Err(FrameError::Truncated));
    assert_eq!(
        decode_frame(&mut vec![1u8; MAX_FRAME_BYTES + 1]),
        Err(FrameError::TooLarge)
    );
}

#[test]
fn an_oversized_frame_is_dropped_and_reading_resumes() {
    let mut reader = FrameReader::<64>::default();
    let mut stream = vec![1u8; 100];
    stream.push(0);
    stream.extend(encode(&Message::EpisodeEnd(EpisodeEnd { success: false })));
    let mut events = vec![];
    for b in stream {
        match reader.push(b) {
            Push::Pending => {}
            Push::Overflow => events.push("overflow".to_string()),
            Push::Frame(n) => events.push(format!("{:?}", decode_frame(reader.frame(n)))),
        }
    }
    assert_eq!(
        events,
        ["overflow", "Ok(EpisodeEnd(EpisodeEnd { success: false }))"]
    );
}

#[test]
fn encoding_refuses_small_buffers() {
    let msg = Message::Hello(Hello {
        protocol: 1,
        robot: truncated("x"),
    });
    let (mut scratch, mut out) = ([0u8; 4], [0u8; 64]);
    assert_eq!(
        encode_frame(&msg, &mut scratch, &mut out),
        Err(FrameError::TooLarge)
    );
    let (mut scratch, mut out) = ([0u8; 64], [0u8; 4]);
    assert_eq!(
        encode_frame(&msg, &mut scratch, &mut out),
        Err(FrameError::TooLarge)
    );
}
