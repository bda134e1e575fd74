//! Grasp localisation on synthetic depth images.

mod common;

use awda_core::{LocaliseError, Localiser, Reference};
use awda_schema::profile::DepthLimits;
use awda_schema::{DepthObservation, DepthUnit, DepthView, Intrinsics};
use common::{camera_pose, observation, profile, render, Block, BACKGROUND};

const TCP: [f32; 3] = [0.0, 0.7, 0.15];

fn k() -> Intrinsics {
    profile().eye_in_hand.intrinsics
}

/// The point straight below the camera: the image centre looks there.
fn below_camera() -> [f32; 2] {
    let p = camera_pose(TCP).position;
    [p[0], p[1]]
}

fn puck(dx: f32, dy: f32) -> Block {
    let c = below_camera();
    Block {
        centre: [c[0] + dx, c[1] + dy],
        half: [0.02, 0.02],
        bottom: 0.0,
        top: 0.04,
    }
}

fn locate(data: &[u8]) -> Result<awda_core::ObjectFix, LocaliseError> {
    let limits = profile().depth;
    let obs = observation(&k(), camera_pose(TCP), data);
    Localiser::default().locate(&obs, &k(), &limits, TCP[2] - 0.01)
}

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() < tol
}

#[test]
fn flat_table_has_no_object() {
    let data = render(&k(), &camera_pose(TCP), &[], Some(0.0));
    assert_eq!(locate(&data), Err(LocaliseError::NoObject));
}

#[test]
fn one_box_is_found_at_its_centre_and_top() {
    let b = puck(0.03, -0.02);
    let data = render(&k(), &camera_pose(TCP), &[b], Some(0.0));
    let f = locate(&data).unwrap();
    assert!(close(f.position[0], b.centre[0], 0.003), "{f:?} vs {b:?}");
    assert!(close(f.position[1], b.centre[1], 0.003), "{f:?} vs {b:?}");
    assert!(close(f.position[2], b.top, 0.002), "{f:?}");
    assert_eq!(f.components, 1);
}

#[test]
fn of_two_boxes_the_one_nearest_the_centre_wins() {
    let near = puck(-0.02, 0.01);
    let far = puck(0.09, 0.08);
    let data = render(&k(), &camera_pose(TCP), &[far, near], Some(0.0));
    let f = locate(&data).unwrap();
    assert_eq!(f.components, 2);
    assert!(close(f.position[0], near.centre[0], 0.003), "{f:?}");
    assert!(close(f.position[1], near.centre[1], 0.003), "{f:?}");
}

#[test]
fn box_at_the_edge_is_found_and_loses_to_a_central_one() {
    // the camera sees ±0.23 m at 0.25 m range; this box is cut by the left edge
    let edge = puck(-0.24, 0.0);
    let data = render(&k(), &camera_pose(TCP), &[edge], Some(0.0));
    let f = locate(&data).unwrap();
    assert!(f.position[0] < below_camera()[0] - 0.2, "{f:?}");
    let centre = puck(0.0, 0.0);
    let data = render(&k(), &camera_pose(TCP), &[edge, centre], Some(0.0));
    let f = locate(&data).unwrap();
    assert!(close(f.position[0], centre.centre[0], 0.003), "{f:?}");
}

#[test]
fn nan_pixels_are_ignored() {
    let b = puck(0.0, 0.0);
    let mut data = render(&k(), &camera_pose(TCP), &[b], Some(0.0));
    // scattered dropouts (~15%), as a real sensor has them
    let mut seed = 12345u32;
    for px in data.chunks_exact_mut(4) {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        match seed >> 24 {
            0..=24 => px.copy_from_slice(&f32::NAN.to_le_bytes()),
            25..=38 => px.copy_from_slice(&f32::INFINITY.to_le_bytes()),
            _ => {}
        }
    }
    let f = locate(&data).unwrap();
    assert!(close(f.position[0], b.centre[0], 0.003), "{f:?}");
    assert!(close(f.position[1], b.centre[1], 0.003), "{f:?}");
    let all_nan: Vec<u8> = data
        .chunks_exact(4)
        .flat_map(|_| f32::NAN.to_le_bytes())
        .collect();
    assert_eq!(locate(&all_nan), Err(LocaliseError::NoObject));
}

#[test]
fn all_background_has_no_object() {
    let data = render(&k(), &camera_pose(TCP), &[], None);
    assert!(data.chunks_exact(4).all(|p| p == BACKGROUND.to_le_bytes()));
    assert_eq!(locate(&data), Err(LocaliseError::NoObject));
}

#[test]
fn specks_below_the_minimum_size_are_not_objects() {
    let c = below_camera();
    let speck = Block {
        centre: c,
        half: [0.0015, 0.0015],
        bottom: 0.0,
        top: 0.03,
    };
    let data = render(&k(), &camera_pose(TCP), &[speck], Some(0.0));
    assert_eq!(locate(&data), Err(LocaliseError::NoObject));
}

#[test]
fn millimetre_depth_works_too() {
    let b = puck(0.01, 0.02);
    let data = render(&k(), &camera_pose(TCP), &[b], Some(0.0));
    let mm: Vec<u8> = data
        .chunks_exact(4)
        .flat_map(|p| {
            let d = f32::from_le_bytes([p[0], p[1], p[2], p[3]]);
            let v = if d > 60.0 {
                0
            } else {
                (d * 1000.0).round() as u16
            };
            v.to_le_bytes()
        })
        .collect();
    let obs = DepthObservation {
        depth: DepthView {
            width: 112,
            height: 112,
            unit: DepthUnit::Millimetres,
            data: &mm,
        },
        pose: camera_pose(TCP),
    };
    let f = Localiser::default()
        .locate(&obs, &k(), &profile().depth, TCP[2] - 0.01)
        .unwrap();
    assert!(close(f.position[0], b.centre[0], 0.004), "{f:?}");
    assert!(close(f.position[1], b.centre[1], 0.004), "{f:?}");
}

#[test]
fn malformed_images_are_refused() {
    let data = render(&k(), &camera_pose(TCP), &[], Some(0.0));
    let mut obs = observation(&k(), camera_pose(TCP), &data[..data.len() - 4]);
    let mut loc = Localiser::default();
    let lim = profile().depth;
    assert!(matches!(
        loc.locate(&obs, &k(), &lim, 0.1),
        Err(LocaliseError::BadImage(_))
    ));
    obs.depth.data = &data;
    let mut small = k();
    small.width = 64;
    assert_eq!(
        loc.locate(&obs, &small, &lim, 0.1),
        Err(LocaliseError::IntrinsicsMismatch)
    );
    obs.pose.position[0] = f32::NAN;
    assert_eq!(
        loc.locate(&obs, &k(), &lim, 0.1),
        Err(LocaliseError::BadCamera)
    );
    let big = vec![0u8; 129 * 128 * 4];
    let obs = DepthObservation {
        depth: DepthView {
            width: 129,
            height: 128,
            unit: DepthUnit::Metres,
            data: &big,
        },
        pose: camera_pose(TCP),
    };
    assert!(matches!(
        loc.locate(&obs, &k(), &lim, 0.1),
        Err(LocaliseError::BadImage(_))
    ));
}

#[test]
fn the_fingers_above_the_ceiling_are_not_objects() {
    // a finger hanging from the hand down to the fingertips (the tcp), in view
    let c = below_camera();
    let finger = Block {
        centre: [c[0] - 0.04, c[1] + 0.03],
        half: [0.008, 0.01],
        bottom: TCP[2],
        top: TCP[2] + 0.04,
    };
    let data = render(&k(), &camera_pose(TCP), &[finger], Some(0.0));
    // the control: with the ceiling above the hand, the finger is taken for an object
    let obs = observation(&k(), camera_pose(TCP), &data);
    let seen = Localiser::default()
        .locate(&obs, &k(), &profile().depth, TCP[2] + 0.1)
        .expect("the finger is in view");
    assert!(close(seen.position[0], finger.centre[0], 0.005), "{seen:?}");
    assert!(close(seen.position[2], finger.top, 0.002), "{seen:?}");
    // with the ceiling below the fingertips (what `locate` passes), it is not
    assert_eq!(locate(&data), Err(LocaliseError::NoObject));
    // and beside a real object, the object is what is found, at its own top
    let b = puck(0.02, 0.01);
    let data = render(&k(), &camera_pose(TCP), &[finger, b], Some(0.0));
    let f = locate(&data).unwrap();
    assert_eq!(f.components, 1, "{f:?}");
    assert!(close(f.position[0], b.centre[0], 0.003), "{f:?} vs {b:?}");
    assert!(close(f.position[2], b.top, 0.002), "{f:?}");
}

/// Localises as a grasp does: nearest `at`, its fix read in the window around it.
fn locate_at(
    data: &[u8],
    limits: &DepthLimits,
    at: [f32; 3],
) -> Result<awda_core::ObjectFix, LocaliseError> {
    let obs = observation(&k(), camera_pose(TCP), data);
    let r = Reference {
        near: Some(at),
        focus: Some(at),
    };
    Localiser::default().locate_near(&obs, &k(), limits, TCP[2] - 0.01, r)
}

/// A 4 cm cube 5 cm tall, `dx`, `dy` from below the camera.
fn cube(dx: f32, dy: f32) -> Block {
    Block {
        top: 0.05,
        ..puck(dx, dy)
    }
}

/// A wall 6 cm tall along y, its inner face at x offset `face` from below the camera.
fn wall_along_y(face: f32) -> Block {
    let c = below_camera();
    Block {
        centre: [c[0] + face + 0.005, c[1]],
        half: [0.005, 0.09],
        bottom: 0.0,
        top: 0.06,
    }
}

/// A wall along x, its inner face at y offset `face` (its body on the far side).
fn wall_along_x(face: f32, top: f32) -> Block {
    let c = below_camera();
    let side = face.signum() * 0.005;
    Block {
        centre: [c[0], c[1] + face + side],
        half: [0.09, 0.005],
        bottom: 0.0,
        top,
    }
}

#[test]
fn a_cube_against_a_taller_wall_is_found_by_its_own_top() {
    // the cube touches the wall: one component, and the window around the plan's point
    // holds the wall's top, 1 cm above the cube's
    let b = cube(0.0, 0.0);
    let data = render(&k(), &camera_pose(TCP), &[b, wall_along_y(0.02)], Some(0.0));
    let at = [b.centre[0], b.centre[1], 0.02];
    let limits = profile().depth;
    assert!(
        limits.local_step > 0.0,
        "the shipped Sawyer profile takes the local surface"
    );
    let f = locate_at(&data, &limits, at).unwrap();
    // the wall's face seen from above joins the cube's top by one row of pixels
    assert!(close(f.position[0], b.centre[0], 0.005), "{f:?} vs {b:?}");
    assert!(close(f.position[1], b.centre[1], 0.003), "{f:?} vs {b:?}");
    assert!(close(f.position[2], b.top, 0.002), "{f:?}");
    // the control: the whole window's mean is pulled to the wall, its top is the wall's
    let whole = DepthLimits {
        local_step: 0.0,
        ..limits
    };
    let f = locate_at(&data, &whole, at).unwrap();
    assert!(f.position[0] > b.centre[0] + 0.008, "{f:?}");
    assert!(close(f.position[2], 0.06, 0.002), "{f:?}");
}

#[test]
fn a_handle_above_its_lid_keeps_the_windows_top() {
    // a bar 1 cm wide standing 5 cm above a lid that fills the window: the surface under
    // the plan's point is the lid, a small share of the window is the bar
    let c = below_camera();
    let lid = Block {
        centre: c,
        half: [0.06, 0.06],
        bottom: 0.0,
        top: 0.02,
    };
    let bar = Block {
        centre: [c[0] + 0.01, c[1]],
        half: [0.005, 0.03],
        bottom: 0.02,
        top: 0.07,
    };
    let data = render(&k(), &camera_pose(TCP), &[lid, bar], Some(0.0));
    let f = locate_at(&data, &profile().depth, [c[0], c[1], 0.03]).unwrap();
    assert!(close(f.position[2], bar.top, 0.002), "{f:?}");
}

#[test]
fn the_fingers_clear_a_wall_beside_the_cube() {
    let b = cube(0.0, 0.0);
    let at = [b.centre[0], b.centre[1], 0.02];
    let limits = profile().depth;
    let [_, reach] = limits.finger_reach;
    assert!(
        reach > 0.0 && limits.finger_shift > 0.0,
        "the Sawyer clears its fingers"
    );
    let fix_y = |walls: &[Block]| {
        let mut scene = vec![b];
        scene.extend_from_slice(walls);
        let data = render(&k(), &camera_pose(TCP), &scene, Some(0.0));
        locate_at(&data, &limits, at).unwrap().position[1] - b.centre[1]
    };
    // a wall 4.7 cm in front (-y): a finger 6 cm out would land on it, so the fix moves
    // back (+y) until the finger clears the face, by at most `finger_shift`
    let front = wall_along_x(-0.047, 0.06);
    let shift = fix_y(&[front]);
    assert!(
        shift > 0.008 && shift <= limits.finger_shift + 1e-4,
        "{shift}"
    );
    let far_side = fix_y(&[wall_along_x(0.047, 0.06)]);
    assert!(close(far_side, -shift, 0.002), "{far_side} vs {shift}");
    // walls on both sides: no move clears both, the fix stays on the cube
    let both = fix_y(&[front, wall_along_x(0.047, 0.06)]);
    assert!(close(both, 0.0, 0.002), "{both}");
    // a wall lower than the cube's top is no obstacle
    let low = fix_y(&[wall_along_x(-0.047, 0.03)]);
    assert!(close(low, 0.0, 0.002), "{low}");
}
