//! A straight walk: the root follows the planted feet and its error stays bounded.

mod common;

use std::f64::consts::{PI, TAU};

use common::{empty_parts, frame, frames_in, random_mountings};
use glam::{DQuat, DVec3, Vec3};
use mocap_core::{BodyDimensions, BoneId, DEFAULT_MODULE_LAYOUT};
use mocap_sim::{Motion, Pose, ProceduralMotion, VirtualSuit};
use mocap_solver::{ContactConfig, Solver, SolverConfig};

const HOLD_S: f64 = 2.0;
const STEP_S: f64 = 1e-4;
const GAIT_S: f64 = 1.1;

/// Walks along +X with flat feet; the hips move exactly so that the lower (stance) ankle stays
/// where it landed, so the truth has no foot slide.
struct StraightWalk {
    thigh_m: f64,
    shank_m: f64,
    hip_z_m: f64,
    roots_x: Vec<f64>,
}

impl StraightWalk {
    fn new(dims: &BodyDimensions, duration_s: f64) -> Self {
        let mut walk = Self {
            thigh_m: f64::from(dims.segment_length(BoneId::LEFT_LEG)),
            shank_m: f64::from(dims.segment_length(BoneId::LEFT_FOOT)),
            hip_z_m: f64::from(dims.offset(BoneId::HIPS).z),
            roots_x: Vec::new(),
        };
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "test sizes"
        )]
        let n = (duration_s / STEP_S) as usize + 2;
        let mut x = 0.0;
        let mut previous = walk.ankles(0.0);
        for i in 0..n {
            let t = i as f64 * STEP_S;
            let now = walk.ankles(t);
            let stance = usize::from(now[1].z < now[0].z);
            x -= now[stance].x - previous[stance].x;
            walk.roots_x.push(x);
            previous = now;
        }
        walk
    }

    fn amplitude(t_s: f64) -> f64 {
        let s = ((t_s - HOLD_S) / 1.5).clamp(0.0, 1.0);
        s * s * (3.0 - 2.0 * s)
    }

    /// Thigh pitch and knee flexion of each leg (right, left).
    fn legs(t_s: f64) -> [(f64, f64); 2] {
        let a = Self::amplitude(t_s);
        let phase = TAU * (t_s - HOLD_S).max(0.0) / GAIT_S;
        [phase, phase + PI].map(|p| {
            let swing = p.cos().max(0.0);
            (-0.35 * a * p.sin(), 0.9 * a * swing * swing)
        })
    }

    /// Ankles relative to the hip joints' midpoint, hips upright.
    fn ankles(&self, t_s: f64) -> [DVec3; 2] {
        Self::legs(t_s).map(|(thigh, knee)| {
            let q1 = DQuat::from_rotation_y(thigh);
            let q2 = q1 * DQuat::from_rotation_y(knee);
            q1 * DVec3::new(0.0, 0.0, -self.thigh_m) + q2 * DVec3::new(0.0, 0.0, -self.shank_m)
        })
    }
}

impl Motion for StraightWalk {
    fn pose(&self, t_s: f64) -> Pose {
        let mut rotations = [DQuat::IDENTITY; BoneId::COUNT];
        let legs = Self::legs(t_s);
        for ((thigh, knee), (up, leg, foot)) in legs.iter().zip([
            (BoneId::RIGHT_UP_LEG, BoneId::RIGHT_LEG, BoneId::RIGHT_FOOT),
            (BoneId::LEFT_UP_LEG, BoneId::LEFT_LEG, BoneId::LEFT_FOOT),
        ]) {
            rotations[up.index()] = DQuat::from_rotation_y(*thigh);
            rotations[leg.index()] = DQuat::from_rotation_y(*knee);
            rotations[foot.index()] = DQuat::from_rotation_y(-thigh - knee); // flat feet
        }
        let arms = 0.3 * Self::amplitude(t_s) * (TAU * (t_s - HOLD_S).max(0.0) / GAIT_S).sin();
        rotations[BoneId::RIGHT_ARM.index()] = DQuat::from_rotation_y(arms);
        rotations[BoneId::LEFT_ARM.index()] = DQuat::from_rotation_y(-arms);
        let ankles = self.ankles(t_s);
        let stance_z = ankles[0].z.min(ankles[1].z);
        let step = (t_s / STEP_S).max(0.0);
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "in range"
        )]
        let index = (step as usize).min(self.roots_x.len() - 2);
        let frac = step - index as f64;
        let root_x = self.roots_x[index] * (1.0 - frac) + self.roots_x[index + 1] * frac;
        // The stance ankle stays at its rest height above the floor.
        let root_z = self.hip_z_m - (self.thigh_m + self.shank_m) - stance_z;
        Pose {
            root_position_m: DVec3::new(root_x, 0.0, root_z),
            local_rotations: rotations,
        }
    }
}

/// How the solved root followed the truth over a run: the truth's path (m), the largest and the
/// mean distance between them after removing their offset at the first calibrated frame (m).
#[allow(clippy::struct_field_names, reason = "the unit is part of each name")]
struct RootTrack {
    path_m: f32,
    worst_m: f32,
    mean_m: f32,
}

/// Plays `seconds` of `suit` through a solver with `contact` and the default layout.
fn track_root<M: Motion>(suit: &VirtualSuit<M>, seconds: f64, contact: ContactConfig) -> RootTrack {
    let dims = BodyDimensions::default();
    let config = SolverConfig {
        contact,
        ..SolverConfig::default()
    };
    let mut solver = Solver::new(dims, &DEFAULT_MODULE_LAYOUT, 120.0, config).unwrap();
    let mut out = empty_parts();
    let (mut offset, mut previous) = (None, None::<Vec3>);
    let (mut path_m, mut worst_m, mut sum_m, mut n) = (0.0f32, 0.0f32, 0.0f32, 0u32);
    for k in 0..frames_in(seconds) {
        let f = frame(suit, k);
        if !solver.solve(&f.modules, &mut out).unwrap().is_calibrated() {
            continue;
        }
        let truth = Vec3::from(f.parts[0].position_m);
        let estimate = Vec3::from(out[0].position_m);
        let offset = *offset.get_or_insert(estimate - truth);
        let error_m = (estimate - truth - offset).length();
        worst_m = worst_m.max(error_m);
        sum_m += error_m;
        n += 1;
        if let Some(p) = previous {
            path_m += (truth - p).length();
        }
        previous = Some(truth);
    }
    #[allow(clippy::cast_precision_loss, reason = "frame counts")]
    let mean_m = sum_m / n.max(1) as f32;
    RootTrack {
        path_m,
        worst_m,
        mean_m,
    }
}

/// Walks 20 s straight with `contact`; asserts the root error stays within 3 % of the path.
fn assert_straight_walk_root_error_bounded(contact: ContactConfig) {
    let dims = BodyDimensions::default();
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let duration_s = 20.0;
    let suit = VirtualSuit::new(
        StraightWalk::new(&dims, duration_s + 0.1),
        dims,
        layout.clone(),
        &random_mountings(layout.len(), 31),
    );
    let RootTrack {
        path_m, worst_m, ..
    } = track_root(&suit, duration_s, contact);
    assert!(path_m > 8.0, "walked only {path_m} m");
    assert!(
        worst_m < 0.03 * path_m,
        "root error {worst_m} m over {path_m} m"
    );
}

/// With the defaults, inertial bound included: the bound never acts while a planted foot's module
/// is stationary, so even this walk's hips accelerometer, which aliases the walk's abrupt changes
/// of velocity into an 8 m/s² mean, does not move the root.
#[test]
fn straight_walk_root_error_stays_bounded() {
    assert_straight_walk_root_error_bounded(ContactConfig::default());
}

#[test]
fn straight_walk_without_the_inertial_bound_stays_bounded() {
    assert_straight_walk_root_error_bounded(ContactConfig {
        inertial_tolerance_m_s2: 0.0,
        ..ContactConfig::default()
    });
}

/// The built-in walk of `mocapd --simulate` (a circle, planted feet): the root follows it to
/// within 1 % of its path on average, the blend out of the calibration hold included.
#[test]
fn the_built_in_walk_is_followed() {
    let dims = BodyDimensions::default();
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let suit = VirtualSuit::new(
        ProceduralMotion::new(&dims).with_hold(3.0),
        dims,
        layout.clone(),
        &random_mountings(layout.len(), 7),
    );
    let RootTrack { path_m, mean_m, .. } = track_root(&suit, 23.0, ContactConfig::default());
    assert!(path_m > 15.0, "walked only {path_m} m");
    assert!(
        mean_m < 0.01 * path_m,
        "mean root error {mean_m} m over {path_m} m"
    );
}
