//! The virtual suit of mocapd: a body motion played on an avatar's skeleton, turned into what its
//! inertial modules would measure and the body-part states that motion has.
//!
//! - Motions: the [`Motion`] trait and the built-in [`ProceduralMotion`] (walks a circle, turns,
//!   swings its arms, nods); [`leg_ik`] for motions that put a foot where they want it.
//! - [`VirtualSuit::sample`] gives, for a capture instant, a [`Frame`] with the exact body-part
//!   states (positions by forward kinematics over Table 1, orientations, velocities) and the
//!   module samples consistent with them: module orientation = part orientation × a fixed mounting
//!   rotation; gyroscope = the module-frame angular velocity; accelerometer = the module-frame
//!   specific force in g, gravity included.
//!
//! - [`VirtualHub`] is an IMU hub speaking the wire protocol of `mocap-wire` on a serial port:
//!   it answers host commands and streams the suit's raw samples in real time, with
//!   [`SensorNoise`] (gyroscope noise and bias, accelerometer noise, magnetic disturbance)
//!   seeded for repeatability.
//!
//! - BVH clips: [`Bvh`] parses a file, [`JointMap`] names its joints as Table 1 parts (built-in
//!   maps for the CMU, Mixamo and Table 1 conventions, or a TOML map file), and [`BvhMotion`]
//!   plays the clip retargeted onto the 59 parts after a calibration hold ([`BvhOptions`]), its
//!   lengths in metres whatever the file's unit ([`BvhUnits`], told from the skeleton's size
//!   unless given). Its modules sense the clip low-passed ([`BvhOptions::smoothing_hz`],
//!   [`Motion::sensed_pose`]): a recording's marker jitter is no motion of the body.
//!
//! - Scoring: [`Scorer`] compares solved body-part states with the true ones frame by frame
//!   (orientation of the sensored parts, root-relative key points, root trajectory, foot slide
//!   per contact) into a [`MotionScore`]; used by the solver's and the daemon's evaluations.
//!
//! Derivatives are central differences in `f64` over ±1 ms of the motion, which is smooth, so
//! the signals agree with the states to well below sensor noise (with a clip's smoothing, with
//! the smoothed states). A hub's modules read means over its sample period instead, from eight
//! such differences across it ([`VirtualSuit::with_reading_period`]).
//!
//! [`Frame`]: mocap_core::Frame

mod bvh;
mod hub;
mod motion;
mod noise;
mod score;
mod suit;

pub use bvh::{
    Bvh, BvhChannel, BvhError, BvhFirstFrame, BvhJoint, BvhMotion, BvhOptions, BvhResult, BvhUnits,
    DEFAULT_SMOOTHING_HZ, HoldPose, JointMap,
};
pub use hub::{HubOptions, VirtualHub};
pub use motion::{Motion, Pose, ProceduralMotion, leg_ik};
pub use noise::{NoiseLevel, SensorNoise};
pub use score::{ContactCriteria, ContactScore, MotionScore, Scorer, percentile};
pub use suit::{VirtualSuit, default_mountings, random_mountings};
