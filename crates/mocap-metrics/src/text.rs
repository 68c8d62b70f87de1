//! Writing the text exposition format 0.0.4: names, escaping and number formatting.

use std::fmt::Write as _;

use crate::{MetricsError, Result};

/// Checks `[a-zA-Z_:][a-zA-Z0-9_:]*`.
pub(crate) fn validate_metric_name(name: &str) -> Result<()> {
    let mut chars = name.chars();
    let first_ok = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_' || c == ':');
    if first_ok && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':') {
        Ok(())
    } else {
        Err(MetricsError::InvalidMetricName(name.to_owned()))
    }
}

/// Checks `[a-zA-Z_][a-zA-Z0-9_]*` without the reserved `__` prefix; `le` is reserved on
/// histograms, where it carries the bucket bound.
pub(crate) fn validate_label_name(metric: &str, label: &str, histogram: bool) -> Result<()> {
    let mut chars = label.chars();
    let first_ok = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
    let invalid = |extra| MetricsError::InvalidLabelName {
        metric: metric.to_owned(),
        label: label.to_owned(),
        extra,
    };
    if !first_ok || !chars.all(|c| c.is_ascii_alphanumeric() || c == '_') || label.starts_with("__")
    {
        return Err(invalid(""));
    }
    if histogram && label == "le" {
        return Err(invalid(", and `le` is reserved on histograms"));
    }
    Ok(())
}

/// Writes a `# HELP` and a `# TYPE` line.
pub(crate) fn write_header(out: &mut String, name: &str, help: &str, kind: &str) {
    out.push_str("# HELP ");
    out.push_str(name);
    out.push(' ');
    for c in help.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push_str("\n# TYPE ");
    out.push_str(name);
    out.push(' ');
    out.push_str(kind);
    out.push('\n');
}

fn write_label_value(out: &mut String, value: &str) {
    for c in value.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
}

/// Writes `name{l1="v1",...,le="bound"}` (the braces only when there are labels).
pub(crate) fn write_series(
    out: &mut String,
    name: &str,
    suffix: &str,
    labels: impl Iterator<Item = (impl AsRef<str>, impl AsRef<str>)>,
    le: Option<f64>,
) {
    out.push_str(name);
    out.push_str(suffix);
    let mut any = false;
    for (label, value) in labels {
        out.push(if any { ',' } else { '{' });
        any = true;
        out.push_str(label.as_ref());
        out.push_str("=\"");
        write_label_value(out, value.as_ref());
        out.push('"');
    }
    if let Some(bound) = le {
        out.push(if any { ',' } else { '{' });
        any = true;
        out.push_str("le=\"");
        write_f64(out, bound);
        out.push('"');
    }
    if any {
        out.push('}');
    }
}

/// A float as the format's parsers read it: `+Inf`, `-Inf`, `NaN`, or the shortest decimal that
/// reads back to the same value (an exponent for very large or small magnitudes, no `.0` on
/// integers so that `le` bounds match other exporters).
pub(crate) fn write_f64(out: &mut String, value: f64) {
    if value.is_nan() {
        out.push_str("NaN");
    } else if value == f64::INFINITY {
        out.push_str("+Inf");
    } else if value == f64::NEG_INFINITY {
        out.push_str("-Inf");
    } else {
        let start = out.len();
        let _ = write!(out, "{value:?}");
        if out[start..].ends_with(".0") {
            out.truncate(out.len() - 2);
        }
    }
}

/// A sample's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SampleValue {
    /// A count, written exactly.
    U64(u64),
    /// A signed level, written exactly.
    I64(i64),
    /// A measurement.
    F64(f64),
}

impl SampleValue {
    pub(crate) fn write(self, out: &mut String) {
        match self {
            Self::U64(v) => {
                let _ = write!(out, "{v}");
            }
            Self::I64(v) => {
                let _ = write!(out, "{v}");
            }
            Self::F64(v) => write_f64(out, v),
        }
    }
}

impl From<u64> for SampleValue {
    fn from(v: u64) -> Self {
        Self::U64(v)
    }
}
impl From<u32> for SampleValue {
    fn from(v: u32) -> Self {
        Self::U64(v.into())
    }
}
impl From<usize> for SampleValue {
    fn from(v: usize) -> Self {
        Self::U64(u64::try_from(v).unwrap_or(u64::MAX))
    }
}
impl From<i64> for SampleValue {
    fn from(v: i64) -> Self {
        Self::I64(v)
    }
}
impl From<i32> for SampleValue {
    fn from(v: i32) -> Self {
        Self::I64(v.into())
    }
}
impl From<f64> for SampleValue {
    fn from(v: f64) -> Self {
        Self::F64(v)
    }
}
impl From<f32> for SampleValue {
    fn from(v: f32) -> Self {
        Self::F64(v.into())
    }
}
