//! Golden tests of the text exposition format 0.0.4.

use std::time::Duration;

use mocap_metrics::Registry;

fn ok<T>(result: mocap_metrics::Result<T>) -> T {
    result.unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn unlabelled_counter_and_gauges() {
    let registry = Registry::new();
    let frames = ok(registry.counter("mocap_frames_total", "Frames published."));
    let clients = ok(registry.gauge("mocap_clients", "Connected clients."));
    let temp = ok(registry.float_gauge("mocap_temp_celsius", "Board temperature."));
    frames.inc_by(41);
    frames.inc();
    clients.set(3);
    clients.dec();
    temp.set(36.6);
    assert_eq!(
        registry.encode(),
        "# HELP mocap_frames_total Frames published.\n\
         # TYPE mocap_frames_total counter\n\
         mocap_frames_total 42\n\
         # HELP mocap_clients Connected clients.\n\
         # TYPE mocap_clients gauge\n\
         mocap_clients 2\n\
         # HELP mocap_temp_celsius Board temperature.\n\
         # TYPE mocap_temp_celsius gauge\n\
         mocap_temp_celsius 36.6\n"
    );
}

#[test]
fn label_values_and_help_are_escaped() {
    let registry = Registry::new();
    let family = ok(registry.counter_family(
        "mocap_source_bytes_total",
        "Bytes read.\nPer source \\ port.",
        &["source", "avatar"],
    ));
    // Labels in any order come out in registration order.
    let counter = ok(family.with_labels(&[("avatar", "0"), ("source", "a\\b\"c\nd")]));
    counter.inc_by(7);
    assert_eq!(
        registry.encode(),
        "# HELP mocap_source_bytes_total Bytes read.\\nPer source \\\\ port.\n\
         # TYPE mocap_source_bytes_total counter\n\
         mocap_source_bytes_total{source=\"a\\\\b\\\"c\\nd\",avatar=\"0\"} 7\n"
    );
}

#[test]
fn with_labels_returns_the_same_metric_for_the_same_values() {
    let registry = Registry::new();
    let family = ok(registry.counter_family("x_total", "x", &["avatar"]));
    let a = ok(family.with_labels(&[("avatar", "0")]));
    let b = ok(family.with_labels(&[("avatar", "0")]));
    let c = ok(family.with_labels(&[("avatar", "1")]));
    a.inc();
    b.inc();
    c.inc_by(5);
    assert_eq!(
        registry.encode(),
        "# HELP x_total x\n# TYPE x_total counter\nx_total{avatar=\"0\"} 2\nx_total{avatar=\"1\"} 5\n"
    );
    assert!(ok(family.remove(&[("avatar", "0")])));
    assert!(!ok(family.remove(&[("avatar", "0")])));
    assert_eq!(
        registry.encode(),
        "# HELP x_total x\n# TYPE x_total counter\nx_total{avatar=\"1\"} 5\n"
    );
}

#[test]
fn families_without_samples_are_left_out() {
    let registry = Registry::new();
    let _family = ok(registry.gauge_family("empty", "nothing yet", &["avatar"]));
    assert_eq!(registry.encode(), "");
}

#[test]
fn histogram_buckets_are_cumulative_with_inf_sum_and_count() {
    let registry = Registry::new();
    let latency = ok(registry.histogram(
        "mocap_frame_latency_seconds",
        "Capture to publish.",
        &[0.001, 0.01, 0.1],
    ));
    latency.observe(0.0005);
    latency.observe(0.001); // on a bound: counted in that bucket (le is inclusive)
    latency.observe_duration(Duration::from_millis(5));
    latency.observe(0.5);
    latency.observe(2.0);
    latency.observe(f64::NAN); // ignored
    let text = registry.encode();
    let sum = 0.0005 + 0.001 + 0.005 + 0.5 + 2.0;
    assert_eq!(
        text,
        format!(
            "# HELP mocap_frame_latency_seconds Capture to publish.\n\
             # TYPE mocap_frame_latency_seconds histogram\n\
             mocap_frame_latency_seconds_bucket{{le=\"0.001\"}} 2\n\
             mocap_frame_latency_seconds_bucket{{le=\"0.01\"}} 3\n\
             mocap_frame_latency_seconds_bucket{{le=\"0.1\"}} 3\n\
             mocap_frame_latency_seconds_bucket{{le=\"+Inf\"}} 5\n\
             mocap_frame_latency_seconds_sum {sum:?}\n\
             mocap_frame_latency_seconds_count 5\n"
        )
    );
}

#[test]
fn labelled_histogram_puts_le_last() {
    let registry = Registry::new();
    let family = ok(registry.histogram_family("stage_seconds", "s", &["stage"], &[1.0, 2.5]));
    ok(family.with_labels(&[("stage", "fusion")])).observe(1.0);
    assert_eq!(
        registry.encode(),
        "# HELP stage_seconds s\n# TYPE stage_seconds histogram\n\
         stage_seconds_bucket{stage=\"fusion\",le=\"1\"} 1\n\
         stage_seconds_bucket{stage=\"fusion\",le=\"2.5\"} 1\n\
         stage_seconds_bucket{stage=\"fusion\",le=\"+Inf\"} 1\n\
         stage_seconds_sum{stage=\"fusion\"} 1\n\
         stage_seconds_count{stage=\"fusion\"} 1\n"
    );
}

#[test]
fn floats_are_written_as_parsers_read_them() {
    let registry = Registry::new();
    registry.register_collector(|w| {
        let mut g = w.gauge("values", "floats")?;
        for (label, value) in [
            ("inf", f64::INFINITY),
            ("neg_inf", f64::NEG_INFINITY),
            ("nan", f64::NAN),
            ("int", 3.0),
            ("tiny", 1e-9),
            ("huge", 1.5e300),
            ("neg", -0.25),
        ] {
            g.sample(&[("v", label)], value)?;
        }
        Ok(())
    });
    assert_eq!(
        registry.encode(),
        "# HELP values floats\n# TYPE values gauge\n\
         values{v=\"inf\"} +Inf\nvalues{v=\"neg_inf\"} -Inf\nvalues{v=\"nan\"} NaN\n\
         values{v=\"int\"} 3\nvalues{v=\"tiny\"} 1e-9\nvalues{v=\"huge\"} 1.5e300\n\
         values{v=\"neg\"} -0.25\n"
    );
}

#[test]
fn collectors_write_after_registered_families() {
    let registry = Registry::new();
    ok(registry.counter("a_total", "a")).inc();
    registry.register_collector(|w| {
        let mut read = w.counter("mocap_serial_bytes_total", "Bytes read per port.")?;
        read.sample(&[("source", "/dev/ttyUSB0")], 1024_u64)?;
        read.sample(&[("source", "/dev/ttyUSB1")], 0_u64)?;
        drop(read);
        w.gauge("mocap_store_frames", "Frames held.")?
            .sample(&[], 12_usize)?;
        // A family with no samples leaves nothing.
        w.gauge("mocap_unused", "unused")?;
        Ok(())
    });
    assert_eq!(
        registry.encode(),
        "# HELP a_total a\n# TYPE a_total counter\na_total 1\n\
         # HELP mocap_serial_bytes_total Bytes read per port.\n\
         # TYPE mocap_serial_bytes_total counter\n\
         mocap_serial_bytes_total{source=\"/dev/ttyUSB0\"} 1024\n\
         mocap_serial_bytes_total{source=\"/dev/ttyUSB1\"} 0\n\
         # HELP mocap_store_frames Frames held.\n# TYPE mocap_store_frames gauge\n\
         mocap_store_frames 12\n"
    );
}

#[test]
fn a_failing_collector_keeps_the_output_valid() {
    let registry = Registry::new();
    ok(registry.counter("a_total", "a")).inc();
    registry.register_collector(|w| {
        w.gauge("good", "g")?.sample(&[], 1_i64)?;
        // Clashes with the registered counter: refused, nothing written.
        w.counter("a_total", "again")?.sample(&[], 2_u64)?;
        Ok(())
    });
    registry.register_collector(|w| {
        let mut g = w.gauge("bad_label", "b")?;
        g.sample(&[("ok", "1")], 1_i64)?;
        g.sample(&[("__reserved", "1")], 2_i64)?;
        Ok(())
    });
    registry.register_collector(|w| w.gauge("after", "a")?.sample(&[], 3_i64));
    assert_eq!(
        registry.encode(),
        "# HELP a_total a\n# TYPE a_total counter\na_total 1\n\
         # HELP good g\n# TYPE good gauge\ngood 1\n\
         # HELP bad_label b\n# TYPE bad_label gauge\nbad_label{ok=\"1\"} 1\n\
         # HELP after a\n# TYPE after gauge\nafter 3\n"
    );
}

#[test]
fn a_collector_may_register_metrics_without_deadlock() {
    let registry = std::sync::Arc::new(Registry::new());
    let inner = std::sync::Arc::downgrade(&registry);
    registry.register_collector(move |_| {
        if let Some(registry) = inner.upgrade() {
            // Second scrape finds it taken; either way no deadlock.
            let _ = registry.counter("late_total", "registered from a collector");
        }
        Ok(())
    });
    let _ = registry.encode();
    assert_eq!(
        registry.encode(),
        "# HELP late_total registered from a collector\n# TYPE late_total counter\nlate_total 0\n"
    );
}
