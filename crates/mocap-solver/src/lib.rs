//! The skeleton solver of mocapd: from the inertial modules of one avatar (orientation,
//! specific force, angular rate) to the 59 body-part states of T/UWA 022.3-2023 (key-point
//! position, orientation, velocity).
//!
//! - [`Solver`]: one per avatar. [`Solver::new`] takes the avatar's [`BodyDimensions`], its
//!   module layout, the sample rate and a [`SolverConfig`]; [`Solver::calibrate`] aligns
//!   sensors to segments from a pose held still ([`CalibrationPose`]: N-pose or T-pose),
//!   [`Solver::solve`] turns one frame of [`ModuleSample`]s into `[BodyPartState; 59]` without
//!   allocating, and [`Solver::reset_heading`] turns the avatar to face +X again.
//! - Calibration: [`Calibration`] (serde) holds each module's mounting and earth alignment
//!   ([`ModuleCalibration`]); [`CalibrationState`] reports uncalibrated / waiting for stillness
//!   (with progress) / calibrated. What calibration assumes about the modules' earth frames is
//!   set by [`EarthAlignment`] and [`HeadingReference`].
//! - Kinematics: a sensored part's world orientation is its module's orientation, aligned to
//!   the world, times the mounting's inverse; other parts follow their neighbours (spine and
//!   neck between their modules by the trunk model's per-axis shares, [`TrunkConfig`], else
//!   slerped evenly; fingers follow the hand); positions by forward kinematics over Table 1
//!   ([`mocap_core::forward_kinematics`]).
//! - Root translation from foot contact ([`ContactConfig`], [`FootGeometry`]); velocities are
//!   the finite difference of the solved key points over the frame interval.
//! - Errors: [`SolverError`] and [`Result`].
//!
//! The method and its assumptions are described in `docs/solver.md`.
//!
//! [`BodyDimensions`]: mocap_core::BodyDimensions
//! [`ModuleSample`]: mocap_core::ModuleSample
//! [`BodyPartState`]: mocap_core::BodyPartState

mod calibration;
mod config;
mod error;
mod solver;

pub use calibration::{Calibration, CalibrationState, ModuleCalibration};
pub use config::{
    CalibrationPose, ContactConfig, EarthAlignment, FootGeometry, HeadingReference, SolverConfig,
    StillnessConfig, TrunkConfig,
};
pub use error::{Result, SolverError};
pub use solver::Solver;
