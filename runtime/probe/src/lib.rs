//! Embeddability probe: `awda-core` and `awda-schema` linked into a `staticlib` with no
//! `std`, its own panic handler, built with `panic = "abort"` (its own workspace and release profile).
//!
//! `awda_probe_selftest` walks the firmware path once: decode a `State` frame from a
//! byte stream, run a control step, encode the `Command` frame. `check.sh` builds the
//! archive, shows that it references no `std` symbol, runs the self-test and shows that a
//! panic (`awda_probe_panic_selftest`) stops the program on a trap instead of hanging.
#![no_std]
#![deny(missing_docs)]

use awda_core::{Executor, Limits, TransitionTable};
use awda_schema::message::{Command, State};
use awda_schema::profile::{
    ActionScale, DepthLimits, GraspGains, GripperProfile, MoveGains, SafetyLimits, Workspace,
};
use awda_schema::{
    decode_frame, encode_frame, AttributeMask, FrameReader, Intrinsics, Message, Plan, Push,
    Waypoint,
};

/// A firmware would read these from flash; the numbers are the Sawyer profile's.
fn limits() -> Limits {
    Limits {
        action: ActionScale {
            metres_per_unit: 0.01,
            max_component: 1.0,
        },
        gripper: GripperProfile {
            open: -1.0,
            close: 1.0,
            closed_on_nothing: 0.3,
            settle_steps: 20,
            release_on_the_move: true,
            release_idle_steps: 0,
        },
        workspace: Workspace {
            low: [-0.5, 0.35, 0.0],
            high: [0.5, 1.0, 0.45],
        },
        motion: MoveGains {
            gain: 10.0,
            tolerance: 0.01,
            max_steps: 100,
            push_gain: 0.0,
        },
        grasp: GraspGains {
            hover_height: 0.15,
            approach_raise: 0.15,
            centre_tolerance: 0.005,
            centre_steps: 3,
            descend_offset: -0.03,
            lift_height: 0.15,
            max_steps: 200,
            retries: 2,
            slip_steps: 3,
            lift_speed: 0.3,
            stall_steps: 5,
            carry_speed: 0.0,
        },
        depth: DepthLimits {
            max_range: 1.0,
            table_height: 0.0,
            min_object_height: 0.01,
            min_component_pixels: 4,
            support_fraction: 0.25,
            support_band: 0.01,
            max_component_fraction: 1.0,
            grasp_window: 0.04,
            surface_share: 0.0,
            local_step: 0.0,
            local_share: 0.0,
            finger_reach: [0.0, 0.0],
            finger_clearance: 0.0,
            finger_shift: 0.0,
        },
        safety: SafetyLimits {
            watchdog_ms: 2000,
            max_episode_steps: 500,
        },
    }
}

/// Runs one decode → step → encode cycle; returns 0 on success, a negative code on
/// failure.
#[no_mangle]
pub extern "C" fn awda_probe_selftest() -> i32 {
    let k = Intrinsics {
        width: 112,
        height: 112,
        fx: 56.0,
        fy: 56.0,
        cx: 56.0,
        cy: 56.0,
    };
    let mut exec = Executor::new(limits(), TransitionTable::object_in_gripper(1, 0), k);
    exec.start_episode(1, k);
    let mut plan = Plan::default();
    if plan
        .waypoints
        .push(Waypoint {
            position: [0.1, 0.7, 0.2],
            attributes: AttributeMask(0),
        })
        .is_err()
        || exec.set_plan(&plan).is_err()
    {
        return -1;
    }
    // The robot side: a State frame on the byte stream.
    let state = Message::State(State {
        step: 0,
        tcp: [0.0, 0.7, 0.2],
        gripper: 1.0,
        depth: None,
    });
    let (mut scratch, mut wire) = ([0u8; 256], [0u8; 256]);
    let Ok(n) = encode_frame(&state, &mut scratch, &mut wire) else {
        return -2;
    };
    // The runtime side: bytes one at a time, as from a UART.
    let mut reader = FrameReader::<256>::default();
    let mut command: Option<Command> = None;
    for &b in &wire[..n] {
        if let Push::Frame(len) = reader.push(b) {
            match decode_frame(reader.frame(len)) {
                Ok(Message::State(s)) => command = Some(exec.step(&s, 0)),
                _ => return -3,
            }
        }
    }
    let Some(c) = command else {
        return -4;
    };
    if c.action.delta[0] <= 0.0 {
        return -5;
    }
    match encode_frame(&Message::Command(c), &mut scratch, &mut wire) {
        Ok(_) => 0,
        Err(_) => -6,
    }
}

/// Panics on purpose with an index out of bounds (for `index` >= 4): `check.sh` calls
/// it to show that a panic stops the program with a failure instead of hanging it.
#[no_mangle]
pub extern "C" fn awda_probe_panic_selftest(index: usize) -> i32 {
    let table = [0i32, 1, 2, 3];
    table[index]
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // A firmware would trip its motor watchdog here; the probe stops on a trap, so a
    // panic is an observable failure (SIGILL on a host), never a silent hang.
    trap()
}

/// Executes an undefined instruction: the CPU faults and the program stops.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
fn trap() -> ! {
    // SAFETY: `ud2` only raises an invalid-opcode fault; it touches no memory.
    unsafe { core::arch::asm!("ud2", options(noreturn, nomem, nostack)) }
}

/// Executes an undefined instruction: the CPU faults and the program stops.
#[cfg(any(target_arch = "arm", target_arch = "aarch64"))]
fn trap() -> ! {
    // SAFETY: `udf` only raises an undefined-instruction fault; it touches no memory.
    unsafe { core::arch::asm!("udf #0", options(noreturn, nomem, nostack)) }
}

/// Executes an illegal instruction: the CPU faults and the program stops.
#[cfg(any(target_arch = "riscv32", target_arch = "riscv64"))]
fn trap() -> ! {
    // SAFETY: `unimp` only raises an illegal-instruction fault; it touches no memory.
    unsafe { core::arch::asm!("unimp", options(noreturn, nomem, nostack)) }
}

/// No trap instruction known for this target: stop here (the watchdog's job).
#[cfg(not(any(
    target_arch = "x86",
    target_arch = "x86_64",
    target_arch = "arm",
    target_arch = "aarch64",
    target_arch = "riscv32",
    target_arch = "riscv64"
)))]
fn trap() -> ! {
    loop {
        core::hint::spin_loop();
    }
}

/// The host's precompiled `core` carries unwind tables that name this symbol; with
/// `panic = "abort"` it is never called (a firmware target's `core` does not name it).
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}
