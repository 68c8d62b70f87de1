//! Sensor-to-segment calibration from a pose held still, and the stillness detector.

use glam::{Quat, Vec3};
use mocap_core::{BoneId, ModuleSample, Quaternion};
use serde::{Deserialize, Serialize};

use crate::{
    CalibrationPose, EarthAlignment, HeadingReference, Result, SolverError, StillnessConfig,
};

/// One module's calibration: part orientation (world) = `world_from_earth` × module orientation
/// (its filter's earth frame) × `mounting`⁻¹.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModuleCalibration {
    /// The part the module sits on.
    pub bone: BoneId,
    /// The module's frame relative to its part's frame (module → part).
    pub mounting: Quaternion,
    /// A turn about the vertical from the module's earth frame to the avatar's world frame.
    pub world_from_earth: Quaternion,
}

/// The result of a calibration: every module's mounting and earth alignment. Serialisable, so
/// the daemon can keep it per avatar and restore it with [`crate::Solver::set_calibration`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The pose held.
    pub pose: CalibrationPose,
    /// How the earth frames were aligned.
    pub earth: EarthAlignment,
    /// The avatar's heading in the (shared) earth frame during the pose, radians
    /// counter-clockwise from its +X; after calibration the avatar faces the world's +X.
    pub heading_rad: f32,
    /// One entry per module, in layout order.
    pub modules: Vec<ModuleCalibration>,
}

/// Where the calibration of an avatar stands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "state")]
pub enum CalibrationState {
    /// Not calibrated, and no automatic calibration configured.
    Uncalibrated,
    /// Waiting for the avatar to stand still for an automatic calibration.
    WaitingForStillness {
        /// How long the avatar has stood still so far, s.
        still_s: f32,
        /// How long it must, s.
        required_s: f32,
    },
    /// Calibrated: body-part states are solved.
    Calibrated {
        /// The pose the calibration used.
        pose: CalibrationPose,
    },
}

impl CalibrationState {
    /// Progress toward a calibration, 0..=1 (1 when calibrated).
    #[must_use]
    pub fn progress(&self) -> f32 {
        match *self {
            Self::Uncalibrated => 0.0,
            Self::WaitingForStillness {
                still_s,
                required_s,
            } => {
                if required_s > 0.0 {
                    (still_s / required_s).clamp(0.0, 1.0)
                } else {
                    1.0
                }
            }
            Self::Calibrated { .. } => 1.0,
        }
    }

    /// Whether body-part states are being solved.
    #[must_use]
    pub fn is_calibrated(&self) -> bool {
        matches!(self, Self::Calibrated { .. })
    }
}

/// Why a sample is not still, if it is not.
pub(crate) fn motion_of(sample: &ModuleSample, limits: &StillnessConfig) -> Option<String> {
    motion(sample, limits).map(|m| match m {
        Motion::Rotating { gyro_rad_s } => format!(
            "angular rate {gyro_rad_s:.3} rad/s above the stillness limit {} rad/s",
            limits.gyro_threshold_rad_s
        ),
        Motion::Accelerating { accel_g } => format!(
            "specific force {accel_g:.3} g, more than {} g from 1 g",
            limits.accel_tolerance_g
        ),
    })
}

/// How a module is moving, if it is.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Motion {
    /// Turning faster than the stillness limit (or its rate is unknown).
    Rotating { gyro_rad_s: f32 },
    /// Its specific force is too far from 1 g (or unknown).
    Accelerating { accel_g: f32 },
}

/// Whether a sample is still by `limits`, without building a message: checked on every sample.
pub(crate) fn motion(sample: &ModuleSample, limits: &StillnessConfig) -> Option<Motion> {
    let gyro_rad_s = Vec3::from(sample.gyro_rad_s).length();
    let accel_g = Vec3::from(sample.accel_g).length();
    if !gyro_rad_s.is_finite() || gyro_rad_s > limits.gyro_threshold_rad_s {
        Some(Motion::Rotating { gyro_rad_s })
    } else if !accel_g.is_finite() || (accel_g - 1.0).abs() > limits.accel_tolerance_g {
        Some(Motion::Accelerating { accel_g })
    } else {
        None
    }
}

/// A turn about Z.
fn yaw(angle_rad: f32) -> Quat {
    Quat::from_rotation_z(angle_rad)
}

/// The earth-frame heading offset that makes `pose⁻¹ · yaw(-ψ) · q` the smallest rotation.
fn minimal_mounting_heading(pose: Quat, q: Quat) -> f32 {
    // The scalar part of pose⁻¹ (c − s·k) q is a·c + b·s with c, s the half-angle cosine and
    // sine of ψ; it is largest in magnitude for (c, s) ∝ (a, b).
    let a = (pose.inverse() * q).w;
    let b = -(pose.inverse() * Quat::from_xyzw(0.0, 0.0, 1.0, 0.0) * q).w;
    2.0 * b.atan2(a)
}

/// Computes a calibration from module orientations (one per layout entry, in layout order) in
/// the pose.
pub(crate) fn compute(
    layout: &[BoneId],
    orientations: &[Quat],
    pose: CalibrationPose,
    earth: EarthAlignment,
    heading: HeadingReference,
) -> Result<Calibration> {
    let heading_rad = match heading {
        HeadingReference::EarthX => 0.0,
        HeadingReference::Radians(r) => r,
        HeadingReference::ModuleAxis { bone, axis } => {
            let slot = layout.iter().position(|&b| b == bone).ok_or_else(|| {
                SolverError::Config(format!(
                    "the heading reference module on {bone} is not in the layout"
                ))
            })?;
            let forward = orientations[slot] * Vec3::from_array(axis);
            if forward.x.hypot(forward.y) < 1e-3 {
                return Err(SolverError::Config(format!(
                    "the heading reference axis of the module on {bone} points vertically"
                )));
            }
            forward.y.atan2(forward.x)
        }
    };
    let modules = layout
        .iter()
        .zip(orientations)
        .map(|(&bone, &q)| {
            let part = pose.part_orientation(bone);
            let psi = match earth {
                EarthAlignment::Shared => heading_rad,
                EarthAlignment::PerModule => minimal_mounting_heading(part, q),
            };
            let world_from_earth = yaw(-psi);
            let mounting = (part.inverse() * world_from_earth * q).normalize();
            ModuleCalibration {
                bone,
                mounting: mounting.into(),
                world_from_earth: world_from_earth.into(),
            }
        })
        .collect();
    Ok(Calibration {
        pose,
        earth,
        heading_rad,
        modules,
    })
}

/// Tracks how long every module has been still and averages their orientations meanwhile, so an
/// automatic calibration uses the mean over the still window.
#[derive(Debug, Clone)]
pub(crate) struct Stillness {
    limits: StillnessConfig,
    frames: u32,
    sums: Vec<glam::Vec4>,
}

impl Stillness {
    pub(crate) fn new(limits: StillnessConfig, modules: usize) -> Self {
        Self {
            limits,
            frames: 0,
            sums: vec![glam::Vec4::ZERO; modules],
        }
    }

    pub(crate) fn reset(&mut self) {
        self.frames = 0;
        self.sums.iter_mut().for_each(|s| *s = glam::Vec4::ZERO);
    }

    /// Adds a frame: `current` holds each module's latest orientation and whether that sample
    /// was present, valid and still.
    pub(crate) fn update(&mut self, still: bool, orientations: &[Quat]) {
        if !still {
            self.reset();
            return;
        }
        self.frames = self.frames.saturating_add(1);
        for (sum, q) in self.sums.iter_mut().zip(orientations) {
            let v = glam::Vec4::from(*q);
            // Keep every summand in the first one's hemisphere.
            *sum += if sum.dot(v) < 0.0 { -v } else { v };
        }
    }

    pub(crate) fn still_s(&self, rate_hz: f32) -> f32 {
        self.frames as f32 / rate_hz
    }

    pub(crate) fn limits(&self) -> &StillnessConfig {
        &self.limits
    }

    /// The mean orientation of each module over the still window.
    pub(crate) fn mean(&self, out: &mut [Quat]) {
        for (o, s) in out.iter_mut().zip(&self.sums) {
            if s.length_squared() > 0.0 {
                *o = Quat::from_vec4(s.normalize());
            }
        }
    }
}
