//! The golden messages: one instance of every message kind plus edge cases. Shared by
//! the golden-vector test and the property tests.

use awda_schema::message::*;
use awda_schema::*;
use heapless::{String, Vec};

const RGB_2X2: [u8; 12] = [0, 1, 2, 255, 0, 0, 10, 20, 30, 0, 0, 0];
const RGB_3X2: [u8; 18] = [9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 255, 128, 64, 32, 16, 0, 0, 1];

/// 10 x 10 RGB without zero runs, crossing COBS's 254-byte block boundary.
static RGB_10X10: [u8; 300] = {
    let mut a = [0u8; 300];
    let mut i = 0;
    while i < 300 {
        a[i] = (i % 255) as u8 + 1;
        i += 1;
    }
    a
};

/// 2 x 2 depth in f32 metres: 0.5, 1.25, +inf (no reading), 113.0 (background).
static DEPTH_M: [u8; 16] = {
    let v = [
        0.5f32.to_le_bytes(),
        1.25f32.to_le_bytes(),
        f32::INFINITY.to_le_bytes(),
        113.0f32.to_le_bytes(),
    ];
    let mut a = [0u8; 16];
    let mut i = 0;
    while i < 16 {
        a[i] = v[i / 4][i % 4];
        i += 1;
    }
    a
};

/// 2 x 2 depth in u16 millimetres: 500, 0 (no reading), 1250, 65535.
const DEPTH_MM: [u8; 8] = [0xf4, 0x01, 0, 0, 0xe2, 0x04, 0xff, 0xff];

fn s<const N: usize>(text: &str) -> String<N> {
    String::try_from(text).expect("fits")
}

fn plan(points: &[([f32; 3], u8)]) -> Plan {
    let waypoints: Vec<Waypoint, 16> = points
        .iter()
        .map(|&(position, a)| Waypoint {
            position,
            attributes: AttributeMask(a),
        })
        .collect();
    Plan { waypoints }
}

fn camera() -> CameraMatrix {
    CameraMatrix([
        [-1.866, -1.866, 0.0, 1.306],
        [0.3, -0.3, -2.2, 0.77],
        [-0.6, 0.6, -0.5, 1.4],
        [0.0, 0.0, 0.0, 1.0],
    ])
}

fn pose() -> Pose {
    Pose {
        position: [0.04, 0.61, 0.3],
        rotation: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
    }
}

/// Every golden message with its file name.
pub fn golden_messages() -> std::vec::Vec<(&'static str, Message<'static>)> {
    std::vec![
        (
            "hello",
            Message::Hello(Hello {
                protocol: PROTOCOL_VERSION,
                robot: s("metaworld-sawyer")
            })
        ),
        (
            "hello_token",
            Message::HelloToken(HelloToken {
                protocol: PROTOCOL_VERSION,
                robot: s("metaworld-sawyer"),
                token: s("a-shared-token-0123456789abcdef")
            })
        ),
        (
            "hello_ack",
            Message::HelloAck(HelloAck {
                protocol: PROTOCOL_VERSION,
                model_id: s("awda-metaworld-cpu-0123abcd"),
                frames: 10,
                height: 112,
                width: 112,
                max_demo_frames: 500,
            }),
        ),
        (
            "episode_start",
            Message::EpisodeStart(EpisodeStart {
                episode: 7,
                seed: 0xdead_beef_cafe_f00d,
                camera: camera(),
                eye_in_hand: Intrinsics {
                    width: 112,
                    height: 112,
                    fx: 56.0,
                    fy: 56.0,
                    cx: 56.0,
                    cy: 56.0
                },
                demo_frames: 300,
            }),
        ),
        (
            "demo_frame",
            Message::DemoFrame(DemoFrame {
                index: 0,
                rgb: RgbView {
                    width: 2,
                    height: 2,
                    data: &RGB_2X2
                }
            })
        ),
        (
            "demo_frame_long",
            Message::DemoFrame(DemoFrame {
                index: 299,
                rgb: RgbView {
                    width: 10,
                    height: 10,
                    data: &RGB_10X10
                }
            }),
        ),
        (
            "observation",
            Message::Observation(Observation {
                rgb: RgbView {
                    width: 3,
                    height: 2,
                    data: &RGB_3X2
                }
            })
        ),
        (
            "set_plan",
            Message::SetPlan(plan(&[
                ([0.0, 0.6, 0.2], 0),
                ([0.1, 0.65, 0.02], 1),
                ([-0.1, 0.8, 0.3], 1),
                ([-0.1, 0.8, 0.1], 0),
                ([0.05, 0.7, 0.25], 0)
            ]))
        ),
        ("set_plan_empty", Message::SetPlan(Plan::default())),
        (
            "plan",
            Message::Plan(PlanReport {
                plan: plan(&[([0.5, 1.0, 0.45], 0), ([-0.25, 0.4, 0.0], 0b11)]),
                clamped: 0b01
            }),
        ),
        (
            "state",
            Message::State(State {
                step: 0,
                tcp: [0.0, 0.6, 0.2],
                gripper: 1.0,
                depth: None
            })
        ),
        (
            "state_depth_metres",
            Message::State(State {
                step: 128,
                tcp: [-0.02, 0.71, 0.155],
                gripper: 0.3,
                depth: Some(DepthObservation {
                    depth: DepthView {
                        width: 2,
                        height: 2,
                        unit: DepthUnit::Metres,
                        data: &DEPTH_M
                    },
                    pose: pose(),
                }),
            }),
        ),
        (
            "state_depth_millimetres",
            Message::State(State {
                step: 70_000,
                tcp: [0.1, 0.5, 0.05],
                gripper: 0.0,
                depth: Some(DepthObservation {
                    depth: DepthView {
                        width: 2,
                        height: 2,
                        unit: DepthUnit::Millimetres,
                        data: &DEPTH_MM
                    },
                    pose: pose(),
                }),
            }),
        ),
        (
            "command",
            Message::Command(Command {
                action: Action {
                    delta: [1.0, -0.5, 0.125],
                    gripper: -1.0
                },
                primitive: Primitive::Move,
                waypoint: 0,
                want_depth: false,
                status: Status::Running,
            }),
        ),
        (
            "command_grasp",
            Message::Command(Command {
                action: Action {
                    delta: [0.0, 0.0, -0.3],
                    gripper: -1.0
                },
                primitive: Primitive::Grasp,
                waypoint: 1,
                want_depth: true,
                status: Status::Running,
            }),
        ),
        (
            "command_hold",
            Message::Command(Command {
                action: Action {
                    delta: [0.0, 0.0, 0.0],
                    gripper: 1.0
                },
                primitive: Primitive::Hold,
                waypoint: 4,
                want_depth: false,
                status: Status::Holding(HoldReason::Watchdog),
            }),
        ),
        (
            "command_step_limit",
            Message::Command(Command {
                action: Action {
                    delta: [0.0, 0.0, 0.0],
                    gripper: -1.0
                },
                primitive: Primitive::Hold,
                waypoint: 5,
                want_depth: false,
                status: Status::Holding(HoldReason::StepLimit),
            }),
        ),
        (
            "episode_end",
            Message::EpisodeEnd(EpisodeEnd { success: true })
        ),
        (
            "episode_summary",
            Message::EpisodeSummary(EpisodeSummary {
                episode: 7,
                steps: 212,
                success: false,
                waypoints_reached: 3,
                aborts: 1,
                holds: 2,
                retries: 1
            }),
        ),
        (
            "error",
            Message::Error(ErrorMessage::new(
                ErrorCode::BadInput,
                "demo frame 3 is 96x96, model takes 112x112 (é)"
            ))
        ),
    ]
}
