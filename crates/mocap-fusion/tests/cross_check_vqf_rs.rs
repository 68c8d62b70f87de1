//! Cross-check against the `vqf-rs` crate on a synthetic trajectory: with the same parameters
//! (and no output prediction) both estimates agree closely.

// Synthetic-data tests convert small counts and sample times and compare exact values.
#![allow(
    clippy::float_cmp,
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_lossless,
    clippy::many_single_char_names
)]

mod common;

use common::{RATE_HZ, Scenario, deg_s, generate};
use mocap_fusion::{OrientationFilter, Vqf, VqfParams};

#[test]
fn agrees_with_vqf_rs() {
    let rate = |t: f64| {
        deg_s(
            60.0 * (0.7 * t).sin(),
            40.0 * (0.5 * t).cos(),
            80.0 * (0.3 * t).sin(),
        )
    };
    let samples = generate(&Scenario {
        duration_s: 60.0,
        rate_rad_s: &rate,
        gyro_bias_rad_s: deg_s(0.3, -0.2, 0.1),
        ..Scenario::default()
    });
    // vqf-rs defaults (its paper values); our prediction and scale estimation (not in the paper)
    // off.
    let params = VqfParams {
        output_lead_s: 0.0,
        gyro_scale_estimation: false,
        tau_mag_s: 9.0,
        bias_sigma_rest_deg_s: 0.03,
        ..VqfParams::default()
    };
    let mut ours = Vqf::new(params).unwrap();
    let mut theirs = vqf_rs::VQF::new(1.0 / RATE_HZ, None, None, None);
    let mut worst_6d = 0.0f32;
    let mut worst_9d = 0.0f32;
    for (i, s) in samples.iter().enumerate() {
        ours.update(
            s.gyro_rad_s,
            s.accel,
            Some(s.mag_ut),
            if i == 0 { 0.0 } else { (1.0 / RATE_HZ) as f32 },
        );
        let f = |v: glam::Vec3| [f64::from(v.x), f64::from(v.y), f64::from(v.z)];
        theirs.update(f(s.gyro_rad_s), f(s.accel), Some(f(s.mag_ut)));
        if s.t_s < 10.0 {
            continue;
        }
        let to_glam = |q: vqf_rs::Quaternion| {
            // vqf-rs stores w, x, y, z.
            glam::Quat::from_xyzw(q.1 as f32, q.2 as f32, q.3 as f32, q.0 as f32)
        };
        let (q6, q9) = (to_glam(theirs.quat_6d()), to_glam(theirs.quat_9d()));
        // 6D frames may differ in heading by a constant: compare inclination via the up axis.
        let up_ours = ours.quat_6d().inverse() * glam::Vec3::Z;
        let up_theirs = q6.inverse() * glam::Vec3::Z;
        worst_6d = worst_6d.max(up_ours.angle_between(up_theirs).to_degrees());
        worst_9d = worst_9d.max(ours.quat_9d().angle_between(q9).to_degrees());
    }
    assert!(worst_6d < 0.5, "inclination differs by {worst_6d:.3}°");
    assert!(worst_9d < 1.5, "9D differs by {worst_9d:.3}°");
}
