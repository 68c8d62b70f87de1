//! The body model, data types and frames of T/UWA 022.3-2023, the software interface standard
//! of inertial motion capture systems. Every other mocapd crate builds on these types; this crate
//! depends on no other crate of the project.
//!
//! - The 59-part body model of Table 1: [`BoneId`], [`BODY_PARTS`], [`BoneId::parent`],
//!   [`BoneId::children`], [`DEPTH_FIRST`], and the default 17-module layout
//!   [`DEFAULT_MODULE_LAYOUT`].
//! - The data types 4.1–4.10: [`AvatarId`], [`FrameId`], [`Timecode`] and [`CaptureTime`],
//!   [`Vector3`] and [`Quaternion`] (the standard's single-precision reals), [`ModuleSample`]
//!   (4.4–4.7) and [`BodyPartState`] (4.8–4.10).
//! - [`Frame`]: one capture instant of one avatar.
//! - Body dimensions and forward kinematics over Table 1: [`BodyDimensions`], [`forward_kinematics`].
//!
//! World frame: right-handed, Z up, metres, floor at z = 0; an avatar faces +X. Quaternions are
//! unit, Hamilton, and rotate vectors from the local frame of a module or part into the world frame.

mod body;
mod dimensions;
mod error;
mod frame;
mod time;
mod units;

pub use body::{BODY_PARTS, BodyPart, BoneId, DEFAULT_MODULE_LAYOUT, DEPTH_FIRST};
pub use dimensions::{BodyDimensions, FootSole, forward_kinematics};
pub use error::{CoreError, Result};
pub use frame::{AvatarId, BodyPartState, Frame, FrameId, ModuleSample};
pub use time::{CaptureTime, Timecode};
pub use units::{Quaternion, STANDARD_GRAVITY_M_S2, Vector3};
