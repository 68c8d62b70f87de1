//! Names, labels and buckets are checked at registration: errors, never panics.

use mocap_metrics::{MetricsError, Registry, exponential_buckets};

#[test]
fn metric_names_outside_the_alphabet_are_errors() {
    let registry = Registry::new();
    for bad in ["", "1abc", "a-b", "a b", "é", "a.b"] {
        let err = registry.gauge(bad, "h").err();
        assert!(
            matches!(&err, Some(MetricsError::InvalidMetricName(n)) if n == bad),
            "{bad:?}: {err:?}"
        );
    }
    for good in ["a", "_a", ":a", "a:b_c9", "A"] {
        assert!(registry.gauge(good, "h").is_ok(), "{good}");
    }
}

#[test]
fn counters_must_end_in_total() {
    let registry = Registry::new();
    let err = registry.counter("mocap_frames", "h").err();
    assert!(
        matches!(err, Some(MetricsError::CounterSuffix(_))),
        "{err:?}"
    );
    let message = err.map(|e| e.to_string()).unwrap_or_default();
    assert!(
        message.contains("mocap_frames") && message.contains("_total"),
        "{message}"
    );
}

#[test]
fn label_names_are_checked() {
    let registry = Registry::new();
    for bad in ["", "1a", "a:b", "__x", "a-b"] {
        let err = registry.counter_family("x_total", "h", &[bad]).err();
        assert!(
            matches!(&err, Some(MetricsError::InvalidLabelName { label, .. }) if label == bad),
            "{bad:?}: {err:?}"
        );
    }
    let err = registry.counter_family("x_total", "h", &["a", "a"]).err();
    assert!(
        matches!(err, Some(MetricsError::InvalidLabelName { .. })),
        "{err:?}"
    );
    let err = registry
        .histogram_family("h_seconds", "h", &["le"], &[1.0])
        .err();
    assert!(
        matches!(err, Some(MetricsError::InvalidLabelName { .. })),
        "{err:?}"
    );
}

#[test]
fn duplicates_and_histogram_series_clash() {
    let registry = Registry::new();
    assert!(registry.gauge("g", "h").is_ok());
    assert!(matches!(
        registry.gauge("g", "h"),
        Err(MetricsError::Duplicate(_))
    ));
    assert!(registry.histogram("lat_seconds", "h", &[1.0]).is_ok());
    assert!(matches!(
        registry.gauge("lat_seconds_count", "h"),
        Err(MetricsError::Duplicate(_))
    ));
    assert!(registry.gauge("x_sum", "h").is_ok());
    assert!(matches!(
        registry.histogram("x", "h", &[1.0]),
        Err(MetricsError::Duplicate(_))
    ));
}

#[test]
fn wrong_labels_are_errors() {
    let registry = Registry::new();
    let family = registry
        .counter_family("x_total", "h", &["avatar", "source"])
        .unwrap_or_else(|e| panic!("{e}"));
    for labels in [
        &[("avatar", "0")][..],
        &[("avatar", "0"), ("port", "1")][..],
        &[("avatar", "0"), ("avatar", "1")][..],
        &[("avatar", "0"), ("source", "s"), ("x", "y")][..],
    ] {
        let err = family.with_labels(labels).err();
        assert!(
            matches!(err, Some(MetricsError::LabelMismatch { .. })),
            "{labels:?}: {err:?}"
        );
    }
    let message = family
        .with_labels(&[])
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(message.contains("avatar, source"), "{message}");
}

#[test]
fn buckets_must_be_finite_and_increasing() {
    let registry = Registry::new();
    for bounds in [
        &[1.0, 1.0][..],
        &[2.0, 1.0][..],
        &[f64::NAN][..],
        &[1.0, f64::INFINITY][..],
    ] {
        let err = registry.histogram("h", "h", bounds).err();
        assert!(
            matches!(err, Some(MetricsError::InvalidBuckets { .. })),
            "{bounds:?}: {err:?}"
        );
    }
    assert!(registry.histogram("h", "h", &[]).is_ok());
    assert!(mocap_metrics::Histogram::new(&[0.5, 0.1]).is_err());
}

#[test]
fn exponential_buckets_grow_by_the_factor() {
    let bounds = exponential_buckets(0.001, 2.0, 4).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(bounds, [0.001, 0.002, 0.004, 0.008]);
    assert!(exponential_buckets(0.0, 2.0, 4).is_err());
    assert!(exponential_buckets(1.0, 1.0, 4).is_err());
    assert!(exponential_buckets(1.0, 2.0, 0).is_err());
    assert!(exponential_buckets(1.0, 2.0, 65).is_err());
}
