//! Each primitive against scripted state sequences.

mod common;

use awda_core::grasp::{Grasp, GraspConfig, GraspPhase, GraspStep};
use awda_core::motion::{move_delta, MoveStep, MoveTo};
use awda_core::release::{ReleaseStep, ReleaseThenMove};
use awda_core::{LocaliseError, ObjectFix};
use common::limits;

fn fix(p: [f32; 3]) -> Option<Result<ObjectFix, LocaliseError>> {
    Some(Ok(ObjectFix {
        position: p,
        pixels: 100,
        components: 1,
    }))
}

#[test]
fn move_is_a_scaled_straight_line() {
    let l = limits();
    // far: the vector is scaled so its largest component is exactly the maximum
    let a = move_delta([0.0, 0.6, 0.2], [0.2, 0.5, 0.1], l.motion.gain, &l.action);
    assert_eq!(a[0], 1.0);
    assert!(
        (a[1] + 0.5).abs() < 1e-6 && (a[2] + 0.5).abs() < 1e-6,
        "{a:?}"
    );
    // near: plain gain times the error
    let a = move_delta([0.0, 0.6, 0.2], [0.05, 0.6, 0.17], l.motion.gain, &l.action);
    assert!(
        (a[0] - 0.5).abs() < 1e-6 && a[1] == 0.0 && (a[2] + 0.3).abs() < 1e-5,
        "{a:?}"
    );
}

#[test]
fn move_reaches_within_tolerance() {
    let l = limits();
    let target = [0.1, 0.7, 0.2];
    let mut mv = MoveTo::new(target);
    let mut tcp = [-0.1, 0.6, 0.1];
    let mut steps = 0;
    loop {
        match mv.step(tcp, &l.motion, &l.action) {
            MoveStep::Delta(d) => {
                for i in 0..3 {
                    tcp[i] += d[i] * l.action.metres_per_unit;
                }
                steps += 1;
            }
            MoveStep::Reached => break,
            MoveStep::TimedOut => panic!("timed out at {tcp:?}"),
        }
    }
    let err: f32 = (0..3)
        .map(|i| (tcp[i] - target[i]).powi(2))
        .sum::<f32>()
        .sqrt();
    assert!(err <= l.motion.tolerance);
    // 24 cm at ≤ 1 cm per step, then the exponential tail
    assert!((24..60).contains(&steps), "{steps}");
}

#[test]
fn move_times_out_at_the_step_cap() {
    let l = limits();
    let mut mv = MoveTo::new([0.3, 0.7, 0.2]);
    let stuck = [0.0, 0.7, 0.2];
    for _ in 0..l.motion.max_steps {
        assert!(matches!(
            mv.step(stuck, &l.motion, &l.action),
            MoveStep::Delta(_)
        ));
    }
    assert_eq!(mv.step(stuck, &l.motion, &l.action), MoveStep::TimedOut);
}

/// Drives a grasp with an ideal robot: the hand goes where it is sent.
fn run_grasp(
    object: Option<[f32; 3]>,
    guess: [f32; 3],
    hand: [f32; 3],
) -> (Grasp, Vec<GraspStep>, [f32; 3]) {
    run_grasp_on(object, guess, hand, f32::MIN, &limits().grasp_config())
}

/// `run_grasp` with a floor the hand cannot go below and a given configuration.
fn run_grasp_on(
    object: Option<[f32; 3]>,
    guess: [f32; 3],
    hand: [f32; 3],
    floor: f32,
    cfg: &GraspConfig,
) -> (Grasp, Vec<GraspStep>, [f32; 3]) {
    let l = limits();
    let mut g = Grasp::new(guess);
    let mut tcp = hand;
    let mut steps = Vec::new();
    for _ in 0..400 {
        let f = if g.wants_depth() {
            Some(
                object
                    .map(|p| ObjectFix {
                        position: p,
                        pixels: 100,
                        components: 1,
                    })
                    .ok_or(LocaliseError::NoObject),
            )
        } else {
            None
        };
        let gripper = if matches!(g.phase, GraspPhase::Close { .. } | GraspPhase::Lift) {
            0.4
        } else {
            1.0
        };
        let s = g.step(tcp, gripper, f, cfg);
        steps.push(s);
        match s {
            GraspStep::Act { delta, .. } => {
                for i in 0..3 {
                    tcp[i] += delta[i] * l.action.metres_per_unit;
                }
                tcp[2] = tcp[2].max(floor);
            }
            _ => break,
        }
    }
    (g, steps, tcp)
}

#[test]
fn grasp_hovers_centres_descends_closes_lifts() {
    let l = limits();
    let object = [0.03, 0.72, 0.04];
    let (g, steps, tcp) = run_grasp(Some(object), [0.0, 0.7, 0.02], [0.0, 0.7, 0.17]);
    assert_eq!(*steps.last().unwrap(), GraspStep::Done { held: true });
    // hover steps ask for depth with the gripper open; descent does not
    let first = steps[0];
    assert!(
        matches!(
            first,
            GraspStep::Act {
                close: false,
                want_depth: true,
                ..
            }
        ),
        "{first:?}"
    );
    let closing: Vec<_> = steps
        .iter()
        .filter(|s| matches!(s, GraspStep::Act { close: true, delta, .. } if *delta == [0.0; 3]))
        .collect();
    assert_eq!(closing.len(), l.gripper.settle_steps as usize);
    // ends lifted above the descent point, centred on the object
    let descent_z = object[2] + l.grasp.descend_offset;
    assert!(
        (tcp[0] - object[0]).abs() < 0.01 && (tcp[1] - object[1]).abs() < 0.01,
        "{tcp:?}"
    );
    assert!(
        tcp[2] > descent_z + l.grasp.lift_height - 2.0 * l.motion.tolerance,
        "{tcp:?}"
    );
    assert!(g.held);
}

/// The hand's positions along a grasp run by `run_grasp` from `hand` (the same ideal
/// robot: the hand goes where it is sent).
fn path(hand: [f32; 3], steps: &[GraspStep]) -> Vec<[f32; 3]> {
    let l = limits();
    let mut tcp = hand;
    let mut out = vec![tcp];
    for s in steps {
        if let GraspStep::Act { delta, .. } = s {
            for i in 0..3 {
                tcp[i] += delta[i] * l.action.metres_per_unit;
            }
            out.push(tcp);
        }
    }
    out
}

#[test]
fn grasp_without_an_object_descends_blind_to_the_guess() {
    let l = limits();
    // high enough that a descent offset below the guess would not be cut by the table
    let guess = [0.05, 0.68, 0.1];
    let hand = [0.0, 0.7, 0.25];
    let (g, steps, tcp) = run_grasp(None, guess, hand);
    assert!(matches!(steps.last().unwrap(), GraspStep::Done { .. }));
    assert!(g.object.is_none());
    // the lowest point is the guess itself (no descent offset without a fix), centred
    let points = path(hand, &steps);
    assert_eq!(*points.last().unwrap(), tcp);
    let lowest =
        points.iter().copied().fold(
            [0.0, 0.0, f32::INFINITY],
            |a, p| if p[2] < a[2] { p } else { a },
        );
    let err: f32 = (0..3)
        .map(|i| (lowest[i] - guess[i]).powi(2))
        .sum::<f32>()
        .sqrt();
    assert!(err <= l.motion.tolerance + 1e-4, "{lowest:?} vs {guess:?}");
    // then it closed and lifted straight up from there
    assert!(
        (tcp[0] - lowest[0]).abs() < 1e-3 && (tcp[1] - lowest[1]).abs() < 1e-3,
        "{tcp:?} from {lowest:?}"
    );
    assert!(
        tcp[2] > lowest[2] + l.grasp.lift_height - 2.0 * l.motion.tolerance,
        "{tcp:?} from {lowest:?}"
    );
}

#[test]
fn blocked_descent_closes_where_the_hand_stopped() {
    let l = limits();
    let object = [0.03, 0.72, 0.08];
    // a bin floor 2.5 cm above the descent target (beyond the move tolerance): without
    // the stall rule the descent pushes on it until the grasp's step limit
    let floor = object[2] + l.grasp.descend_offset + 0.025;
    let mut cfg = l.grasp_config();
    cfg.grasp.stall_steps = 0;
    let (_, steps, _) = run_grasp_on(Some(object), object, [0.0, 0.7, 0.17], floor, &cfg);
    assert_eq!(*steps.last().unwrap(), GraspStep::Aborted);
    cfg.grasp.stall_steps = 5;
    let (g, steps, tcp) = run_grasp_on(Some(object), object, [0.0, 0.7, 0.17], floor, &cfg);
    assert_eq!(*steps.last().unwrap(), GraspStep::Done { held: true });
    assert!(g.steps < l.grasp.max_steps, "{} steps", g.steps);
    // closed on the floor, then lifted from there
    assert!(tcp[2] > floor + l.grasp.lift_height - 2.0 * l.motion.tolerance);
}

#[test]
fn lift_runs_at_the_profile_lift_speed() {
    let l = limits();
    let object = [0.03, 0.72, 0.04];
    let mut cfg = l.grasp_config();
    cfg.grasp.lift_speed = 0.2;
    let (g, steps, _) = run_grasp_on(Some(object), object, [0.0, 0.7, 0.17], f32::MIN, &cfg);
    assert_eq!(*steps.last().unwrap(), GraspStep::Done { held: true });
    let lifting: Vec<_> = steps
        .iter()
        .filter_map(|s| match s {
            GraspStep::Act {
                close: true, delta, ..
            } if *delta != [0.0; 3] => Some(*delta),
            _ => None,
        })
        .collect();
    // 15 cm at 2 mm per step
    assert!(lifting.len() as f32 >= l.grasp.lift_height / 0.002 - 10.0);
    assert!(lifting
        .iter()
        .all(|d| d.iter().all(|x| x.abs() <= 0.2 + 1e-6)));
    assert!(g.held);
}

#[test]
fn grasp_aborts_after_its_step_limit() {
    let l = limits();
    let cfg = l.grasp_config();
    let mut g = Grasp::new([0.0, 0.7, 0.02]);
    let stuck = [0.2, 0.5, 0.3];
    for _ in 0..l.grasp.max_steps {
        assert!(matches!(
            g.step(stuck, 1.0, fix([0.0, 0.7, 0.04]), &cfg),
            GraspStep::Act { .. }
        ));
    }
    assert_eq!(
        g.step(stuck, 1.0, fix([0.0, 0.7, 0.04]), &cfg),
        GraspStep::Aborted
    );
}

#[test]
fn grasp_that_closes_on_nothing_reports_it() {
    let l = limits();
    let cfg = l.grasp_config();
    let mut g = Grasp::new([0.0, 0.7, 0.04]);
    // already centred and at the descent point: centring, then close, then lift
    let mut tcp = [0.0, 0.7, 0.04 + l.grasp.hover_height];
    let object = fix([0.0, 0.7, 0.04]);
    let mut last = None;
    for _ in 0..300 {
        let s = g.step(
            tcp,
            l.gripper.closed_on_nothing,
            if g.wants_depth() { object } else { None },
            &cfg,
        );
        last = Some(s);
        if let GraspStep::Act { delta, .. } = s {
            for i in 0..3 {
                tcp[i] += delta[i] * l.action.metres_per_unit;
            }
        } else {
            break;
        }
    }
    assert_eq!(last, Some(GraspStep::Done { held: false }));
}

#[test]
fn release_opens_in_place_then_moves() {
    let l = limits();
    let mut r = ReleaseThenMove::new([0.1, 0.7, 0.2]);
    let tcp = [0.0, 0.7, 0.1];
    for _ in 0..l.gripper.settle_steps {
        assert_eq!(
            r.step(tcp, l.gripper.settle_steps, &l.motion, &l.action),
            ReleaseStep::Opening
        );
    }
    assert!(matches!(
        r.step(tcp, l.gripper.settle_steps, &l.motion, &l.action),
        ReleaseStep::Moving(MoveStep::Delta(_))
    ));
    assert_eq!(
        r.step(
            [0.1, 0.7, 0.2],
            l.gripper.settle_steps,
            &l.motion,
            &l.action
        ),
        ReleaseStep::Moving(MoveStep::Reached)
    );
}

#[test]
fn release_on_the_move_opens_while_moving() {
    use awda_core::primitive::{Active, Outcome};
    use awda_core::Transition;
    let (tcp, target) = ([0.0, 0.7, 0.1], [0.1, 0.7, 0.1]);
    let first = |on_the_move: bool| {
        let mut l = limits();
        l.gripper.release_on_the_move = on_the_move;
        let mut a = Active::start(Transition::ReleaseThenMove, target, None, false, &l);
        match a.step(tcp, 0.5, None, &l) {
            Outcome::Act { action, .. } => action,
            other => panic!("{other:?}"),
        }
    };
    let (in_place, moving) = (first(false), first(true));
    let open = limits().gripper.open;
    assert_eq!((in_place.delta, in_place.gripper), ([0.0; 3], open));
    assert!(
        moving.delta[0] > 0.5 && moving.gripper == open,
        "{moving:?}"
    );
}

#[test]
fn carry_runs_at_the_profile_carry_speed_and_free_moves_do_not() {
    use awda_core::primitive::{Active, Outcome};
    use awda_core::Transition;
    let mut l = limits();
    l.grasp.carry_speed = 0.3;
    let largest = |t: Transition| {
        let mut a = Active::start(t, [0.3, 0.7, 0.2], None, false, &l);
        match a.step([0.0, 0.7, 0.2], 0.5, None, &l) {
            Outcome::Act { action, .. } => action.delta.iter().fold(0.0f32, |m, x| m.max(x.abs())),
            other => panic!("{other:?}"),
        }
    };
    assert!((largest(Transition::Carry) - 0.3).abs() < 1e-6);
    assert!((largest(Transition::Move) - l.action.max_component).abs() < 1e-6);
    assert!((largest(Transition::MoveClosed) - l.action.max_component).abs() < 1e-6);
}

#[test]
fn a_slowed_carry_gets_steps_in_proportion() {
    use awda_core::primitive::{Active, Hand, Outcome};
    use awda_core::Transition;
    let mut l = limits();
    l.grasp.carry_speed = 0.5;
    assert_eq!(
        l.move_gains(Hand::Holding).max_steps,
        2 * l.motion.max_steps
    );
    assert_eq!(l.move_gains(Hand::Open).max_steps, l.motion.max_steps);
    // held in place, a carry runs twice the move's step cap before it times out
    let mut a = Active::start(Transition::Carry, [0.3, 0.7, 0.2], None, false, &l);
    let stuck = [0.0, 0.7, 0.2];
    for _ in 0..2 * l.motion.max_steps {
        assert!(matches!(a.step(stuck, 0.5, None, &l), Outcome::Act { .. }));
    }
    assert_eq!(a.step(stuck, 0.5, None, &l), Outcome::Aborted);
}

#[test]
fn a_carry_into_a_release_on_the_move_arrives_at_speed() {
    use awda_core::primitive::{Active, Outcome};
    use awda_core::Transition;
    let mut l = limits();
    l.grasp.carry_speed = 0.5;
    let target = [0.3, 0.7, 0.2];
    // the largest action component 1.5 tolerances before the waypoint
    let near = [target[0] - 1.5 * l.motion.tolerance, target[1], target[2]];
    let speed = |next: Option<Transition>, on_the_move: bool| {
        let mut l = l;
        l.gripper.release_on_the_move = on_the_move;
        let mut a = Active::start(Transition::Carry, target, next, false, &l);
        match a.step(near, 0.5, None, &l) {
            Outcome::Act { action, .. } => action.delta.iter().fold(0.0f32, |m, x| m.max(x.abs())),
            other => panic!("{other:?}"),
        }
    };
    let release = Some(Transition::ReleaseThenMove);
    assert!((speed(release, true) - l.action.max_component).abs() < 1e-5);
    // a plain carry slows down into its waypoint, and so does one before a release in place
    let slowed = l.motion.gain * 1.5 * l.motion.tolerance;
    assert!((speed(Some(Transition::Carry), true) - slowed).abs() < 1e-5);
    assert!((speed(release, false) - slowed).abs() < 1e-5);
}

#[test]
fn an_open_move_of_a_plan_without_grasps_pushes_at_the_push_gain() {
    use awda_core::primitive::{Active, Outcome};
    use awda_core::Transition;
    let l = limits();
    assert!(
        l.motion.push_gain > l.motion.gain,
        "the shipped Sawyer pushes briskly"
    );
    // the largest action component 3 cm before the waypoint
    let near = |t: Transition, pushing: bool| {
        let mut a = Active::start(t, [0.3, 0.7, 0.2], None, pushing, &l);
        match a.step([0.27, 0.7, 0.2], 1.0, None, &l) {
            Outcome::Act { action, .. } => action.delta.iter().fold(0.0f32, |m, x| m.max(x.abs())),
            other => panic!("{other:?}"),
        }
    };
    let slowing = l.motion.gain * 0.03;
    assert!(slowing < l.action.max_component);
    assert!((near(Transition::Move, false) - slowing).abs() < 1e-4);
    assert_eq!(
        near(Transition::Move, true),
        l.action.max_component,
        "still at speed"
    );
    // a closed-hand move (a press) and a carry keep the move's own gain
    assert_eq!(
        near(Transition::MoveClosed, true),
        near(Transition::MoveClosed, false)
    );
    assert_eq!(
        near(Transition::Carry, true),
        near(Transition::Carry, false)
    );
}
