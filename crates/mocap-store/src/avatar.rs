use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use arc_swap::{ArcSwap, ArcSwapOption};
use mocap_core::{
    AvatarId, BodyDimensions, BoneId, CaptureTime, DEFAULT_MODULE_LAYOUT, Frame, FrameId,
};
use tokio::sync::broadcast;

use crate::{Result, StoreError};

/// Marks "no frame written yet" in the newest-id atomic.
const NONE: u64 = u64::MAX;

/// What the store keeps about an avatar besides its frames.
#[derive(Debug, Clone, PartialEq)]
pub struct AvatarSpec {
    /// The avatar.
    pub id: AvatarId,
    /// A human name.
    pub name: String,
    /// Nominal capture rate, Hz.
    pub rate_hz: f32,
    /// How many frames the ring holds.
    pub capacity_frames: usize,
    /// How many frames a live subscriber may fall behind before it skips.
    pub live_backlog_frames: usize,
    /// The parts that carry an inertial module, sorted.
    pub layout: Vec<BoneId>,
    /// Body dimensions.
    pub dimensions: BodyDimensions,
}

impl AvatarSpec {
    /// An avatar with the default layout and dimensions holding `seconds` of frames at `rate_hz`.
    #[must_use]
    pub fn new(id: AvatarId, rate_hz: f32, seconds: f32) -> Self {
        // A store of a few minutes at a few hundred Hz: far inside usize.
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "small positive"
        )]
        let capacity_frames = (rate_hz * seconds).ceil().max(1.0) as usize;
        Self {
            id,
            name: format!("avatar {}", id.0),
            rate_hz,
            capacity_frames,
            live_backlog_frames: 256,
            layout: DEFAULT_MODULE_LAYOUT.to_vec(),
            dimensions: BodyDimensions::default(),
        }
    }

    /// One frame period, µs.
    #[must_use]
    pub fn frame_period_us(&self) -> u64 {
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "small positive"
        )]
        let period = (1e6 / f64::from(self.rate_hz.max(1e-3))).round() as u64;
        period
    }
}

/// The frame ids an avatar holds: every id in `oldest..=newest` is held or was lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HeldRange {
    /// Oldest id still in the ring.
    pub oldest: FrameId,
    /// Newest id written.
    pub newest: FrameId,
}

impl fmt::Display for HeldRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}..={}", self.oldest, self.newest)
    }
}

/// The read side of one avatar's frames. Shared by every reader; lock-free.
pub struct AvatarFrames {
    id: AvatarId,
    spec: ArcSwap<AvatarSpec>,
    slots: Box<[ArcSwapOption<Frame>]>,
    // The first id ever written (NONE before), and the newest (NONE before). The newest is
    // published after its slot is stored, so a reader that sees it sees the frame.
    first: AtomicU64,
    newest: AtomicU64,
    live: broadcast::Sender<Arc<Frame>>,
    // Called on the writer's thread for every frame; swapped whole on a change so that the
    // writer reads the list without a lock.
    taps: ArcSwap<Vec<(TapId, Arc<dyn FrameTap>)>>,
    // The next tap's id; held around every change to `taps` (rare) so that none is lost
    // between a load and a store.
    tap_changes: Mutex<u64>,
}

/// A consumer called synchronously on the writer's thread with every frame, right after the
/// frame is stored and before live subscribers are woken: for outputs whose latency budget has
/// no room for a thread wake-up (the UDP stream). A tap must not block and must be cheap: it runs
/// inside the pipeline and delays the next sample by what it takes. Slow or fallible work
/// belongs on a [`LiveFeed`] instead.
pub trait FrameTap: Send + Sync {
    /// Called with each frame written, in order.
    fn on_frame(&self, frame: &Arc<Frame>);
}

/// Names one tap added with [`AvatarFrames::add_tap`], for [`AvatarFrames::remove_tap`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TapId(u64);

impl fmt::Debug for AvatarFrames {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("AvatarFrames")
            .field("id", &self.id)
            .field("capacity", &self.slots.len())
            .field("held", &self.held_range())
            .finish_non_exhaustive()
    }
}

/// A live subscription: frames as they are written. A subscriber that falls more than the
/// avatar's backlog behind skips to newer frames; the writer never waits for it.
pub type LiveFeed = broadcast::Receiver<Arc<Frame>>;

impl AvatarFrames {
    pub(crate) fn new(spec: AvatarSpec) -> Result<Self> {
        if spec.capacity_frames == 0 {
            return Err(StoreError::ZeroCapacity);
        }
        let slots = (0..spec.capacity_frames)
            .map(|_| ArcSwapOption::empty())
            .collect();
        let (live, _) = broadcast::channel(spec.live_backlog_frames.max(1));
        Ok(Self {
            id: spec.id,
            spec: ArcSwap::from_pointee(spec),
            slots,
            first: AtomicU64::new(NONE),
            newest: AtomicU64::new(NONE),
            live,
            taps: ArcSwap::from_pointee(Vec::new()),
            tap_changes: Mutex::new(0),
        })
    }

    /// The avatar's id.
    #[must_use]
    pub fn id(&self) -> AvatarId {
        self.id
    }

    /// The avatar's description (layout, dimensions, rate).
    #[must_use]
    pub fn spec(&self) -> Arc<AvatarSpec> {
        self.spec.load_full()
    }

    /// How many frames the ring holds at most.
    #[must_use]
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// The held id range, `None` before the first frame.
    #[must_use]
    pub fn held_range(&self) -> Option<HeldRange> {
        let newest = self.newest.load(Ordering::Acquire);
        if newest == NONE {
            return None;
        }
        let first = self.first.load(Ordering::Acquire);
        let window_start = newest.saturating_sub(self.slots.len() as u64 - 1);
        Some(HeldRange {
            oldest: FrameId(first.max(window_start)),
            newest: FrameId(newest),
        })
    }

    fn slot(&self, id: u64) -> &ArcSwapOption<Frame> {
        // The ring is addressed by id modulo capacity; the remainder is below the slice length.
        #[allow(clippy::cast_possible_truncation, reason = "remainder < slots.len()")]
        let index = (id % self.slots.len() as u64) as usize;
        &self.slots[index]
    }

    /// The frame with this id, if it is held and was present in the ring.
    fn probe(&self, id: u64) -> Option<Arc<Frame>> {
        self.slot(id).load_full().filter(|f| f.frame_id.0 == id)
    }

    /// The frame with this id: O(1).
    pub fn get(&self, id: FrameId) -> Result<Arc<Frame>> {
        let range = self.held_range().ok_or(StoreError::Empty(self.id))?;
        if id < range.oldest || id > range.newest {
            return Err(StoreError::OutOfRange {
                requested: id,
                range,
            });
        }
        match self.slot(id.0).load_full() {
            Some(frame) if frame.frame_id == id => Ok(frame),
            // Overwritten while we looked: it left the ring.
            Some(frame) if frame.frame_id > id => Err(StoreError::OutOfRange {
                requested: id,
                range: self.held_range().unwrap_or(range),
            }),
            _ => Err(StoreError::Lost(id)),
        }
    }

    /// The newest frame.
    pub fn latest(&self) -> Result<Arc<Frame>> {
        let range = self.held_range().ok_or(StoreError::Empty(self.id))?;
        self.get(range.newest)
    }

    /// The held frame whose capture time is nearest to `time` (ties: the earlier), within one frame
    /// period plus 1 ms (the resolution of a time of day): O(log n) when nothing was lost.
    pub fn nearest(&self, time: CaptureTime) -> Result<Arc<Frame>> {
        let range = self.held_range().ok_or(StoreError::Empty(self.id))?;
        let tolerance_us = self.spec.load().frame_period_us() + 1_000;
        let (lo, hi) = (range.oldest.0, range.newest.0);
        let first = self.first_present(lo, hi);
        let last = self.last_present(lo, hi);
        let (Some(first), Some(last)) = (first, last) else {
            return Err(StoreError::Empty(self.id));
        };
        if time.0.saturating_add(tolerance_us) < first.capture_time.0
            || time.0 > last.capture_time.0.saturating_add(tolerance_us)
        {
            return Err(StoreError::time_out_of_range(
                time,
                first.capture_time,
                last.capture_time,
            ));
        }
        // Lower bound over ids: every present frame below `lo` is earlier than `time`, every
        // present frame at or above `hi` is not.
        let (mut lo, mut hi) = (first.frame_id.0, last.frame_id.0 + 1);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            match self.first_present(mid, hi - 1) {
                Some(f) if f.capture_time < time => lo = f.frame_id.0 + 1,
                _ => hi = mid,
            }
        }
        let after = self.first_present(lo, last.frame_id.0);
        let before = if lo > first.frame_id.0 {
            self.last_present(first.frame_id.0, lo - 1)
        } else {
            None
        };
        let best = match (before, after) {
            (Some(b), Some(a)) => {
                if time.0 - b.capture_time.0 <= a.capture_time.0 - time.0 {
                    b
                } else {
                    a
                }
            }
            (Some(b), None) => b,
            (None, Some(a)) => a,
            (None, None) => return Err(StoreError::Empty(self.id)),
        };
        if best.capture_time.0.abs_diff(time.0) > tolerance_us {
            return Err(StoreError::NoFrameNear {
                requested: time.timecode().to_string(),
                tolerance_us,
            });
        }
        Ok(best)
    }

    fn first_present(&self, from: u64, to: u64) -> Option<Arc<Frame>> {
        (from..=to).find_map(|id| self.probe(id))
    }

    fn last_present(&self, from: u64, to: u64) -> Option<Arc<Frame>> {
        (from..=to).rev().find_map(|id| self.probe(id))
    }

    /// A live subscription starting with the next frame written.
    #[must_use]
    pub fn subscribe(&self) -> LiveFeed {
        self.live.subscribe()
    }

    /// Number of live subscribers now.
    #[must_use]
    pub fn subscriber_count(&self) -> usize {
        self.live.receiver_count()
    }

    /// Calls `tap` with every frame written from now on, on the writer's thread (see
    /// [`FrameTap`]).
    pub fn add_tap(&self, tap: Arc<dyn FrameTap>) -> TapId {
        let mut next = self
            .tap_changes
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        let id = TapId(*next);
        *next += 1;
        let mut taps = Vec::clone(&self.taps.load());
        taps.push((id, tap));
        self.taps.store(Arc::new(taps));
        id
    }

    /// Stops calling the tap `id`; returns whether it was there. A frame being written while
    /// this runs may still reach it.
    pub fn remove_tap(&self, id: TapId) -> bool {
        let _changing = self
            .tap_changes
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        let taps = self.taps.load();
        let kept: Vec<_> = taps.iter().filter(|(t, _)| *t != id).cloned().collect();
        let found = kept.len() != taps.len();
        if found {
            self.taps.store(Arc::new(kept));
        }
        found
    }

    /// Number of taps now.
    #[must_use]
    pub fn tap_count(&self) -> usize {
        self.taps.load().len()
    }
}

/// The one writer of an avatar's frames (not `Clone`).
#[derive(Debug)]
pub struct FrameWriter {
    frames: Arc<AvatarFrames>,
}

impl FrameWriter {
    pub(crate) fn new(frames: Arc<AvatarFrames>) -> Self {
        Self { frames }
    }

    /// The avatar's read side.
    #[must_use]
    pub fn frames(&self) -> &Arc<AvatarFrames> {
        &self.frames
    }

    /// Stores a frame (evicting the oldest once the ring is full) and publishes it live.
    /// Frame ids must increase; gaps are allowed and stay gaps.
    pub fn push(&mut self, frame: Frame) -> Result<Arc<Frame>> {
        let frames = &*self.frames;
        if frame.avatar != frames.id {
            return Err(StoreError::WrongAvatar {
                pushed: frame.avatar,
                writer: frames.id,
            });
        }
        let id = frame.frame_id.0;
        let newest = frames.newest.load(Ordering::Relaxed);
        if newest != NONE && id <= newest {
            return Err(StoreError::NotIncreasing {
                pushed: frame.frame_id,
                newest: FrameId(newest),
            });
        }
        if id == NONE {
            return Err(StoreError::NotIncreasing {
                pushed: frame.frame_id,
                newest: FrameId(newest),
            });
        }
        let frame = Arc::new(frame);
        frames.slot(id).store(Some(Arc::clone(&frame)));
        if newest == NONE {
            frames.first.store(id, Ordering::Release);
        }
        frames.newest.store(id, Ordering::Release);
        // Taps before the live feed: waking subscriber threads first would put them in the
        // way of the latency-critical sends a tap makes.
        for (_, tap) in frames.taps.load().iter() {
            tap.on_frame(&frame);
        }
        // No subscriber is not an error: the frame is in the ring either way.
        let _ = frames.live.send(Arc::clone(&frame));
        Ok(frame)
    }

    /// Replaces the avatar's description (after calibration or a reload).
    pub fn set_spec(&self, spec: AvatarSpec) {
        self.frames.spec.store(Arc::new(spec));
    }
}
