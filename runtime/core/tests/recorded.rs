//! Grasp localisation on eye-in-hand depth images recorded in simulation at the moment
//! an oracle grasp started centring (`bench/record_depth.py` wrote them, with the
//! object's true position beside each image).

mod common;

use awda_core::{LocaliseError, Localiser, ObjectFix, Reference};
use awda_schema::profile::DepthLimits;
use awda_schema::{DepthObservation, DepthUnit, DepthView, Intrinsics, Pose, Vec3};
use common::{panda_profile, profile};

/// One recorded image and what was true when it was taken.
struct Fixture {
    k: Intrinsics,
    pose: Pose,
    tcp: Vec3,
    guess: Vec3,
    object: Vec3,
    depth: Vec<u8>,
}

fn load(name: &str) -> Fixture {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let text = std::fs::read_to_string(dir.join(format!("{name}.txt"))).unwrap();
    let field = |key: &str| -> Vec<f32> {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(key))
            .unwrap_or_else(|| panic!("{name}.txt has no {key}"));
        line.split_whitespace()
            .skip(1)
            .map(|v| v.parse().unwrap())
            .collect()
    };
    let v3 = |key: &str| -> Vec3 { field(key).try_into().unwrap() };
    let i = field("intrinsics");
    let r = field("camera_rotation");
    Fixture {
        k: Intrinsics {
            width: field("width")[0] as u16,
            height: field("height")[0] as u16,
            fx: i[0],
            fy: i[1],
            cx: i[2],
            cy: i[3],
        },
        pose: Pose {
            position: v3("camera_position"),
            rotation: [[r[0], r[1], r[2]], [r[3], r[4], r[5]], [r[6], r[7], r[8]]],
        },
        tcp: v3("tcp"),
        guess: v3("guess"),
        object: v3("object"),
        depth: std::fs::read(dir.join(format!("{name}.depth"))).unwrap(),
    }
}

impl Fixture {
    fn observation(&self) -> DepthObservation<'_> {
        DepthObservation {
            depth: DepthView {
                width: self.k.width,
                height: self.k.height,
                unit: DepthUnit::Millimetres,
                data: &self.depth,
            },
            pose: self.pose,
        }
    }

    /// Localises as the executor does (ceiling: the fingertips less the minimum height).
    fn locate_with(&self, limits: &DepthLimits, r: Reference) -> Result<ObjectFix, LocaliseError> {
        let ceiling = self.tcp[2] - limits.min_object_height;
        Localiser::default().locate_near(&self.observation(), &self.k, limits, ceiling, r)
    }

    /// Nearest `near`, no grasp window.
    fn locate(&self, limits: &DepthLimits, near: Option<Vec3>) -> Result<ObjectFix, LocaliseError> {
        self.locate_with(limits, Reference { near, focus: None })
    }

    /// As during a grasp: nearest the plan's point, windowed on it.
    fn locate_grasp(&self, limits: &DepthLimits) -> Result<ObjectFix, LocaliseError> {
        let at = Some(self.guess);
        self.locate_with(
            limits,
            Reference {
                near: at,
                focus: at,
            },
        )
    }

    /// The fix is on the object (within 2 cm in x, y) and its top between the object's
    /// centre and `top_below`.
    fn assert_found(&self, f: &ObjectFix, top_below: f32) {
        assert!(self.xy_error(f) < 0.02, "{f:?} vs object {:?}", self.object);
        assert!(
            f.position[2] > self.object[2] && f.position[2] < top_below,
            "{f:?}"
        );
    }

    fn xy_error(&self, f: &ObjectFix) -> f32 {
        let (dx, dy) = (
            f.position[0] - self.object[0],
            f.position[1] - self.object[1],
        );
        (dx * dx + dy * dy).sqrt()
    }
}

#[test]
fn sweep_into_puck_is_found_on_the_raised_table() {
    let fx = load("sweep-into-s0e0");
    let limits = profile().depth;
    for near in [Some(fx.guess), None] {
        let f = fx.locate(&limits, near).unwrap();
        // the puck's top: above its centre, at most its height above it
        fx.assert_found(&f, fx.object[2] + 0.04);
        assert!(f.pixels < 1000, "{f:?}");
    }
}

#[test]
fn sweep_into_without_the_support_estimate_takes_the_table() {
    // What the runtime did before: the table top and the puck on it are one component
    // of most of the image, and its centre is nowhere near the puck's.
    let fx = load("sweep-into-s0e0");
    let limits = DepthLimits {
        support_fraction: 0.0,
        ..profile().depth
    };
    let f = fx.locate(&limits, None).unwrap();
    assert!(f.pixels > 5000, "{f:?}");
    // A cap on component size alone rejects that component, puck and all.
    let capped = DepthLimits {
        max_component_fraction: 0.25,
        ..limits
    };
    match fx.locate(&capped, Some(fx.guess)) {
        Err(LocaliseError::NoObject) => {}
        Ok(f) => assert!(
            fx.xy_error(&f) > 0.02,
            "the cap alone found the puck: {f:?}"
        ),
        Err(e) => panic!("{e:?}"),
    }
}

#[test]
fn pick_out_of_hole_peg_is_found_below_the_table_top() {
    // The table top (5 cm) is the support; the peg's top (4 cm) stands in a pit in it,
    // apart from the surface's component, and keeps the table's threshold.
    let fx = load("pick-out-of-hole-s0e0");
    let limits = profile().depth;
    for near in [Some(fx.guess), None] {
        let f = fx.locate(&limits, near).unwrap();
        fx.assert_found(&f, 0.05);
    }
}

#[test]
fn handle_pull_side_handle_is_found_on_its_housing() {
    // The handle (top ~6 cm) sticks out of a housing 25 cm tall: one component. Its
    // whole centre and top are the housing's; within the grasp window they are the handle's.
    let fx = load("handle-pull-side-s0e0");
    let limits = profile().depth;
    assert!(limits.grasp_window > 0.0);
    let f = fx.locate_grasp(&limits).unwrap();
    fx.assert_found(&f, fx.object[2] + 0.03);
    let whole = DepthLimits {
        grasp_window: 0.0,
        ..limits
    };
    let f = fx.locate_grasp(&whole).unwrap();
    assert!(fx.xy_error(&f) > 0.04 && f.position[2] > 0.15, "{f:?}");
}

#[test]
fn pp_can_beside_a_taller_box_is_found_by_its_top_surface() {
    // The can (its top 4 cm above its centre) touches a box 6 cm taller: one component.
    // The window around the plan's point holds a sliver of the box, so the window's
    // highest point is the box's top; its top surface is the can's lid.
    let fx = load("pp-can-bin2-s0e15");
    let limits = panda_profile().depth;
    assert!(limits.grasp_window > 0.0 && limits.surface_share > 0.0);
    let f = fx.locate_grasp(&limits).unwrap();
    assert!(fx.xy_error(&f) < 0.01, "{f:?} vs object {:?}", fx.object);
    let can_top = fx.object[2] + 0.04;
    assert!((f.position[2] - can_top).abs() < 0.01, "{f:?}");
    let highest = DepthLimits {
        surface_share: 0.0,
        ..limits
    };
    let f = fx.locate_grasp(&highest).unwrap();
    assert!(f.position[2] > can_top + 0.04, "{f:?}");
}

#[test]
fn bin_picking_cube_against_the_bins_wall_is_found_by_its_own_top() {
    // Hover images of two episodes whose grasps failed (session 45): the cube's top
    // (5 cm) touches the +x wall's (6 cm) in the image, so they are one component, and
    // the window's mean lay 1 cm towards the wall, where the fingers landed on it.
    // the fingers' clearance off: it moves episode 7's fix (the next test)
    let limits = DepthLimits {
        finger_reach: [0.0; 2],
        ..profile().depth
    };
    for name in ["bin-picking-s0e1f4", "bin-picking-s0e7f5"] {
        let fx = load(name);
        let f = fx.locate_grasp(&limits).unwrap();
        assert!(
            fx.xy_error(&f) < 0.008,
            "{name}: {f:?} vs object {:?}",
            fx.object
        );
        assert!((f.position[2] - 0.05).abs() < 0.003, "{name}: {f:?}");
        let whole = DepthLimits {
            local_step: 0.0,
            ..limits
        };
        let near = fx.xy_error(&f);
        let f = fx.locate_grasp(&whole).unwrap();
        assert!(fx.xy_error(&f) > near + 0.005, "{name}: {f:?} vs {near}");
        assert!(f.position[2] > 0.058, "{name}: the wall's top: {f:?}");
    }
}

#[test]
fn bin_picking_fingers_stand_off_the_front_wall() {
    // episode 7's cube lies 4.2 cm from the -y wall's face: a hand centred on it puts the
    // front finger on the wall's top, so the fix moves to +y (the probe: at +1 cm the
    // hand reaches the cube's height, at +2 cm it touches nothing)
    let fx = load("bin-picking-s0e7f5");
    let limits = profile().depth;
    let f = fx.locate_grasp(&limits).unwrap();
    let centred = DepthLimits {
        finger_reach: [0.0; 2],
        ..limits
    };
    let c = fx.locate_grasp(&centred).unwrap();
    let shift = f.position[1] - c.position[1];
    assert!(
        shift > 0.005 && shift <= limits.finger_shift,
        "{f:?} vs {c:?}"
    );
    assert_eq!(f.position[0], c.position[0]);
}
