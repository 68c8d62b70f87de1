//! The avatars being captured: each with its source thread and pipeline, started from the
//! config and changed in place by a reload. A supervisor thread owns them, so the slow parts of a
//! reload (stopping a source, opening a port) never run on the async runtime.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, PoisonError, RwLock, mpsc};
use std::thread::JoinHandle;

use anyhow::Context as _;
use mocap_core::{AvatarId, BodyDimensions};
use mocap_ingest::{HubEvent, SerialConfig, SourceStats, run_serial};
use mocap_proto::v1 as pb;
use mocap_sim::{HubOptions, ProceduralMotion, VirtualHub, VirtualSuit, random_mountings};
use mocap_solver::{ContactConfig, SolverConfig};
use mocap_store::{AvatarSpec, FrameWriter, Store};
use tokio::sync::oneshot;
use tonic::Status;

use crate::pipeline::{AvatarPipeline, PipelineHandle};
use crate::{AvatarConfig, Config, DaemonMetrics, HubPort, SourceConfig, run_virtual_hub};

// How long the simulated suit stands still before it walks: long enough for the filters to
// settle and an automatic calibration to take.
const SIMULATED_HOLD_S: f64 = 3.0;

/// One source as the control side sees it.
#[derive(Debug, Clone)]
pub(crate) struct SourceEntry {
    pub(crate) kind: &'static str,
    pub(crate) path: PathBuf,
    pub(crate) avatar: AvatarId,
    pub(crate) stats: Arc<SourceStats>,
}

/// What RPCs read of the running captures; replaced whole after every change.
#[derive(Debug, Default)]
pub(crate) struct Tables {
    pub(crate) pipelines: BTreeMap<u32, PipelineHandle>,
    pub(crate) sources: Vec<SourceEntry>,
}

/// A shared, swappable view of the captures.
pub(crate) type SharedTables = Arc<RwLock<Arc<Tables>>>;

/// A request to the supervisor.
#[derive(Debug)]
pub(crate) enum SupervisorCommand {
    /// Re-read the config file and apply it.
    Reload(oneshot::Sender<Result<pb::ReloadResponse, Status>>),
}

/// The running source of one avatar.
#[derive(Debug)]
struct Running {
    stop: Arc<AtomicBool>,
    source: JoinHandle<AvatarPipeline>,
    hub: Option<JoinHandle<()>>,
    pty_dir: Option<PathBuf>,
    entry: SourceEntry,
    handle: PipelineHandle,
}

/// One configured avatar: its settings, and its source when it has one.
#[derive(Debug)]
struct Capture {
    avatar: AvatarConfig,
    source: Option<SourceConfig>,
    running: Option<Running>,
    // An avatar without a source keeps its writer here.
    idle: Option<FrameWriter>,
}

impl Capture {
    /// Starts `source` (if any) writing `writer`'s avatar.
    fn start(
        config: &Config,
        metrics: Option<&DaemonMetrics>,
        avatar: &AvatarConfig,
        source: Option<&SourceConfig>,
        writer: FrameWriter,
    ) -> anyhow::Result<Self> {
        let Some(source) = source else {
            return Ok(Self {
                avatar: avatar.clone(),
                source: None,
                running: None,
                idle: Some(writer),
            });
        };
        let stop = Arc::new(AtomicBool::new(false));
        let (path, baud, kind, hub, pty_dir) = match source {
            SourceConfig::Serial { path, baud, .. } => (path.clone(), *baud, "serial", None, None),
            SourceConfig::Simulated { noise, seed, .. } => {
                let dir = pty_dir()?;
                let link = dir.join("hub");
                let hub = start_virtual_hub(&writer, &link, (*noise).into(), *seed, &stop)?;
                (link, 921_600, "simulated", Some(hub), Some(dir))
            }
        };
        let (mut pipeline, handle) = pipeline(config, avatar, writer)?;
        if let Some(metrics) = metrics {
            pipeline = pipeline.with_metrics(metrics.pipeline(avatar.id)?);
        }
        let stats = Arc::new(SourceStats::new());
        let entry = SourceEntry {
            kind,
            path: path.clone(),
            avatar: AvatarId(avatar.id),
            stats: Arc::clone(&stats),
        };
        let source_thread = start_serial_source(path, baud, pipeline, stats, &stop)?;
        Ok(Self {
            avatar: avatar.clone(),
            source: Some(source.clone()),
            running: Some(Running {
                stop,
                source: source_thread,
                hub,
                pty_dir,
                entry,
                handle,
            }),
            idle: None,
        })
    }

    /// Stops the source and returns the writer.
    fn stop(self) -> Option<FrameWriter> {
        let Some(running) = self.running else {
            return self.idle;
        };
        running.stop.store(true, Ordering::Relaxed);
        if let Some(hub) = running.hub {
            let _ = hub.join();
        }
        let writer = running.source.join().ok().map(AvatarPipeline::into_writer);
        if let Some(dir) = running.pty_dir {
            let _ = std::fs::remove_dir_all(dir);
        }
        writer
    }

    /// The stop flag, so that shutdown can raise every flag before joining any thread.
    fn raise_stop(&self) {
        if let Some(running) = &self.running {
            running.stop.store(true, Ordering::Relaxed);
        }
    }
}

/// Owns the captures; runs on its own thread.
#[derive(Debug)]
pub(crate) struct Supervisor {
    config: Config,
    config_path: Option<PathBuf>,
    store: Arc<Store>,
    captures: BTreeMap<u32, Capture>,
    tables: SharedTables,
    metrics: Option<DaemonMetrics>,
}

impl Supervisor {
    /// Adds every configured avatar to the store and starts its source.
    pub(crate) fn start(
        config: Config,
        config_path: Option<PathBuf>,
        store: Arc<Store>,
        metrics: Option<DaemonMetrics>,
    ) -> anyhow::Result<Self> {
        let specs = specs_by_id(&config)?;
        let mut supervisor = Self {
            config,
            config_path,
            store,
            captures: BTreeMap::new(),
            tables: SharedTables::default(),
            metrics,
        };
        let config = &supervisor.config;
        for avatar in &config.avatars {
            let spec = specs[&avatar.id].clone();
            let writer = supervisor
                .store
                .add_avatar(spec)
                .with_context(|| format!("avatar {}", avatar.id))?;
            let source = source_of(config, avatar.id);
            let capture =
                Capture::start(config, supervisor.metrics.as_ref(), avatar, source, writer)
                    .with_context(|| format!("avatar {}", avatar.id))?;
            supervisor.captures.insert(avatar.id, capture);
        }
        supervisor.publish();
        Ok(supervisor)
    }

    /// The view RPCs read.
    pub(crate) fn tables(&self) -> SharedTables {
        Arc::clone(&self.tables)
    }

    /// Serves commands until `commands` closes, then stops every source.
    pub(crate) fn spawn(
        mut self,
        commands: mpsc::Receiver<SupervisorCommand>,
    ) -> anyhow::Result<JoinHandle<()>> {
        std::thread::Builder::new()
            .name("supervisor".to_owned())
            .spawn(move || {
                while let Ok(command) = commands.recv() {
                    match command {
                        SupervisorCommand::Reload(reply) => {
                            let _ = reply.send(self.reload());
                        }
                    }
                }
                self.stop_all();
            })
            .context("cannot start the supervisor thread")
    }

    fn stop_all(&mut self) {
        for capture in self.captures.values() {
            capture.raise_stop();
        }
        for (_, capture) in std::mem::take(&mut self.captures) {
            drop(capture.stop());
        }
        self.publish();
    }

    fn publish(&self) {
        let mut tables = Tables::default();
        for (&id, capture) in &self.captures {
            if let Some(running) = &capture.running {
                tables.pipelines.insert(id, running.handle.clone());
                tables.sources.push(running.entry.clone());
            }
        }
        *self.tables.write().unwrap_or_else(PoisonError::into_inner) = Arc::new(tables);
    }

    /// Re-reads the config file and applies what changed.
    fn reload(&mut self) -> Result<pb::ReloadResponse, Status> {
        let path = self.config_path.clone().ok_or_else(|| {
            Status::failed_precondition("the daemon runs without a config file; nothing to reload")
        })?;
        let mut next = Config::from_file(&path).map_err(|e| {
            Status::failed_precondition(format!("{e}; the running configuration is kept"))
        })?;
        // What only a restart applies stays as it runs now.
        let mut changes = pb::ReloadResponse {
            needs_restart: next.keep_restart_settings(&self.config),
            ..pb::ReloadResponse::default()
        };
        let specs = specs_by_id(&next).map_err(|e| Status::failed_precondition(e.to_string()))?;
        let wanted: BTreeSet<u32> = next.avatars.iter().map(|a| a.id).collect();
        let mut errors = Vec::new();
        for id in self.captures.keys().copied().collect::<Vec<_>>() {
            if !wanted.contains(&id) {
                if let Some(capture) = self.captures.remove(&id) {
                    drop(capture.stop());
                }
                let _ = self.store.remove_avatar(AvatarId(id));
                if let Some(metrics) = &self.metrics {
                    metrics.forget(id);
                }
                changes.removed.push(id);
            }
        }
        for avatar in &next.avatars {
            let id = avatar.id;
            let source = source_of(&next, id);
            let spec = &specs[&id];
            let writer = match self.captures.remove(&id) {
                Some(old) if old.avatar == *avatar && old.source.as_ref() == source => {
                    self.captures.insert(id, old);
                    changes.unchanged.push(id);
                    continue;
                }
                Some(old) => {
                    changes.restarted.push(id);
                    match old.stop() {
                        Some(writer) if same_ring(&writer.frames().spec(), spec) => {
                            writer.set_spec(spec.clone());
                            Ok(writer)
                        }
                        _ => {
                            // A new rate or ring length needs a new ring: the history goes.
                            let _ = self.store.remove_avatar(AvatarId(id));
                            self.store.add_avatar(spec.clone())
                        }
                    }
                }
                None => {
                    changes.added.push(id);
                    self.store.add_avatar(spec.clone())
                }
            };
            let started = writer
                .map_err(anyhow::Error::from)
                .and_then(|w| Capture::start(&next, self.metrics.as_ref(), avatar, source, w));
            match started {
                Ok(capture) => {
                    self.captures.insert(id, capture);
                }
                Err(e) => errors.push(format!("avatar {id}: {e:#}")),
            }
        }
        self.config = next;
        self.publish();
        tracing::info!(
            added = ?changes.added,
            removed = ?changes.removed,
            restarted = ?changes.restarted,
            needs_restart = ?changes.needs_restart,
            "configuration reloaded"
        );
        if errors.is_empty() {
            Ok(changes)
        } else {
            Err(Status::internal(format!(
                "reloaded with errors: {}",
                errors.join("; ")
            )))
        }
    }
}

/// Whether a writer of `old` can take `new` in place: the same rate and ring.
fn same_ring(old: &AvatarSpec, new: &AvatarSpec) -> bool {
    old.rate_hz.to_bits() == new.rate_hz.to_bits()
        && old.capacity_frames == new.capacity_frames
        && old.live_backlog_frames == new.live_backlog_frames
}

fn specs_by_id(config: &Config) -> anyhow::Result<BTreeMap<u32, AvatarSpec>> {
    Ok(config
        .avatar_specs()?
        .into_iter()
        .map(|s| (s.id.0, s))
        .collect())
}

fn source_of(config: &Config, avatar: u32) -> Option<&SourceConfig> {
    config.sources.iter().find(|s| s.avatar().0 == avatar)
}

fn pipeline(
    config: &Config,
    avatar: &AvatarConfig,
    writer: FrameWriter,
) -> anyhow::Result<(AvatarPipeline, PipelineHandle)> {
    let solver = SolverConfig {
        auto_calibrate: avatar.auto_calibrate.pose(),
        contact: ContactConfig {
            inertial_tolerance_m_s2: avatar.root_inertial_tolerance_m_s2,
            planted_tolerance_m_s2: avatar.root_planted_tolerance_m_s2,
            pivot_accel_tolerance_m_s2: avatar.foot_pivot_accel_tolerance_m_s2,
            pivot_turn_rad_s: avatar.foot_pivot_turn_rad_s,
            airborne_below_g: avatar.root_airborne_below_g,
            ..ContactConfig::default()
        },
        trunk: avatar.trunk,
        ..SolverConfig::default()
    };
    let file = config
        .state_dir
        .as_ref()
        .map(|d| d.join(format!("avatar-{}.calibration.json", avatar.id)));
    AvatarPipeline::new(
        writer,
        &avatar.fusion,
        avatar.use_magnetometer,
        solver,
        file,
    )
}

fn pty_dir() -> anyhow::Result<PathBuf> {
    use std::sync::atomic::AtomicU64;
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("mocapd-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    Ok(dir)
}

/// The virtual suit as a hub on a pseudo-terminal whose slave is `link`, on its own thread.
fn start_virtual_hub(
    writer: &FrameWriter,
    link: &std::path::Path,
    noise: mocap_sim::NoiseLevel,
    seed: u64,
    stop: &Arc<AtomicBool>,
) -> anyhow::Result<JoinHandle<()>> {
    let spec = writer.frames().spec();
    let dims: BodyDimensions = spec.dimensions.clone();
    let mountings = random_mountings(spec.layout.len(), seed);
    let motion = ProceduralMotion::new(&dims).with_hold(SIMULATED_HOLD_S);
    let suit = VirtualSuit::new(motion, dims, spec.layout.clone(), &mountings);
    let options = HubOptions {
        rate_hz: spec.rate_hz,
        noise,
        seed,
        ..HubOptions::default()
    };
    let mut hub = VirtualHub::new(suit, options);
    let mut port = HubPort::pty(link)?;
    let rate = f64::from(spec.rate_hz);
    let stop = Arc::clone(stop);
    std::thread::Builder::new()
        .name(format!("sim-hub-{}", spec.id))
        .spawn(move || {
            if let Err(e) = run_virtual_hub(&mut hub, &mut port, rate, &stop, None) {
                tracing::error!(error = %e, "simulated hub stopped");
            }
        })
        .context("cannot start the simulated hub")
}

/// A serial source feeding a pipeline, on its own thread (serial reads block); the thread
/// hands the pipeline back when the source stops.
fn start_serial_source(
    path: PathBuf,
    baud: u32,
    mut pipeline: AvatarPipeline,
    stats: Arc<SourceStats>,
    stop: &Arc<AtomicBool>,
) -> anyhow::Result<JoinHandle<AvatarPipeline>> {
    let mut config = SerialConfig::new(path);
    config.baud = baud;
    let stop = Arc::clone(stop);
    std::thread::Builder::new()
        .name("serial-source".to_owned())
        .spawn(move || {
            run_serial(&config, &stats, &stop, |event| {
                if let HubEvent::Sample(sample) = event {
                    pipeline.on_sample(&sample);
                }
            });
            pipeline
        })
        .context("cannot start a serial source")
}
