//! Prometheus metrics of mocapd: hot-path metric types, a registry that encodes the text
//! exposition format 0.0.4, and the HTTP endpoint that serves it.
//!
//! - Metric types (one relaxed atomic per update, no lock, no allocation): [`Counter`] (u64),
//!   [`Gauge`] (i64), [`FloatGauge`] (f64), [`Histogram`] over fixed buckets in seconds
//!   ([`DEFAULT_LATENCY_BUCKETS_S`], [`exponential_buckets`]; read back as a
//!   [`HistogramSnapshot`]).
//! - [`Registry`]: registers unlabelled metrics ([`Registry::counter`], [`Registry::gauge`],
//!   [`Registry::float_gauge`], [`Registry::histogram`]) and labelled [`Family`]s
//!   ([`Registry::counter_family`] and the like; [`Family::with_labels`] once per label set);
//!   holds scrape-time [`Collector`]s ([`Registry::register_collector`]) that write values
//!   kept elsewhere through a [`MetricWriter`] and its [`SampleWriter`]s; and encodes it all
//!   with [`Registry::encode`]. Names are checked when registered: a bad one is a
//!   [`MetricsError`], never a panic.
//! - [`serve_metrics`]: answers `GET /metrics` with [`CONTENT_TYPE_TEXT_0_0_4`] over HTTP/1.1.
//!
//! The format is Prometheus' text exposition format, version 0.0.4 ("Exposition formats",
//! <https://prometheus.io/docs/instrumenting/exposition_formats/>): one `# HELP` and `# TYPE` per family,
//! counters named `*_total`, histogram buckets cumulative with a final `le="+Inf"` equal to
//! `_count`.
//!
//! ```
//! use std::sync::Arc;
//! use std::sync::atomic::{AtomicU64, Ordering};
//! use mocap_metrics::{DEFAULT_LATENCY_BUCKETS_S, Registry};
//!
//! # fn main() -> mocap_metrics::Result<()> {
//! let registry = Arc::new(Registry::new());
//! // A labelled counter: look the label set up once, then update lock-free.
//! let frames = registry.counter_family("mocap_frames_total", "Frames published.", &["avatar"])?;
//! let avatar0 = frames.with_labels(&[("avatar", "0")])?;
//! avatar0.inc();
//! // A histogram in seconds.
//! let latency = registry.histogram(
//!     "mocap_frame_latency_seconds",
//!     "Capture to publish.",
//!     DEFAULT_LATENCY_BUCKETS_S,
//! )?;
//! latency.observe(0.0021);
//! // A value kept elsewhere, read at scrape time.
//! let bytes_read = Arc::new(AtomicU64::new(4096));
//! let source_bytes = Arc::clone(&bytes_read);
//! registry.register_collector(move |w| {
//!     let mut bytes = w.counter("mocap_source_bytes_total", "Bytes read per source.")?;
//!     bytes.sample(&[("source", "/dev/ttyUSB0")], source_bytes.load(Ordering::Relaxed))
//! });
//! let text = registry.encode();
//! assert!(text.contains("mocap_frames_total{avatar=\"0\"} 1\n"));
//! assert!(text.contains("mocap_source_bytes_total{source=\"/dev/ttyUSB0\"} 4096\n"));
//! # Ok(())
//! # }
//! ```

mod error;
mod http;
mod metric;
mod registry;
mod text;

pub use error::{MetricsError, Result};
pub use http::{CONTENT_TYPE_TEXT_0_0_4, METRICS_PATH, serve_metrics};
pub use metric::{
    Counter, DEFAULT_LATENCY_BUCKETS_S, FloatGauge, Gauge, Histogram, HistogramSnapshot,
    exponential_buckets,
};
pub use registry::{Collector, Family, MetricWriter, Registry, SampleWriter};
pub use text::SampleValue;
