//! Synthetic IMU trajectories with exact truth, shared by the integration tests.

// Synthetic-data tests convert small counts and sample times and compare exact values.
#![allow(
    clippy::float_cmp,
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_lossless,
    clippy::many_single_char_names
)]
// Each test file uses a different subset of these helpers.
#![allow(dead_code)]

use glam::{DQuat, DVec3, Quat, Vec3};
use mocap_fusion::OrientationFilter;

/// Gravity, m/s².
pub(crate) const G: f64 = 9.81;
/// Sample rate of the synthetic data, Hz.
pub(crate) const RATE_HZ: f64 = 200.0;
/// Earth field in ENU, µT: north and downwards (dip ≈ 66°).
pub(crate) const MAG_EARTH: DVec3 = DVec3::new(0.0, 20.0, -45.0);

/// One synthetic sample with its truth.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Synth {
    pub(crate) t_s: f64,
    pub(crate) gyro_rad_s: Vec3,
    pub(crate) accel: Vec3,
    pub(crate) mag_ut: Vec3,
    pub(crate) truth: Quat,
}

/// Deterministic noise source (xorshift), roughly standard normal via a sum of uniforms.
#[derive(Debug, Clone)]
pub(crate) struct Noise(u64);

impl Noise {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(crate) fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
    }
    pub(crate) fn vec(&mut self, sigma: f64) -> DVec3 {
        DVec3::new(self.normal(), self.normal(), self.normal()) * sigma
    }
}

/// What to simulate; closures of time return sensor-frame rate, earth-frame linear acceleration
/// and an earth-frame field disturbance.
pub(crate) struct Scenario<'a> {
    pub(crate) duration_s: f64,
    pub(crate) start: DQuat,
    pub(crate) rate_rad_s: &'a dyn Fn(f64) -> DVec3,
    pub(crate) lin_acc_earth: &'a dyn Fn(f64) -> DVec3,
    pub(crate) mag_disturbance_earth: &'a dyn Fn(f64) -> DVec3,
    pub(crate) gyro_bias_rad_s: DVec3,
    /// Scale error per axis: the gyroscope reads `(1 + s)·ω + b`.
    pub(crate) gyro_scale_error: DVec3,
    pub(crate) gyro_noise_rad_s: f64,
    pub(crate) accel_noise: f64,
    pub(crate) mag_noise_ut: f64,
    pub(crate) seed: u64,
}

impl Default for Scenario<'_> {
    fn default() -> Self {
        Self {
            duration_s: 60.0,
            start: DQuat::IDENTITY,
            rate_rad_s: &|_| DVec3::ZERO,
            lin_acc_earth: &|_| DVec3::ZERO,
            mag_disturbance_earth: &|_| DVec3::ZERO,
            gyro_bias_rad_s: DVec3::ZERO,
            gyro_scale_error: DVec3::ZERO,
            gyro_noise_rad_s: 0.003,
            accel_noise: 0.03,
            mag_noise_ut: 0.3,
            seed: 7,
        }
    }
}

/// Generates samples; truth is integrated in f64 with 20 sub-steps per sample.
pub(crate) fn generate(s: &Scenario<'_>) -> Vec<Synth> {
    let dt = 1.0 / RATE_HZ;
    let n = (s.duration_s * RATE_HZ).round() as usize;
    let mut q = s.start;
    let mut noise = Noise::new(s.seed);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 * dt;
        if i > 0 {
            let sub = 20;
            for k in 0..sub {
                let tk = t - dt + (k as f64 + 0.5) * dt / sub as f64;
                q = (q * DQuat::from_scaled_axis((s.rate_rad_s)(tk) * dt / sub as f64)).normalize();
            }
        }
        let inv = q.inverse();
        let gyro = (s.rate_rad_s)(t) * (DVec3::ONE + s.gyro_scale_error)
            + s.gyro_bias_rad_s
            + noise.vec(s.gyro_noise_rad_s);
        let accel = inv * (DVec3::Z * G + (s.lin_acc_earth)(t)) + noise.vec(s.accel_noise);
        let mag = inv * (MAG_EARTH + (s.mag_disturbance_earth)(t)) + noise.vec(s.mag_noise_ut);
        out.push(Synth {
            t_s: t,
            gyro_rad_s: gyro.as_vec3(),
            accel: accel.as_vec3(),
            mag_ut: mag.as_vec3(),
            truth: q.as_quat(),
        });
    }
    out
}

/// Error angles of an estimate against truth, degrees: (total, heading, inclination), with the
/// BROAD decomposition of `q_est ⊗ q_truth⁻¹`.
pub(crate) fn errors_deg(est: Quat, truth: Quat) -> (f64, f64, f64) {
    let mut e = est.as_dquat() * truth.as_dquat().inverse();
    if e.w < 0.0 {
        e = -e;
    }
    let total = 2.0 * e.w.min(1.0).acos();
    let heading = 2.0 * (e.z / e.w).abs().atan();
    let incl = 2.0 * (e.w * e.w + e.z * e.z).sqrt().min(1.0).acos();
    (total.to_degrees(), heading.to_degrees(), incl.to_degrees())
}

/// Signed heading error, degrees.
pub(crate) fn heading_error_deg(est: Quat, truth: Quat) -> f64 {
    let mut e = est.as_dquat() * truth.as_dquat().inverse();
    if e.w < 0.0 {
        e = -e;
    }
    (2.0 * e.z.atan2(e.w)).to_degrees()
}

/// Feeds all samples, calling `each(index, filter)` after every update.
pub(crate) fn run<F: OrientationFilter>(
    filter: &mut F,
    samples: &[Synth],
    use_mag: bool,
    mut each: impl FnMut(usize, &F),
) {
    let dt = (1.0 / RATE_HZ) as f32;
    for (i, s) in samples.iter().enumerate() {
        let dt_s = if i == 0 { 0.0 } else { dt };
        filter.update(s.gyro_rad_s, s.accel, use_mag.then_some(s.mag_ut), dt_s);
        each(i, filter);
    }
}

/// Largest error (total, heading, inclination) over samples from `from_s` on.
pub(crate) fn max_errors<F: OrientationFilter>(
    filter: &mut F,
    samples: &[Synth],
    use_mag: bool,
    from_s: f64,
) -> (f64, f64, f64) {
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    run(filter, samples, use_mag, |i, f| {
        if samples[i].t_s >= from_s {
            let q = if use_mag { f.quat_9d() } else { f.quat_6d() };
            let (t, h, inc) = errors_deg(q, samples[i].truth);
            worst = (worst.0.max(t), worst.1.max(h), worst.2.max(inc));
        }
    });
    worst
}

/// Convenience: f32 vector in degrees/s to rad/s.
pub(crate) fn deg_s(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z) * std::f64::consts::PI / 180.0
}

/// Unused-import guard for files that only need `Vec3`.
pub(crate) fn zero() -> Vec3 {
    Vec3::ZERO
}
