//! VQF-class orientation filter after Laidig & Seel 2023, "VQF: Highly Accurate IMU Orientation
//! Estimation with Bias Estimation and Magnetic Disturbance Rejection".
//!
//! Structure (paper, section 3): the gyroscope is integrated into a strapdown quaternion
//! (sensor → almost-inertial frame I); the accelerometer is rotated into I and low-pass filtered
//! there, and an inclination quaternion (I → E₆) turns the filtered vector to vertical; a
//! heading offset δ (E₆ → E) follows the magnetometer with disturbance detection and rejection;
//! a Kalman filter estimates the gyroscope bias from rest phases and from the inclination
//! corrections during motion.

use glam::{Mat3A, Quat, Vec3, Vec3A};
use serde::Deserialize;

use crate::filter::{rotation_to_up, usable};
use crate::lowpass::{Lp2Coeffs, Lp2Mat, Lp2Vec, lp1_gain};
use crate::{FilterKind, FusionError, OrientationFilter, Result};

const DEG: f32 = std::f32::consts::PI / 180.0;

/// Parameters of [`Vqf`]. Angles and rates are in degrees for readability in configuration files.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
// Independent on/off switches of the filter's mechanisms, set from configuration files.
#[allow(clippy::struct_excessive_bools)]
pub struct VqfParams {
    /// Time constant of the accelerometer low-pass in the almost-inertial frame, s (cut-off
    /// `√2 / (2π·τ)`). Larger trusts the gyroscope more.
    pub tau_acc_s: f32,
    /// Interval of the inclination correction, s: the accelerometer, rotated into the
    /// almost-inertial frame every sample, is averaged over this interval before it enters the
    /// low-pass (a box pre-filter, far above the low-pass cut-off) and the correction is applied
    /// (0 = every sample).
    pub acc_update_period_s: f32,
    /// Time constant of the magnetometer heading correction, s.
    pub tau_mag_s: f32,
    /// Optional latency compensation, s: when > 0 the outputs are predicted this far ahead with
    /// the current bias-corrected angular rate (for a sensor whose internal filters or transport
    /// delay are known). Off (0) by default; the filter state itself never uses it.
    pub output_lead_s: f32,
    /// Estimate gyroscope bias from the inclination corrections while moving.
    pub motion_bias_estimation: bool,
    /// Detect rest and estimate gyroscope bias from the resting gyroscope.
    pub rest_bias_estimation: bool,
    /// Detect magnetic disturbances and hold heading on the gyroscope through them.
    pub mag_disturbance_rejection: bool,
    /// Initial standard deviation of the bias estimate, °/s.
    pub bias_sigma_init_deg_s: f32,
    /// Time for the bias uncertainty to grow by 0.1 °/s without measurements, s.
    pub bias_forgetting_time_s: f32,
    /// Largest bias accepted per axis, °/s; also bounds innovations and the rest detector.
    pub bias_clip_deg_s: f32,
    /// Converged bias standard deviation from motion updates, °/s (smaller converges faster).
    pub bias_sigma_motion_deg_s: f32,
    /// Interval between bias Kalman updates, s; measurements in between are averaged (the bias
    /// changes slowly, so this only saves computation).
    pub bias_update_period_s: f32,
    /// Weight of the pseudo-measurement pulling the unobservable vertical bias to zero.
    pub bias_vertical_forgetting_factor: f32,
    /// Converged bias standard deviation from rest updates, °/s.
    pub bias_sigma_rest_deg_s: f32,
    /// Estimate each gyroscope axis's scale error alongside the bias from the inclination
    /// corrections while moving, once a bias has been measured at rest (an addition to the
    /// paper; needs `motion_bias_estimation`).
    pub gyro_scale_estimation: bool,
    /// Initial standard deviation of the scale-error estimate, % of the rate.
    pub scale_sigma_init_pct: f32,
    /// Time for the scale-error uncertainty to grow by 0.1 % without measurements, s.
    pub scale_forgetting_time_s: f32,
    /// Largest scale error accepted per axis, % of the rate.
    pub scale_clip_pct: f32,
    /// How long the sensor must look still before it counts as resting, s.
    pub rest_min_time_s: f32,
    /// Time constant of the rest detector's low-pass filters, s.
    pub rest_filter_tau_s: f32,
    /// Rest threshold on the gyroscope deviation from its low-pass, °/s.
    pub rest_threshold_gyro_deg_s: f32,
    /// Rest threshold on the accelerometer deviation from its low-pass, in units of gravity.
    pub rest_threshold_accel_g: f32,
    /// Time constant smoothing field norm and dip before disturbance detection, s.
    pub mag_current_tau_s: f32,
    /// Time constant with which the reference field norm and dip follow the undisturbed field, s.
    pub mag_ref_tau_s: f32,
    /// Relative field-norm deviation from the reference that counts as disturbed.
    pub mag_norm_threshold: f32,
    /// Dip-angle deviation from the reference that counts as disturbed, °.
    pub mag_dip_threshold_deg: f32,
    /// Time a different but steady field must persist (while moving) to become the reference, s.
    pub mag_new_time_s: f32,
    /// The same for the very first reference, s.
    pub mag_new_first_time_s: f32,
    /// Angular rate below which time does not count towards accepting a new field, °/s.
    pub mag_new_min_gyro_deg_s: f32,
    /// Time within the thresholds before the field counts as undisturbed again, s.
    pub mag_min_undisturbed_time_s: f32,
    /// Longest disturbance during which heading corrections are fully suspended, s.
    pub mag_max_rejection_time_s: f32,
    /// Slow-down of the heading correction once a disturbance outlasts the rejection time.
    pub mag_rejection_factor: f32,
    /// Interval between magnetometer updates (heading correction and disturbance detection), s;
    /// the latest sample is used each time (0 = every sample). Heading changes only on the scale
    /// of `tau_mag_s` and disturbances are judged over tenths of seconds, so a few tens of
    /// milliseconds lose nothing but computation.
    pub mag_update_period_s: f32,
    /// Estimate the sensor's offset from the centre of rotation and remove the centripetal
    /// acceleration it causes before the inclination correction.
    pub lever_arm_estimation: bool,
    /// Memory of the lever-arm estimate (time constant of its forgetting), s.
    pub lever_arm_tau_s: f32,
    /// Largest lever arm accepted, m (assuming the accelerometer is in m/s² or g).
    pub lever_arm_max_m: f32,
}

impl Default for VqfParams {
    fn default() -> Self {
        Self {
            tau_acc_s: 3.0,
            acc_update_period_s: 0.01,
            tau_mag_s: 20.0,
            output_lead_s: 0.0,
            motion_bias_estimation: true,
            rest_bias_estimation: true,
            mag_disturbance_rejection: true,
            bias_sigma_init_deg_s: 0.5,
            bias_forgetting_time_s: 100.0,
            bias_clip_deg_s: 2.0,
            bias_sigma_motion_deg_s: 0.1,
            bias_update_period_s: 0.04,
            bias_vertical_forgetting_factor: 1e-4,
            bias_sigma_rest_deg_s: 0.01,
            gyro_scale_estimation: true,
            scale_sigma_init_pct: 1.0,
            scale_forgetting_time_s: 100.0,
            scale_clip_pct: 5.0,
            rest_min_time_s: 1.5,
            rest_filter_tau_s: 0.5,
            rest_threshold_gyro_deg_s: 2.0,
            rest_threshold_accel_g: 0.05,
            mag_current_tau_s: 0.05,
            mag_ref_tau_s: 20.0,
            mag_norm_threshold: 0.1,
            mag_dip_threshold_deg: 10.0,
            mag_new_time_s: 20.0,
            mag_new_first_time_s: 5.0,
            mag_new_min_gyro_deg_s: 20.0,
            mag_min_undisturbed_time_s: 0.5,
            mag_max_rejection_time_s: 60.0,
            mag_rejection_factor: 2.0,
            mag_update_period_s: 0.02,
            lever_arm_estimation: false,
            lever_arm_tau_s: 20.0,
            lever_arm_max_m: 0.5,
        }
    }
}

impl VqfParams {
    /// Whether the scale error is estimated (it needs the motion bias updates).
    fn scale_estimated(&self) -> bool {
        self.gyro_scale_estimation && self.motion_bias_estimation
    }

    /// Initial variance of the scale-error estimate; zero (the scale stays 0) when it is not
    /// estimated.
    fn scale_prior_variance(&self) -> f32 {
        if self.scale_estimated() {
            (self.scale_sigma_init_pct * 0.01).powi(2)
        } else {
            0.0
        }
    }

    fn validate(&self) -> Result<()> {
        let positive = [
            ("tau_mag_s", self.tau_mag_s),
            ("bias_sigma_init_deg_s", self.bias_sigma_init_deg_s),
            ("bias_forgetting_time_s", self.bias_forgetting_time_s),
            ("bias_clip_deg_s", self.bias_clip_deg_s),
            ("bias_sigma_motion_deg_s", self.bias_sigma_motion_deg_s),
            (
                "bias_vertical_forgetting_factor",
                self.bias_vertical_forgetting_factor,
            ),
            ("bias_sigma_rest_deg_s", self.bias_sigma_rest_deg_s),
            ("scale_forgetting_time_s", self.scale_forgetting_time_s),
            ("scale_sigma_init_pct", self.scale_sigma_init_pct),
            ("scale_clip_pct", self.scale_clip_pct),
            ("mag_norm_threshold", self.mag_norm_threshold),
            ("mag_dip_threshold_deg", self.mag_dip_threshold_deg),
            ("mag_rejection_factor", self.mag_rejection_factor),
            ("lever_arm_tau_s", self.lever_arm_tau_s),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(FusionError::InvalidParameter {
                    name,
                    reason: "must be finite and > 0",
                });
            }
        }
        let non_negative = [
            ("tau_acc_s", self.tau_acc_s),
            ("acc_update_period_s", self.acc_update_period_s),
            ("output_lead_s", self.output_lead_s),
            ("rest_min_time_s", self.rest_min_time_s),
            ("bias_update_period_s", self.bias_update_period_s),
            ("rest_filter_tau_s", self.rest_filter_tau_s),
            ("rest_threshold_gyro_deg_s", self.rest_threshold_gyro_deg_s),
            ("rest_threshold_accel_g", self.rest_threshold_accel_g),
            ("mag_current_tau_s", self.mag_current_tau_s),
            ("mag_ref_tau_s", self.mag_ref_tau_s),
            ("mag_new_time_s", self.mag_new_time_s),
            ("mag_new_first_time_s", self.mag_new_first_time_s),
            ("mag_new_min_gyro_deg_s", self.mag_new_min_gyro_deg_s),
            (
                "mag_min_undisturbed_time_s",
                self.mag_min_undisturbed_time_s,
            ),
            ("mag_max_rejection_time_s", self.mag_max_rejection_time_s),
            ("mag_update_period_s", self.mag_update_period_s),
            ("lever_arm_max_m", self.lever_arm_max_m),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FusionError::InvalidParameter {
                    name,
                    reason: "must be finite and ≥ 0",
                });
            }
        }
        Ok(())
    }
}

/// Coefficients derived from the parameters and the sample time; recomputed when dt changes.
#[derive(Debug, Clone, Copy)]
struct Coeffs {
    dt_s: f32,
    /// Samples averaged per inclination correction, and the low-pass for that interval.
    acc_every: u32,
    acc_lp: Lp2Coeffs,
    rest_lp: Lp2Coeffs,
    k_gravity: f32,
    /// Bias random-walk variance added per second, (rad/s)²/s.
    bias_q_per_s: f32,
    /// Scale-error random-walk variance added per second, 1/s.
    scale_q_per_s: f32,
    /// Per-sample measurement variances, (rad/s)².
    r_rest: f32,
    r_motion: f32,
    r_vertical: f32,
}

impl Coeffs {
    // The sample count is a small positive ratio of two times.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    fn new(p: &VqfParams, dt_s: f32) -> Self {
        let acc_every = if dt_s > 0.0 {
            (p.acc_update_period_s / dt_s).round().clamp(1.0, 1000.0) as u32
        } else {
            1
        };
        // Random walk reaching 0.1 °/s after the forgetting time.
        let bias_q = (0.1 * DEG).powi(2) * dt_s / p.bias_forgetting_time_s;
        // With variance q added and a measurement of variance r every sample, the steady-state
        // variance is ≈ √(q·r); choose r so that it equals σ².
        let r_for = |sigma_deg_s: f32| (sigma_deg_s * DEG).powi(4) / bias_q;
        let r_motion = r_for(p.bias_sigma_motion_deg_s);
        Self {
            dt_s,
            acc_every,
            acc_lp: Lp2Coeffs::new(p.tau_acc_s, dt_s * acc_every as f32),
            rest_lp: Lp2Coeffs::new(p.rest_filter_tau_s, dt_s),
            k_gravity: lp1_gain(10.0, dt_s),
            bias_q_per_s: bias_q / dt_s,
            scale_q_per_s: 1e-6 / p.scale_forgetting_time_s,
            r_rest: r_for(p.bias_sigma_rest_deg_s),
            r_motion,
            r_vertical: r_motion / p.bias_vertical_forgetting_factor,
        }
    }
}

/// Gains of the magnetometer update for the time between two such updates.
#[derive(Debug, Clone, Copy)]
struct MagCoeffs {
    dt_s: f32,
    k_mag: f32,
    k_mag_current: f32,
    k_mag_ref: f32,
    /// Sine and cosine of the dip threshold.
    dip_th_sin: f32,
    dip_th_cos: f32,
}

impl MagCoeffs {
    fn new(p: &VqfParams, dt_s: f32) -> Self {
        Self {
            dt_s,
            k_mag: lp1_gain(p.tau_mag_s, dt_s),
            k_mag_current: lp1_gain(p.mag_current_tau_s, dt_s),
            k_mag_ref: lp1_gain(p.mag_ref_tau_s, dt_s),
            dip_th_sin: (p.mag_dip_threshold_deg * DEG).sin(),
            dip_th_cos: (p.mag_dip_threshold_deg * DEG).cos(),
        }
    }
}

/// Bias measurements gathered between two Kalman updates.
#[derive(Debug, Clone, Copy)]
struct BiasAccum {
    time_s: f32,
    /// Sum of inclination-correction angles (E₆) and their time, over moving samples.
    corr_sum: Vec3A,
    motion_time_s: f32,
    motion_n: u32,
    rest_z: Vec3A,
    rest_n: u32,
    /// Sum of `R(q_gyr)·diag(ω)` over the samples (the drift per unit scale error), and their
    /// count; gathered only with scale estimation.
    scale_sum: Mat3A,
    scale_n: u32,
}

/// Online least-squares estimate of the lever arm `r` (sensor position relative to a point that
/// stays still while the body rotates, sensor frame): the accelerometer then reads
/// `g + α×r + ω×(ω×r)`. The centripetal part has a non-zero mean in the almost-inertial frame
/// under back-and-forth rotation (the tangential part integrates to a velocity change and
/// averages out), so it is removed before the gravity low-pass.
#[derive(Debug, Clone, Copy)]
struct LeverArm {
    prev_gyro: Vec3A,
    /// Normal equations `Σ MᵀM`, `Σ Mᵀy` since the last solve, `M = [ω×]² + [α×]`.
    sum_mtm: Mat3A,
    sum_mty: Vec3A,
    n: u32,
    /// Sample counter: only every `LEVER_EVERY`-th sample enters the normal equations.
    phase: u32,
    /// Exponentially forgotten normal equations and their sample weight.
    mtm: Mat3A,
    mty: Vec3A,
    weight: f32,
    /// Estimate, in accelerometer units · s².
    r: Vec3A,
}

impl Default for LeverArm {
    fn default() -> Self {
        Self {
            prev_gyro: Vec3A::ZERO,
            sum_mtm: Mat3A::ZERO,
            sum_mty: Vec3A::ZERO,
            n: 0,
            phase: 0,
            mtm: Mat3A::ZERO,
            mty: Vec3A::ZERO,
            weight: 0.0,
            r: Vec3A::ZERO,
        }
    }
}

/// Weight of the prior `r = 0`, (rad/s)⁴ per sample: rotations well below 1 rad/s identify no
/// lever arm.
const LEVER_PRIOR: f32 = 0.05;

/// The lever arm changes slowly: every fourth sample is plenty for its normal equations.
const LEVER_EVERY: u32 = 4;

impl LeverArm {
    /// Gathers one sample and returns the accelerometer without the centripetal term of the
    /// current estimate. `q6` is the previous orientation, `g2` the squared gravity.
    #[inline]
    fn compensate(&mut self, gyro: Vec3A, accel: Vec3A, q6: Quat, g2: f32, dt_s: f32) -> Vec3A {
        let alpha = (gyro - self.prev_gyro) * (1.0 / dt_s);
        self.prev_gyro = gyro;
        let w2 = gyro.length_squared();
        // [ω×]² = ωωᵀ − |ω|²·I, plus the skew matrix of α.
        let m = Mat3A::from_cols(
            gyro * gyro.x + Vec3A::new(-w2, alpha.z, -alpha.y),
            gyro * gyro.y + Vec3A::new(-alpha.z, -w2, alpha.x),
            gyro * gyro.z + Vec3A::new(alpha.y, -alpha.x, -w2),
        );
        self.phase += 1;
        if self.phase >= LEVER_EVERY {
            self.phase = 0;
            let g_s = q6.conjugate() * Vec3A::new(0.0, 0.0, g2.sqrt());
            let y = accel - g_s;
            let mt = m.transpose();
            self.sum_mtm += mt * m;
            self.sum_mty += mt * y;
            self.n += 1;
        }
        accel - m * self.r
    }

    /// Folds the gathered samples in with forgetting gain `k` and solves for the lever arm.
    fn solve(&mut self, k: f32, max: f32) {
        let keep = 1.0 - k;
        #[allow(clippy::cast_precision_loss)] // sample counts per period are small
        let n = self.n as f32;
        self.mtm = self.mtm * keep + self.sum_mtm;
        self.mty = self.mty * keep + self.sum_mty;
        self.weight = self.weight * keep + n;
        self.sum_mtm = Mat3A::ZERO;
        self.sum_mty = Vec3A::ZERO;
        self.n = 0;
        let a = self.mtm + Mat3A::from_diagonal(Vec3::splat(LEVER_PRIOR * self.weight.max(1.0)));
        let det = a.determinant();
        if !(det.is_finite() && det > 0.0) {
            return;
        }
        let r = a.inverse() * self.mty;
        self.r = if r.is_finite() {
            r.clamp_length_max(max)
        } else {
            Vec3A::ZERO
        };
    }
}

/// Accelerometer samples (in I) gathered for the next inclination correction.
#[derive(Debug, Clone, Copy)]
struct AccAccum {
    sum: Vec3A,
    n: u32,
    time_s: f32,
}

impl Default for AccAccum {
    fn default() -> Self {
        Self {
            sum: Vec3A::ZERO,
            n: 0,
            time_s: 0.0,
        }
    }
}

impl Default for BiasAccum {
    fn default() -> Self {
        Self {
            time_s: 0.0,
            corr_sum: Vec3A::ZERO,
            motion_time_s: 0.0,
            motion_n: 0,
            rest_z: Vec3A::ZERO,
            rest_n: 0,
            scale_sum: Mat3A::ZERO,
            scale_n: 0,
        }
    }
}

/// Magnetic disturbance detection state.
#[derive(Debug, Clone, Copy, Default)]
struct MagState {
    /// Smoothed current field norm and sine of the dip.
    norm: f32,
    dip: f32,
    /// Reference (undisturbed) norm and dip sine; norm 0 = no reference yet.
    ref_norm: f32,
    ref_dip: f32,
    undisturbed: bool,
    undisturbed_time_s: f32,
    rejection_time_s: f32,
    /// Candidate for a new reference field.
    cand_norm: f32,
    cand_dip: f32,
    cand_time_s: f32,
    /// Heading updates since initialisation, for the fast start.
    n_updates: u32,
    initialised: bool,
}

impl MagState {
    /// Disturbance detection and rejection for the current smoothed norm and dip: returns the
    /// heading-correction gain for this sample (0 while a disturbance is rejected).
    fn heading_gain(&mut self, gyro: Vec3A, c: &MagCoeffs, p: &VqfParams) -> f32 {
        let ms = self;
        let dt = c.dt_s;
        let (sin_th, cos_th) = (c.dip_th_sin, c.dip_th_cos);
        let close = |rn: f32, rd: f32| {
            if rn <= 0.0 || (ms.norm - rn).abs() >= p.mag_norm_threshold * rn {
                return false;
            }
            // sin(asin(rd) ± θ), saturating where asin(rd) ± θ leaves [−90°, 90°].
            let cr = (1.0 - rd * rd).max(0.0).sqrt();
            let hi = if rd > cos_th {
                1.0
            } else {
                rd * cos_th + cr * sin_th
            };
            let lo = if rd < -cos_th {
                -1.0
            } else {
                rd * cos_th - cr * sin_th
            };
            ms.dip > lo && ms.dip < hi
        };
        if close(ms.ref_norm, ms.ref_dip) {
            ms.undisturbed_time_s += dt;
            if ms.undisturbed_time_s >= p.mag_min_undisturbed_time_s {
                ms.undisturbed = true;
            }
            if ms.undisturbed {
                ms.ref_norm += c.k_mag_ref * (ms.norm - ms.ref_norm);
                ms.ref_dip += c.k_mag_ref * (ms.dip - ms.ref_dip);
            }
        } else {
            ms.undisturbed_time_s = 0.0;
            ms.undisturbed = false;
        }
        if ms.undisturbed {
            ms.rejection_time_s = (ms.rejection_time_s - dt * p.mag_rejection_factor).max(0.0);
        } else {
            ms.rejection_time_s += dt;
            // A steady other field, seen long enough while moving, becomes the reference.
            let first = ms.ref_norm <= 0.0;
            if close(ms.cand_norm, ms.cand_dip) {
                if first || gyro.length() >= p.mag_new_min_gyro_deg_s * DEG {
                    ms.cand_time_s += dt;
                }
                ms.cand_norm += c.k_mag_ref * (ms.norm - ms.cand_norm);
                ms.cand_dip += c.k_mag_ref * (ms.dip - ms.cand_dip);
            } else {
                ms.cand_norm = ms.norm;
                ms.cand_dip = ms.dip;
                ms.cand_time_s = 0.0;
            }
            let needed = if first {
                p.mag_new_first_time_s
            } else {
                p.mag_new_time_s
            };
            if ms.cand_time_s >= needed {
                ms.ref_norm = ms.cand_norm;
                ms.ref_dip = ms.cand_dip;
                ms.undisturbed = true;
                ms.undisturbed_time_s = p.mag_min_undisturbed_time_s;
                ms.rejection_time_s = 0.0;
                ms.cand_time_s = 0.0;
            }
        }
        if ms.undisturbed || ms.ref_norm <= 0.0 {
            c.k_mag
        } else if ms.rejection_time_s > p.mag_max_rejection_time_s {
            c.k_mag / p.mag_rejection_factor
        } else {
            0.0
        }
    }
}

/// VQF-class filter state (see the module documentation).
#[derive(Debug, Clone)]
pub struct Vqf {
    params: VqfParams,
    c: Coeffs,
    initialised: bool,
    /// Sensor → almost-inertial frame I.
    q_gyr: Quat,
    /// I → E₆, inclination only.
    q_acc: Quat,
    /// Heading E₆ → E, rad.
    delta: f32,
    acc_lp: Lp2Vec,
    bias: Vec3A,
    /// Scale error per gyroscope axis (fraction of the rate): the gyroscope reads
    /// `(1 + s)·ω + b`.
    scale: Vec3A,
    /// `1 / (1 + s)` per axis, the factor that turns `g − b` into the rate.
    rate_factor: Vec3A,
    /// Whether motion updates may move the scale error: only once a bias has been measured at
    /// rest (or rest detection is off), since at near-constant rates bias and scale look alike.
    scale_observable: bool,
    /// Covariance of `[b; s]` in blocks: `P_bb`, `P_bs`, `P_ss`.
    bias_p: Mat3A,
    bias_scale_p: Mat3A,
    scale_p: Mat3A,
    /// Low-passed `R(q_gyr)`, `R(q_gyr)·diag(ω)` and the applied correction `R·(b + s∘ω)`,
    /// delayed like the accelerometer.
    motion_r_lp: Lp2Mat,
    motion_m_lp: Lp2Mat,
    motion_r_bias_lp: Lp2Vec,
    /// Coefficients of those low-passes, run once per bias update period, and that period.
    motion_lp: Lp2Coeffs,
    motion_lp_dt_s: f32,
    rest_gyro_lp: Lp2Vec,
    rest_acc_lp: Lp2Vec,
    rest_time_s: f32,
    rest: bool,
    /// Low-passed squared accelerometer norm of near-gravity samples.
    gravity_sq: f32,
    mag: MagState,
    acc_accum: AccAccum,
    /// Gains for the current interval between magnetometer updates.
    mc: MagCoeffs,
    /// Time since the last magnetometer update, s.
    mag_elapsed_s: f32,
    /// `q_acc ⊗ q_gyr`, the 6D orientation after the last sample (without lead).
    q6: Quat,
    accum: BiasAccum,
    lever: LeverArm,
    /// Heading rotation E₆ → E for δ.
    q_heading: Quat,
    /// Output prediction `exp(ω·lead)` applied on the sensor side.
    q_lead: Quat,
}

impl Default for Vqf {
    fn default() -> Self {
        Self::with_params(VqfParams::default())
    }
}

impl Vqf {
    /// A filter with `params`.
    pub fn new(params: VqfParams) -> Result<Self> {
        params.validate()?;
        Ok(Self::with_params(params))
    }

    fn with_params(params: VqfParams) -> Self {
        let c = Coeffs::new(&params, 0.01);
        let mc = MagCoeffs::new(&params, 0.02);
        let p0 = (params.bias_sigma_init_deg_s * DEG).powi(2);
        let s0 = params.scale_prior_variance();
        let scale_observable = !params.rest_bias_estimation;
        Self {
            params,
            c,
            initialised: false,
            q_gyr: Quat::IDENTITY,
            q_acc: Quat::IDENTITY,
            delta: 0.0,
            acc_lp: Lp2Vec::new(Vec3A::ZERO),
            bias: Vec3A::ZERO,
            scale: Vec3A::ZERO,
            rate_factor: Vec3A::ONE,
            scale_observable,
            bias_p: Mat3A::from_diagonal(Vec3::splat(p0)),
            bias_scale_p: Mat3A::ZERO,
            scale_p: Mat3A::from_diagonal(Vec3::splat(s0)),
            motion_r_lp: Lp2Mat::new(Mat3A::IDENTITY),
            motion_m_lp: Lp2Mat::new(Mat3A::ZERO),
            motion_r_bias_lp: Lp2Vec::new(Vec3A::ZERO),
            motion_lp: Lp2Coeffs::new(0.0, 0.0),
            motion_lp_dt_s: 0.0,
            rest_gyro_lp: Lp2Vec::new(Vec3A::ZERO),
            rest_acc_lp: Lp2Vec::new(Vec3A::ZERO),
            rest_time_s: 0.0,
            rest: false,
            gravity_sq: 1.0,
            mag: MagState::default(),
            acc_accum: AccAccum::default(),
            mc,
            mag_elapsed_s: 0.0,
            q6: Quat::IDENTITY,
            q_lead: Quat::IDENTITY,
            accum: BiasAccum::default(),
            lever: LeverArm::default(),
            q_heading: Quat::IDENTITY,
        }
    }

    /// The parameters in use.
    #[must_use]
    pub fn params(&self) -> &VqfParams {
        &self.params
    }

    /// Whether the sensor is currently detected as resting.
    #[must_use]
    pub fn rest_detected(&self) -> bool {
        self.rest
    }

    /// Whether the magnetic field is currently regarded as disturbed.
    #[must_use]
    pub fn mag_disturbed(&self) -> bool {
        self.mag.initialised && !self.mag.undisturbed
    }

    /// Standard deviation of the bias estimate (largest axis), rad/s.
    #[must_use]
    pub fn gyro_bias_sigma_rad_s(&self) -> f32 {
        let d = Vec3::new(
            self.bias_p.x_axis.x,
            self.bias_p.y_axis.y,
            self.bias_p.z_axis.z,
        );
        d.max_element().max(0.0).sqrt()
    }

    /// Estimated scale error of each gyroscope axis, as a fraction of the rate (the gyroscope
    /// reads `(1 + s)·ω + b`); zero unless `gyro_scale_estimation` is on.
    #[must_use]
    pub fn gyro_scale_error(&self) -> Vec3 {
        self.scale.into()
    }

    /// Heading offset between the 6D and the 9D earth frame, rad.
    #[must_use]
    pub fn heading_offset_rad(&self) -> f32 {
        self.delta
    }

    fn initialise(&mut self, accel: Vec3A, gyro: Vec3A) {
        let p0 = (self.params.bias_sigma_init_deg_s * DEG).powi(2);
        let s0 = self.params.scale_prior_variance();
        self.q_gyr = Quat::IDENTITY;
        self.q_acc = rotation_to_up(Vec3::from(accel.normalize()));
        self.delta = 0.0;
        self.acc_lp = Lp2Vec::new(accel);
        self.bias = Vec3A::ZERO;
        self.scale = Vec3A::ZERO;
        self.rate_factor = Vec3A::ONE;
        self.scale_observable = !self.params.rest_bias_estimation;
        self.bias_p = Mat3A::from_diagonal(Vec3::splat(p0));
        self.bias_scale_p = Mat3A::ZERO;
        self.scale_p = Mat3A::from_diagonal(Vec3::splat(s0));
        self.motion_r_lp = Lp2Mat::new(Mat3A::IDENTITY);
        self.motion_m_lp = Lp2Mat::new(Mat3A::ZERO);
        self.motion_r_bias_lp = Lp2Vec::new(Vec3A::ZERO);
        self.rest_gyro_lp = Lp2Vec::new(gyro);
        self.rest_acc_lp = Lp2Vec::new(accel);
        self.rest_time_s = 0.0;
        self.rest = false;
        self.gravity_sq = accel.length_squared();
        self.mag = MagState::default();
        self.mag_elapsed_s = 0.0;
        self.acc_accum = AccAccum::default();
        self.q6 = self.q_acc;
        self.accum = BiasAccum::default();
        self.lever = LeverArm {
            prev_gyro: gyro,
            ..LeverArm::default()
        };
        self.q_heading = Quat::IDENTITY;
        self.q_lead = Quat::IDENTITY;
        self.initialised = true;
    }

    /// Kalman measurement update of bias and scale error: `z = H_b·b + H_s·s + noise(r)`. With
    /// the scale not estimated its covariance blocks are zero and this is the bias-only update.
    #[inline]
    // Kalman-filter notation (P, H, z, r, K) and its covariance blocks P_bb, P_bs, P_ss.
    #[allow(clippy::many_single_char_names, clippy::similar_names)]
    fn bias_update(&mut self, h_b: Mat3A, h_s: Mat3A, z: Vec3A, r: Vec3) {
        let clip = self.params.bias_clip_deg_s * DEG;
        let clip_s = self.params.scale_clip_pct * 0.01;
        let (p_bb, p_bs, p_ss) = (self.bias_p, self.bias_scale_p, self.scale_p);
        // P·Hᵀ in blocks: the bias rows a, the scale rows c.
        let a = p_bb * h_b.transpose() + p_bs * h_s.transpose();
        let c = p_bs.transpose() * h_b.transpose() + p_ss * h_s.transpose();
        let s = h_b * a + h_s * c + Mat3A::from_diagonal(r);
        let det = s.determinant();
        if !(det.is_finite() && det > 0.0) {
            return;
        }
        let s_inv = s.inverse();
        let (k_b, k_s) = (a * s_inv, c * s_inv);
        let innovation =
            (z - h_b * self.bias - h_s * self.scale).clamp(Vec3A::splat(-clip), Vec3A::splat(clip));
        self.bias = (self.bias + k_b * innovation).clamp(Vec3A::splat(-clip), Vec3A::splat(clip));
        self.scale =
            (self.scale + k_s * innovation).clamp(Vec3A::splat(-clip_s), Vec3A::splat(clip_s));
        self.rate_factor = (Vec3A::ONE + self.scale).recip();
        let p_bb = p_bb - k_b * a.transpose();
        let p_ss = p_ss - k_s * c.transpose();
        // Keep P symmetric against f32 round-off.
        self.bias_p = (p_bb + p_bb.transpose()) * 0.5;
        self.bias_scale_p = p_bs - k_b * c.transpose();
        self.scale_p = (p_ss + p_ss.transpose()) * 0.5;
    }

    fn update_rest_detection(&mut self, gyro: Vec3A, accel: Vec3A) {
        let c = &self.c;
        let p = &self.params;
        let gyro_lp = self.rest_gyro_lp.update(&c.rest_lp, gyro);
        let acc_lp = self.rest_acc_lp.update(&c.rest_lp, accel);
        let th_gyr = p.rest_threshold_gyro_deg_s * DEG;
        let th_acc = p.rest_threshold_accel_g;
        let still = (gyro - gyro_lp).length_squared() < th_gyr * th_gyr
            && (accel - acc_lp).length_squared() < th_acc * th_acc * self.gravity_sq
            && gyro_lp.abs().max_element() < p.bias_clip_deg_s * DEG;
        if still {
            self.rest_time_s += c.dt_s;
            self.rest = self.rest_time_s >= p.rest_min_time_s;
        } else {
            self.rest_time_s = 0.0;
            self.rest = false;
        }
    }

    /// Magnetometer update for the field `mag` after `dt_s` since the previous one.
    fn update_mag(&mut self, mag: Vec3A, gyro: Vec3A, dt_s: f32) {
        if (dt_s - self.mc.dt_s).abs() > 0.02 * self.mc.dt_s {
            self.mc = MagCoeffs::new(&self.params, dt_s);
        }
        let m_e = self.q6 * mag;
        let norm = m_e.length();
        // Dip is kept as its sine; thresholds are mapped into that domain (asin is monotonic).
        let dip = (m_e.z / norm).clamp(-1.0, 1.0);
        let c = self.mc;
        let p = &self.params;
        let ms = &mut self.mag;
        if ms.initialised {
            ms.norm += c.k_mag_current * (norm - ms.norm);
            ms.dip += c.k_mag_current * (dip - ms.dip);
        } else {
            *ms = MagState {
                norm,
                dip,
                initialised: true,
                ..MagState::default()
            };
        }

        let k = if p.mag_disturbance_rejection {
            ms.heading_gain(gyro, &c, p)
        } else {
            c.k_mag
        };
        if k <= 0.0 || m_e.x * m_e.x + m_e.y * m_e.y < 1e-6 * norm * norm {
            return;
        }
        // Fast start: average the first headings, then settle to the time constant.
        ms.n_updates = ms.n_updates.saturating_add(1);
        #[allow(clippy::cast_precision_loss)] // only compared against k, ≤ 1
        let k = k.max(1.0 / ms.n_updates as f32);
        // Heading error of the field in the current 9D frame: rotate by δ (cos, sin of δ from the
        // cached half-angle quaternion) and measure its angle from north.
        let (hz, hw) = (self.q_heading.z, self.q_heading.w);
        let (cd, sd) = (1.0 - 2.0 * hz * hz, 2.0 * hz * hw);
        let err = atan2_fast(cd * m_e.x - sd * m_e.y, sd * m_e.x + cd * m_e.y);
        let step = k * err;
        self.delta = wrap_pi(self.delta + step);
        self.q_heading = if step.abs() < 0.2 {
            let h = 0.5 * step;
            let dq = Quat::from_xyzw(0.0, 0.0, h * (1.0 - h * h / 6.0), 1.0 - h * h / 2.0);
            renormalize(dq * self.q_heading)
        } else {
            Quat::from_rotation_z(self.delta)
        };
    }

    /// Applies the gathered bias measurements once per update period.
    // Kalman-filter notation (q, r, z).
    #[allow(clippy::many_single_char_names)]
    fn flush_bias(&mut self) {
        let a = self.accum;
        if a.time_s < self.params.bias_update_period_s {
            return;
        }
        self.accum = BiasAccum::default();
        if self.params.lever_arm_estimation {
            let p = &self.params;
            // Lengths scale with the accelerometer unit: 9.81 m/s² of gravity ↔ `gravity` units.
            let max = p.lever_arm_max_m / 9.81 * self.gravity_sq.sqrt();
            self.lever.solve(lp1_gain(p.lever_arm_tau_s, a.time_s), max);
        }
        let q = self.c.bias_q_per_s * a.time_s;
        self.bias_p.x_axis.x += q;
        self.bias_p.y_axis.y += q;
        self.bias_p.z_axis.z += q;
        let estimate_scale = self.params.scale_estimated();
        if estimate_scale {
            let q_s = self.c.scale_q_per_s * a.time_s;
            self.scale_p.x_axis.x += q_s;
            self.scale_p.y_axis.y += q_s;
            self.scale_p.z_axis.z += q_s;
        }
        let c = self.c;
        // n averaged samples weigh like n single ones.
        #[allow(clippy::cast_precision_loss)] // sample counts per period are small
        if self.params.motion_bias_estimation {
            // R(q_gyr) and R·b̂ are low-passed like the accelerometer, but at the update rate:
            // their pass band is far below it.
            if (a.time_s - self.motion_lp_dt_s).abs() > 0.02 * a.time_s {
                self.motion_lp = Lp2Coeffs::new(self.params.tau_acc_s, a.time_s);
                self.motion_lp_dt_s = a.time_s;
            }
            let lp = self.motion_lp;
            let r_gyr = Mat3A::from_quat(self.q_gyr);
            let r_lp = self.motion_r_lp.update(&lp, r_gyr);
            // The correction applied over the period: R·b̂ + mean(R·diag(ω))·ŝ.
            let (m_lp, applied) = if estimate_scale && a.scale_n > 0 {
                #[allow(clippy::cast_precision_loss)] // sample counts per period are small
                let m = a.scale_sum * (1.0 / a.scale_n as f32);
                (
                    self.motion_m_lp.update(&lp, m),
                    r_gyr * self.bias + m * self.scale,
                )
            } else {
                (Mat3A::ZERO, r_gyr * self.bias)
            };
            let r_bias_lp = self.motion_r_bias_lp.update(&lp, applied);
            if a.motion_n > 0 {
                // The correction undoes the (low-passed) drift R·(b − b̂); adding back the
                // low-passed R·b̂ leaves a measurement of LP(R)·b in E₆. Its vertical component
                // is unobservable: a weak zero pseudo-measurement bounds it.
                let r_acc = Mat3A::from_quat(self.q_acc);
                let corr_rate = a.corr_sum / a.motion_time_s;
                let mut z = r_acc * r_bias_lp - corr_rate;
                z.z = 0.0;
                let inv_n = 1.0 / a.motion_n as f32;
                let r = Vec3::new(c.r_motion, c.r_motion, c.r_vertical) * inv_n;
                // The vertical pseudo-measurement is a prior on the bias alone.
                let mut h_s = if self.scale_observable {
                    r_acc * m_lp
                } else {
                    Mat3A::ZERO
                };
                h_s.x_axis.z = 0.0;
                h_s.y_axis.z = 0.0;
                h_s.z_axis.z = 0.0;
                self.bias_update(r_acc * r_lp, h_s, z, r);
            }
        }
        #[allow(clippy::cast_precision_loss)] // sample counts per period are small
        if a.rest_n > 0 {
            let inv_n = 1.0 / a.rest_n as f32;
            // At rest the rate is ~0: the scale error leaves no trace.
            self.bias_update(
                Mat3A::IDENTITY,
                Mat3A::ZERO,
                a.rest_z * inv_n,
                Vec3::splat(c.r_rest * inv_n),
            );
            self.scale_observable = true;
        }
    }
}

/// `q` scaled back to unit length by one Newton step for `1/|q|` around 1: for `|q|² = 1 + e` the
/// result is off by `O(e²)`. Products of unit quaternions drift by round-off only, so this keeps
/// them unit without a square root or a division.
#[inline]
fn renormalize(q: Quat) -> Quat {
    q * (1.5 - 0.5 * q.length_squared())
}

/// `a ⊗ b` for an `a` with zero z component (an inclination correction).
#[inline]
fn mul_inclination(a: Quat, b: Quat) -> Quat {
    Quat::from_xyzw(
        a.w * b.x + a.x * b.w + a.y * b.z,
        a.w * b.y + a.y * b.w - a.x * b.z,
        a.w * b.z + a.x * b.y - a.y * b.x,
        a.w * b.w - a.x * b.x - a.y * b.y,
    )
}

/// Inclination correction: the shortest rotation taking the direction of `v` (any length) onto
/// +z. Each sample corrects only the tiny change of the low-passed accelerometer, so a series in
/// the tilt θ (exact to `O(θ⁴)`, used below 0.01 rad) replaces the square roots of the exact form.
#[inline]
// Vector-component notation (v, x, y).
#[allow(clippy::many_single_char_names)]
fn correction_to_up(v: Vec3A) -> Quat {
    let h2 = v.x * v.x + v.y * v.y;
    if v.z > 0.0 && h2 < 1e-4 * v.z * v.z {
        // Exact: axis (v.y, −v.x)/|h|, angle θ with tan θ = |h|/v.z. With u = h/(2·v.z):
        // sin(θ/2)/|h| · |h| = |u|·(1 − 3θ²/8 + …) and cos(θ/2) = 1 − θ²/8 + …, θ² ≈ 4|u|².
        let s = 0.5 / v.z;
        let (x, y) = (v.y * s, -v.x * s);
        let u2 = x * x + y * y;
        let f = 1.0 - 1.5 * u2;
        Quat::from_xyzw(x * f, y * f, 0.0, 1.0 - 0.5 * u2)
    } else {
        let n2 = v.length_squared();
        if n2 > 0.0 && n2.is_finite() {
            rotation_to_up((v * (1.0 / n2.sqrt())).into())
        } else {
            Quat::IDENTITY
        }
    }
}

/// Rotation quaternion for the rotation vector `v` (rad); a series for the usual small steps.
#[inline]
fn exp_rotation(v: Vec3A) -> Quat {
    let t2 = v.length_squared();
    if t2 < 0.04 {
        // cos(θ/2) and sin(θ/2)/θ to θ⁴; the next terms are below 2e-9 for θ < 0.2.
        let w = 1.0 - t2 * (1.0 / 8.0) + t2 * t2 * (1.0 / 384.0);
        let s = 0.5 - t2 * (1.0 / 48.0) + t2 * t2 * (1.0 / 3840.0);
        Quat::from_xyzw(v.x * s, v.y * s, v.z * s, w)
    } else {
        Quat::from_scaled_axis(v.into())
    }
}

/// `y.atan2(x)` to within 2.5e-4 rad (0.015°), several times faster than the library call;
/// ample for an error that is low-passed over tens of seconds.
#[inline]
// Conventional atan2 argument names.
#[allow(clippy::many_single_char_names)]
fn atan2_fast(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    if hi <= 0.0 || !hi.is_finite() {
        return y.atan2(x);
    }
    let a = lo / hi;
    let s = a * a;
    // Minimax polynomial for atan on [0, 1].
    let mut r = ((-0.046_496_473 * s + 0.159_314_22) * s - 0.327_622_77) * s * a + a;
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 { -r } else { r }
}

/// Wraps an angle into [−π, π].
#[inline]
fn wrap_pi(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    if a > PI {
        a - TAU
    } else if a < -PI {
        a + TAU
    } else {
        a
    }
}

impl OrientationFilter for Vqf {
    fn update(&mut self, gyro_rad_s: Vec3, accel: Vec3, mag_ut: Option<Vec3>, dt_s: f32) {
        if !(dt_s >= 0.0 && gyro_rad_s.is_finite()) {
            return;
        }
        let gyro = Vec3A::from(gyro_rad_s);
        let accel_ok = usable(accel);
        let accel = Vec3A::from(accel);
        if !self.initialised {
            if !accel_ok {
                return;
            }
            self.initialise(accel, gyro);
        }
        let mag = mag_ut.filter(|m| usable(*m)).map(Vec3A::from);
        if dt_s == 0.0 {
            // Initialisation-only sample: no time has passed, only the heading can be set.
            if let Some(m) = mag {
                let dt_mag = self.mc.dt_s;
                self.update_mag(m, gyro, dt_mag);
            }
            return;
        }
        if (dt_s - self.c.dt_s).abs() > 0.02 * self.c.dt_s {
            self.c = Coeffs::new(&self.params, dt_s);
        }

        // Strapdown integration of the bias-corrected rate (right-multiplied: body rates).
        // The gyroscope reads (1 + s)·ω + b: at rest (g = b) the rate is exactly zero.
        let omega = (gyro - self.bias) * self.rate_factor;
        if self.params.scale_estimated() {
            let r = Mat3A::from_quat(self.q_gyr);
            let a = &mut self.accum;
            a.scale_sum +=
                Mat3A::from_cols(r.x_axis * omega.x, r.y_axis * omega.y, r.z_axis * omega.z);
            a.scale_n += 1;
        }
        self.q_gyr = renormalize(self.q_gyr * exp_rotation(omega * dt_s));
        if self.params.output_lead_s > 0.0 {
            // The lead angle is tiny: first order, normalised, is exact to ~θ³.
            let h = omega * (0.5 * self.params.output_lead_s);
            self.q_lead = Quat::from_xyzw(h.x, h.y, h.z, 1.0).normalize();
        }
        self.accum.time_s += dt_s;

        if accel_ok {
            let c = self.c;
            if self.params.rest_bias_estimation {
                self.update_rest_detection(gyro, accel);
            }
            // Only samples within ±10 % of gravity refine its (squared) magnitude; units are free.
            let n2 = accel.length_squared();
            let g2 = self.gravity_sq;
            if n2 > 0.81 * g2 && n2 < 1.21 * g2 {
                self.gravity_sq += c.k_gravity * (n2 - g2);
            }

            // Inclination: low-pass in I, then turn the filtered vector to vertical in E₆.
            // The box average over acc_every samples is the low-pass input at that rate.
            let accel_i = if self.params.lever_arm_estimation {
                self.lever.compensate(gyro, accel, self.q6, g2, dt_s)
            } else {
                accel
            };
            let aa = &mut self.acc_accum;
            aa.sum += self.q_gyr * accel_i;
            aa.n += 1;
            aa.time_s += dt_s;
            if aa.n >= c.acc_every {
                let AccAccum { sum, n, time_s } = std::mem::take(aa);
                #[allow(clippy::cast_precision_loss)] // n ≤ 1000
                let acc_i_lp = self.acc_lp.update(&c.acc_lp, sum * (1.0 / n as f32));
                let q_corr = correction_to_up(self.q_acc * acc_i_lp);
                self.q_acc = renormalize(mul_inclination(q_corr, self.q_acc));

                if self.params.motion_bias_estimation && !self.rest {
                    let a = &mut self.accum;
                    a.corr_sum += Vec3A::new(q_corr.x, q_corr.y, 0.0) * 2.0;
                    a.motion_time_s += time_s;
                    a.motion_n += n;
                }
            }
        }
        if self.rest {
            self.accum.rest_z += self.rest_gyro_lp.value();
            self.accum.rest_n += 1;
        }
        self.flush_bias();
        self.q6 = self.q_acc * self.q_gyr;

        // The heading moves on the scale of tau_mag_s: update it every mag_update_period_s with
        // the latest field (a long gap counts as at most two periods for the detector's timers).
        self.mag_elapsed_s += dt_s;
        if let Some(m) = mag {
            let period = self.params.mag_update_period_s;
            if self.mag_elapsed_s >= period - 0.5 * dt_s {
                let dt_mag = self.mag_elapsed_s.min(2.0 * period.max(dt_s));
                self.mag_elapsed_s = 0.0;
                self.update_mag(m, gyro, dt_mag);
            }
        }
    }

    #[inline]
    fn quat_6d(&self) -> Quat {
        if self.params.output_lead_s > 0.0 {
            self.q6 * self.q_lead
        } else {
            self.q6
        }
    }

    #[inline]
    fn quat_9d(&self) -> Quat {
        self.q_heading * self.quat_6d()
    }

    fn gyro_bias_rad_s(&self) -> Vec3 {
        self.bias.into()
    }

    fn reset(&mut self) {
        *self = Self::with_params(self.params.clone());
    }

    fn kind(&self) -> FilterKind {
        FilterKind::Vqf
    }
}

#[cfg(test)]
mod tests {
    use super::{atan2_fast, correction_to_up, mul_inclination, rotation_to_up};
    use glam::{Quat, Vec3, Vec3A};

    #[test]
    fn inclination_product_matches_the_general_one() {
        let a = Quat::from_xyzw(0.01, -0.02, 0.0, 0.9997).normalize();
        let b = Quat::from_xyzw(0.3, -0.1, 0.4, 0.8).normalize();
        let d = (mul_inclination(a, b) - a * b).length();
        assert!(d < 1e-6, "{d}");
    }

    #[test]
    fn small_angle_correction_matches_the_exact_one() {
        for v in [
            Vec3::new(1e-4, -2e-4, 9.81),
            Vec3::new(0.05, 0.07, 9.8),
            Vec3::new(-0.003, 0.0, 1.0),
        ] {
            let exact = rotation_to_up(v.normalize());
            let fast = correction_to_up(Vec3A::from(v));
            assert!((exact - fast).length() < 1e-6, "{v}: {exact} vs {fast}");
        }
    }

    #[test]
    fn fast_atan2_matches_the_library() {
        let mut worst = 0.0f32;
        for i in 0..3600 {
            #[allow(clippy::cast_precision_loss)] // small loop index
            let a = (i as f32 * 0.1 - 180.0).to_radians();
            for r in [1e-3f32, 1.0, 50.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((atan2_fast(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2.5e-4, "{worst}");
    }
}
