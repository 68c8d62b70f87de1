//! A swinging foot whose module reads stationary while the planted foot's module reads a jolt (a
//! recording's jitter, a knock). The swinging foot, held level 2 cm above the floor, is within the
//! support rule's height tolerance but not the lowest.
//! - For one such sample it does not support the body: a foot module is taken to be stationary
//!   for the support rule once it has read so on two samples in a row.
//! - For several samples it does not take over from the planted foot either: it departs from the
//!   root's motion far more than the planted one, which supported the body before.
//!
//! Either way the still hips stay where they are.

mod common;

use common::{
    RATE_HZ, empty_parts, frame, frames_in, lift_right_foot, smoothstep, suit_and_solver,
};
use glam::{DQuat, DVec3, Quat, Vec3};
use mocap_core::{BodyDimensions, BoneId};
use mocap_sim::{Motion, Pose};
use mocap_solver::ContactConfig;

const HOLD_S: f64 = 2.0;
const LIFT_S: f64 = 1.0;
/// How far the right leg is lifted (`lift_right_foot`): its foot, held level, some 2 cm off the
/// floor, within the support rule's height tolerance of the planted one but not the lowest.
const LIFT: f64 = 0.3;
const SWING_START_S: f64 = HOLD_S + LIFT_S + 0.5;
/// The right leg swings forward and back about the hip at this amplitude and rate: some 2.8 rad/s
/// through the middle of the swing, so its foot's module is not stationary there.
const SWING_RAD: f64 = 0.3;
const SWING_HZ: f64 = 1.5;
/// The sample that reads wrong: the middle of the second swing, where the leg turns fastest and
/// its foot is lowest.
const GLITCH_S: f64 = SWING_START_S + 1.0 / SWING_HZ;
const END_S: f64 = GLITCH_S + 0.5;

/// Stands, lifts the right foot a little, then swings the right leg, its foot kept level; the
/// hips stay still.
struct Swing {
    hips_z_m: f64,
}

impl Motion for Swing {
    fn pose(&self, t_s: f64) -> Pose {
        let mut r = [DQuat::IDENTITY; BoneId::COUNT];
        let phase = std::f64::consts::TAU * SWING_HZ * (t_s - SWING_START_S).max(0.0);
        lift_right_foot(&mut r, LIFT * smoothstep((t_s - HOLD_S) / LIFT_S));
        // The thigh swings, and the foot turns back by the thigh's and the knee's turns to stay
        // level.
        let (hip, knee) = (BoneId::RIGHT_UP_LEG.index(), BoneId::RIGHT_LEG.index());
        r[hip] = DQuat::from_rotation_y(SWING_RAD * phase.sin()) * r[hip];
        r[BoneId::RIGHT_FOOT.index()] = (r[hip] * r[knee]).inverse();
        Pose {
            root_position_m: DVec3::new(0.0, 0.0, self.hips_z_m),
            local_rotations: r,
        }
    }
}

/// Plays the swing, with `samples` samples from [`GLITCH_S`] on which the right foot's module reads
/// still and level and the left one reads a jolt. Returns how far the hips moved, from the first
/// of them to the end of the swing, from where they were before it (m); and the contacts of each
/// of those samples.
fn swing_with_wrong_samples(samples: usize) -> (f32, Vec<[bool; 2]>) {
    let dims = BodyDimensions::default();
    let motion = Swing {
        hips_z_m: f64::from(dims.offset(BoneId::HIPS).z),
    };
    let (suit, mut solver) = suit_and_solver(motion, ContactConfig::default(), 4);
    let mut out = empty_parts();
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "a time in the test"
    )]
    let glitch = (GLITCH_S * RATE_HZ).round() as u64;
    let wrong_samples = glitch..glitch + u64::try_from(samples).expect("a few samples");
    let (mut before, mut worst_m, mut contacts) = (None::<Vec3>, 0.0f32, Vec::new());
    for k in 0..frames_in(END_S) {
        let mut f = frame(&suit, k);
        if wrong_samples.contains(&k) {
            for m in &mut f.modules {
                let q = Quat::from(m.orientation);
                if m.bone == BoneId::RIGHT_FOOT {
                    // Still and level, as far as these samples say.
                    m.gyro_rad_s = Vec3::ZERO.into();
                    m.accel_g = (q.inverse() * Vec3::Z).into();
                } else if m.bone == BoneId::LEFT_FOOT {
                    m.accel_g = (q.inverse() * Vec3::new(0.5, 0.0, 1.3)).into();
                }
            }
        }
        let state = solver.solve(&f.modules, &mut out);
        assert!(state.is_ok_and(|s| s.is_calibrated()) || k < glitch / 2);
        let hips = Vec3::from(out[0].position_m);
        if k + 1 == glitch {
            before = Some(hips);
        }
        if wrong_samples.contains(&k) {
            contacts.push(solver.foot_contacts());
        }
        if let Some(b) = before.filter(|_| k >= glitch) {
            worst_m = worst_m.max((hips - b).truncate().length());
        }
    }
    (worst_m, contacts)
}

#[test]
fn one_stationary_sample_of_a_swinging_foot_is_no_support() {
    let (worst_m, contacts) = swing_with_wrong_samples(1);
    eprintln!("the hips moved up to {worst_m:.5} m after the sample");
    // Neither foot reads stationary on two samples: the lowest one supports.
    assert_eq!(contacts, [[false, true]], "right, left");
    // Taking that sample's reading alone, the swinging foot was the stationary support for it and
    // moved the hips 3.3 mm (the planted bound's worth in one frame).
    assert!(worst_m < 0.0005, "the hips moved {worst_m} m");
}

#[test]
fn a_swinging_foot_reading_stationary_does_not_take_over_from_the_planted_one() {
    const SAMPLES: usize = 4;
    let (worst_m, contacts) = swing_with_wrong_samples(SAMPLES);
    eprintln!("the hips moved up to {worst_m:.5} m after the first sample");
    // From the second sample on the swinging foot reads stationary on two in a row, but the
    // planted foot, the lowest, which supported the body, goes on supporting it.
    assert_eq!(contacts, vec![[false, true]; SAMPLES], "right, left");
    assert!(worst_m < 0.0005, "the hips moved {worst_m} m");
}
