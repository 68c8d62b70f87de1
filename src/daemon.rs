use std::future::Future;
use std::path::PathBuf;
use std::sync::{Arc, PoisonError, mpsc};
use std::time::Duration;

use anyhow::Context as _;
use mocap_proto::v1 as pb;
use mocap_server::{Control, ControlFuture};
use mocap_solver::{CalibrationPose, CalibrationState, SolverError};
use mocap_store::Store;
use tokio::net::TcpListener;
use tokio::sync::oneshot;
use tonic::Status;

use crate::capture::{SharedTables, Supervisor, SupervisorCommand, Tables};
use crate::pipeline::PipelineCommand;
use crate::{Config, DaemonMetrics, ServiceNotifier};

// How long a calibration request waits for the next sample.
const COMMAND_TIMEOUT: Duration = Duration::from_secs(3);
// How long a reload may take (stopping and starting sources).
const RELOAD_TIMEOUT: Duration = Duration::from_secs(20);
// After SIGTERM, how long connections get to drain before the daemon exits anyway; with the
// sources' stop this stays within systemd's and the 5 s.
const DRAIN_TIMEOUT: Duration = Duration::from_secs(3);
// How often `systemctl status` is told the daemon's state.
const STATUS_INTERVAL: Duration = Duration::from_secs(5);

/// The UDP stream and the VMC outputs, shared with the metrics while they run.
type Outputs = (
    Option<Arc<mocap_udp::UdpStream>>,
    Option<Arc<mocap_udp::VmcSender>>,
);

/// The running parts of mocapd: the store, the sources feeding it, and the gRPC server.
#[derive(Debug)]
pub struct Daemon {
    config: Config,
    config_path: Option<PathBuf>,
    store: Arc<Store>,
}

/// The daemon's side of [`Control`]: pipelines' command queues, sources' statistics, and the
/// supervisor that applies reloads.
#[derive(Debug)]
struct DaemonControl {
    tables: SharedTables,
    supervisor: mpsc::Sender<SupervisorCommand>,
    notifier: ServiceNotifier,
}

fn pose_pb(pose: CalibrationPose) -> pb::CalibrationPose {
    match pose {
        CalibrationPose::NPose => pb::CalibrationPose::N,
        CalibrationPose::TPose => pb::CalibrationPose::T,
    }
}

fn status_pb(state: CalibrationState) -> pb::CalibrationStatus {
    use pb::calibration_status::State;
    let (s, pose) = match state {
        CalibrationState::Uncalibrated => (State::Uncalibrated, pb::CalibrationPose::Unspecified),
        CalibrationState::WaitingForStillness { .. } => {
            (State::WaitingForStillness, pb::CalibrationPose::Unspecified)
        }
        CalibrationState::Calibrated { pose } => (State::Calibrated, pose_pb(pose)),
    };
    pb::CalibrationStatus {
        state: s as i32,
        progress: state.progress(),
        pose: pose as i32,
    }
}

fn solver_status(e: &SolverError) -> Status {
    if e.is_failed_precondition() {
        Status::failed_precondition(e.to_string())
    } else {
        Status::internal(e.to_string())
    }
}

impl DaemonControl {
    fn tables(&self) -> Arc<Tables> {
        Arc::clone(&self.tables.read().unwrap_or_else(PoisonError::into_inner))
    }

    fn send(
        &self,
        avatar_id: u32,
        command: impl FnOnce(oneshot::Sender<Result<CalibrationState, SolverError>>) -> PipelineCommand,
    ) -> ControlFuture<pb::CalibrationStatus> {
        let Some(handle) = self.tables().pipelines.get(&avatar_id).cloned() else {
            return Box::pin(async move {
                Err(Status::failed_precondition(format!(
                    "avatar_id {avatar_id} has no source feeding it"
                )))
            });
        };
        let (tx, rx) = oneshot::channel();
        let sent = handle.commands.send(command(tx));
        Box::pin(async move {
            sent.map_err(|_| {
                Status::unavailable(format!("avatar_id {avatar_id}: its pipeline has stopped"))
            })?;
            match tokio::time::timeout(COMMAND_TIMEOUT, rx).await {
                Ok(Ok(Ok(state))) => Ok(status_pb(state)),
                Ok(Ok(Err(e))) => Err(solver_status(&e)),
                Ok(Err(_)) => Err(Status::unavailable(format!(
                    "avatar_id {avatar_id}: its pipeline has stopped"
                ))),
                Err(_) => Err(Status::unavailable(format!(
                    "avatar_id {avatar_id}: no sample from its source within {} s",
                    COMMAND_TIMEOUT.as_secs()
                ))),
            }
        })
    }
}

impl Control for DaemonControl {
    fn calibrate(
        &self,
        avatar_id: u32,
        pose: pb::CalibrationPose,
    ) -> ControlFuture<pb::CalibrationStatus> {
        let pose = match pose {
            pb::CalibrationPose::T => CalibrationPose::TPose,
            pb::CalibrationPose::N | pb::CalibrationPose::Unspecified => CalibrationPose::NPose,
        };
        self.send(avatar_id, |reply| PipelineCommand::Calibrate {
            pose,
            reply,
        })
    }

    fn reset_heading(&self, avatar_id: u32) -> ControlFuture<pb::CalibrationStatus> {
        self.send(avatar_id, |reply| PipelineCommand::ResetHeading { reply })
    }

    fn calibration(&self, avatar_id: u32) -> Option<pb::CalibrationStatus> {
        self.tables()
            .pipelines
            .get(&avatar_id)
            .map(|h| status_pb(h.calibration_state()))
    }

    fn sources(&self) -> Vec<pb::SourceStats> {
        self.tables()
            .sources
            .iter()
            .map(|s| {
                let n = s.stats.snapshot();
                pb::SourceStats {
                    kind: s.kind.to_owned(),
                    path: s.path.display().to_string(),
                    avatar_id: s.avatar.0,
                    connected: n.connected,
                    bytes_received: n.bytes_received,
                    frames_decoded: n.frames_decoded,
                    crc_failures: n.crc_failures,
                    resyncs: n.resyncs,
                    bytes_skipped: n.bytes_skipped,
                    oversize_frames: n.oversize_frames,
                    bad_version: n.bad_version,
                    unknown_message_type: n.unknown_message_type,
                    malformed: n.malformed,
                    samples: n.samples,
                    gaps: n.gaps,
                    frames_lost: n.frames_lost,
                    hub_restarts: n.hub_restarts,
                    reconnects: n.reconnects,
                    last_error: n.last_error.unwrap_or_default(),
                }
            })
            .collect()
    }

    fn reload(&self) -> ControlFuture<pb::ReloadResponse> {
        let (tx, rx) = oneshot::channel();
        let sent = self.supervisor.send(SupervisorCommand::Reload(tx));
        let notifier = self.notifier.clone();
        Box::pin(async move {
            let stopped = || Status::unavailable("the daemon is shutting down");
            sent.map_err(|_| stopped())?;
            notifier.reloading();
            let result = match tokio::time::timeout(RELOAD_TIMEOUT, rx).await {
                Ok(Ok(result)) => result,
                Ok(Err(_)) => Err(stopped()),
                Err(_) => Err(Status::deadline_exceeded(format!(
                    "the reload did not finish within {} s",
                    RELOAD_TIMEOUT.as_secs()
                ))),
            };
            notifier.ready("reloaded");
            result
        })
    }
}

impl Daemon {
    /// A daemon for a validated config.
    #[must_use]
    pub fn new(config: Config) -> Self {
        Self {
            config,
            config_path: None,
            store: Arc::new(Store::new()),
        }
    }

    /// The file the config came from: SIGHUP and the `Reload` RPC re-read it.
    #[must_use]
    pub fn with_config_file(mut self, path: PathBuf) -> Self {
        self.config_path = Some(path);
        self
    }

    /// The store the sources write and the server reads.
    #[must_use]
    pub fn store(&self) -> &Arc<Store> {
        &self.store
    }

    /// Starts the sources and serves on `listener` until `shutdown` completes; then stops the
    /// sources, ends live streams and returns once the server has drained (or after a short
    /// grace period, whichever comes first). SIGHUP reloads the config file meanwhile.
    pub async fn run(
        self,
        listener: TcpListener,
        shutdown: impl Future<Output = ()> + Send,
    ) -> anyhow::Result<()> {
        if let Some(dir) = &self.config.state_dir {
            std::fs::create_dir_all(dir).with_context(|| format!("state_dir {}", dir.display()))?;
        }
        let notifier = ServiceNotifier::from_env();
        let mut security = self.config.security()?;
        let stream_stats = Arc::new(mocap_server::StreamStats::new());
        security.serve.stream_stats = Some(Arc::clone(&stream_stats));
        for warning in &security.warnings {
            tracing::warn!("{warning}");
        }
        let metrics = self.bind_metrics().await?;
        let supervisor = Supervisor::start(
            self.config.clone(),
            self.config_path.clone(),
            Arc::clone(&self.store),
            metrics.as_ref().map(|(m, _)| m.clone()),
        )?;
        let tables = supervisor.tables();
        let (streams_stop, streams_stopped) = tokio::sync::watch::channel(false);
        let (udp, vmc) = self.start_streams(security.serve.tokens.clone(), &streams_stopped)?;
        let (metrics_stop, metrics_stopped) = tokio::sync::watch::channel(false);
        let metrics_task = metrics.map(|(metrics, listener)| {
            metrics.collect_sources(Arc::clone(&tables));
            metrics.collect_store(Arc::clone(&self.store));
            metrics.collect_streams(Arc::clone(&stream_stats));
            metrics.collect_udp(udp.clone(), vmc.clone());
            serve_metrics(&metrics, listener, metrics_stopped)
        });
        let (commands, command_rx) = mpsc::channel();
        let supervisor = supervisor.spawn(command_rx)?;
        let control = Arc::new(DaemonControl {
            tables,
            supervisor: commands,
            notifier: notifier.clone(),
        });
        let local = listener.local_addr().context("listener address")?;
        tracing::info!(
            %local,
            tls = security.serve.tls.is_some(),
            mutual_tls = security.serve.tls.as_ref().is_some_and(|t| t.client_ca_pem.is_some()),
            tokens = security.serve.tokens.is_some(),
            "gRPC listening (mocap.v1.InertialMocap, grpc.health.v1, reflection)"
        );

        let hangups = tokio::spawn(reload_on_sighup(Arc::clone(&control)));
        let heartbeat = tokio::spawn(heartbeat(
            Arc::clone(&control),
            Arc::clone(&self.store),
            notifier.clone(),
        ));
        notifier.ready(&status_line(&control, &self.store));

        let (drain_tx, drain_rx) = oneshot::channel::<()>();
        let serve_shutdown = async move {
            shutdown.await;
            let _ = drain_tx.send(());
        };
        let server = mocap_server::serve_with_options(
            listener,
            Arc::clone(&self.store),
            Some(Arc::clone(&control) as Arc<dyn Control>),
            security.serve,
            serve_shutdown,
        );
        let deadline = async move {
            if drain_rx.await.is_ok() {
                notifier.stopping();
                tokio::time::sleep(DRAIN_TIMEOUT).await;
            } else {
                std::future::pending::<()>().await;
            }
        };
        tokio::select! {
            result = server => result?,
            () = deadline => tracing::warn!(
                "clients did not disconnect within {} s; closing their connections",
                DRAIN_TIMEOUT.as_secs()
            ),
        }
        hangups.abort();
        heartbeat.abort();
        let _ = metrics_stop.send(true);
        if let Some(task) = metrics_task {
            let _ = task.await;
        }
        let _ = streams_stop.send(true);
        if let Some(udp) = udp {
            udp.join().await;
        }
        if let Some(vmc) = vmc {
            vmc.join().await;
        }
        // The supervisor stops every source once its command queue closes.
        drop(control);
        tokio::task::spawn_blocking(move || supervisor.join())
            .await
            .context("supervisor thread")?
            .map_err(|_| anyhow::anyhow!("the supervisor thread panicked"))?;
        tracing::info!("stopped");
        Ok(())
    }

    /// The metric families and the bound `/metrics` listener, when configured.
    async fn bind_metrics(&self) -> anyhow::Result<Option<(DaemonMetrics, TcpListener)>> {
        let Some(config) = &self.config.metrics else {
            return Ok(None);
        };
        let listener = TcpListener::bind(config.listen)
            .await
            .with_context(|| format!("metrics.listen: cannot listen on {}", config.listen))?;
        Ok(Some((DaemonMetrics::new().context("metrics")?, listener)))
    }

    /// The UDP datagram stream and the VMC outputs, when configured.
    fn start_streams(
        &self,
        tokens: Option<Arc<mocap_server::TokenSet>>,
        stopped: &tokio::sync::watch::Receiver<bool>,
    ) -> anyhow::Result<Outputs> {
        let udp = match &self.config.udp {
            Some(config) => Some(Arc::new(
                mocap_udp::UdpStream::start_with_tokens(
                    Arc::clone(&self.store),
                    config,
                    tokens,
                    stopped,
                )
                .context("udp")?,
            )),
            None => None,
        };
        let vmc = if self.config.vmc.is_empty() {
            None
        } else {
            Some(Arc::new(
                mocap_udp::VmcSender::start(&self.store, &self.config.vmc, stopped)
                    .context("vmc")?,
            ))
        };
        Ok((udp, vmc))
    }
}

/// Serves `/metrics` until `stopped` turns true.
fn serve_metrics(
    metrics: &DaemonMetrics,
    listener: TcpListener,
    mut stopped: tokio::sync::watch::Receiver<bool>,
) -> tokio::task::JoinHandle<mocap_metrics::Result<()>> {
    if let Ok(addr) = listener.local_addr() {
        tracing::info!(%addr, "metrics at http://{addr}/metrics");
    }
    tokio::spawn(mocap_metrics::serve_metrics(
        listener,
        Arc::clone(metrics.registry()),
        async move {
            let _ = stopped.wait_for(|&s| s).await;
        },
    ))
}

/// Reloads the config file on every SIGHUP until aborted.
async fn reload_on_sighup(control: Arc<DaemonControl>) {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let Ok(mut hangups) = signal(SignalKind::hangup()) else {
            tracing::warn!("cannot install the SIGHUP handler; reload through the Reload RPC");
            return;
        };
        while hangups.recv().await.is_some() {
            tracing::info!("SIGHUP: reloading the configuration");
            if let Err(status) = control.reload().await {
                tracing::error!(error = status.message(), "reload failed");
            }
        }
    }
    #[cfg(not(unix))]
    drop(control);
}

/// Tells the service manager the daemon is alive (at half its watchdog interval) and how it is
/// doing, until aborted.
async fn heartbeat(control: Arc<DaemonControl>, store: Arc<Store>, notifier: ServiceNotifier) {
    let watchdog = notifier.watchdog_interval().map(|d| d / 2);
    let tick = watchdog.map_or(STATUS_INTERVAL, |w| w.min(STATUS_INTERVAL));
    let mut ticks = tokio::time::interval(tick);
    let mut since_status = Duration::ZERO;
    loop {
        ticks.tick().await;
        if watchdog.is_some() {
            notifier.watchdog();
        }
        since_status += tick;
        if since_status >= STATUS_INTERVAL {
            since_status = Duration::ZERO;
            notifier.status(&status_line(&control, &store));
        }
    }
}

/// "avatars: 3; sources connected: 2/3", for `systemctl status`.
fn status_line(control: &DaemonControl, store: &Store) -> String {
    let tables = control.tables();
    let connected = tables
        .sources
        .iter()
        .filter(|s| s.stats.snapshot().connected)
        .count();
    format!(
        "avatars: {}; sources connected: {connected}/{}",
        store.avatars().len(),
        tables.sources.len()
    )
}
