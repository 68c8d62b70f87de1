//! Time of `TokenSet::role_of` for a matching token, a token sharing all but its last byte with
//! a stored one, a token differing in its first byte, an empty one and an oversize one, over a
//! set of 8 tokens. The comparison covers every stored token over 256 bytes each, so the first
//! four should take the same time; only the oversize one (refused by its length, which the
//! presenter knows) is faster.

#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented functions"
)]

use std::fmt::Write as _;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use mocap_auth::TokenSet;

fn tokens() -> (TokenSet, String) {
    let mut text = String::new();
    for i in 0..8 {
        let role = if i % 2 == 0 { "control" } else { "read" };
        let _ = writeln!(text, "{role} token-{i:02}-0123456789abcdefghijklmnop");
    }
    (
        TokenSet::parse(&text).unwrap(),
        "token-07-0123456789abcdefghijklmnop".to_owned(),
    )
}

fn role_of(c: &mut Criterion) {
    let (set, last) = tokens();
    let mut prefix = last.clone().into_bytes();
    if let Some(b) = prefix.last_mut() {
        *b = b'!';
    }
    let mut first = last.clone().into_bytes();
    first[0] = b'!';
    let oversize = vec![b'a'; 300];
    let mut group = c.benchmark_group("role_of");
    group.bench_function("match_last_token", |b| {
        b.iter(|| set.role_of(black_box(last.as_bytes())));
    });
    group.bench_function("all_but_last_byte", |b| {
        b.iter(|| set.role_of(black_box(&prefix)));
    });
    group.bench_function("first_byte_differs", |b| {
        b.iter(|| set.role_of(black_box(&first)));
    });
    group.bench_function("empty", |b| b.iter(|| set.role_of(black_box(b""))));
    group.bench_function("oversize_300_bytes", |b| {
        b.iter(|| set.role_of(black_box(&oversize)));
    });
    group.finish();
}

criterion_group!(benches, role_of);
criterion_main!(benches);
