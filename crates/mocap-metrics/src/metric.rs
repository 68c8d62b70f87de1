//! The hot-path metric types: one relaxed atomic operation per update (a compare-and-swap loop
//! for float sums), no lock and no allocation.

use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::time::Duration;

use crate::{MetricsError, Result};

/// A monotonically increasing count, exposed as a Prometheus `counter`.
#[derive(Debug, Default)]
pub struct Counter {
    value: AtomicU64,
}

impl Counter {
    /// A counter at zero (unregistered: register through [`Registry`](crate::Registry) to
    /// expose it).
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one.
    #[inline]
    pub fn inc(&self) {
        self.value.fetch_add(1, Ordering::Relaxed);
    }

    /// Adds `n`.
    #[inline]
    pub fn inc_by(&self, n: u64) {
        self.value.fetch_add(n, Ordering::Relaxed);
    }

    /// The current count.
    #[must_use]
    pub fn get(&self) -> u64 {
        self.value.load(Ordering::Relaxed)
    }
}

/// A signed level that goes up and down (queue depth, connected clients), exposed as a
/// Prometheus `gauge`.
#[derive(Debug, Default)]
pub struct Gauge {
    value: AtomicI64,
}

impl Gauge {
    /// A gauge at zero.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the level.
    #[inline]
    pub fn set(&self, value: i64) {
        self.value.store(value, Ordering::Relaxed);
    }

    /// Adds one.
    #[inline]
    pub fn inc(&self) {
        self.value.fetch_add(1, Ordering::Relaxed);
    }

    /// Subtracts one.
    #[inline]
    pub fn dec(&self) {
        self.value.fetch_sub(1, Ordering::Relaxed);
    }

    /// Adds `delta` (negative to subtract).
    #[inline]
    pub fn add(&self, delta: i64) {
        self.value.fetch_add(delta, Ordering::Relaxed);
    }

    /// The current level.
    #[must_use]
    pub fn get(&self) -> i64 {
        self.value.load(Ordering::Relaxed)
    }
}

/// A float-valued gauge (temperatures, rates, ratios), stored as the bits of an `f64`.
#[derive(Debug, Default)]
pub struct FloatGauge {
    bits: AtomicU64,
}

impl FloatGauge {
    /// A gauge at 0.0.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the value.
    #[inline]
    pub fn set(&self, value: f64) {
        self.bits.store(value.to_bits(), Ordering::Relaxed);
    }

    /// Adds `delta`.
    #[inline]
    pub fn add(&self, delta: f64) {
        add_f64(&self.bits, delta);
    }

    /// The current value.
    #[must_use]
    pub fn get(&self) -> f64 {
        f64::from_bits(self.bits.load(Ordering::Relaxed))
    }
}

#[inline]
fn add_f64(bits: &AtomicU64, delta: f64) {
    // The closure always returns Some, so fetch_update cannot fail.
    let _ = bits.fetch_update(Ordering::Relaxed, Ordering::Relaxed, |old| {
        Some((f64::from_bits(old) + delta).to_bits())
    });
}

/// Bucket upper bounds in seconds for latencies from 100 µs to 1 s, a fit for the pipeline's
/// per-frame stages and RPC handling at 60–400 Hz frame rates.
pub const DEFAULT_LATENCY_BUCKETS_S: &[f64] = &[
    0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0,
];

/// `count` bucket bounds `start, start·factor, start·factor², …`.
///
/// `start` must be finite and > 0, `factor` finite and > 1, `count` in 1..=64.
pub fn exponential_buckets(start: f64, factor: f64, count: usize) -> Result<Vec<f64>> {
    let invalid = |reason: String| MetricsError::InvalidBuckets {
        metric: String::new(),
        reason,
    };
    if !(start.is_finite() && start > 0.0) {
        return Err(invalid(format!("start = {start}: allowed finite and > 0")));
    }
    if !(factor.is_finite() && factor > 1.0) {
        return Err(invalid(format!(
            "factor = {factor}: allowed finite and > 1"
        )));
    }
    if !(1..=64).contains(&count) {
        return Err(invalid(format!("count = {count}: allowed 1..=64")));
    }
    let mut bounds = Vec::with_capacity(count);
    let mut bound = start;
    for _ in 0..count {
        bounds.push(bound);
        bound *= factor;
    }
    validate_buckets("", &bounds)?;
    Ok(bounds)
}

pub(crate) fn validate_buckets(metric: &str, bounds: &[f64]) -> Result<()> {
    let invalid = |reason: String| MetricsError::InvalidBuckets {
        metric: metric.to_owned(),
        reason,
    };
    if let Some(bad) = bounds.iter().find(|b| !b.is_finite()) {
        return Err(invalid(format!(
            "bound {bad} is not finite: the +Inf bucket is always added, give finite bounds"
        )));
    }
    for pair in bounds.windows(2) {
        if let &[lower, upper] = pair
            && lower >= upper
        {
            return Err(invalid(format!(
                "bounds {lower} then {upper} are not strictly increasing"
            )));
        }
    }
    Ok(())
}

/// A distribution of observations in seconds over fixed buckets, exposed as a Prometheus
/// `histogram` (cumulative `_bucket{le=…}` series with `+Inf`, `_sum`, `_count`).
///
/// An observation is one atomic add on its bucket and a compare-and-swap loop on the sum; the
/// count is the sum of the buckets at scrape time, so `_count` always equals the `+Inf` bucket.
#[derive(Debug)]
pub struct Histogram {
    /// Finite upper bounds, strictly increasing.
    upper_bounds_s: Box<[f64]>,
    /// Per-bucket (not cumulative) counts; the last slot is the `+Inf` bucket.
    bucket_counts: Box<[AtomicU64]>,
    sum_bits: AtomicU64,
}

/// What a [`Histogram`] holds at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct HistogramSnapshot {
    /// `(upper bound in seconds, cumulative count)` for each finite bound, increasing.
    pub cumulative_buckets: Vec<(f64, u64)>,
    /// Observations in all (the `+Inf` bucket).
    pub count: u64,
    /// Sum of the observations in seconds.
    pub sum_s: f64,
}

impl Histogram {
    /// A histogram over `upper_bounds_s` (finite, strictly increasing; `+Inf` is implied).
    pub fn new(upper_bounds_s: &[f64]) -> Result<Self> {
        validate_buckets("", upper_bounds_s)?;
        Ok(Self::with_valid_bounds(upper_bounds_s))
    }

    pub(crate) fn with_valid_bounds(upper_bounds_s: &[f64]) -> Self {
        Self {
            upper_bounds_s: upper_bounds_s.into(),
            bucket_counts: (0..=upper_bounds_s.len())
                .map(|_| AtomicU64::new(0))
                .collect(),
            sum_bits: AtomicU64::new(0.0_f64.to_bits()),
        }
    }

    /// Records one observation in seconds. A NaN carries no duration and is ignored.
    #[inline]
    pub fn observe(&self, seconds: f64) {
        if seconds.is_nan() {
            return;
        }
        // First bound >= the value: buckets are `le`, inclusive of their bound.
        let index = self
            .upper_bounds_s
            .partition_point(|&bound| bound < seconds);
        if let Some(bucket) = self.bucket_counts.get(index) {
            bucket.fetch_add(1, Ordering::Relaxed);
        }
        add_f64(&self.sum_bits, seconds);
    }

    /// Records one observation of a duration.
    #[inline]
    pub fn observe_duration(&self, duration: Duration) {
        self.observe(duration.as_secs_f64());
    }

    /// The finite upper bounds in seconds.
    #[must_use]
    pub fn upper_bounds_s(&self) -> &[f64] {
        &self.upper_bounds_s
    }

    /// The current buckets, count and sum.
    #[must_use]
    pub fn snapshot(&self) -> HistogramSnapshot {
        let mut cumulative = 0_u64;
        let mut cumulative_buckets = Vec::with_capacity(self.upper_bounds_s.len());
        for (bound, bucket) in self.upper_bounds_s.iter().zip(self.bucket_counts.iter()) {
            cumulative = cumulative.wrapping_add(bucket.load(Ordering::Relaxed));
            cumulative_buckets.push((*bound, cumulative));
        }
        let overflow = self
            .bucket_counts
            .last()
            .map_or(0, |bucket| bucket.load(Ordering::Relaxed));
        HistogramSnapshot {
            cumulative_buckets,
            count: cumulative.wrapping_add(overflow),
            sum_s: f64::from_bits(self.sum_bits.load(Ordering::Relaxed)),
        }
    }
}
