//! Prints the exposition of a registry with one metric of each kind, for checking the format
//! with an external parser (e.g. `promtool check metrics`).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use mocap_metrics::{DEFAULT_LATENCY_BUCKETS_S, Registry};

fn main() -> mocap_metrics::Result<()> {
    let registry = Registry::new();
    let frames = registry.counter_family(
        "mocap_frames_published_total",
        "Frames published to the store, per avatar.",
        &["avatar"],
    )?;
    frames.with_labels(&[("avatar", "0")])?.inc_by(12_345);
    frames.with_labels(&[("avatar", "1")])?.inc_by(12_001);
    registry
        .gauge("mocap_grpc_clients", "Connected gRPC streaming clients.")?
        .set(2);
    registry
        .float_gauge(
            "mocap_frame_rate_hz",
            "Output frame rate over the last second.",
        )?
        .set(99.97);
    let latency = registry.histogram_family(
        "mocap_frame_latency_seconds",
        "Capture to publish latency of a frame.",
        &["avatar"],
        DEFAULT_LATENCY_BUCKETS_S,
    )?;
    let latency0 = latency.with_labels(&[("avatar", "0")])?;
    for i in 0..1000_u32 {
        latency0.observe(0.000_2 * f64::from(i % 40 + 1));
    }
    latency0.observe(3.5);
    let bytes_read = Arc::new(AtomicU64::new(1_048_576));
    registry.register_collector(move |w| {
        let mut bytes = w.counter(
            "mocap_source_bytes_read_total",
            "Bytes read from a serial source.",
        )?;
        bytes.sample(
            &[("source", "/dev/ttyUSB0")],
            bytes_read.load(Ordering::Relaxed),
        )?;
        bytes.sample(&[("source", "odd \"name\" \\ with\nnewline")], 0_u64)?;
        drop(bytes);
        w.gauge("mocap_store_frames", "Frames held in the store's ring.")?
            .sample(&[("avatar", "0")], 512_usize)
    });
    print!("{}", registry.encode());
    Ok(())
}
