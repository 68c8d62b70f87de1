//! The simulated suit is physically consistent: what its modules measure agrees with the motion
//! its body parts make.

use glam::{Quat, Vec3};
use mocap_core::{
    AvatarId, BodyDimensions, BoneId, CaptureTime, DEFAULT_MODULE_LAYOUT, Frame, FrameId,
    STANDARD_GRAVITY_M_S2,
};
use mocap_sim::{ProceduralMotion, VirtualSuit, default_mountings};

const RATE_HZ: f64 = 120.0;
const DT_S: f32 = 1.0 / 120.0;

fn suit() -> VirtualSuit<ProceduralMotion> {
    let dims = BodyDimensions::default();
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let mountings = default_mountings(&layout);
    VirtualSuit::new(ProceduralMotion::new(&dims), dims, layout, &mountings)
}

fn frames(n: u64) -> Vec<Frame> {
    frames_of(&suit(), n)
}

fn frames_of(suit: &VirtualSuit<ProceduralMotion>, n: u64) -> Vec<Frame> {
    (0..n)
        .map(|k| {
            #[allow(clippy::cast_precision_loss, reason = "small test counts")]
            let t = k as f64 / RATE_HZ;
            suit.sample(AvatarId(0), FrameId(k), CaptureTime(k * 8_333), t)
        })
        .collect()
}

#[test]
fn segment_lengths_stay_constant() {
    let dims = BodyDimensions::default();
    for frame in frames(600) {
        for bone in BoneId::all() {
            let Some(parent) = bone.parent() else {
                continue;
            };
            let d =
                Vec3::from(frame.part(bone).position_m) - Vec3::from(frame.part(parent).position_m);
            assert!(
                (d.length() - dims.segment_length(bone)).abs() < 1e-5,
                "{bone}"
            );
        }
    }
}

#[test]
fn quaternions_are_unit() {
    for frame in frames(300) {
        for p in &frame.parts {
            assert!((Quat::from(p.orientation).length() - 1.0).abs() < 1e-5);
        }
        for m in &frame.modules {
            assert!((Quat::from(m.orientation).length() - 1.0).abs() < 1e-5);
        }
    }
}

#[test]
fn velocity_matches_differences_of_position() {
    let f = frames(600);
    let dt = DT_S;
    for w in f.windows(3) {
        for bone in BoneId::all() {
            let diff = (Vec3::from(w[2].part(bone).position_m)
                - Vec3::from(w[0].part(bone).position_m))
                / (2.0 * dt);
            let v = Vec3::from(w[1].part(bone).velocity_m_s);
            assert!(
                (diff - v).length() < 0.02 * (1.0 + v.length()),
                "{bone}: {diff} vs {v}"
            );
        }
    }
}

#[test]
fn gyroscope_matches_change_of_orientation() {
    let f = frames(600);
    let dt = DT_S;
    for w in f.windows(2) {
        for (m0, m1) in w[0].modules.iter().zip(&w[1].modules) {
            let (q0, q1) = (Quat::from(m0.orientation), Quat::from(m1.orientation));
            // Integrate the mean body rate over one period and compare.
            let omega = (Vec3::from(m0.gyro_rad_s) + Vec3::from(m1.gyro_rad_s)) / 2.0;
            let predicted = q0 * Quat::from_scaled_axis(omega * dt);
            // Angle from the vector part: precise for tiny angles, unlike acos of a dot product in f32.
            let err = (2.0 * (predicted.conjugate() * q1).xyz().length().asin()).to_degrees();
            assert!(err < 0.01, "{}: {err}° {omega}", m0.bone);
        }
    }
}

#[test]
fn accelerometer_holds_gravity_and_motion() {
    let f = frames(1320); // 11 s: ten gait cycles
    let dt = DT_S;
    // Averaged in the world frame over whole gait cycles, the specific force is +1 g up (the
    // body's mean acceleration is only the small centripetal one of the circle).
    let mut mean = Vec3::ZERO;
    for frame in &f {
        let m = frame.module(BoneId::HIPS).unwrap();
        mean += Quat::from(m.orientation) * Vec3::from(m.accel_g);
    }
    mean /= f.len() as f32;
    assert!((mean - Vec3::Z).length() < 0.05, "{mean}");
    // Frame by frame, the specific force is the second difference of the hips module's path
    // (which the lever arm moves too) minus gravity: check through the part's key point for
    // Hips, whose module lever is small, within a loose bound.
    for w in f.windows(3) {
        let m = w[1].module(BoneId::HIPS).unwrap();
        let world = Quat::from(m.orientation) * Vec3::from(m.accel_g) * STANDARD_GRAVITY_M_S2;
        let p = |k: usize| Vec3::from(w[k].part(BoneId::HIPS).position_m);
        let a = (p(2) - 2.0 * p(1) + p(0)) / (dt * dt);
        assert!(
            (world - (a + Vec3::new(0.0, 0.0, STANDARD_GRAVITY_M_S2))).length() < 1.5,
            "{world} vs {a}"
        );
    }
}

#[test]
fn a_stance_foot_stays_planted() {
    let dims = BodyDimensions::default();
    // The ankle's height above the floor when the foot is down.
    let ankle_z = dims.offset(BoneId::HIPS).z
        - dims.segment_length(BoneId::RIGHT_LEG)
        - dims.segment_length(BoneId::RIGHT_FOOT);
    let mut planted = 0;
    for frame in frames(1320) {
        for foot in [BoneId::RIGHT_FOOT, BoneId::LEFT_FOOT] {
            let part = frame.part(foot);
            if part.position_m.z < ankle_z + 1e-6 {
                planted += 1;
                let v = Vec3::from(part.velocity_m_s);
                // A stance foot is still; the bound leaves room for the first instants of a
                // swing, which rises 1 µm while it moves 3 mm/s (a sliding foot moves at walking
                // speed).
                assert!(v.length() < 5e-3, "{foot} moves at {v} m/s while down");
            }
        }
    }
    // Each foot is down for 55 % of the gait cycle.
    assert!(planted > 1320, "only {planted} foot-frames down");
}

#[test]
fn accelerometer_integrates_to_the_modules_path() {
    // Dead reckoning each module from its accelerometer (gravity removed in the world frame,
    // leapfrog: velocity at half periods) from its true start follows its true path over 2 s of
    // walking, within 8 mm for the feet (the worst) and under 1 mm for the upper body: the
    // samples carry the motion's velocity changes, landings included.
    let suit = suit();
    let f = frames(241);
    let dt = DT_S;
    let gravity = Vec3::new(0.0, 0.0, STANDARD_GRAVITY_M_S2);
    for &bone in &DEFAULT_MODULE_LAYOUT {
        let lever = suit.module_lever_m(bone).as_vec3();
        let at = |k: usize| {
            let part = f[k].part(bone);
            Vec3::from(part.position_m) + Quat::from(part.orientation) * lever
        };
        let accel = |k: usize| {
            let m = f[k].module(bone).unwrap();
            Quat::from(m.orientation) * Vec3::from(m.accel_g) * STANDARD_GRAVITY_M_S2 - gravity
        };
        let mut p = at(1);
        let mut v = (at(1) - at(0)) / dt;
        let mut worst = 0.0f32;
        for k in 1..f.len() - 1 {
            v += accel(k) * dt;
            p += v * dt;
            worst = worst.max((p - at(k + 1)).length());
        }
        assert!(
            worst < 0.01,
            "{bone}: {:.1} mm off after 2 s",
            worst * 1000.0
        );
    }
}

#[test]
fn readings_averaged_over_the_period_integrate_to_the_next_orientation() {
    // A reading averaged over the period before its instant carries that period's turn: one
    // step from the last orientation lands on this one (to 0.0003° here), where the instant's own
    // rate, the rate at the period's end, misses by up to 0.2° on this walk.
    let step_error_deg = |s: &VirtualSuit<ProceduralMotion>| {
        let frames = frames_of(s, 600);
        let mut worst = 0.0f32;
        for w in frames.windows(2) {
            for (m0, m1) in w[0].modules.iter().zip(&w[1].modules) {
                let step = Quat::from_scaled_axis(Vec3::from(m1.gyro_rad_s) * DT_S);
                let predicted = Quat::from(m0.orientation) * step;
                let q1 = Quat::from(m1.orientation);
                let err = 2.0 * (predicted.conjugate() * q1).xyz().length().asin();
                worst = worst.max(err.to_degrees());
            }
        }
        worst
    };
    let averaged = step_error_deg(&suit().with_reading_period(1.0 / RATE_HZ));
    let instant = step_error_deg(&suit());
    assert!(averaged < 0.002, "averaged: {averaged}°");
    assert!(
        averaged < 0.05 * instant,
        "averaged {averaged}° against {instant}°"
    );
}
