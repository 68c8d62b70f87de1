//! Cost of one update of the hot-path metric types, alone and with two threads updating the
//! same metric, beside a `Mutex<u64>` baseline.

#![allow(
    missing_docs,
    reason = "criterion_group! generates an undocumented function"
)]

use std::hint::black_box;
use std::sync::{Barrier, Mutex, PoisonError};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use mocap_metrics::{Counter, DEFAULT_LATENCY_BUCKETS_S, Histogram};

/// Runs `op` `iters` times on each of `threads` threads at once; the time is wall-clock from the
/// common start to the last thread's end, so one "iteration" is one update per thread.
fn contended(threads: usize, iters: u64, op: &(impl Fn(u64) + Sync)) -> Duration {
    let barrier = Barrier::new(threads + 1);
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    barrier.wait();
                    for i in 0..iters {
                        op(i);
                    }
                })
            })
            .collect();
        barrier.wait();
        let start = Instant::now();
        for handle in handles {
            let _ = handle.join();
        }
        start.elapsed()
    })
}

/// Observations spread over the buckets (50 µs to 1.3 s).
fn observation_s(i: u64) -> f64 {
    0.000_05 * f64::from(1_u32 << (i % 15))
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("update");
    let counter = Counter::new();
    let mutex = Mutex::new(0_u64);
    let histogram = Histogram::new(DEFAULT_LATENCY_BUCKETS_S).unwrap_or_else(|e| panic!("{e}"));

    group.bench_function("counter_inc/1_thread", |b| {
        b.iter(|| black_box(&counter).inc());
    });
    group.bench_function("mutex_u64_inc/1_thread", |b| {
        b.iter(|| {
            *black_box(&mutex)
                .lock()
                .unwrap_or_else(PoisonError::into_inner) += 1;
        });
    });
    let mut i = 0_u64;
    group.bench_function("histogram_observe/1_thread", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            black_box(&histogram).observe(observation_s(i));
        });
    });

    group.bench_function("counter_inc/2_threads", |b| {
        b.iter_custom(|iters| contended(2, iters, &|_| black_box(&counter).inc()));
    });
    group.bench_function("mutex_u64_inc/2_threads", |b| {
        b.iter_custom(|iters| {
            contended(2, iters, &|_| {
                *black_box(&mutex)
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner) += 1;
            })
        });
    });
    group.bench_function("histogram_observe/2_threads", |b| {
        b.iter_custom(|iters| {
            contended(2, iters, &|i| {
                black_box(&histogram).observe(observation_s(i));
            })
        });
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
