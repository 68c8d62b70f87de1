//! Two feet down, one of them sliding: both modules look stationary (the sliding foot keeps
//! flat, at a steady speed, on the floor), but two planted feet would move the root alike, so
//! the foot whose proposal parts from the other's and from the inertial prediction is not taken
//! as planted, and the still hips stay put instead of following half the slide.

mod common;

use common::{RATE_HZ, empty_parts, frame, frames_in, random_mountings, smoothstep};
use glam::{DQuat, DVec3, Vec2, Vec3};
use mocap_core::{BodyDimensions, BoneId, DEFAULT_MODULE_LAYOUT};
use mocap_sim::{Motion, Pose, VirtualSuit, leg_ik};
use mocap_solver::{Solver, SolverConfig};

const HOLD_S: f64 = 2.0;
/// The knees bend while the hips sink this far over one second.
const CROUCH_S: f64 = 1.0;
const CROUCH_M: f64 = 0.05;
/// Then the left foot slides this far forward, flat on the floor, over `SLIDE_S` (at up to
/// 0.33 m/s, 1.5 × 0.2 m / 0.9 s).
const SLIDE_START_S: f64 = HOLD_S + CROUCH_S + 0.5;
const SLIDE_S: f64 = 0.9;
const SLIDE_M: f64 = 0.2;
const END_S: f64 = SLIDE_START_S + SLIDE_S + 0.5;

/// Stands, sinks on bent knees, then slides the left foot forward with the hips still; each
/// leg reaches its ankle by two-link inverse kinematics, knee forward, foot flat.
#[allow(
    clippy::struct_field_names,
    reason = "lengths in metres, units in the names"
)]
struct SlidingFoot {
    hips_z_m: f64,
    thigh_m: f64,
    shank_m: f64,
}

impl SlidingFoot {
    fn new(dims: &BodyDimensions) -> Self {
        Self {
            hips_z_m: f64::from(dims.offset(BoneId::HIPS).z),
            thigh_m: f64::from(dims.segment_length(BoneId::LEFT_LEG)),
            shank_m: f64::from(dims.segment_length(BoneId::LEFT_FOOT)),
        }
    }

    /// Local rotations of thigh, shank and foot that put the ankle `forward_m` ahead of and
    /// `below_m` under the hip joint (the hips stay level).
    fn leg(&self, forward_m: f64, below_m: f64) -> [DQuat; 3] {
        let ankle = DVec3::new(forward_m, 0.0, -below_m);
        let (thigh, shank) = leg_ik(DVec3::ZERO, ankle, DVec3::X, self.thigh_m, self.shank_m);
        [thigh, thigh.inverse() * shank, shank.inverse()]
    }
}

impl Motion for SlidingFoot {
    fn pose(&self, t_s: f64) -> Pose {
        let sink = CROUCH_M * smoothstep((t_s - HOLD_S) / CROUCH_S);
        let slide = SLIDE_M * smoothstep((t_s - SLIDE_START_S) / SLIDE_S);
        let below = self.thigh_m + self.shank_m - sink;
        let mut r = [DQuat::IDENTITY; BoneId::COUNT];
        for (legs, forward) in [
            (
                [BoneId::RIGHT_UP_LEG, BoneId::RIGHT_LEG, BoneId::RIGHT_FOOT],
                0.0,
            ),
            (
                [BoneId::LEFT_UP_LEG, BoneId::LEFT_LEG, BoneId::LEFT_FOOT],
                slide,
            ),
        ] {
            for (bone, q) in legs.into_iter().zip(self.leg(forward, below)) {
                r[bone.index()] = q;
            }
        }
        Pose {
            root_position_m: DVec3::new(0.0, 0.0, self.hips_z_m - sink),
            local_rotations: r,
        }
    }
}

#[test]
fn a_foot_sliding_beside_a_planted_one_does_not_drag_the_hips() {
    let dims = BodyDimensions::default();
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let suit = VirtualSuit::new(
        SlidingFoot::new(&dims),
        dims.clone(),
        layout.clone(),
        &random_mountings(layout.len(), 11),
    );
    #[allow(clippy::cast_possible_truncation, reason = "a small rate")]
    let mut solver = Solver::new(dims, &layout, RATE_HZ as f32, SolverConfig::default()).unwrap();
    let mut out = empty_parts();
    let (mut start, mut worst_m, mut left_ankle_m) = (None::<Vec2>, 0.0f32, 0.0f32);
    let mut left_start = None::<Vec2>;
    for k in 0..frames_in(END_S) {
        let f = frame(&suit, k);
        assert!(solver.solve(&f.modules, &mut out).is_ok());
        if (k as f64) < (SLIDE_START_S - 0.1) * RATE_HZ {
            continue;
        }
        let hips = Vec3::from(out[0].position_m).truncate();
        let ankle = Vec3::from(f.parts[BoneId::LEFT_FOOT.index()].position_m).truncate();
        worst_m = worst_m.max((hips - *start.get_or_insert(hips)).length());
        left_ankle_m = left_ankle_m.max((ankle - *left_start.get_or_insert(ankle)).length());
    }
    assert!(
        (left_ankle_m - 0.2).abs() < 0.01,
        "the left ankle slid {left_ankle_m} m"
    );
    eprintln!("the hips travelled {worst_m} m while the left foot slid {left_ankle_m} m");
    assert!(worst_m < 0.005, "the hips travelled {worst_m} m");
}
