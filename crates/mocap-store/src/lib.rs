//! The time-indexed store of mocapd: per avatar, a ring of the most recent [`Frame`]s, looked up
//! by frame id in O(1), by capture time in O(log n), or as the latest, and a live feed of frames as
//! they are written.
//!
//! - Write side: [`Store::add_avatar`] returns the avatar's single [`FrameWriter`];
//!   [`FrameWriter::push`] stores a frame and publishes it to live subscribers.
//! - Read side: [`Store::avatar`] gives an [`AvatarFrames`] with [`AvatarFrames::get`] (by id),
//!   [`AvatarFrames::nearest`] (by time), [`AvatarFrames::latest`], [`AvatarFrames::held_range`]
//!   and [`AvatarFrames::subscribe`]; [`AvatarFrames::add_tap`] registers a [`FrameTap`] called on
//!   the writer's thread with every frame, for outputs that cannot afford a thread wake-up.
//!
//! Readers never block the writer: each ring slot is an atomically swapped `Arc<Frame>`, so a read
//! is a lock-free pointer load and a reader that still holds an old frame only delays its release.
//! A frame id inside the held range that was lost on the wire stays a gap ([`StoreError::Lost`]).

mod avatar;
mod error;
mod store;

pub use avatar::{AvatarFrames, AvatarSpec, FrameTap, FrameWriter, HeldRange, LiveFeed, TapId};
pub use error::{Result, StoreError};
pub use store::Store;
