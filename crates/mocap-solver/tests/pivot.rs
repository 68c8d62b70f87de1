//! Turning on one heel: a foot that turns flat on the floor pivots about the point that keeps
//! the hips moving smoothly, not about the middle of its sole.

mod common;

use common::{empty_parts, frame, random_mountings, smoothstep};
use glam::{DQuat, DVec3, Vec3};
use mocap_core::{BodyDimensions, BoneId, DEFAULT_MODULE_LAYOUT};
use mocap_sim::{Motion, Pose, VirtualSuit};
use mocap_solver::{FootGeometry, Solver, SolverConfig};

const HOLD_S: f64 = 2.0;
const LIFT_S: f64 = 0.5;
const TURN_S: f64 = 2.0;
const TURN_RAD: f64 = 1.5;

/// Stands, lifts the left foot well clear of the floor, then turns the whole body on the flat
/// right foot about a vertical axis through the right heel.
struct HeelTurn {
    hips_m: DVec3,
    heel_m: DVec3,
}

impl HeelTurn {
    fn new(dims: &BodyDimensions) -> Self {
        let hips_m = DVec3::new(0.0, 0.0, f64::from(dims.offset(BoneId::HIPS).z));
        let ankle: Vec3 = [BoneId::RIGHT_UP_LEG, BoneId::RIGHT_LEG, BoneId::RIGHT_FOOT]
            .iter()
            .map(|&b| dims.offset(b))
            .sum();
        let heel = ankle + Vec3::from_array(FootGeometry::from_dimensions(dims).heel_m);
        Self {
            hips_m,
            heel_m: hips_m + heel.as_dvec3(),
        }
    }

    fn turn_rad(t_s: f64) -> f64 {
        TURN_RAD * smoothstep((t_s - HOLD_S - LIFT_S) / TURN_S)
    }
}

impl Motion for HeelTurn {
    fn pose(&self, t_s: f64) -> Pose {
        let lift = smoothstep((t_s - HOLD_S) / LIFT_S);
        let turn = DQuat::from_rotation_z(Self::turn_rad(t_s));
        let mut local_rotations = [DQuat::IDENTITY; BoneId::COUNT];
        local_rotations[BoneId::HIPS.index()] = turn;
        local_rotations[BoneId::LEFT_UP_LEG.index()] = DQuat::from_rotation_y(-0.7 * lift);
        local_rotations[BoneId::LEFT_LEG.index()] = DQuat::from_rotation_y(1.4 * lift);
        let pivot = DVec3::new(self.heel_m.x, self.heel_m.y, 0.0);
        Pose {
            root_position_m: pivot + turn * (self.hips_m - pivot),
            local_rotations,
        }
    }
}

/// The largest root error over the motion, m.
fn turn_error_m(config: SolverConfig) -> f32 {
    let dims = BodyDimensions::default();
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let suit = VirtualSuit::new(
        HeelTurn::new(&dims),
        dims.clone(),
        layout.clone(),
        &random_mountings(layout.len(), 23),
    );
    let mut solver = Solver::new(dims, &layout, 120.0, config).unwrap();
    let mut out = empty_parts();
    let mut offset = None;
    let mut worst_m = 0.0f32;
    // Hold, lift and turn, then half a second standing on the turned foot: 600 frames.
    for k in 0..600 {
        let f = frame(&suit, k);
        if !solver.solve(&f.modules, &mut out).unwrap().is_calibrated() {
            continue;
        }
        let error = Vec3::from(out[0].position_m) - Vec3::from(f.parts[0].position_m);
        let offset = *offset.get_or_insert(error);
        worst_m = worst_m.max((error - offset).length());
    }
    assert!(offset.is_some(), "never calibrated");
    worst_m
}

#[test]
fn turning_on_a_heel_keeps_the_hips_on_their_arc() {
    // The hips travel an arc of 1.5 rad at about 0.1 m from the heel (15 cm); pivoting about
    // the middle of the sole instead would put them about as far off.
    let worst_m = turn_error_m(SolverConfig::default());
    assert!(worst_m < 0.015, "the hips are {worst_m} m off");
}
