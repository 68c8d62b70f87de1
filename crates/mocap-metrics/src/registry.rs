//! The registry: registered families, scrape-time collectors, and the text encoding.

use std::collections::HashSet;
use std::fmt;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use crate::metric::validate_buckets;
use crate::text::{
    SampleValue, validate_label_name, validate_metric_name, write_header, write_series,
};
use crate::{Counter, FloatGauge, Gauge, Histogram, MetricsError, Result};

/// One encodable family of registered metrics.
trait EncodeFamily: Send + Sync {
    fn encode(&self, out: &mut String);
}

/// How a metric type writes its samples.
trait EncodeMetric {
    const KIND: &'static str;
    fn encode(&self, out: &mut String, name: &str, label_names: &[String], values: &[String]);
}

fn labels<'a>(
    names: &'a [String],
    values: &'a [String],
) -> impl Iterator<Item = (&'a String, &'a String)> {
    names.iter().zip(values)
}

fn encode_value(
    out: &mut String,
    name: &str,
    label_names: &[String],
    values: &[String],
    value: SampleValue,
) {
    write_series(out, name, "", labels(label_names, values), None);
    out.push(' ');
    value.write(out);
    out.push('\n');
}

impl EncodeMetric for Counter {
    const KIND: &'static str = "counter";
    fn encode(&self, out: &mut String, name: &str, label_names: &[String], values: &[String]) {
        encode_value(out, name, label_names, values, self.get().into());
    }
}

impl EncodeMetric for Gauge {
    const KIND: &'static str = "gauge";
    fn encode(&self, out: &mut String, name: &str, label_names: &[String], values: &[String]) {
        encode_value(out, name, label_names, values, self.get().into());
    }
}

impl EncodeMetric for FloatGauge {
    const KIND: &'static str = "gauge";
    fn encode(&self, out: &mut String, name: &str, label_names: &[String], values: &[String]) {
        encode_value(out, name, label_names, values, self.get().into());
    }
}

impl EncodeMetric for Histogram {
    const KIND: &'static str = "histogram";
    fn encode(&self, out: &mut String, name: &str, label_names: &[String], values: &[String]) {
        let snapshot = self.snapshot();
        for &(bound, count) in &snapshot.cumulative_buckets {
            write_series(
                out,
                name,
                "_bucket",
                labels(label_names, values),
                Some(bound),
            );
            out.push(' ');
            SampleValue::U64(count).write(out);
            out.push('\n');
        }
        write_series(
            out,
            name,
            "_bucket",
            labels(label_names, values),
            Some(f64::INFINITY),
        );
        out.push(' ');
        SampleValue::U64(snapshot.count).write(out);
        out.push('\n');
        write_series(out, name, "_sum", labels(label_names, values), None);
        out.push(' ');
        SampleValue::F64(snapshot.sum_s).write(out);
        out.push('\n');
        write_series(out, name, "_count", labels(label_names, values), None);
        out.push(' ');
        SampleValue::U64(snapshot.count).write(out);
        out.push('\n');
    }
}

type Children<M> = Vec<(Vec<String>, Arc<M>)>;

struct FamilyInner<M> {
    name: String,
    help: String,
    label_names: Vec<String>,
    children: Mutex<Children<M>>,
    new_metric: Box<dyn Fn() -> M + Send + Sync>,
}

fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    // Every critical section leaves the data consistent, so a panic elsewhere does not taint it.
    mutex.lock().unwrap_or_else(PoisonError::into_inner)
}

impl<M: EncodeMetric + Send + Sync> EncodeFamily for FamilyInner<M> {
    fn encode(&self, out: &mut String) {
        let children = lock(&self.children).clone();
        if children.is_empty() {
            return;
        }
        write_header(out, &self.name, &self.help, M::KIND);
        for (values, metric) in &children {
            metric.encode(out, &self.name, &self.label_names, values);
        }
    }
}

/// A labelled family of one metric type: each distinct label set is registered once with
/// [`Family::with_labels`] and the returned `Arc` is then updated lock-free.
///
/// Cloning is cheap and refers to the same family.
pub struct Family<M> {
    inner: Arc<FamilyInner<M>>,
}

impl<M> Clone for Family<M> {
    fn clone(&self) -> Self {
        Self {
            inner: Arc::clone(&self.inner),
        }
    }
}

impl<M> fmt::Debug for Family<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Family")
            .field("name", &self.inner.name)
            .field("label_names", &self.inner.label_names)
            .field("children", &lock(&self.inner.children).len())
            .finish()
    }
}

impl<M> Family<M> {
    /// The family's metric name.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.inner.name
    }

    /// The label names the family was registered with, in exposition order.
    #[must_use]
    pub fn label_names(&self) -> &[String] {
        &self.inner.label_names
    }

    /// Puts `labels` (any order, each registered name exactly once) into exposition order.
    fn values_of(&self, labels: &[(&str, &str)]) -> Result<Vec<String>> {
        let names = &self.inner.label_names;
        let mismatch = || MetricsError::LabelMismatch {
            metric: self.inner.name.clone(),
            expected: names.join(", "),
            given: labels
                .iter()
                .map(|(name, _)| *name)
                .collect::<Vec<_>>()
                .join(", "),
        };
        if labels.len() != names.len() {
            return Err(mismatch());
        }
        names
            .iter()
            .map(|name| {
                let mut found = labels.iter().filter(|(given, _)| given == name);
                match (found.next(), found.next()) {
                    (Some((_, value)), None) => Ok((*value).to_owned()),
                    _ => Err(mismatch()),
                }
            })
            .collect()
    }

    /// The metric of one label set, created at zero on first use; the same `Arc` for the same
    /// values after that. Takes a lock: call once per label set and keep the `Arc`.
    pub fn with_labels(&self, labels: &[(&str, &str)]) -> Result<Arc<M>> {
        let values = self.values_of(labels)?;
        let mut children = lock(&self.inner.children);
        if let Some((_, metric)) = children.iter().find(|(v, _)| *v == values) {
            return Ok(Arc::clone(metric));
        }
        let metric = Arc::new((self.inner.new_metric)());
        children.push((values, Arc::clone(&metric)));
        Ok(metric)
    }

    /// Stops exposing one label set (e.g. a source that was removed). Returns whether it was
    /// there; `Arc`s still held keep working but are no longer scraped.
    pub fn remove(&self, labels: &[(&str, &str)]) -> Result<bool> {
        let values = self.values_of(labels)?;
        let mut children = lock(&self.inner.children);
        let before = children.len();
        children.retain(|(v, _)| *v != values);
        Ok(children.len() != before)
    }
}

/// A scrape-time collector: writes values kept elsewhere (e.g. a source's atomic statistics)
/// each time the registry is encoded.
pub type Collector = Box<dyn Fn(&mut MetricWriter<'_>) -> Result<()> + Send + Sync>;

#[derive(Default)]
struct RegistryInner {
    /// Every series name taken (a histogram takes its `_bucket`, `_sum` and `_count` too).
    taken: HashSet<String>,
    families: Vec<Arc<dyn EncodeFamily>>,
    collectors: Vec<Arc<Collector>>,
}

/// The set of metrics one endpoint exposes: registered families (encoded in registration order)
/// followed by the output of the collectors (in registration order).
#[derive(Default)]
pub struct Registry {
    inner: Mutex<RegistryInner>,
}

impl fmt::Debug for Registry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let inner = lock(&self.inner);
        f.debug_struct("Registry")
            .field("families", &inner.families.len())
            .field("collectors", &inner.collectors.len())
            .finish()
    }
}

fn series_names(name: &str, histogram: bool) -> Vec<String> {
    if histogram {
        ["", "_bucket", "_sum", "_count"]
            .iter()
            .map(|suffix| format!("{name}{suffix}"))
            .collect()
    } else {
        vec![name.to_owned()]
    }
}

fn reserve(taken: &mut HashSet<String>, name: &str, histogram: bool) -> Result<()> {
    let series = series_names(name, histogram);
    if let Some(clash) = series.iter().find(|s| taken.contains(s.as_str())) {
        return Err(MetricsError::Duplicate(clash.clone()));
    }
    taken.extend(series);
    Ok(())
}

fn validate_family(name: &str, kind: &str, label_names: &[&str]) -> Result<()> {
    validate_metric_name(name)?;
    if kind == "counter" && !name.ends_with("_total") {
        return Err(MetricsError::CounterSuffix(name.to_owned()));
    }
    for (i, label) in label_names.iter().enumerate() {
        validate_label_name(name, label, kind == "histogram")?;
        if label_names[..i].contains(label) {
            return Err(MetricsError::InvalidLabelName {
                metric: name.to_owned(),
                label: (*label).to_owned(),
                extra: ", and each label name once",
            });
        }
    }
    Ok(())
}

impl Registry {
    /// An empty registry.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    fn register<M: EncodeMetric + Send + Sync + 'static>(
        &self,
        name: &str,
        help: &str,
        label_names: &[&str],
        new_metric: Box<dyn Fn() -> M + Send + Sync>,
    ) -> Result<Family<M>> {
        validate_family(name, M::KIND, label_names)?;
        let family = Family {
            inner: Arc::new(FamilyInner {
                name: name.to_owned(),
                help: help.to_owned(),
                label_names: label_names.iter().map(|&l| l.to_owned()).collect(),
                children: Mutex::new(Vec::new()),
                new_metric,
            }),
        };
        let mut inner = lock(&self.inner);
        reserve(&mut inner.taken, name, M::KIND == "histogram")?;
        inner
            .families
            .push(Arc::clone(&family.inner) as Arc<dyn EncodeFamily>);
        Ok(family)
    }

    /// Registers a counter family; `name` must end in `_total`.
    pub fn counter_family(
        &self,
        name: &str,
        help: &str,
        label_names: &[&str],
    ) -> Result<Family<Counter>> {
        self.register(name, help, label_names, Box::new(Counter::new))
    }

    /// Registers an integer gauge family.
    pub fn gauge_family(
        &self,
        name: &str,
        help: &str,
        label_names: &[&str],
    ) -> Result<Family<Gauge>> {
        self.register(name, help, label_names, Box::new(Gauge::new))
    }

    /// Registers a float gauge family.
    pub fn float_gauge_family(
        &self,
        name: &str,
        help: &str,
        label_names: &[&str],
    ) -> Result<Family<FloatGauge>> {
        self.register(name, help, label_names, Box::new(FloatGauge::new))
    }

    /// Registers a histogram family over `upper_bounds_s` (finite, strictly increasing; `+Inf`
    /// is implied). `le` is not allowed as a label name.
    pub fn histogram_family(
        &self,
        name: &str,
        help: &str,
        label_names: &[&str],
        upper_bounds_s: &[f64],
    ) -> Result<Family<Histogram>> {
        validate_buckets(name, upper_bounds_s)?;
        let bounds: Arc<[f64]> = upper_bounds_s.into();
        self.register(
            name,
            help,
            label_names,
            Box::new(move || Histogram::with_valid_bounds(&bounds)),
        )
    }

    /// Registers an unlabelled counter; `name` must end in `_total`.
    pub fn counter(&self, name: &str, help: &str) -> Result<Arc<Counter>> {
        self.counter_family(name, help, &[])?.with_labels(&[])
    }

    /// Registers an unlabelled integer gauge.
    pub fn gauge(&self, name: &str, help: &str) -> Result<Arc<Gauge>> {
        self.gauge_family(name, help, &[])?.with_labels(&[])
    }

    /// Registers an unlabelled float gauge.
    pub fn float_gauge(&self, name: &str, help: &str) -> Result<Arc<FloatGauge>> {
        self.float_gauge_family(name, help, &[])?.with_labels(&[])
    }

    /// Registers an unlabelled histogram over `upper_bounds_s`.
    pub fn histogram(
        &self,
        name: &str,
        help: &str,
        upper_bounds_s: &[f64],
    ) -> Result<Arc<Histogram>> {
        self.histogram_family(name, help, &[], upper_bounds_s)?
            .with_labels(&[])
    }

    /// Adds a collector run at every scrape, after the registered families. An error it
    /// returns is logged; what it wrote before the error stays in the output (each sample is
    /// checked before it is written, so the output stays valid).
    pub fn register_collector(
        &self,
        collector: impl Fn(&mut MetricWriter<'_>) -> Result<()> + Send + Sync + 'static,
    ) {
        lock(&self.inner)
            .collectors
            .push(Arc::new(Box::new(collector)));
    }

    /// The text exposition (format 0.0.4) of every metric, collectors included.
    #[must_use]
    pub fn encode(&self) -> String {
        // Copy out under the lock and encode without it, so a collector may use the registry.
        let (families, collectors, taken) = {
            let inner = lock(&self.inner);
            (
                inner.families.clone(),
                inner.collectors.clone(),
                inner.taken.clone(),
            )
        };
        let mut out = String::new();
        for family in &families {
            family.encode(&mut out);
        }
        let mut writer = MetricWriter {
            out: &mut out,
            taken,
        };
        for collector in &collectors {
            if let Err(error) = collector(&mut writer) {
                tracing::warn!(%error, "metrics collector failed; its remaining samples are left out");
            }
        }
        out
    }
}

/// What a collector writes to at scrape time. Open each family once with
/// [`MetricWriter::counter`], [`MetricWriter::gauge`] or [`MetricWriter::untyped`], then write
/// all its samples (e.g. one per source) before opening the next.
pub struct MetricWriter<'a> {
    out: &'a mut String,
    taken: HashSet<String>,
}

impl fmt::Debug for MetricWriter<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MetricWriter")
            .field("bytes", &self.out.len())
            .finish_non_exhaustive()
    }
}

impl MetricWriter<'_> {
    fn open(&mut self, name: &str, help: &str, kind: &'static str) -> Result<SampleWriter<'_>> {
        validate_family(name, kind, &[])?;
        reserve(&mut self.taken, name, false)?;
        Ok(SampleWriter {
            out: self.out,
            name: name.to_owned(),
            help: help.to_owned(),
            kind,
            header_written: false,
        })
    }

    /// Opens a counter family; `name` must end in `_total`.
    pub fn counter(&mut self, name: &str, help: &str) -> Result<SampleWriter<'_>> {
        self.open(name, help, "counter")
    }

    /// Opens a gauge family.
    pub fn gauge(&mut self, name: &str, help: &str) -> Result<SampleWriter<'_>> {
        self.open(name, help, "gauge")
    }

    /// Opens a family of no declared type (`untyped`).
    pub fn untyped(&mut self, name: &str, help: &str) -> Result<SampleWriter<'_>> {
        self.open(name, help, "untyped")
    }
}

/// The samples of one family written by a collector. `# HELP` and `# TYPE` are written with the
/// first sample, so a family without samples leaves no trace.
pub struct SampleWriter<'a> {
    out: &'a mut String,
    name: String,
    help: String,
    kind: &'static str,
    header_written: bool,
}

impl fmt::Debug for SampleWriter<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SampleWriter")
            .field("name", &self.name)
            .field("kind", &self.kind)
            .finish_non_exhaustive()
    }
}

impl SampleWriter<'_> {
    /// Writes one sample with `labels` (written in the order given; label values may hold any
    /// text and are escaped).
    pub fn sample(&mut self, labels: &[(&str, &str)], value: impl Into<SampleValue>) -> Result<()> {
        for (i, (label, _)) in labels.iter().enumerate() {
            validate_label_name(&self.name, label, false)?;
            if labels[..i].iter().any(|(earlier, _)| earlier == label) {
                return Err(MetricsError::InvalidLabelName {
                    metric: self.name.clone(),
                    label: (*label).to_owned(),
                    extra: ", and each label name once",
                });
            }
        }
        if !self.header_written {
            write_header(self.out, &self.name, &self.help, self.kind);
            self.header_written = true;
        }
        write_series(
            self.out,
            &self.name,
            "",
            labels.iter().map(|&(l, v)| (l, v)),
            None,
        );
        self.out.push(' ');
        value.into().write(self.out);
        self.out.push('\n');
        Ok(())
    }
}
