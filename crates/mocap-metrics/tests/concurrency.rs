//! Many threads updating the same metrics lose no update.

use std::sync::Arc;

use mocap_metrics::Registry;

const THREADS: usize = 8;
const PER_THREAD: u64 = 100_000;

#[test]
fn counter_total_is_exact() {
    let registry = Registry::new();
    let family = registry
        .counter_family("x_total", "h", &["avatar"])
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::scope(|scope| {
        for _ in 0..THREADS {
            let family = family.clone();
            scope.spawn(move || {
                // Every thread looks the label set up itself: all must get the same counter.
                let counter = family
                    .with_labels(&[("avatar", "0")])
                    .unwrap_or_else(|e| panic!("{e}"));
                for _ in 0..PER_THREAD {
                    counter.inc();
                }
            });
        }
    });
    let counter = family
        .with_labels(&[("avatar", "0")])
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(counter.get(), THREADS as u64 * PER_THREAD);
    assert!(registry.encode().contains(&format!(
        "x_total{{avatar=\"0\"}} {}\n",
        THREADS as u64 * PER_THREAD
    )));
}

#[test]
fn gauges_and_histograms_are_exact() {
    let registry = Registry::new();
    let gauge = registry.gauge("g", "h").unwrap_or_else(|e| panic!("{e}"));
    let float = registry
        .float_gauge("f", "h")
        .unwrap_or_else(|e| panic!("{e}"));
    let histogram = registry
        .histogram("h_seconds", "h", &[0.5])
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::scope(|scope| {
        for t in 0..THREADS {
            let (gauge, float, histogram) = (
                Arc::clone(&gauge),
                Arc::clone(&float),
                Arc::clone(&histogram),
            );
            scope.spawn(move || {
                for i in 0..PER_THREAD {
                    gauge.inc();
                    if i % 2 == 0 {
                        gauge.dec();
                    }
                    // 0.25 and 1.0 are exact in binary, so the float sums are exact too.
                    float.add(0.25);
                    histogram.observe(if (i + t as u64) % 2 == 0 { 0.25 } else { 1.0 });
                }
            });
        }
    });
    let total = THREADS as u64 * PER_THREAD;
    assert_eq!(gauge.get(), i64::try_from(total / 2).unwrap_or(i64::MAX));
    assert!((float.get() - total as f64 * 0.25).abs() < f64::EPSILON);
    let snapshot = histogram.snapshot();
    assert_eq!(snapshot.count, total);
    assert_eq!(snapshot.cumulative_buckets, vec![(0.5, total / 2)]);
    assert!((snapshot.sum_s - (total / 2) as f64 * 1.25).abs() < f64::EPSILON);
}

#[test]
fn scraping_while_updating_stays_consistent() {
    let registry = Arc::new(Registry::new());
    let histogram = registry
        .histogram("h_seconds", "h", &[0.1, 1.0])
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::scope(|scope| {
        for _ in 0..2 {
            let histogram = Arc::clone(&histogram);
            scope.spawn(move || {
                for i in 0..PER_THREAD {
                    histogram.observe(if i % 3 == 0 { 0.05 } else { 5.0 });
                }
            });
        }
        for _ in 0..50 {
            let text = registry.encode();
            let value = |series: &str| -> u64 {
                text.lines()
                    .find_map(|line| line.strip_prefix(series))
                    .and_then(|v| v.trim().parse().ok())
                    .unwrap_or_else(|| panic!("{series} missing in {text}"))
            };
            // One snapshot: the +Inf bucket equals _count and buckets never decrease.
            let b1 = value("h_seconds_bucket{le=\"0.1\"}");
            let b2 = value("h_seconds_bucket{le=\"1\"}");
            let inf = value("h_seconds_bucket{le=\"+Inf\"}");
            assert!(b1 <= b2 && b2 <= inf);
            assert_eq!(inf, value("h_seconds_count"));
        }
    });
}
