use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use mocap_core::{AvatarId, BodyDimensions, BoneId, DEFAULT_MODULE_LAYOUT};
use mocap_fusion::FusionConfig;
use mocap_sim::{BvhMotion, BvhOptions, BvhUnits, NoiseLevel};
use mocap_solver::{CalibrationPose, ContactConfig, TrunkConfig};
use mocap_store::AvatarSpec;
use mocap_udp::{UdpConfig, VmcConfig};
use serde::Deserialize;
use thiserror::Error;

/// A configuration error: the key, the value, and what is allowed.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not valid TOML for this schema (unknown keys, wrong types).
    #[error("config {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message, naming the key and line.
        message: String,
    },
    /// A value outside what is allowed.
    #[error("config key `{key}` = {value}: {allowed}")]
    Invalid {
        /// The key, e.g. `avatar[0].rate_hz`.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

#[allow(
    clippy::needless_pass_by_value,
    reason = "call sites pass numbers and temporaries"
)]
fn invalid(
    key: impl Into<String>,
    value: impl ToString,
    allowed: impl Into<String>,
) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// How log lines are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LogFormat {
    /// Human-readable lines.
    #[default]
    Human,
    /// One JSON object a line (for journald and log shippers).
    Json,
}

/// The daemon's configuration (TOML).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// gRPC listen address; loopback unless configured.
    #[serde(default = "default_listen")]
    pub listen: SocketAddr,
    /// Frame store settings.
    #[serde(default)]
    pub store: StoreConfig,
    /// Log settings.
    #[serde(default)]
    pub log: LogConfig,
    /// Avatars.
    #[serde(default, rename = "avatar")]
    pub avatars: Vec<AvatarConfig>,
    /// Data sources.
    #[serde(default, rename = "source")]
    pub sources: Vec<SourceConfig>,
    /// Where calibrations are kept across restarts; none kept if absent.
    #[serde(default)]
    pub state_dir: Option<PathBuf>,
    /// The UDP datagram stream (`[udp]`, docs/udp-stream.md); off if absent.
    #[serde(default)]
    pub udp: Option<UdpConfig>,
    /// VMC (OSC) outputs (`[[vmc]]`, docs/vmc.md).
    #[serde(default)]
    pub vmc: Vec<VmcConfig>,
    /// The Prometheus endpoint (`[metrics]`, docs/operations.md); off if absent.
    #[serde(default)]
    pub metrics: Option<MetricsConfig>,
    /// TLS on the gRPC port (`[tls]`, docs/security.md); plaintext if absent.
    #[serde(default)]
    pub tls: Option<TlsConfig>,
    /// Bearer tokens (`[auth]`, docs/security.md); every method open if absent.
    #[serde(default)]
    pub auth: Option<AuthConfig>,
    /// Size, rate, stream and keepalive limits of the gRPC server (`[limits]`).
    #[serde(default)]
    pub limits: LimitsConfig,
}

/// TLS on the gRPC port.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsConfig {
    /// The server's certificate chain, PEM.
    pub cert: PathBuf,
    /// Its private key, PEM (PKCS#8, PKCS#1 or SEC1).
    pub key: PathBuf,
    /// CA certificates, PEM, that client certificates must chain to; when given, every client
    /// must present one (mutual TLS).
    #[serde(default)]
    pub client_ca: Option<PathBuf>,
    /// How long a TLS handshake may take, s.
    #[serde(default = "default_handshake_timeout")]
    pub handshake_timeout_seconds: f64,
}

/// Bearer tokens.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuthConfig {
    /// A file of `read TOKEN` / `control TOKEN` lines (docs/security.md); tokens are never in
    /// the config itself.
    pub tokens_file: PathBuf,
}

/// Limits of the gRPC server.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsConfig {
    /// Largest request accepted, bytes.
    pub max_message_bytes: usize,
    /// Largest response sent, bytes.
    pub max_response_bytes: usize,
    /// Requests a second per client IP address (a token bucket); unlimited if absent.
    pub requests_per_second: Option<f64>,
    /// Requests a client may make at once above that rate; default: one second's worth.
    pub burst: Option<u32>,
    /// Concurrent calls (live subscriptions included) per connection.
    pub max_concurrent_streams: u32,
    /// Idle connections are pinged this often, s; 0: never.
    pub http2_keepalive_seconds: f64,
    /// An unanswered ping closes the connection after this long, s.
    pub http2_keepalive_timeout_seconds: f64,
}

impl Default for LimitsConfig {
    fn default() -> Self {
        Self {
            max_message_bytes: mocap_server::DEFAULT_MAX_MESSAGE_BYTES,
            max_response_bytes: mocap_server::DEFAULT_MAX_RESPONSE_BYTES,
            requests_per_second: None,
            burst: None,
            max_concurrent_streams: mocap_server::DEFAULT_MAX_CONCURRENT_STREAMS,
            http2_keepalive_seconds: mocap_server::DEFAULT_HTTP2_KEEPALIVE_INTERVAL.as_secs_f64(),
            http2_keepalive_timeout_seconds: mocap_server::DEFAULT_HTTP2_KEEPALIVE_TIMEOUT
                .as_secs_f64(),
        }
    }
}

/// What the gRPC server and the UDP stream need of `[tls]`, `[auth]` and `[limits]`, with the
/// files they name read and checked.
#[derive(Debug, Clone)]
pub struct Security {
    /// The server's options.
    pub serve: mocap_server::ServeOptions,
    /// Warnings for the log: files readable by others, tokens without TLS off loopback.
    pub warnings: Vec<String>,
}

/// The Prometheus endpoint.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsConfig {
    /// Where `GET /metrics` answers, e.g. "127.0.0.1:9750".
    pub listen: SocketAddr,
}

/// Frame store settings.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoreConfig {
    /// Seconds of frames held per avatar.
    #[serde(default = "default_store_seconds")]
    pub seconds: f32,
    /// Frames a live subscriber may fall behind before it skips.
    #[serde(default = "default_live_backlog")]
    pub live_backlog_frames: usize,
}

impl Default for StoreConfig {
    fn default() -> Self {
        Self {
            seconds: default_store_seconds(),
            live_backlog_frames: default_live_backlog(),
        }
    }
}

/// Log settings; `RUST_LOG`, when set, overrides the level.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogConfig {
    /// A `tracing` filter, e.g. `info` or `mocapd=debug,info`.
    #[serde(default)]
    pub level: Option<String>,
    /// Human or JSON lines.
    #[serde(default)]
    pub format: LogFormat,
}

/// One avatar.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AvatarConfig {
    /// The avatar id clients use.
    pub id: u32,
    /// A human name.
    #[serde(default)]
    pub name: Option<String>,
    /// Capture rate, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f32,
    /// Standing height for the body dimensions, m.
    #[serde(default = "default_height")]
    pub height_m: f32,
    /// Parts that carry an inertial module, by Table 1 name; the default 17-module layout if absent.
    #[serde(default)]
    pub layout: Option<Vec<String>>,
    /// The orientation filter of raw modules and its parameters (`[avatar.fusion]`).
    #[serde(default)]
    pub fusion: FusionConfig,
    /// Use the magnetometer (9D) when modules send one; `false`: 6D, heading relative.
    #[serde(default = "default_true")]
    pub use_magnetometer: bool,
    /// Calibrate automatically once the avatar stands still in this pose: `n_pose`, `t_pose`,
    /// or "off" to wait for a Calibrate call.
    #[serde(default = "default_auto_calibrate")]
    pub auto_calibrate: AutoCalibrate,
    /// Body dimensions from the skeleton of a BVH file (its mapped joints; the rest from the
    /// proportions of its height) instead of `height_m`.
    #[serde(default)]
    pub skeleton_bvh: Option<PathBuf>,
    /// A TOML joint-name map for `skeleton_bvh`; default: the built-in map that fits the file.
    #[serde(default)]
    pub skeleton_map: Option<PathBuf>,
    /// The length unit of `skeleton_bvh`: "auto" (told from the skeleton's size), "m", "cm",
    /// "mm", "in", "cmu" (the CMU database's 1/0.45 inch), or metres per file unit.
    #[serde(default)]
    pub skeleton_units: Option<String>,
    /// Explicit segment lengths by Table 1 name, m: the distance from the part's key point to its
    /// parent's (for Hips, the hip height). They override the height's proportions or the BVH.
    #[serde(default)]
    pub segments: BTreeMap<String, f32>,
    /// Root translation: while no stationary foot is down, how much faster than the hips
    /// module's acceleration the feet may change the hips' velocity, m/s² (docs/solver.md,
    /// "Inertial bound"); default 4, 0 takes the feet's proposal as it is.
    #[serde(default = "default_inertial_tolerance")]
    pub root_inertial_tolerance_m_s2: f32,
    /// Root translation: the same while a stationary foot is down, m/s² (docs/solver.md,
    /// "Inertial bound"); default 48, 0 follows a stationary foot as it is.
    #[serde(default = "default_planted_tolerance")]
    pub root_planted_tolerance_m_s2: f32,
    /// Root translation: the acceleration scale with which a stationary supporting foot's
    /// accelerometer takes part in choosing the point it turns about, m/s² (docs/solver.md,
    /// "Pivot"); default 2, 0 leaves the accelerometer out.
    #[serde(default = "default_pivot_accel_tolerance")]
    pub foot_pivot_accel_tolerance_m_s2: f32,
    /// Root translation: the accelerometer also weighs in while a supporting foot turns about the
    /// vertical faster than this, its module not stationary, rad/s (docs/solver.md, "Pivot");
    /// default 1, 0 only while stationary.
    #[serde(default = "default_pivot_turn")]
    pub foot_pivot_turn_rad_s: f32,
    /// Root translation: a fall begins when the hips module's vertical specific force drops
    /// under this, and the body is in the air once the fall lifts the feet off the floor
    /// (docs/solver.md, "Flight"), g; default 0.3, 0 keeps the lowest foot on the floor always.
    #[serde(default = "default_airborne_below")]
    pub root_airborne_below_g: f32,
    /// How the spine and the neck turn between the chest module and the hips' and the head's
    /// (`[avatar.trunk]`, docs/solver.md, "The trunk"); default: the shares fitted to the CMU
    /// database.
    #[serde(default)]
    pub trunk: TrunkConfig,
}

/// Automatic calibration of an avatar.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AutoCalibrate {
    /// Wait for an explicit calibration.
    Off,
    /// In the N-pose.
    NPose,
    /// In the T-pose.
    TPose,
}

impl AutoCalibrate {
    /// The solver's setting.
    #[must_use]
    pub fn pose(self) -> Option<CalibrationPose> {
        match self {
            Self::Off => None,
            Self::NPose => Some(CalibrationPose::NPose),
            Self::TPose => Some(CalibrationPose::TPose),
        }
    }
}

/// One data source.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum SourceConfig {
    /// An IMU hub on a serial port.
    Serial {
        /// The device, opened by path on every reconnect (a re-pointed symlink is followed).
        path: PathBuf,
        /// Baud rate.
        #[serde(default = "default_baud")]
        baud: u32,
        /// The avatar it drives.
        avatar: u32,
    },
    /// The built-in virtual suit as a hub on an internal pseudo-terminal, through the same
    /// decoder, fusion and solver as a serial hub.
    Simulated {
        /// The avatar it drives.
        avatar: u32,
        /// Sensor noise: "none", "low", "default", "high".
        #[serde(default)]
        noise: SimNoise,
        /// Seed of the noise and the modules' mounting rotations.
        #[serde(default = "default_seed")]
        seed: u64,
    },
}

/// Noise level of the simulated suit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SimNoise {
    /// Exact signals.
    None,
    /// Half the default.
    Low,
    /// A consumer-grade suit.
    #[default]
    Default,
    /// Twice the default.
    High,
}

impl From<SimNoise> for NoiseLevel {
    fn from(n: SimNoise) -> Self {
        match n {
            SimNoise::None => Self::None,
            SimNoise::Low => Self::Low,
            SimNoise::Default => Self::Default,
            SimNoise::High => Self::High,
        }
    }
}

impl SourceConfig {
    /// The avatar a source feeds.
    #[must_use]
    pub fn avatar(&self) -> AvatarId {
        match self {
            Self::Serial { avatar, .. } | Self::Simulated { avatar, .. } => AvatarId(*avatar),
        }
    }
}

fn default_baud() -> u32 {
    921_600
}
fn default_seed() -> u64 {
    1
}
fn default_true() -> bool {
    true
}
fn default_inertial_tolerance() -> f32 {
    ContactConfig::default().inertial_tolerance_m_s2
}
fn default_planted_tolerance() -> f32 {
    ContactConfig::default().planted_tolerance_m_s2
}
fn default_pivot_accel_tolerance() -> f32 {
    ContactConfig::default().pivot_accel_tolerance_m_s2
}
fn default_pivot_turn() -> f32 {
    ContactConfig::default().pivot_turn_rad_s
}
fn default_airborne_below() -> f32 {
    ContactConfig::default().airborne_below_g
}

fn default_auto_calibrate() -> AutoCalibrate {
    AutoCalibrate::NPose
}

fn default_listen() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 50051))
}
fn default_store_seconds() -> f32 {
    60.0
}
fn default_live_backlog() -> usize {
    256
}
fn default_rate() -> f32 {
    120.0
}
fn default_height() -> f32 {
    1.75
}
fn default_handshake_timeout() -> f64 {
    mocap_server::DEFAULT_TLS_HANDSHAKE_TIMEOUT.as_secs_f64()
}

/// Reads a PEM file named by `key`, checking that it holds what `label` says.
fn read_pem(key: &str, path: &Path, label: &str) -> Result<Vec<u8>, ConfigError> {
    let bytes = std::fs::read(path)
        .map_err(|e| invalid(key, path.display(), format!("cannot read it: {e}")))?;
    if !String::from_utf8_lossy(&bytes).contains(label) {
        return Err(invalid(
            key,
            path.display(),
            format!("must be a PEM file with a `{label}` block"),
        ));
    }
    Ok(bytes)
}

/// `seconds` as a duration, if it is finite and within `range`.
fn seconds(
    key: &str,
    seconds: f64,
    range: std::ops::RangeInclusive<f64>,
) -> Result<std::time::Duration, ConfigError> {
    if seconds.is_finite() && range.contains(&seconds) {
        Ok(std::time::Duration::from_secs_f64(seconds))
    } else {
        Err(invalid(
            key,
            seconds,
            format!("allowed: {}..={} s", range.start(), range.end()),
        ))
    }
}

const MAX_RATE_HZ: f32 = 2000.0;

impl Config {
    /// Reads and validates a config file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Parses and validates config text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let config: Self = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: origin.to_owned(),
            message: e.to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// The built-in configuration of `mocapd --simulate`: avatar 0 with the default layout on a
    /// 1.75 m adult, driven by the virtual suit at `rate_hz`.
    pub fn simulated(rate_hz: f32) -> Result<Self, ConfigError> {
        let config = Self {
            listen: default_listen(),
            store: StoreConfig::default(),
            log: LogConfig::default(),
            avatars: vec![AvatarConfig {
                id: 0,
                name: Some("simulated suit".to_owned()),
                rate_hz,
                height_m: default_height(),
                layout: None,
                fusion: FusionConfig::default(),
                use_magnetometer: true,
                auto_calibrate: AutoCalibrate::NPose,
                skeleton_bvh: None,
                skeleton_map: None,
                skeleton_units: None,
                segments: BTreeMap::new(),
                root_inertial_tolerance_m_s2: default_inertial_tolerance(),
                root_planted_tolerance_m_s2: default_planted_tolerance(),
                foot_pivot_accel_tolerance_m_s2: default_pivot_accel_tolerance(),
                foot_pivot_turn_rad_s: default_pivot_turn(),
                root_airborne_below_g: default_airborne_below(),
                trunk: TrunkConfig::default(),
            }],
            sources: vec![SourceConfig::Simulated {
                avatar: 0,
                noise: SimNoise::Default,
                seed: default_seed(),
            }],
            state_dir: None,
            udp: None,
            vmc: Vec::new(),
            metrics: None,
            tls: None,
            auth: None,
            limits: LimitsConfig::default(),
        };
        config.validate()?;
        Ok(config)
    }

    /// Checks every value, naming the key of the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.store.seconds > 0.0 && self.store.seconds <= 3600.0) {
            return Err(invalid(
                "store.seconds",
                self.store.seconds,
                "allowed: > 0 and <= 3600",
            ));
        }
        if !(1..=65_536).contains(&self.store.live_backlog_frames) {
            return Err(invalid(
                "store.live_backlog_frames",
                self.store.live_backlog_frames,
                "allowed: 1..=65536",
            ));
        }
        for (i, avatar) in self.avatars.iter().enumerate() {
            if self.avatars[..i].iter().any(|a| a.id == avatar.id) {
                return Err(invalid(
                    format!("avatar[{i}].id"),
                    avatar.id,
                    "avatar ids must be unique",
                ));
            }
            if !(avatar.rate_hz >= 1.0 && avatar.rate_hz <= MAX_RATE_HZ) {
                return Err(invalid(
                    format!("avatar[{i}].rate_hz"),
                    avatar.rate_hz,
                    format!("allowed: 1..={MAX_RATE_HZ} Hz"),
                ));
            }
            if !(avatar.height_m >= 0.5 && avatar.height_m <= 2.5) {
                return Err(invalid(
                    format!("avatar[{i}].height_m"),
                    avatar.height_m,
                    "allowed: 0.5..=2.5 m",
                ));
            }
            avatar.validate_solver(i)?;
            avatar.module_layout(i)?;
            avatar.dimensions(i)?;
            avatar
                .fusion
                .build()
                .map_err(|e| invalid(format!("avatar[{i}].fusion"), "…", e.to_string()))?;
        }
        self.validate_streams()?;
        self.validate_sources()?;
        if let Some(metrics) = &self.metrics {
            if metrics.listen == self.listen {
                return Err(invalid(
                    "metrics.listen",
                    metrics.listen,
                    "must differ from `listen` (the gRPC address)",
                ));
            }
        }
        Ok(())
    }

    fn validate_streams(&self) -> Result<(), ConfigError> {
        let avatar_known = |id: u32| self.avatars.iter().any(|a| a.id == id);
        if let Some(udp) = &self.udp {
            udp.validate()
                .map_err(|e| invalid("udp", "…", e.to_string()))?;
            for (i, d) in udp.destination.iter().enumerate() {
                if !avatar_known(d.avatar.0) {
                    return Err(invalid(
                        format!("udp.destination[{i}].avatar"),
                        d.avatar,
                        "must name an avatar configured under [[avatar]]",
                    ));
                }
            }
        }
        for (i, v) in self.vmc.iter().enumerate() {
            v.validate(i)
                .map_err(|e| invalid(format!("vmc[{i}]"), "…", e.to_string()))?;
            if !avatar_known(v.avatar.0) {
                return Err(invalid(
                    format!("vmc[{i}].avatar"),
                    v.avatar,
                    "must name an avatar configured under [[avatar]]",
                ));
            }
        }
        Ok(())
    }

    fn validate_sources(&self) -> Result<(), ConfigError> {
        for (i, source) in self.sources.iter().enumerate() {
            let id = source.avatar();
            if !self.avatars.iter().any(|a| a.id == id.0) {
                return Err(invalid(
                    format!("source[{i}].avatar"),
                    id,
                    "must name an avatar configured under [[avatar]]",
                ));
            }
            if self.sources[..i].iter().any(|s| s.avatar() == id) {
                return Err(invalid(
                    format!("source[{i}].avatar"),
                    id,
                    "each avatar takes one source",
                ));
            }
            if let SourceConfig::Serial { baud, path, .. } = source {
                if !(1_200..=12_000_000).contains(baud) {
                    return Err(invalid(
                        format!("source[{i}].baud"),
                        baud,
                        "allowed: 1200..=12000000",
                    ));
                }
                if path.as_os_str().is_empty() {
                    return Err(invalid(
                        format!("source[{i}].path"),
                        "\"\"",
                        "allowed: a serial device path, e.g. /dev/ttyUSB0",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Takes from `running` every setting that only a restart applies, and returns the keys
    /// of those that `self` changed (a reload applies avatars and sources only).
    pub fn keep_restart_settings(&mut self, running: &Self) -> Vec<String> {
        fn keep<T: PartialEq + Clone>(
            key: &str,
            next: &mut T,
            running: &T,
            keys: &mut Vec<String>,
        ) {
            if next != running {
                keys.push(key.to_owned());
                next.clone_from(running);
            }
        }
        let mut keys = Vec::new();
        keep("listen", &mut self.listen, &running.listen, &mut keys);
        keep("store", &mut self.store, &running.store, &mut keys);
        keep("log", &mut self.log, &running.log, &mut keys);
        keep(
            "state_dir",
            &mut self.state_dir,
            &running.state_dir,
            &mut keys,
        );
        keep("udp", &mut self.udp, &running.udp, &mut keys);
        keep("vmc", &mut self.vmc, &running.vmc, &mut keys);
        keep("metrics", &mut self.metrics, &running.metrics, &mut keys);
        keep("tls", &mut self.tls, &running.tls, &mut keys);
        keep("auth", &mut self.auth, &running.auth, &mut keys);
        keep("limits", &mut self.limits, &running.limits, &mut keys);
        keys
    }

    /// Reads and checks the files `[tls]` and `[auth]` name, and builds the server's options
    /// from them and `[limits]`.
    pub fn security(&self) -> Result<Security, ConfigError> {
        let mut warnings = Vec::new();
        let limits = &self.limits;
        let mut serve = mocap_server::ServeOptions {
            max_message_bytes: limits.max_message_bytes,
            max_response_bytes: limits.max_response_bytes,
            max_concurrent_streams: Some(limits.max_concurrent_streams),
            http2_keepalive_interval: match limits.http2_keepalive_seconds {
                0.0 => None,
                s => Some(seconds("limits.http2_keepalive_seconds", s, 1.0..=3600.0)?),
            },
            http2_keepalive_timeout: seconds(
                "limits.http2_keepalive_timeout_seconds",
                limits.http2_keepalive_timeout_seconds,
                1.0..=600.0,
            )?,
            ..mocap_server::ServeOptions::default()
        };
        if let Some(rate) = limits.requests_per_second {
            if !(rate.is_finite() && rate > 0.0 && rate <= 1e6) {
                return Err(invalid(
                    "limits.requests_per_second",
                    rate,
                    "allowed: > 0 and <= 1000000",
                ));
            }
            #[allow(
                clippy::cast_possible_truncation,
                clippy::cast_sign_loss,
                reason = "rate is in 0..=1e6"
            )]
            let one_second = rate.ceil() as u32;
            serve.rate_limit = Some(mocap_server::RateLimit {
                requests_per_second: rate,
                burst: limits.burst.unwrap_or(one_second),
            });
        } else if limits.burst.is_some() {
            return Err(invalid(
                "limits.burst",
                limits.burst.unwrap_or_default(),
                "needs limits.requests_per_second",
            ));
        }
        if let Some(tls) = &self.tls {
            let mut options = mocap_server::TlsOptions::new(
                read_pem("tls.cert", &tls.cert, "CERTIFICATE")?,
                read_pem("tls.key", &tls.key, "PRIVATE KEY")?,
            );
            if let Some(ca) = &tls.client_ca {
                options = options.with_client_ca(read_pem("tls.client_ca", ca, "CERTIFICATE")?);
            }
            options.handshake_timeout = seconds(
                "tls.handshake_timeout_seconds",
                tls.handshake_timeout_seconds,
                0.1..=120.0,
            )?;
            if mocap_auth::readable_by_others(&tls.key).unwrap_or(false) {
                warnings.push(format!(
                    "tls.key {} is readable by group or others; chmod 0600 it",
                    tls.key.display()
                ));
            }
            serve.tls = Some(options);
        }
        if let Some(auth) = &self.auth {
            let file = mocap_auth::TokenFile::load(&auth.tokens_file).map_err(|e| {
                invalid(
                    "auth.tokens_file",
                    auth.tokens_file.display(),
                    e.to_string(),
                )
            })?;
            warnings.extend(file.warning);
            serve.tokens = Some(std::sync::Arc::new(file.tokens));
            if self.tls.is_none() && !self.listen.ip().is_loopback() {
                warnings.push(format!(
                    "tokens are sent in clear: listen = {} is not loopback and [tls] is not set",
                    self.listen
                ));
            }
        }
        serve
            .validate()
            .map_err(|e| invalid("limits", "…", e.to_string()))?;
        Ok(Security { serve, warnings })
    }

    /// The store description of every avatar.
    pub fn avatar_specs(&self) -> Result<Vec<AvatarSpec>, ConfigError> {
        self.avatars
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let mut spec = AvatarSpec::new(AvatarId(a.id), a.rate_hz, self.store.seconds);
                spec.name = a.name.clone().unwrap_or_else(|| format!("avatar {}", a.id));
                spec.live_backlog_frames = self.store.live_backlog_frames;
                spec.layout = a.module_layout(i)?;
                spec.dimensions = a.dimensions(i)?;
                Ok(spec)
            })
            .collect()
    }
}

impl AvatarConfig {
    /// The solver's settings of avatar `i`: each within its bounds.
    fn validate_solver(&self, i: usize) -> Result<(), ConfigError> {
        // The root translation's settings: each from 0 (off) up to its own bound.
        for (key, value, max, unit) in [
            (
                "root_inertial_tolerance_m_s2",
                self.root_inertial_tolerance_m_s2,
                100.0,
                "m/s² (0: off)",
            ),
            (
                "foot_pivot_accel_tolerance_m_s2",
                self.foot_pivot_accel_tolerance_m_s2,
                100.0,
                "m/s² (0: off)",
            ),
            (
                "root_planted_tolerance_m_s2",
                self.root_planted_tolerance_m_s2,
                1000.0,
                "m/s² (0: off)",
            ),
            (
                "foot_pivot_turn_rad_s",
                self.foot_pivot_turn_rad_s,
                50.0,
                "rad/s (0: only while stationary)",
            ),
            (
                "root_airborne_below_g",
                self.root_airborne_below_g,
                1.0,
                "g (0: off)",
            ),
        ] {
            if !(0.0..=max).contains(&value) {
                return Err(invalid(
                    format!("avatar[{i}].{key}"),
                    value,
                    format!("allowed: 0..={max} {unit}"),
                ));
            }
        }
        if let Some((key, value)) = self.trunk.out_of_range() {
            return Err(invalid(
                format!("avatar[{i}].trunk.{key}"),
                value,
                format!("allowed: -{0}..={0}", TrunkConfig::MAX_SHARE),
            ));
        }
        Ok(())
    }

    /// The body dimensions: from the BVH skeleton or the height, then the explicit segments.
    fn dimensions(&self, index: usize) -> Result<BodyDimensions, ConfigError> {
        let units = match &self.skeleton_units {
            Some(text) => text.parse::<BvhUnits>().map_err(|e| {
                invalid(
                    format!("avatar[{index}].skeleton_units"),
                    text,
                    e.to_string(),
                )
            })?,
            None => BvhUnits::Auto,
        };
        let base = match &self.skeleton_bvh {
            Some(path) => {
                let options = BvhOptions {
                    units,
                    ..BvhOptions::default()
                };
                let motion = BvhMotion::from_file(path, self.skeleton_map.as_deref(), options)
                    .map_err(|e| {
                        invalid(
                            format!("avatar[{index}].skeleton_bvh"),
                            path.display(),
                            e.to_string(),
                        )
                    })?;
                motion.dimensions().clone()
            }
            None => BodyDimensions::from_height(self.height_m),
        };
        let mut lengths = Vec::with_capacity(self.segments.len());
        for (name, &length_m) in &self.segments {
            let key = format!("avatar[{index}].segments.{name}");
            let bone = BoneId::from_name(name).map_err(|_| {
                invalid(
                    &key,
                    length_m,
                    "the key must be a body part name of Table 1, e.g. \"RightUpLeg\"",
                )
            })?;
            if !(length_m > 0.0 && length_m <= 1.5) {
                return Err(invalid(key, length_m, "allowed: > 0 and <= 1.5 m"));
            }
            lengths.push((bone, length_m));
        }
        Ok(lengths.into_iter().fold(base, |dims, (bone, length_m)| {
            dims.with_segment_length(bone, length_m)
        }))
    }

    /// The module layout, sorted, checked: names from Table 1, each at most once.
    fn module_layout(&self, index: usize) -> Result<Vec<BoneId>, ConfigError> {
        let Some(names) = &self.layout else {
            return Ok(DEFAULT_MODULE_LAYOUT.to_vec());
        };
        let mut layout = Vec::with_capacity(names.len());
        for (k, name) in names.iter().enumerate() {
            let key = format!("avatar[{index}].layout[{k}]");
            let bone = BoneId::from_name(name).map_err(|_| {
                invalid(
                    &key,
                    format!("{name:?}"),
                    "allowed: a body part name of Table 1, e.g. \"LeftForeArm\"",
                )
            })?;
            if layout.contains(&bone) {
                return Err(invalid(
                    key,
                    format!("{name:?}"),
                    "each part carries at most one module",
                ));
            }
            layout.push(bone);
        }
        if layout.is_empty() {
            return Err(invalid(
                format!("avatar[{index}].layout"),
                "[]",
                "allowed: 1 to 59 body part names",
            ));
        }
        layout.sort_unstable();
        Ok(layout)
    }
}
