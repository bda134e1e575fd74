//! Control-step latency: the executor alone and the whole step as the link sees it.

use super::{plan_of, stats};
use awda_core::{Executor, Limits, TransitionTable};
use awda_scene::{camera_pose, observation, render, to_millimetres, Block};
use awda_schema::limits::{MAX_FRAME_BYTES, MAX_PAYLOAD_BYTES};
use awda_schema::message::State;
use awda_schema::{decode_frame, encode_frame, DepthUnit, Message, RobotProfile};
use serde_json::Value;
use std::time::Instant;

/// Times `steps` calls of the control step in one of two situations: a free-space move
/// (`depth` None) or a grasp centring on a 112 x 112 depth image in that unit
/// (localisation every step).
pub(super) fn control_steps(
    profile: &RobotProfile,
    steps: usize,
    depth: Option<DepthUnit>,
) -> (Value, Value) {
    let localise = depth.is_some();
    let k = profile.eye_in_hand.intrinsics;
    let mut exec = Box::new(Executor::new(
        Limits::from_profile(profile),
        TransitionTable::object_in_gripper(1, 0),
        k,
    ));
    // The hand stays 3 cm off the object so the grasp keeps centring (and localising).
    let tcp = [0.0, 0.7, 0.17];
    let pose = camera_pose(tcp, &profile.eye_in_hand.mount);
    let object = [pose.position[0] + 0.03, pose.position[1]];
    let data = render(
        &k,
        &pose,
        &[Block::on_table(object, [0.02, 0.02], 0.04)],
        Some(0.0),
    );
    let plan = if localise {
        plan_of(&[([object[0], object[1], 0.02], 1)])
    } else {
        plan_of(&[([0.4, 0.9, 0.3], 0)])
    };
    let data = match depth {
        Some(DepthUnit::Millimetres) => to_millimetres(&data),
        _ => data,
    };
    let mut obs = observation(&k, pose, &data);
    obs.depth.unit = depth.unwrap_or(DepthUnit::Metres);
    let depth = localise.then_some(obs);
    let state = State {
        step: 0,
        tcp,
        gripper: 1.0,
        depth,
    };
    // Restart well before the primitive's step cap so every timed step does the work.
    let restart = (profile.motion.max_steps.min(profile.grasp.max_steps) / 2).max(1) as usize;
    let mut core_us = Vec::with_capacity(steps);
    let mut wire_us = Vec::with_capacity(steps);
    let (mut scratch, mut out) = (vec![0u8; MAX_PAYLOAD_BYTES], vec![0u8; MAX_FRAME_BYTES]);
    let n = encode_frame(&Message::State(state.clone()), &mut scratch, &mut out).unwrap_or(0);
    let encoded = out[..n].to_vec();
    let mut frame = encoded.clone();
    let mut t = 0u64;
    for i in 0..steps {
        if i % restart == 0 {
            exec.start_episode(1, k);
            let _ = exec.set_plan(&plan);
        }
        t += 12;
        let s = State {
            step: (i % restart) as u32,
            ..state.clone()
        };
        let start = Instant::now();
        let c = exec.step(&s, t);
        core_us.push(start.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(c);
        // The whole step as the link sees it: decode the State frame in place, step,
        // encode the Command frame (the copy restoring the frame is not timed).
        frame.copy_from_slice(&encoded);
        let start = Instant::now();
        if let Ok(Message::State(s)) = decode_frame(&mut frame) {
            let c = exec.step(&s, t);
            let _ = encode_frame(&Message::Command(c), &mut scratch, &mut out);
        }
        wire_us.push(start.elapsed().as_secs_f64() * 1e6);
    }
    (stats(core_us), stats(wire_us))
}
