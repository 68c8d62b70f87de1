//! The daemon's Prometheus metrics (docs/operations.md lists them): hot-path counters and
//! histograms the pipelines update, and scrape-time collectors over the counters the sources,
//! the store and the streams keep anyway.

use std::sync::Arc;

use mocap_metrics::{Counter, Family, Histogram, MetricsError, Registry, exponential_buckets};
use mocap_store::Store;
use mocap_wire::ModuleStatus;

use crate::capture::SharedTables;

/// One counter of a source's statistics.
type SourceCounter = fn(&mocap_ingest::SourceStatsSnapshot) -> u64;
/// One counter of a UDP or VMC sender.
type SendCounter = fn(&mocap_udp::SendStats) -> u64;
/// One per-avatar gauge of the store.
type StoreGauge = fn(&mocap_store::AvatarFrames) -> u64;

/// What one avatar's pipeline updates for every sample.
#[derive(Debug, Clone)]
pub struct PipelineMetrics {
    /// Frames the pipeline wrote to the store.
    pub frames_in: Arc<Counter>,
    /// Time to fuse all modules of one sample.
    pub fusion: Arc<Histogram>,
    /// Time to solve one sample into 59 parts.
    pub solve: Arc<Histogram>,
    /// Valid module readings carrying each flag of [`FLAGGED_READINGS`], in its order.
    pub flagged: [Arc<Counter>; 4],
}

/// The module status flags counted per avatar, with their `flag` label values.
pub(crate) const FLAGGED_READINGS: [(ModuleStatus, &str); 4] = [
    (ModuleStatus::GYRO_SATURATED, "gyro_saturated"),
    (ModuleStatus::ACCEL_SATURATED, "accel_saturated"),
    (ModuleStatus::MAG_SATURATED, "mag_saturated"),
    (ModuleStatus::STALE, "stale"),
];

/// The registry and the families the pipelines take their metrics from.
#[derive(Debug, Clone)]
pub struct DaemonMetrics {
    registry: Arc<Registry>,
    frames_in: Family<Counter>,
    fusion: Family<Histogram>,
    solve: Family<Histogram>,
    flagged: Family<Counter>,
}

impl DaemonMetrics {
    /// The daemon's metric families.
    pub fn new() -> Result<Self, MetricsError> {
        let registry = Arc::new(Registry::new());
        // 1 µs to 16 ms: a fusion or solve step takes microseconds; the top buckets catch stalls.
        let buckets = exponential_buckets(1e-6, 2.0, 15)?;
        let frames_in = registry.counter_family(
            "mocap_frames_in_total",
            "Frames written to the store per avatar, from its source through fusion and the solver.",
            &["avatar"],
        )?;
        let fusion = registry.histogram_family(
            "mocap_fusion_seconds",
            "Time to fuse every module of one sample, per avatar.",
            &["avatar"],
            &buckets,
        )?;
        let solve = registry.histogram_family(
            "mocap_solve_seconds",
            "Time to solve one sample into the 59 body parts, per avatar.",
            &["avatar"],
            &buckets,
        )?;
        let flagged = registry.counter_family(
            "mocap_module_readings_flagged_total",
            "Valid module readings the hub flagged, per avatar and flag: a saturated gyroscope, accelerometer or magnetometer axis, or a stale (repeated) reading. Saturated or stale accelerometer and magnetometer readings are left out of the fusion's corrections; a saturated gyroscope, and records the hub fused itself, are counted only.",
            &["avatar", "flag"],
        )?;
        let build = registry.gauge_family(
            "mocap_build_info",
            "The running mocapd version.",
            &["version"],
        )?;
        build
            .with_labels(&[("version", env!("CARGO_PKG_VERSION"))])?
            .set(1);
        Ok(Self {
            registry,
            frames_in,
            fusion,
            solve,
            flagged,
        })
    }

    /// The registry, for the `/metrics` endpoint and the other collectors.
    #[must_use]
    pub fn registry(&self) -> &Arc<Registry> {
        &self.registry
    }

    /// The metrics of one avatar's pipeline.
    pub fn pipeline(&self, avatar: u32) -> Result<PipelineMetrics, MetricsError> {
        let id = avatar.to_string();
        let labels = [("avatar", id.as_str())];
        let [gyro, accel, mag, stale] = FLAGGED_READINGS.map(|(_, flag)| {
            self.flagged
                .with_labels(&[("avatar", id.as_str()), ("flag", flag)])
        });
        Ok(PipelineMetrics {
            frames_in: self.frames_in.with_labels(&labels)?,
            fusion: self.fusion.with_labels(&labels)?,
            solve: self.solve.with_labels(&labels)?,
            flagged: [gyro?, accel?, mag?, stale?],
        })
    }

    /// Drops a removed avatar's series.
    pub fn forget(&self, avatar: u32) {
        let id = avatar.to_string();
        let labels = [("avatar", id.as_str())];
        let _ = self.frames_in.remove(&labels);
        let _ = self.fusion.remove(&labels);
        let _ = self.solve.remove(&labels);
        for (_, flag) in FLAGGED_READINGS {
            let _ = self
                .flagged
                .remove(&[("avatar", id.as_str()), ("flag", flag)]);
        }
    }

    /// A collector over the sources' statistics, read at every scrape.
    pub(crate) fn collect_sources(&self, tables: SharedTables) {
        self.registry.register_collector(move |w| {
            let tables = Arc::clone(
                &tables
                    .read()
                    .unwrap_or_else(std::sync::PoisonError::into_inner),
            );
            let stats: Vec<_> = tables
                .sources
                .iter()
                .map(|s| {
                    let avatar = s.avatar.0.to_string();
                    let path = s.path.display().to_string();
                    (avatar, path, s.kind, s.stats.snapshot())
                })
                .collect();
            let counters: [(&str, &str, SourceCounter); 10] = [
                (
                    "mocap_source_bytes_total",
                    "Bytes read from the source.",
                    |n| n.bytes_received,
                ),
                (
                    "mocap_source_frames_decoded_total",
                    "Wire frames decoded.",
                    |n| n.frames_decoded,
                ),
                (
                    "mocap_source_crc_failures_total",
                    "Wire frames whose CRC-32C did not match.",
                    |n| n.crc_failures,
                ),
                (
                    "mocap_source_resyncs_total",
                    "Times the decoder skipped to the next delimiter.",
                    |n| n.resyncs,
                ),
                (
                    "mocap_source_malformed_total",
                    "Frames with a good CRC but a bad body.",
                    |n| n.malformed,
                ),
                (
                    "mocap_source_samples_total",
                    "Samples delivered to the pipeline.",
                    |n| n.samples,
                ),
                (
                    "mocap_source_gaps_total",
                    "Gaps in the hub's sample counter.",
                    |n| n.gaps,
                ),
                (
                    "mocap_source_frames_lost_total",
                    "Frames missing in those gaps.",
                    |n| n.frames_lost,
                ),
                (
                    "mocap_source_hub_restarts_total",
                    "Hub restarts seen (counter reset).",
                    |n| n.hub_restarts,
                ),
                (
                    "mocap_source_reconnects_total",
                    "Times the port was reopened.",
                    |n| n.reconnects,
                ),
            ];
            for (name, help, value) in counters {
                let mut family = w.counter(name, help)?;
                for (avatar, path, kind, n) in &stats {
                    family.sample(
                        &[("avatar", avatar), ("source", path), ("kind", kind)],
                        value(n),
                    )?;
                }
            }
            let mut connected = w.gauge(
                "mocap_source_connected",
                "1 while the source's port is open.",
            )?;
            for (avatar, path, kind, n) in &stats {
                connected.sample(
                    &[("avatar", avatar), ("source", path), ("kind", kind)],
                    u64::from(n.connected),
                )?;
            }
            Ok(())
        });
    }

    /// A collector over the store's occupancy and live readers.
    pub(crate) fn collect_store(&self, store: Arc<Store>) {
        self.registry.register_collector(move |w| {
            let avatars = store.avatars();
            let gauges: [(&str, &str, StoreGauge); 3] = [
                ("mocap_store_frames", "Frames held per avatar.", |a| {
                    let held = a.held_range().map_or(0, |r| r.newest.0 - r.oldest.0 + 1);
                    held.min(a.capacity() as u64)
                }),
                (
                    "mocap_store_capacity_frames",
                    "Frames each avatar's ring holds when full.",
                    |a| a.capacity() as u64,
                ),
                (
                    "mocap_live_subscribers",
                    "Live readers of each avatar's frames (gRPC streams, UDP and VMC senders).",
                    |a| a.subscriber_count() as u64,
                ),
            ];
            for (name, help, value) in gauges {
                let mut family = w.gauge(name, help)?;
                for a in &avatars {
                    family.sample(&[("avatar", &a.id().0.to_string())], value(a))?;
                }
            }
            Ok(())
        });
    }

    /// Collectors over the live subscriptions' counters.
    pub(crate) fn collect_streams(&self, stats: Arc<mocap_server::StreamStats>) {
        self.registry.register_collector(move |w| {
            let avatars = stats.snapshot();
            let mut sent = w.counter(
                "mocap_stream_frames_sent_total",
                "Frames sent to gRPC live subscribers (one per subscriber per frame).",
            )?;
            for a in &avatars {
                sent.sample(&[("avatar", &a.avatar_id.to_string())], a.frames_sent)?;
            }
            drop(sent);
            let mut skipped = w.counter(
                "mocap_stream_frames_skipped_total",
                "Frames gRPC live subscribers skipped because they fell behind.",
            )?;
            for a in &avatars {
                skipped.sample(&[("avatar", &a.avatar_id.to_string())], a.frames_skipped)?;
            }
            drop(skipped);
            let mut open = w.gauge(
                "mocap_stream_subscriptions",
                "gRPC live subscriptions open now.",
            )?;
            open.sample(&[], stats.active_subscriptions())
        });
    }

    /// Collectors over the UDP stream's and the VMC outputs' counters.
    pub(crate) fn collect_udp(
        &self,
        udp: Option<Arc<mocap_udp::UdpStream>>,
        vmc: Option<Arc<mocap_udp::VmcSender>>,
    ) {
        if udp.is_none() && vmc.is_none() {
            return;
        }
        self.registry.register_collector(move |w| {
            let udp = udp.as_ref().map(|u| u.stats());
            let vmc = vmc.as_ref().map(|v| v.stats());
            // (output, avatar, destination, counters) of every sender.
            let mut senders = Vec::new();
            if let Some(udp) = &udp {
                for d in &udp.destinations {
                    senders.push(("udp", d.avatar.0.to_string(), d.address.to_string(), d.sent));
                }
                senders.push(("udp", String::new(), "leased".to_owned(), udp.leased));
            }
            for d in vmc.iter().flat_map(|v| &v.destinations) {
                senders.push(("vmc", d.avatar.0.to_string(), d.address.to_string(), d.sent));
            }
            let counters: [(&str, &str, SendCounter); 3] = [
                (
                    "mocap_output_frames_sent_total",
                    "Frames sent per UDP or VMC destination (all leased UDP streams together).",
                    |s| s.frames_sent,
                ),
                (
                    "mocap_output_datagrams_sent_total",
                    "Datagrams sent per destination.",
                    |s| s.datagrams_sent,
                ),
                (
                    "mocap_output_send_errors_total",
                    "Failed sends per destination.",
                    |s| s.send_errors,
                ),
            ];
            for (name, help, value) in counters {
                let mut family = w.counter(name, help)?;
                for (output, avatar, destination, sent) in &senders {
                    family.sample(
                        &[
                            ("output", output),
                            ("avatar", avatar),
                            ("destination", destination),
                        ],
                        value(sent),
                    )?;
                }
            }
            if let Some(udp) = &udp {
                let mut leases = w.gauge(
                    "mocap_udp_active_leases",
                    "Run-time UDP streams leased now.",
                )?;
                leases.sample(&[], udp.active_leases)?;
                drop(leases);
                let h = &udp.handshake;
                let mut rejected = w.counter(
                    "mocap_udp_requests_rejected_total",
                    "Run-time UDP stream requests refused, by reason.",
                )?;
                for (reason, n) in [
                    ("network", h.rejected_network),
                    ("malformed", h.malformed),
                    ("throttled", h.throttled),
                    ("cookie", h.rejected_cookie),
                    ("token", h.rejected_token),
                ] {
                    rejected.sample(&[("reason", reason)], n)?;
                }
            }
            Ok(())
        });
    }
}
