//! A counting global allocator proves that a control step allocates nothing after
//! start-up, with and without grasp localisation.

mod common;

use awda_schema::message::State;
use awda_schema::Primitive;
use awda_schema::Status;
use common::{
    camera_pose, executor, executor_with_hand, observation, plan, profile, render, Block,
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

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

// One test function: the counter is global and the test harness runs tests in threads.
#[test]
fn control_steps_allocate_nothing() {
    let k = profile().eye_in_hand.intrinsics;
    let mut exec = Box::new(executor());
    exec.start_episode(1, k);
    exec.set_plan(&plan(&[([0.3, 0.7, 0.2], 0), ([0.0, 0.7, 0.02], 1)]))
        .unwrap();

    // without localisation: a free-space move
    let s = State {
        step: 0,
        tcp: [0.0, 0.7, 0.2],
        gripper: 1.0,
        depth: None,
    };
    let mut cmd = None;
    let n = allocations_during(|| {
        for i in 0..50 {
            cmd = Some(exec.step(
                &State {
                    step: i,
                    ..s.clone()
                },
                i as u64,
            ));
        }
    });
    assert_eq!(cmd.unwrap().primitive, Primitive::Move);
    assert_eq!(n, 0, "move steps allocated");

    // with localisation: the grasp centring on a 112 x 112 depth image, the block on a
    // table 5 cm above the profile's (the support estimate finds and removes it)
    let tcp = [0.0, 0.7, 0.22];
    let pose = camera_pose(tcp);
    let block = Block {
        centre: [pose.position[0], pose.position[1]],
        half: [0.02, 0.02],
        bottom: 0.05,
        top: 0.09,
    };
    let data = render(&k, &pose, &[block], Some(0.05));
    exec.start_episode(2, k);
    exec.set_plan(&plan(&[([0.04, 0.71, 0.02], 1)])).unwrap();
    let mut located = 0;
    let n = allocations_during(|| {
        for i in 0..2 {
            let s = State {
                step: i,
                tcp,
                gripper: 1.0,
                depth: Some(observation(&k, pose, &data)),
            };
            let c = exec.step(&s, i as u64);
            assert_eq!(c.primitive, Primitive::Grasp);
            located += exec
                .events()
                .iter()
                .filter(|e| matches!(e, awda_core::ExecutorEvent::Located(f) if f.pixels < 2000))
                .count();
        }
    });
    assert_eq!(located, 2, "localisation ran");
    assert_eq!(n, 0, "grasp steps with localisation allocated");
    local_surface_and_finger_clearance();

    // a move with the hand closed, then the plan's end, settling on its last waypoint
    let mut exec = Box::new(executor_with_hand());
    exec.start_episode(3, k);
    exec.set_plan(&plan(&[([0.0, 0.7, 0.15], 0b10)])).unwrap();
    let mut last = None;
    let n = allocations_during(|| {
        for i in 0..20 {
            // away from the waypoint for 10 steps, then 5 mm from it (inside the tolerance)
            let z = if i < 10 { 0.2 } else { 0.155 };
            let s = State {
                step: i,
                tcp: [0.0, 0.7, z],
                gripper: 0.3,
                depth: None,
            };
            let c = exec.step(&s, i as u64);
            if i < 10 {
                assert_eq!((c.primitive, c.action.gripper), (Primitive::Move, 1.0));
            }
            last = Some(c);
        }
    });
    let c = last.unwrap();
    assert_eq!(c.status, Status::PlanComplete);
    assert!(c.action.delta[2] < 0.0, "settling towards the waypoint");
    assert_eq!(n, 0, "closed-hand moves and settling allocated");

    // the hand still holds something after the plan's end: it lets go
    let mut last = None;
    let n = allocations_during(|| {
        for i in 20..60 {
            let s = State {
                step: i,
                tcp: [0.0, 0.7, 0.155],
                gripper: 0.45,
                depth: None,
            };
            last = Some(exec.step(&s, i as u64));
        }
    });
    assert!(last.unwrap().action.gripper < 0.0, "let go");
    assert_eq!(n, 0, "letting go after the plan allocated");

    blocked_descent_slow_lift_and_carry();
    blocked_approach_detour();
}

/// Part of the one test above: a cube against a taller wall, so the fix is the cube's
/// own surface, and a cube near a wall in front, so the fingers' clearance moves it.
fn local_surface_and_finger_clearance() {
    let k = profile().eye_in_hand.intrinsics;
    let tcp = [0.0, 0.7, 0.15];
    let pose = camera_pose(tcp);
    let c = [pose.position[0], pose.position[1]];
    let wall = |centre: [f32; 2], half: [f32; 2]| Block {
        centre,
        half,
        bottom: 0.0,
        top: 0.06,
    };
    let cube = Block {
        top: 0.05,
        ..wall(c, [0.02, 0.02])
    };
    let side = wall([c[0] + 0.025, c[1]], [0.005, 0.09]);
    let front = wall([c[0], c[1] - 0.052], [0.09, 0.005]);
    let mut exec = Box::new(executor());
    for (episode, scene) in [(4, [cube, side]), (5, [cube, front])] {
        let data = render(&k, &pose, &scene, Some(0.0));
        exec.start_episode(episode, k);
        exec.set_plan(&plan(&[([c[0], c[1], 0.02], 1)])).unwrap();
        let mut fix = None;
        let n = allocations_during(|| {
            let s = State {
                step: 0,
                tcp,
                gripper: 1.0,
                depth: Some(observation(&k, pose, &data)),
            };
            exec.step(&s, 0);
            fix = exec.events().iter().find_map(|e| match e {
                awda_core::ExecutorEvent::Located(f) => Some(*f),
                _ => None,
            });
        });
        let f = fix.expect("localisation ran");
        assert!(
            (f.position[2] - cube.top).abs() < 0.003,
            "the cube's top: {f:?}"
        );
        if episode == 5 {
            assert!(
                f.position[1] > c[1] + 0.003,
                "moved off the front wall: {f:?}"
            );
        }
        assert_eq!(
            n, 0,
            "the local surface and the fingers' clearance allocated"
        );
    }
}

/// Part of the one test above: a raised approach held back by a shelf times out, the
/// executor takes the plan's own path down and grasps in place (its detour).
fn blocked_approach_detour() {
    let k = profile().eye_in_hand.intrinsics;
    let scale = profile().action.metres_per_unit;
    let mut exec = Box::new(executor_with_hand());
    exec.start_episode(4, k);
    exec.set_plan(&plan(&[
        ([0.0, 0.6, 0.1], 0),
        ([0.0, 0.75, 0.02], 0),
        ([0.0, 0.75, 0.02], 0b11),
        ([0.0, 0.62, 0.02], 0b11),
    ]))
    .unwrap();
    let mut tcp = [0.0, 0.6, 0.1];
    let (mut grasped, mut last) = (false, Status::Running);
    let n = allocations_during(|| {
        for i in 0..500 {
            let s = State {
                step: i,
                tcp,
                gripper: 0.5,
                depth: None,
            };
            let c = exec.step(&s, i as u64);
            grasped |= c.primitive == Primitive::Grasp;
            last = c.status;
            for (j, d) in c.action.delta.iter().enumerate() {
                tcp[j] += d * scale;
            }
            if tcp[1] > 0.7 {
                tcp[2] = tcp[2].min(0.12); // the shelf
            }
            if last == Status::PlanComplete {
                break;
            }
        }
    });
    assert!(grasped && last == Status::PlanComplete, "{last:?}");
    assert_eq!(exec.summary(false).aborts, 1, "the approach timed out once");
    assert_eq!(n, 0, "the blocked approach's detour allocated");
}

/// Part of the one test above: a grasp whose descent stalls on a floor, its capped lift,
/// then a capped carry step.
fn blocked_descent_slow_lift_and_carry() {
    use awda_core::grasp::{Grasp, GraspStep};
    use awda_core::primitive::{Active, Outcome};
    use awda_core::{LocaliseError, ObjectFix, Transition};
    let lim = awda_core::Limits::from_profile(&profile());
    let cfg = lim.grasp_config();
    let object = [0.03, 0.72, 0.08];
    // the hand goes where it is sent, down to a floor above the descent target
    let floor = object[2] + lim.grasp.descend_offset + 0.025;
    let mut g = Grasp::new(object);
    let mut tcp = [0.0, 0.7, 0.17];
    let mut carry = Active::start(Transition::Carry, [0.3, 0.7, 0.2], None, false, &lim);
    let mut end = None;
    let mut carried = None;
    let n = allocations_during(|| {
        for _ in 0..400 {
            let fix: Option<Result<ObjectFix, LocaliseError>> =
                g.wants_depth().then_some(Ok(ObjectFix {
                    position: object,
                    pixels: 100,
                    components: 1,
                }));
            match g.step(tcp, 0.4, fix, &cfg) {
                GraspStep::Act { delta, .. } => {
                    for i in 0..3 {
                        tcp[i] += delta[i] * lim.action.metres_per_unit;
                    }
                    tcp[2] = tcp[2].max(floor);
                }
                other => {
                    end = Some(other);
                    break;
                }
            }
        }
        carried = Some(carry.step(tcp, 0.4, None, &lim));
    });
    assert_eq!(
        end,
        Some(GraspStep::Done { held: true }),
        "closed on the floor and lifted"
    );
    assert!(matches!(carried, Some(Outcome::Act { .. })), "{carried:?}");
    assert_eq!(n, 0, "grasp (stall, lift) and carry steps allocated");
}
