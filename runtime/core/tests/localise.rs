//! Grasp localisation on synthetic depth images.

mod common;

use awda_core::{LocaliseError, Localiser};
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
