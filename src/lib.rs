//! The mocapd daemon's wiring: configuration, the pipeline tasks that feed the store, and
//! shutdown on signals. The binaries are `mocapd` (the daemon) and `mocap` (the command-line
//! client and tools).
//!
//! - [`Config`]: the TOML configuration, validated with errors that name the key.
//! - [`Daemon`]: builds the store and sources from a config and serves the gRPC API.
//! - [`shutdown`]: a future that completes on SIGINT or SIGTERM; SIGHUP reloads the config.
//! - [`DaemonMetrics`]: the Prometheus metrics and their `/metrics` endpoint.
//! - [`ServiceNotifier`]: readiness, status and watchdog for a systemd `Type=notify` unit.
//! - [`run_virtual_hub`]: the virtual suit as an IMU hub on a serial port or pseudo-terminal
//!   (`mocap sim`); [`load_bvh_motion`] and [`bvh_suit`] build the suit that plays a BVH clip
//!   (`mocap sim --motion`).

mod capture;
mod config;
mod daemon;
mod hub_port;
mod metrics;
mod notify;
mod pipeline;
mod shutdown;

pub use config::{
    AuthConfig, AutoCalibrate, AvatarConfig, Config, ConfigError, LimitsConfig, LogFormat,
    MetricsConfig, Security, SimNoise, SourceConfig, TlsConfig,
};
pub use daemon::Daemon;
pub use hub_port::{HubPort, HubRunStats, bvh_suit, load_bvh_motion, run_virtual_hub};
pub use metrics::{DaemonMetrics, PipelineMetrics};
pub use notify::ServiceNotifier;
pub use pipeline::{AvatarPipeline, PipelineCommand, PipelineHandle, load_calibration};
pub use shutdown::shutdown;
