//! A gyroscope scale error is learned from the inclination corrections while the sensor tumbles,
//! and with it the 6D heading stops drifting.

mod common;

use common::{Scenario, Synth, deg_s, generate, heading_error_deg, run};
use glam::DVec3;
use mocap_fusion::{OrientationFilter, Vqf, VqfParams};

const SCALE_ERROR: DVec3 = DVec3::new(0.008, -0.005, 0.006);

/// Tumbling with a net rotation about every axis (means 60, −50, 80 °/s).
fn tumble(t: f64) -> DVec3 {
    deg_s(
        60.0 + 40.0 * (0.7 * t).sin(),
        -50.0 + 30.0 * (0.5 * t).cos(),
        80.0 + 50.0 * (0.3 * t).sin(),
    )
}

/// Five minutes of tumbling after 10 s of rest.
fn tumbling(scale_error: DVec3) -> Vec<Synth> {
    let rate = |t: f64| if t < 10.0 { DVec3::ZERO } else { tumble(t) };
    generate(&Scenario {
        duration_s: 310.0,
        rate_rad_s: &rate,
        gyro_bias_rad_s: deg_s(0.3, -0.2, 0.4),
        gyro_scale_error: scale_error,
        ..Scenario::default()
    })
}

/// Largest 6D heading change from `from_s` on, degrees.
fn heading_drift_deg(f: &mut Vqf, samples: &[Synth], from_s: f64) -> f64 {
    let (mut start, mut worst) = (None, 0.0f64);
    run(f, samples, false, |i, f| {
        if samples[i].t_s >= from_s {
            let h = heading_error_deg(f.quat_6d(), samples[i].truth);
            let h0 = *start.get_or_insert(h);
            worst = worst.max((h - h0).abs());
        }
    });
    worst
}

#[test]
fn the_scale_error_of_each_axis_converges() {
    let samples = tumbling(SCALE_ERROR);
    let mut f = Vqf::default();
    run(&mut f, &samples, false, |_, _| {});
    let err = f.gyro_scale_error().as_dvec3() - SCALE_ERROR;
    assert!(
        err.abs().max_element() < 0.0015,
        "estimated {} against {SCALE_ERROR}",
        f.gyro_scale_error()
    );
}

#[test]
fn a_learned_scale_error_stops_the_6d_heading_drift() {
    let samples = tumbling(SCALE_ERROR);
    // Over the last two minutes.
    let with = heading_drift_deg(&mut Vqf::default(), &samples, 190.0);
    let mut plain = Vqf::new(VqfParams {
        gyro_scale_estimation: false,
        ..VqfParams::default()
    })
    .unwrap();
    let without = heading_drift_deg(&mut plain, &samples, 190.0);
    assert_eq!(plain.gyro_scale_error(), glam::Vec3::ZERO);
    assert!(
        with < 1.0 && with < 0.2 * without,
        "6D heading drift over 2 min: {with:.2}° with scale estimation, {without:.2}° without"
    );
}

#[test]
fn an_exact_gyroscope_keeps_a_zero_scale_estimate() {
    let samples = tumbling(DVec3::ZERO);
    let mut f = Vqf::default();
    let mut worst = 0.0f32;
    run(&mut f, &samples, false, |i, f| {
        if samples[i].t_s >= 60.0 {
            worst = worst.max(f.gyro_scale_error().abs().max_element());
        }
    });
    assert!(
        worst < 0.001,
        "scale estimate reached {worst} with no scale error, ended at {}",
        f.gyro_scale_error()
    );
}

#[test]
fn a_learned_scale_error_leaves_a_resting_heading_still() {
    // A large bias: the scale correction must not act on it once the sensor rests.
    let rate = |t: f64| {
        if (10.0..250.0).contains(&t) {
            tumble(t)
        } else {
            DVec3::ZERO
        }
    };
    let samples = generate(&Scenario {
        duration_s: 430.0,
        rate_rad_s: &rate,
        gyro_bias_rad_s: deg_s(1.2, -1.0, 1.5),
        gyro_scale_error: SCALE_ERROR,
        ..Scenario::default()
    });
    let mut f = Vqf::default();
    let worst = heading_drift_deg(&mut f, &samples, 260.0);
    assert!(
        f.gyro_scale_error().abs().max_element() > 0.002,
        "no scale error was learned: {}",
        f.gyro_scale_error()
    );
    assert!(worst < 0.1, "6D heading moved {worst:.3}° in 170 s of rest");
}

#[test]
fn no_scale_error_is_learned_before_a_bias_was_measured_at_rest() {
    // Tumbling from the first sample at near-constant rates: bias and scale look alike.
    let samples = generate(&Scenario {
        duration_s: 300.0,
        rate_rad_s: &tumble,
        gyro_bias_rad_s: deg_s(1.2, -1.0, 1.5),
        ..Scenario::default()
    });
    let mut f = Vqf::default();
    run(&mut f, &samples, false, |_, _| {});
    assert_eq!(f.gyro_scale_error(), glam::Vec3::ZERO);
}
