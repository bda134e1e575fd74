//! The executor on plans with and without grasps, and its safety rules.

mod common;

use awda_core::{plan_from_output, CameraModel, ExecutorEvent};
use awda_schema::manifest::AttributeTiming;
use awda_schema::message::{Command, State};
use awda_schema::{AttributeMask, CameraMatrix, HoldReason, Plan, Primitive, Status};
use common::{
    executor, executor_with_hand, executor_with_hand_for, executor_with_retries, plan, profile,
    Block, SimRobot,
};

/// Runs an episode to plan completion (or `max` steps); returns every command.
fn run(exec: &mut awda_core::Executor, robot: &mut SimRobot, max: usize) -> Vec<Command> {
    run_with(exec, robot, max, |_, _| {})
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f32>().sqrt()
}

#[test]
fn plan_without_grasps_visits_every_waypoint() {
    let mut exec = executor();
    exec.start_episode(1, profile().eye_in_hand.intrinsics);
    let p = plan(&[
        ([0.1, 0.6, 0.2], 0),
        ([-0.1, 0.7, 0.15], 0),
        ([0.0, 0.8, 0.25], 0),
    ]);
    let report = exec.set_plan(&p).unwrap();
    assert_eq!(report.clamped, 0);
    assert_eq!(report.plan, p, "no grasp: nothing raised");
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![]);
    let cmds = run(&mut exec, &mut robot, 500);
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete);
    assert!(cmds
        .iter()
        .all(|c| !c.want_depth && c.action.gripper == -1.0));
    assert!(cmds
        .iter()
        .all(|c| c.action.delta.iter().all(|x| x.abs() <= 1.0)));
    assert!(dist(robot.tcp, [0.0, 0.8, 0.25]) <= 0.01);
    let s = exec.summary(true);
    assert_eq!((s.waypoints_reached, s.aborts, s.holds), (3, 0, 0), "{s:?}");
}

#[test]
fn pick_and_place_moves_the_block() {
    let mut exec = executor();
    exec.start_episode(2, profile().eye_in_hand.intrinsics);
    // the model's grasp point is 2 cm off the real block: localisation corrects it
    let block = Block {
        centre: [0.02, 0.71],
        half: [0.02, 0.02],
        bottom: 0.0,
        top: 0.04,
    };
    let goal = [0.15, 0.8, 0.15];
    let p = plan(&[
        ([0.0, 0.7, 0.05], 0),
        ([0.0, 0.7, 0.02], 1),
        (goal, 1),
        ([0.15, 0.8, 0.25], 0),
    ]);
    let report = exec.set_plan(&p).unwrap();
    // the waypoint before the grasp is raised by the approach height
    let raised = report.plan.waypoints[0].position[2];
    assert!((raised - (0.05 + profile().grasp.approach_raise)).abs() < 1e-6);
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![block]);
    let cmds = run(&mut exec, &mut robot, 500);
    assert_eq!(
        cmds.last().unwrap().status,
        Status::PlanComplete,
        "{:?}",
        exec.summary(false)
    );
    let prims: Vec<Primitive> = cmds.iter().map(|c| c.primitive).collect();
    for p in [
        Primitive::Move,
        Primitive::Grasp,
        Primitive::Carry,
        Primitive::Release,
    ] {
        assert!(prims.contains(&p), "{p:?} never ran");
    }
    // depth is asked for only while the grasp centres
    assert!(cmds
        .iter()
        .filter(|c| c.want_depth)
        .all(|c| c.primitive == Primitive::Grasp));
    assert!(cmds.iter().any(|c| c.want_depth));
    let b = robot.blocks[0].centre;
    assert!(
        (b[0] - goal[0]).abs() < 0.015 && (b[1] - goal[1]).abs() < 0.015,
        "block at {b:?}"
    );
    assert!(robot.held.is_none(), "released");
    let s = exec.summary(true);
    assert_eq!((s.waypoints_reached, s.aborts), (4, 0), "{s:?}");
}

#[test]
fn a_completed_plan_keeps_servoing_to_its_last_waypoint() {
    let mut exec = executor();
    exec.start_episode(4, profile().eye_in_hand.intrinsics);
    let last = [0.1, 0.7, 0.1];
    exec.set_plan(&plan(&[([0.0, 0.6, 0.15], 0), (last, 0)]))
        .unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![]);
    let n = run(&mut exec, &mut robot, 500).len() as u64;
    let at_completion = dist(robot.tcp, last);
    assert!(at_completion <= profile().motion.tolerance);
    // the move stopped within its tolerance; the hold that follows closes the rest
    let after: Vec<Command> = (0..40)
        .map(|t| {
            let c = exec.step(&robot.state(false), (n + t) * 12);
            robot.apply(&c);
            c
        })
        .collect();
    assert!(after
        .iter()
        .all(|c| c.status == Status::PlanComplete && c.primitive == Primitive::Hold));
    assert!(dist(robot.tcp, last) < 0.002, "{:?}", robot.tcp);
    assert!(after
        .last()
        .unwrap()
        .action
        .delta
        .iter()
        .all(|x| x.abs() < 0.02));
}

#[test]
fn a_plan_whose_last_move_is_blocked_ends_in_a_zero_hold() {
    let mut exec = executor();
    exec.start_episode(5, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.0, 0.6, 0.15], 0), ([0.1, 0.7, 0.1], 0)]))
        .unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![]);
    // a wall 2 cm along the last move: the hand stops there however hard it is pushed
    let mut wall: Option<[f32; 3]> = None;
    let cmds = run_with(&mut exec, &mut robot, 400, |robot, c| {
        if c.waypoint == 1 && c.primitive == Primitive::Move {
            let w = *wall.get_or_insert(robot.tcp);
            robot.tcp = w;
        }
    });
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete);
    assert_eq!(exec.summary(false).aborts, 1);
    let n = cmds.len() as u64;
    for t in 0..20 {
        let c = exec.step(&robot.state(false), (n + t) * 12);
        assert_eq!(c.status, Status::PlanComplete);
        assert_eq!(
            c.action.delta, [0.0; 3],
            "the push built up against the wall is kept"
        );
    }
}

#[test]
fn a_plan_that_ends_carrying_ends_in_a_zero_hold() {
    let mut exec = executor();
    exec.start_episode(6, profile().eye_in_hand.intrinsics);
    let p = plan(&[([0.0, 0.7, 0.05], 0), ([0.0, 0.7, 0.02], 1), (GOAL, 1)]);
    exec.set_plan(&p).unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![BLOCK]);
    let cmds = run(&mut exec, &mut robot, 800);
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete);
    assert!(robot.held.is_some(), "still carrying");
    let n = cmds.len() as u64;
    for t in 0..10 {
        let c = exec.step(&robot.state(false), (n + t) * 12);
        assert_eq!((c.status, c.action.delta), (Status::PlanComplete, [0.0; 3]));
        assert_eq!(c.action.gripper, 1.0, "the hand stays closed on the object");
    }
}

#[test]
fn an_object_still_held_after_the_plan_is_let_go() {
    let p = plan(&[([0.0, 0.7, 0.05], 0), ([0.0, 0.7, 0.02], 1), (GOAL, 1)]);
    let wait = profile().gripper.release_idle_steps;
    assert!(wait > 0, "the shipped Sawyer profile lets go");
    // the gripper commands after the plan's end, for a hand holding the block or empty,
    // standing still or creeping on by `creep` metres a step
    let after_end = |empty: bool, creep: f32| {
        let mut exec = executor();
        exec.start_episode(6, profile().eye_in_hand.intrinsics);
        exec.set_plan(&p).unwrap();
        let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![BLOCK]);
        let n = run(&mut exec, &mut robot, 800).len() as u64;
        assert!(robot.held.is_some(), "carried to the end");
        if empty {
            robot.gripper = profile().gripper.closed_on_nothing;
        }
        (0..wait as u64 + 10)
            .map(|t| {
                robot.tcp[0] += creep;
                let c = exec.step(&robot.state(false), (n + t) * 12);
                assert_eq!(c.status, Status::PlanComplete);
                c.action.gripper
            })
            .collect::<Vec<f32>>()
    };
    let held = after_end(false, 0.0);
    let first_open = held.iter().position(|&g| g < 0.0).expect("let go");
    // `run`'s last command was the plan end's first step, so these start at its second
    assert_eq!(first_open + 2, wait as usize, "{held:?}");
    assert!(
        held[first_open..].iter().all(|&g| g < 0.0),
        "and stays open"
    );
    let empty = after_end(true, 0.0);
    assert!(
        empty.iter().all(|&g| g > 0.0),
        "an empty closed hand stays closed"
    );
    // a loaded hand still catching up with its carry may bring the object to its goal
    let moving = after_end(false, awda_core::executor::STILL * 1.5);
    assert!(moving.iter().all(|&g| g > 0.0), "a moving hand holds on");
}

#[test]
fn hand_closed_moves_close_the_hand_and_the_grasp_still_opens_it() {
    let mut exec = executor_with_hand();
    exec.start_episode(3, profile().eye_in_hand.intrinsics);
    // push with the closed hand, then an ordinary pick and place (bit 1: hand closed)
    let p = plan(&[
        ([0.0, 0.6, 0.1], 0b10),
        ([0.0, 0.7, 0.05], 0b10),
        ([0.0, 0.7, 0.02], 0b11),
        (GOAL, 0b11),
        ([0.15, 0.8, 0.25], 0),
    ]);
    exec.set_plan(&p).unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![BLOCK]);
    let cmds = run(&mut exec, &mut robot, 800);
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete);
    let first_grasp = cmds
        .iter()
        .position(|c| c.primitive == Primitive::Grasp)
        .expect("a grasp ran");
    // every free move before the grasp closed the hand, and it read closed on nothing
    assert!(cmds[..first_grasp]
        .iter()
        .all(|c| c.primitive == Primitive::Move && c.action.gripper == 1.0));
    assert!(
        robot.held.is_none() && at_goal(&robot),
        "{:?}",
        robot.blocks
    );
    // closed on nothing while moving is no slip: nothing redone, nothing missed
    assert!(!exec
        .events()
        .iter()
        .any(|e| matches!(e, ExecutorEvent::Slipped(_) | ExecutorEvent::GraspMissed(_))));
    // the last waypoint has the hand open again
    assert_eq!(cmds.last().unwrap().action.gripper, -1.0);
}

#[test]
fn waypoints_outside_the_workspace_are_clamped_and_reported() {
    let mut exec = executor();
    exec.start_episode(3, profile().eye_in_hand.intrinsics);
    let p = plan(&[([0.0, 0.7, 0.2], 0), ([2.0, 0.7, -1.0], 0)]);
    let r = exec.set_plan(&p).unwrap();
    assert_eq!(r.clamped, 0b10);
    assert_eq!(r.plan.waypoints[1].position, [0.5, 0.7, 0.0]);
    let mut bad = p.clone();
    bad.waypoints[0].position[1] = f32::NAN;
    assert!(exec.set_plan(&bad).is_err());
    assert!(exec.set_plan(&Plan::default()).is_err());
}

fn state(step: u32, tcp: [f32; 3]) -> State<'static> {
    State {
        step,
        tcp,
        gripper: 1.0,
        depth: None,
    }
}

fn is_hold(c: &Command, reason: HoldReason) -> bool {
    c.status == Status::Holding(reason)
        && c.action.delta == [0.0; 3]
        && c.primitive == Primitive::Hold
}

#[test]
fn bad_input_gets_a_safe_hold_with_the_gripper_unchanged() {
    let mut exec = executor();
    exec.start_episode(4, profile().eye_in_hand.intrinsics);
    assert!(is_hold(
        &exec.step(&state(0, [0.0, 0.7, 0.2]), 0),
        HoldReason::NoPlan
    ));
    exec.set_plan(&plan(&[([0.0, 0.7, 0.02], 1), ([0.1, 0.7, 0.2], 1)]))
        .unwrap();
    let c = exec.step(&state(1, [0.0, 0.7, 0.2]), 10);
    assert_eq!(c.primitive, Primitive::Grasp);
    assert!(c.want_depth);
    let gripper = c.action.gripper;
    // depth was asked for and did not come
    let c = exec.step(&state(2, [0.0, 0.7, 0.2]), 20);
    assert!(is_hold(&c, HoldReason::BadInput) && c.want_depth && c.action.gripper == gripper);
    assert!(exec
        .events()
        .iter()
        .any(|e| matches!(e, ExecutorEvent::BadInput(_))));
    // NaN in the state
    let c = exec.step(&state(3, [f32::NAN, 0.7, 0.2]), 30);
    assert!(is_hold(&c, HoldReason::BadInput) && c.action.gripper == gripper);
    // a late state trips the watchdog
    let late = profile().safety.watchdog_ms as u64 + 31;
    assert!(exec.watchdog_expired(late));
    assert!(is_hold(
        &exec.step(&state(4, [0.0, 0.7, 0.2]), late),
        HoldReason::Watchdog
    ));
    // past the episode's step limit (a new episode: the watchdog stopped this one)
    exec.start_episode(5, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.0, 0.7, 0.02], 1), ([0.1, 0.7, 0.2], 1)]))
        .unwrap();
    let limit = profile().safety.max_episode_steps;
    let c = exec.step(&state(limit, [0.0, 0.7, 0.2]), late + 10);
    assert!(is_hold(&c, HoldReason::StepLimit), "{c:?}");
}

#[test]
fn a_watchdog_stop_holds_and_is_never_resumed() {
    let limit = profile().safety.watchdog_ms as u64;
    let mut exec = executor();
    exec.start_episode(8, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.2, 0.7, 0.2], 0), ([0.3, 0.7, 0.2], 0)]))
        .unwrap();
    // not armed before the first state
    assert_eq!(exec.watchdog_deadline(), None);
    assert!(exec.tick(10 * limit).is_none());
    let c = exec.step(&state(0, [0.0, 0.7, 0.2]), 100);
    assert_eq!(c.status, Status::Running);
    let gripper = c.action.gripper;
    assert_eq!(exec.watchdog_deadline(), Some(100 + limit + 1));
    assert!(exec.tick(100 + limit).is_none(), "not yet");
    // silence past the limit: time alone gives the hold, gripper unchanged
    let c = exec
        .tick(100 + limit + 1)
        .expect("the watchdog fires on silence");
    assert!(is_hold(&c, HoldReason::Watchdog) && c.action.gripper == gripper);
    assert!(exec.watchdog_stopped());
    assert_eq!(exec.watchdog_deadline(), None);
    assert!(exec.tick(100 + 3 * limit).is_none(), "one stop, one hold");
    // timely states afterwards do not resume the plan
    for i in 1..5u32 {
        let c = exec.step(&state(i, [0.0, 0.7, 0.2]), 100 + limit + 10 * i as u64);
        assert!(is_hold(&c, HoldReason::Watchdog), "{c:?}");
    }
    // a state that comes too late (nobody ticked) stops the episode the same way
    exec.start_episode(9, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.2, 0.7, 0.2], 0), ([0.3, 0.7, 0.2], 0)]))
        .unwrap();
    assert_eq!(
        exec.step(&state(0, [0.0, 0.7, 0.2]), 0).status,
        Status::Running
    );
    let late = exec.step(&state(1, [0.0, 0.7, 0.2]), limit + 1);
    assert!(is_hold(&late, HoldReason::Watchdog));
    let next = exec.step(&state(2, [0.0, 0.7, 0.2]), limit + 2);
    assert!(is_hold(&next, HoldReason::Watchdog), "{next:?}");
    // NaN states are not valid: they do not keep the watchdog fed
    exec.start_episode(10, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.2, 0.7, 0.2], 0)])).unwrap();
    exec.step(&state(0, [0.0, 0.7, 0.2]), 0);
    for i in 1..4u32 {
        exec.step(&state(i, [f32::NAN, 0.7, 0.2]), i as u64 * limit / 2);
    }
    assert!(exec.tick(limit + 1).is_some());
    // the next episode runs again
    exec.start_episode(11, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.2, 0.7, 0.2], 0)])).unwrap();
    assert_eq!(
        exec.step(&state(0, [0.0, 0.7, 0.2]), 0).status,
        Status::Running
    );
}

#[test]
fn after_an_error_holds_until_the_next_episode() {
    let mut exec = executor();
    exec.start_episode(5, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.2, 0.7, 0.2], 0)])).unwrap();
    assert_eq!(
        exec.step(&state(0, [0.0, 0.7, 0.2]), 0).status,
        Status::Running
    );
    exec.fault();
    for i in 1..5 {
        assert!(is_hold(
            &exec.step(&state(i, [0.0, 0.7, 0.2]), i as u64),
            HoldReason::Error
        ));
    }
    exec.start_episode(6, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.2, 0.7, 0.2], 0)])).unwrap();
    assert_eq!(
        exec.step(&state(0, [0.0, 0.7, 0.2]), 100).status,
        Status::Running
    );
}

#[test]
fn a_stuck_move_is_aborted_and_the_plan_continues() {
    let mut exec = executor();
    exec.start_episode(7, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.3, 0.7, 0.2], 0), ([0.0, 0.7, 0.2], 0)]))
        .unwrap();
    let stuck = [0.0, 0.7, 0.3];
    let max = profile().motion.max_steps as u32;
    for i in 0..max {
        assert_eq!(
            exec.step(&state(i, stuck), i as u64).primitive,
            Primitive::Move
        );
    }
    let c = exec.step(&state(max, stuck), max as u64);
    assert!(is_hold(&c, HoldReason::PrimitiveTimeout), "{c:?}");
    assert_eq!(c.waypoint, 1);
    assert_eq!(exec.summary(false).aborts, 1);
    // the next waypoint runs
    assert_eq!(
        exec.step(&state(max + 1, stuck), max as u64 + 1).status,
        Status::Running
    );
}

#[test]
fn model_output_becomes_a_plan() {
    // camera 1 m above the table looking down: u = x / w, v = y / w, w = 1 - z
    let m = CameraMatrix([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, -1.0, 1.0],
        [0.0, 0.0, 0.0, 1.0],
    ]);
    let cam = CameraModel::new(&m).unwrap();
    let raw = [0.1, 0.8, 0.9, 0.05, /* */ 0.0, 0.7, 0.98, 0.2];
    let p = plan_from_output(&raw, 1, 0.1, &cam).unwrap();
    assert_eq!(p.waypoints.len(), 2);
    let w0 = p.waypoints[0];
    assert!((w0.position[0] - 0.09).abs() < 1e-6 && (w0.position[1] - 0.72).abs() < 1e-6);
    assert!((w0.position[2] - 0.1).abs() < 1e-6);
    assert_eq!(
        (w0.attributes, p.waypoints[1].attributes),
        (AttributeMask(0), AttributeMask(1))
    );
    assert!(plan_from_output(&raw[..7], 1, 0.1, &cam).is_err());
    assert!(plan_from_output(&[0.0, 0.0, -1.0, 0.0], 1, 0.1, &cam).is_err());
    assert!(plan_from_output(&[f32::NAN, 0.0, 1.0, 0.0], 1, 0.1, &cam).is_err());
}

/// `run`, with `hook` called after each command is applied (the test's disturbance).
fn run_with(
    exec: &mut awda_core::Executor,
    robot: &mut SimRobot,
    max: usize,
    mut hook: impl FnMut(&mut SimRobot, &Command),
) -> Vec<Command> {
    let mut out = Vec::new();
    let mut want = false;
    for t in 0..max {
        let s = robot.state(want);
        let c = exec.step(&s, t as u64 * 12);
        robot.apply(&c);
        hook(robot, &c);
        want = c.want_depth;
        let done = c.status == Status::PlanComplete;
        out.push(c);
        if done {
            break;
        }
    }
    out
}

const BLOCK: Block = Block {
    centre: [0.02, 0.71],
    half: [0.02, 0.02],
    bottom: 0.0,
    top: 0.04,
};
const GOAL: [f32; 3] = [0.15, 0.8, 0.15];
/// Grasp retries of the recovery tests (the shipped profiles have them off).
const RETRIES: u16 = 2;

fn pick_and_place() -> Plan {
    plan(&[
        ([0.0, 0.7, 0.05], 0),
        ([0.0, 0.7, 0.02], 1),
        (GOAL, 1),
        ([0.15, 0.8, 0.25], 0),
    ])
}

fn at_goal(robot: &SimRobot) -> bool {
    let b = robot.blocks[0].centre;
    (b[0] - GOAL[0]).abs() < 0.015 && (b[1] - GOAL[1]).abs() < 0.015
}

/// Drops the block after `after` carry steps, once.
fn drop_during_carry(after: usize) -> impl FnMut(&mut SimRobot, &Command) {
    let mut carried = 0;
    move |robot, c| {
        if c.primitive == Primitive::Carry && robot.held.is_some() {
            carried += 1;
            if carried == after {
                robot.held = None;
            }
        }
    }
}

/// `pick_and_place` holding on at the end: its carries run at the profile's carry speed
/// (a carry into a release on the move runs at full speed, so a slip there is noticed
/// further on, and the retry centres further from the dropped block).
fn pick_and_hold() -> Plan {
    plan(&[
        ([0.0, 0.7, 0.05], 0),
        ([0.0, 0.7, 0.02], 1),
        (GOAL, 1),
        ([0.15, 0.8, 0.25], 1),
    ])
}

#[test]
fn an_object_that_slips_during_the_carry_is_grasped_again() {
    let mut exec = executor_with_retries(RETRIES);
    exec.start_episode(8, profile().eye_in_hand.intrinsics);
    exec.set_plan(&pick_and_hold()).unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![BLOCK]);
    let cmds = run_with(&mut exec, &mut robot, 500, drop_during_carry(5));
    let s = exec.summary(true);
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete, "{s:?}");
    assert!(at_goal(&robot), "block at {:?}", robot.blocks[0].centre);
    // the grasp waypoint is reached twice: once before the slip, once after
    assert_eq!(
        (s.retries, s.waypoints_reached, s.aborts),
        (1, 5, 0),
        "{s:?}"
    );
    // the second grasp re-localised (asked for depth again) after the carry began
    let first_carry = cmds.iter().position(|c| c.primitive == Primitive::Carry);
    assert!(cmds[first_carry.unwrap()..].iter().any(|c| c.want_depth));
}

#[test]
fn without_retries_in_the_profile_a_slip_is_carried_on_as_before() {
    let mut exec = executor_with_retries(0);
    exec.start_episode(9, profile().eye_in_hand.intrinsics);
    exec.set_plan(&pick_and_place()).unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![BLOCK]);
    let cmds = run_with(&mut exec, &mut robot, 500, drop_during_carry(5));
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete);
    assert!(!at_goal(&robot));
    assert_eq!(exec.summary(false).retries, 0);
}

#[test]
fn a_grasp_that_closes_on_nothing_is_relocalised_and_redone() {
    let mut exec = executor_with_retries(RETRIES);
    exec.start_episode(10, profile().eye_in_hand.intrinsics);
    exec.set_plan(&pick_and_place()).unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], vec![BLOCK]);
    // the first close pushes the block 4 cm aside: the jaws meet on nothing
    let mut pushed = false;
    let cmds = run_with(&mut exec, &mut robot, 500, |robot, c| {
        if !pushed && c.primitive == Primitive::Grasp && c.action.gripper > 0.0 {
            robot.blocks[0].centre[1] += 0.04;
            robot.held = None;
            pushed = true;
        }
    });
    let s = exec.summary(true);
    assert!(pushed);
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete, "{s:?}");
    assert!(at_goal(&robot), "block at {:?}", robot.blocks[0].centre);
    assert_eq!((s.retries, s.waypoints_reached), (1, 4), "{s:?}");
}

/// Runs the pick-and-place plan to completion, every close pushing the block `push`
/// metres aside when `push` is set; returns (retry events, missed-grasp events).
fn count_retries(
    blocks: Vec<Block>,
    push: bool,
) -> (u16, u16, awda_schema::message::EpisodeSummary) {
    let mut exec = executor_with_retries(RETRIES);
    exec.start_episode(11, profile().eye_in_hand.intrinsics);
    exec.set_plan(&pick_and_place()).unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.2], blocks);
    let (mut retried, mut missed, mut closing) = (0, 0, false);
    let mut want = false;
    for t in 0..3000u32 {
        let s = robot.state(want);
        let c = exec.step(&s, t as u64 * 12);
        for e in exec.events() {
            match e {
                ExecutorEvent::GraspRetry(1) => retried += 1,
                ExecutorEvent::GraspMissed(1) => missed += 1,
                _ => {}
            }
        }
        robot.apply(&c);
        let close = c.primitive == Primitive::Grasp && c.action.gripper > 0.0;
        if push && close && !closing {
            robot.blocks[0].centre[1] += 0.04; // slips away from every close
            robot.held = None;
        }
        closing = close;
        want = c.want_depth;
        if c.status == Status::PlanComplete {
            break;
        }
    }
    (retried, missed, exec.summary(false))
}

#[test]
fn retries_are_bounded_by_the_profile() {
    let (retried, missed, s) = count_retries(vec![BLOCK], true);
    let allowed = RETRIES;
    assert_eq!(s.retries, allowed, "{s:?}");
    assert_eq!((retried, missed), (allowed, allowed + 1));
}

#[test]
fn a_grasp_that_never_saw_an_object_is_not_redone() {
    // nothing in view: the hand closed over empty table, as a plan that presses a
    // button with a closed hand does; retrying would find nothing either
    let (retried, missed, s) = count_retries(vec![], false);
    assert_eq!((retried, missed, s.retries), (0, 1, 0), "{s:?}");
}

#[test]
fn a_recorded_plans_positions_are_adopted_only_before_the_first_waypoint() {
    let mut exec = executor();
    exec.start_episode(1, profile().eye_in_hand.intrinsics);
    assert!(
        !exec.adopt_positions(&plan(&[([0.0, 0.6, 0.2], 0)])),
        "no plan yet"
    );
    exec.set_plan(&plan(&[([0.1, 0.6, 0.2], 0), ([0.0, 0.8, 0.25], 0)]))
        .unwrap();
    let moved = plan(&[([0.1, 0.65, 0.2], 0), ([0.0, 0.75, 0.25], 0)]);
    let other_attributes = plan(&[([0.1, 0.65, 0.2], 0), ([0.0, 0.75, 0.25], 1)]);
    assert!(!exec.adopt_positions(&other_attributes));
    assert!(
        !exec.adopt_positions(&plan(&[([0.1, 0.65, 0.2], 0)])),
        "one waypoint of two"
    );
    assert!(exec.adopt_positions(&moved));
    assert_eq!(exec.plan().unwrap().plan, moved);
    let mut robot = SimRobot::new([0.1, 0.6, 0.2], vec![]);
    let cmds = run(&mut exec, &mut robot, 500);
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete);
    assert!(
        dist(robot.tcp, [0.0, 0.75, 0.25]) <= 0.01,
        "{:?}",
        robot.tcp
    );
    assert!(!exec.adopt_positions(&moved), "the plan has started");
}

#[test]
fn a_grasp_expects_its_object_half_way_along_the_segment_into_it() {
    use awda_core::plan::prepare_plan;
    use awda_core::TransitionTable;
    let p = plan(&[
        ([0.0, 0.7, 0.05], 1), // a first grasp: its object at the waypoint
        ([0.1, 0.8, 0.2], 0),
        ([0.3, 0.6, 0.1], 1), // grasp from waypoint 1: half way, at the lower end
    ]);
    let ws = profile().workspace;
    let table = TransitionTable::object_in_gripper(1, 0);
    let prepared = prepare_plan(&p, &table, 0.15, &ws, AttributeTiming::End).unwrap();
    let points = &prepared.grasp_points;
    assert_eq!(points.len(), 3);
    assert_eq!(points[0], [0.0, 0.7, 0.05]);
    assert_eq!(
        points[1],
        [0.1, 0.8, 0.2],
        "not a grasp: the waypoint as planned"
    );
    // from the waypoint as the plan gave it, not as raised for the approach
    assert!(dist(points[2], [0.2, 0.7, 0.1]) < 1e-6, "{:?}", points[2]);
    // a model trained with `attr_from: start` grasps at the "on" waypoint itself
    let start = prepare_plan(&p, &table, 0.15, &ws, AttributeTiming::Start).unwrap();
    assert_eq!(start.grasp_points[2], [0.3, 0.6, 0.1]);
    assert_eq!(start.plan, prepared.plan, "only the expected object moves");
}

/// How both detours end: the block held and carried out to `out`, after one timeout.
fn assert_carried_out(exec: &awda_core::Executor, robot: &SimRobot, out: [f32; 3]) {
    assert_eq!(robot.held, Some(0));
    let b = robot.blocks[0].centre;
    assert!((b[1] - out[1]).abs() < 0.015, "block at {b:?}");
    assert_eq!(exec.summary(false).aborts, 1);
}

#[test]
fn a_blocked_approach_from_above_takes_the_plans_own_path_and_grasps_in_place() {
    // coffee-pull: a spout 12-15 cm up over the object stops the raised approach, so
    // the hand comes down along the plan (hand open), closes where it is and pulls
    let mut exec = executor_with_hand();
    exec.start_episode(9, profile().eye_in_hand.intrinsics);
    let block = Block {
        centre: [0.0, 0.75],
        ..BLOCK
    };
    let out = [0.0, 0.62, 0.02];
    let p = plan(&[
        ([0.0, 0.6, 0.1], 0),
        ([0.0, 0.75, 0.02], 0),
        ([0.0, 0.75, 0.02], 0b11),
        (out, 0b11),
    ]);
    let report = exec.set_plan(&p).unwrap();
    assert!(
        report.plan.waypoints[1].position[2] > 0.12,
        "raised into the shelf"
    );
    let mut robot = SimRobot::new([0.0, 0.6, 0.1], vec![block]);
    robot.slab = Some([0.7, 0.12, 0.15]);
    let cmds = run(&mut exec, &mut robot, 500);
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete);
    let timeout = cmds
        .iter()
        .position(|c| is_hold(c, HoldReason::PrimitiveTimeout))
        .expect("the raised approach timed out");
    // back to the waypoint before it, then down to the unraised one
    assert_eq!(cmds[timeout].waypoint, 0);
    let after = &cmds[timeout + 1..];
    let grasp = after
        .iter()
        .position(|c| c.primitive == Primitive::Grasp)
        .expect("a grasp ran");
    assert!(after[..grasp]
        .iter()
        .all(|c| c.primitive == Primitive::Move && c.action.gripper == -1.0));
    // in place: no hover, so no depth asked for, and the object carried out
    assert!(cmds.iter().all(|c| !c.want_depth));
    assert_carried_out(&exec, &robot, out);
}

#[test]
fn a_grasp_blocked_from_above_takes_the_plans_own_path_and_grasps_in_place() {
    // coffee-pull again, with the hand closing at the object: the grasp moves there,
    // its raised predecessor is reachable, and the grasp itself runs out of steps on
    // top of the spout with nothing in the hand
    let mut p = profile();
    p.grasp.max_steps = 45;
    let mut exec = executor_with_hand_for(p);
    exec.start_episode(12, profile().eye_in_hand.intrinsics);
    let block = Block {
        centre: [0.0, 0.675], // half way into the closing waypoint
        ..BLOCK
    };
    let out = [0.0, 0.62, 0.02];
    let p = plan(&[
        ([0.0, 0.6, 0.1], 0),
        ([0.0, 0.75, 0.02], 0b10),
        ([0.0, 0.75, 0.1], 0b11), // lifted under the spout
        (out, 0b11),
    ]);
    exec.set_plan(&p).unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.1], vec![block]);
    robot.slab = Some([0.65, 0.12, 0.15]);
    let cmds = run(&mut exec, &mut robot, 700);
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete);
    let timeout = cmds
        .iter()
        .position(|c| is_hold(c, HoldReason::PrimitiveTimeout))
        .expect("the grasp timed out");
    assert_eq!(cmds[..timeout].last().unwrap().primitive, Primitive::Grasp);
    assert_eq!(cmds[timeout].waypoint, 0, "back to the waypoint before");
    let after = &cmds[timeout + 1..];
    assert!(after.iter().all(|c| !c.want_depth), "in place: no hover");
    assert_carried_out(&exec, &robot, out);
}

#[test]
fn a_grasp_moves_back_to_where_the_hand_first_closed() {
    use awda_core::plan::prepare_plan;
    use awda_core::{Transition, TransitionTable};
    let table = TransitionTable::for_attributes(["object_in_gripper", "hand_closed"]);
    let ws = profile().workspace;
    let prepare = |p: &Plan| prepare_plan(p, &table, 0.15, &ws, AttributeTiming::End).unwrap();
    let at = |z: f32| [0.0, 0.7, z];
    // the expert closed on the object at waypoint 1; "in gripper" came on at 3
    let p = prepare(&plan(&[
        (at(0.2), 0),
        (at(0.02), 0b10),
        (at(0.15), 0b10),
        (at(0.1), 0b11),
    ]));
    use Transition::*;
    assert_eq!(p.transitions.as_slice(), &[Move, Grasp, Carry, Carry]);
    assert_eq!(p.raised, 0b1, "the grasp's own predecessor is raised");
    assert!(dist(p.grasp_points[1], [0.0, 0.7, 0.02]) < 1e-6);
    // a plan that starts with the hand closed has no waypoint to come from: unchanged
    let q = prepare(&plan(&[(at(0.02), 0b10), (at(0.1), 0b11)]));
    assert_eq!(q.transitions.as_slice(), &[MoveClosed, Grasp]);
    // a hand that closed in the air and then went down to the object did not grasp
    let high = prepare(&plan(&[(at(0.3), 0), (at(0.2), 0b10), (at(0.05), 0b11)]));
    assert_eq!(high.transitions.as_slice(), &[Move, MoveClosed, Grasp]);
    // nor did a hand that swept along the table closed
    let flat = prepare(&plan(&[(at(0.2), 0), (at(0.02), 0b10), (at(0.03), 0b11)]));
    assert_eq!(flat.transitions.as_slice(), &[Move, MoveClosed, Grasp]);
    // a flat closed run of two goes open: closed, the raise before the grasp would lift
    // the object and the grasp's hover drop it (sweep-into's `0 2 2 3`)
    let long = prepare(&plan(&[
        (at(0.2), 0),
        (at(0.02), 0b10),
        (at(0.03), 0b10),
        (at(0.04), 0b11),
    ]));
    assert_eq!(long.transitions.as_slice(), &[Move, Move, Move, Grasp]);
    assert_eq!(long.raised, 0b100, "the grasp's predecessor is raised");
    // closed moves that end open again (a press) are no grasp
    let r = prepare(&plan(&[(at(0.2), 0), (at(0.02), 0b10), (at(0.2), 0)]));
    assert_eq!(r.transitions.as_slice(), &[Move, MoveClosed, Move]);
}

#[test]
fn a_timed_out_move_not_before_a_grasp_takes_no_detour() {
    let mut exec = executor();
    exec.start_episode(10, profile().eye_in_hand.intrinsics);
    exec.set_plan(&plan(&[([0.0, 0.75, 0.3], 0), ([0.0, 0.6, 0.1], 0)]))
        .unwrap();
    let mut robot = SimRobot::new([0.0, 0.6, 0.1], vec![]);
    let ceiling = |r: &mut SimRobot, _: &Command| r.tcp[2] = r.tcp[2].min(0.12);
    let cmds = run_with(&mut exec, &mut robot, 500, ceiling);
    let timeout = cmds
        .iter()
        .position(|c| is_hold(c, HoldReason::PrimitiveTimeout))
        .expect("the move timed out");
    assert_eq!(cmds[timeout].waypoint, 1, "on to the next waypoint");
    assert_eq!(cmds.last().unwrap().status, Status::PlanComplete);
}

#[test]
fn adopted_positions_move_the_grasp_points_with_them() {
    // a replay on another CPU: the recording's positions differ from this model run's
    // in the last bits, and the grasp must expect its object where the recording did
    let mut exec = executor();
    exec.start_episode(11, profile().eye_in_hand.intrinsics);
    let ours = plan(&[([0.0, 0.7, 0.05], 0), ([0.02, 0.71, 0.02], 1)]);
    let report = exec.set_plan(&ours).unwrap();
    let mut recorded = report.plan.clone();
    recorded.waypoints[0].position[0] += 1e-4;
    recorded.waypoints[1].position[1] -= 1e-4;
    assert!(exec.adopt_positions(&recorded));
    let g = exec.plan().unwrap().grasp_points[1];
    let (a, b) = (
        recorded.waypoints[0].position,
        recorded.waypoints[1].position,
    );
    assert_eq!([g[0], g[1]], [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]);
    assert!((g[2] - 0.02).abs() < 1e-6, "the lower end, unraised: {g:?}");
    // the same positions change nothing
    let before = exec.plan().unwrap().grasp_points.clone();
    let mut exec2 = executor();
    exec2.start_episode(12, profile().eye_in_hand.intrinsics);
    exec2.set_plan(&ours).unwrap();
    let own = exec2.plan().unwrap().grasp_points.clone();
    assert!(exec2.adopt_positions(&report.plan));
    assert_eq!(exec2.plan().unwrap().grasp_points, own);
    assert_ne!(before, own);
}

#[test]
fn only_a_plan_that_grasps_nothing_pushes_at_the_push_gain() {
    let first_action = |p: &Plan| {
        let mut exec = executor();
        exec.start_episode(7, profile().eye_in_hand.intrinsics);
        exec.set_plan(p).unwrap();
        let mut robot = SimRobot::new([0.27, 0.7, 0.2], vec![]);
        exec.step(&robot.state(false), 0).action.delta[0]
    };
    let push = plan(&[([0.3, 0.7, 0.2], 0), ([0.3, 0.8, 0.2], 0)]);
    // (the waypoint before a grasp is raised: the grasp comes second after it)
    let pick = plan(&[
        ([0.3, 0.7, 0.2], 0),
        ([0.3, 0.8, 0.2], 0),
        ([0.3, 0.8, 0.02], 1),
    ]);
    let l = profile();
    assert_eq!(first_action(&push), l.action.max_component);
    assert!((first_action(&pick) - l.motion.gain * 0.03).abs() < 1e-4);
}
