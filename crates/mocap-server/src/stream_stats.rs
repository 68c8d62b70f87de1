//! Counters of the live subscriptions, per avatar: what was sent and what slow subscribers
//! skipped. Updated with relaxed atomics on the stream path; read as snapshots (metrics).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

/// One avatar's counters.
#[derive(Debug, Default)]
pub(crate) struct AvatarStreamCounters {
    frames_sent: AtomicU64,
    frames_skipped: AtomicU64,
}

impl AvatarStreamCounters {
    pub(crate) fn sent(&self) {
        self.frames_sent.fetch_add(1, Ordering::Relaxed);
    }

    pub(crate) fn skipped(&self, n: u64) {
        self.frames_skipped.fetch_add(n, Ordering::Relaxed);
    }
}

/// One avatar's live-stream totals since the server started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AvatarStreamStats {
    /// The avatar.
    pub avatar_id: u32,
    /// Frame messages sent to subscribers (one per subscriber per frame).
    pub frames_sent: u64,
    /// Frames subscribers skipped because they fell behind.
    pub frames_skipped: u64,
}

/// Something kept per avatar, made on first use: looked up once per subscription, not per frame.
#[derive(Debug)]
pub(crate) struct PerAvatar<T>(Mutex<BTreeMap<u32, Arc<T>>>);

impl<T> Default for PerAvatar<T> {
    fn default() -> Self {
        Self(Mutex::default())
    }
}

impl<T: Default> PerAvatar<T> {
    /// The avatar's, made now if it has none yet.
    pub(crate) fn get(&self, avatar_id: u32) -> Arc<T> {
        let mut avatars = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        Arc::clone(avatars.entry(avatar_id).or_default())
    }

    /// Every avatar's, by id.
    pub(crate) fn all(&self) -> Vec<(u32, Arc<T>)> {
        let avatars = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        avatars.iter().map(|(&id, t)| (id, Arc::clone(t))).collect()
    }
}

/// The live subscriptions' counters; share one with the server through
/// [`ServeOptions::stream_stats`](crate::ServeOptions::stream_stats) to read them.
#[derive(Debug, Default)]
pub struct StreamStats {
    avatars: PerAvatar<AvatarStreamCounters>,
    active: AtomicU64,
}

impl StreamStats {
    /// No counts yet.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The counters of one avatar.
    pub(crate) fn avatar(&self, avatar_id: u32) -> Arc<AvatarStreamCounters> {
        self.avatars.get(avatar_id)
    }

    /// Live subscriptions open now.
    #[must_use]
    pub fn active_subscriptions(&self) -> u64 {
        self.active.load(Ordering::Relaxed)
    }

    /// Counts a subscription open until the guard drops.
    pub(crate) fn open(self: &Arc<Self>) -> ActiveSubscription {
        self.active.fetch_add(1, Ordering::Relaxed);
        ActiveSubscription(Arc::clone(self))
    }

    /// Every avatar's totals, by id.
    #[must_use]
    pub fn snapshot(&self) -> Vec<AvatarStreamStats> {
        self.avatars
            .all()
            .into_iter()
            .map(|(avatar_id, c)| AvatarStreamStats {
                avatar_id,
                frames_sent: c.frames_sent.load(Ordering::Relaxed),
                frames_skipped: c.frames_skipped.load(Ordering::Relaxed),
            })
            .collect()
    }
}

/// An open subscription, counted in [`StreamStats::active_subscriptions`] while it lives.
#[derive(Debug)]
pub(crate) struct ActiveSubscription(Arc<StreamStats>);

impl Drop for ActiveSubscription {
    fn drop(&mut self) {
        self.0.active.fetch_sub(1, Ordering::Relaxed);
    }
}
