//! The whole control step as the binary runs it (decode the State frame in place, the
//! session, encode the Command frame) allocates nothing after start-up, with and without
//! grasp localisation. A counting global allocator proves it.

use awda_run::session::Session;
use awda_scene::{camera_pose, render, Block};
use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use awda_schema::message::{EpisodeStart, Hello, State};
use awda_schema::{
    decode_frame, encode_frame, AttributeMask, CameraMatrix, DepthObservation, DepthUnit,
    DepthView, Message, Plan, Primitive, RobotProfile, Waypoint, PROTOCOL_VERSION,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn profile() -> RobotProfile {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../profiles/metaworld-sawyer.toml"
    );
    toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn wire_control_steps_allocate_nothing() {
    let p = profile();
    let k = p.eye_in_hand.intrinsics;
    let mut session = Session::new(p.clone(), None, 64);
    session.handle(
        &Message::Hello(Hello {
            protocol: PROTOCOL_VERSION,
            robot: p.name.clone(),
        }),
        0,
    );
    let (mut scratch, mut out) = (vec![0u8; MAX_PAYLOAD_BYTES], vec![0u8; MAX_FRAME_BYTES]);
    let tcp = [0.0, 0.7, 0.17];
    let pose = camera_pose(tcp, &p.eye_in_hand.mount);
    let object = [pose.position[0] + 0.03, pose.position[1]];
    let data = render(
        &k,
        &pose,
        &[Block::on_table(object, [0.02, 0.02], 0.04)],
        Some(0.0),
    );
    for (localise, plan_point, attr) in [
        (false, [0.4, 0.9, 0.3], 0u8),
        (true, [object[0], object[1], 0.02], 1),
    ] {
        session.handle(
            &Message::EpisodeStart(EpisodeStart {
                episode: 1,
                seed: 0,
                camera: CameraMatrix([
                    [1.0, 0.0, 0.0, 0.0],
                    [0.0, 1.0, 0.0, 0.0],
                    [0.0, 0.0, 1.0, 1.0],
                    [0.0, 0.0, 0.0, 1.0],
                ]),
                eye_in_hand: k,
                demo_frames: 0,
            }),
            0,
        );
        let mut plan = Plan::default();
        plan.waypoints
            .push(Waypoint {
                position: plan_point,
                attributes: AttributeMask(attr),
            })
            .unwrap();
        session.handle(&Message::SetPlan(plan), 0);
        // frames as they arrive on the wire, encoded before counting
        let frames: Vec<Vec<u8>> = (0..20)
            .map(|step| {
                let depth = localise.then_some(DepthObservation {
                    depth: DepthView {
                        width: k.width,
                        height: k.height,
                        unit: DepthUnit::Metres,
                        data: &data,
                    },
                    pose,
                });
                let n = encode_frame(
                    &Message::State(State {
                        step,
                        tcp,
                        gripper: 1.0,
                        depth,
                    }),
                    &mut scratch,
                    &mut out,
                )
                .unwrap();
                out[..n].to_vec()
            })
            .collect();
        let mut frames = frames;
        let mut primitive = Primitive::Hold;
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for (t, frame) in frames.iter_mut().enumerate() {
            let msg = decode_frame(frame).unwrap();
            let replies = session.handle(&msg, t as u64);
            for m in replies.messages.iter() {
                if let Message::Command(c) = m {
                    primitive = c.primitive;
                }
                encode_frame(m, &mut scratch, &mut out).unwrap();
            }
        }
        let n = ALLOCATIONS.load(Ordering::SeqCst) - before;
        let want = if localise {
            Primitive::Grasp
        } else {
            Primitive::Move
        };
        assert_eq!(primitive, want);
        assert_eq!(n, 0, "{want:?} steps allocated {n} times");
    }
}
