use std::io;

use thiserror::Error;

/// Errors of metric registration, scrape-time collection and the HTTP endpoint.
#[derive(Debug, Error)]
pub enum MetricsError {
    /// A metric name outside the exposition format's alphabet.
    #[error("metric name `{0}` is invalid: allowed [a-zA-Z_:][a-zA-Z0-9_:]*")]
    InvalidMetricName(String),
    /// A label name outside the exposition format's alphabet, or one it reserves.
    #[error(
        "label name `{label}` of metric `{metric}` is invalid: allowed [a-zA-Z_][a-zA-Z0-9_]*, \
         not starting with `__`{extra}"
    )]
    InvalidLabelName {
        /// The metric the label belongs to.
        metric: String,
        /// The label name given.
        label: String,
        /// A further rule that was broken, if any (e.g. `le` on a histogram).
        extra: &'static str,
    },
    /// A counter whose name does not end in `_total`, as the exposition format's convention
    /// requires.
    #[error("counter name `{0}` must end in `_total`")]
    CounterSuffix(String),
    /// A name (or one of a histogram's `_bucket`, `_sum`, `_count` series) already taken.
    #[error("metric name `{0}` is already registered or written in this scrape")]
    Duplicate(String),
    /// Histogram bucket bounds that are not finite and strictly increasing.
    #[error("histogram `{metric}` buckets are invalid: {reason}")]
    InvalidBuckets {
        /// The histogram's name (empty for a histogram built outside a registry).
        metric: String,
        /// What is wrong, with the allowed range.
        reason: String,
    },
    /// Labels given to a family that do not match the names it was registered with.
    #[error("metric `{metric}` takes labels [{expected}]: got [{given}]")]
    LabelMismatch {
        /// The family's name.
        metric: String,
        /// The label names the family was registered with.
        expected: String,
        /// The label names given.
        given: String,
    },
    /// A socket error of the HTTP endpoint.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The operating system's error.
        #[source]
        source: io::Error,
    },
}

/// Result of this crate.
pub type Result<T, E = MetricsError> = std::result::Result<T, E>;
