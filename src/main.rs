//! `mocapd`: the inertial motion-capture daemon.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Parser, Subcommand, ValueEnum};
use mocapd::{Config, Daemon, LogFormat, shutdown};
use tracing_subscriber::EnvFilter;

/// The inertial motion-capture daemon of T/UWA 022.3-2023: captures avatars from their sources
/// and serves the standard's interfaces 10-1..10-7 over gRPC.
#[derive(Debug, Parser)]
#[command(version, about, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Run the built-in simulated suit (avatar 0, the default 17-module layout); no config needed.
    #[arg(long, conflicts_with = "config")]
    simulate: bool,
    /// The TOML configuration file.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// gRPC listen address (overrides the config); default 127.0.0.1:50051.
    #[arg(long, value_name = "ADDR")]
    listen: Option<SocketAddr>,
    /// Capture rate of the simulated suit, Hz.
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 120.0,
        requires = "simulate"
    )]
    rate: f32,
    /// Log lines as "human" or "json" (overrides the config's `log.format`).
    #[arg(long, value_name = "FORMAT")]
    log_format: Option<LogFormatArg>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Validates a config file (and the files it names) without starting anything; exits 0 when
    /// it is valid, 1 with the key, the value and what is allowed when not.
    CheckConfig {
        /// The TOML configuration file.
        file: PathBuf,
    },
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum LogFormatArg {
    Human,
    Json,
}

fn init_logs(config: &Config) {
    let filter = EnvFilter::try_from_default_env()
        .or_else(|_| EnvFilter::try_new(config.log.level.as_deref().unwrap_or("info")))
        .unwrap_or_else(|_| EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    match config.log.format {
        LogFormat::Human => builder.init(),
        LogFormat::Json => builder.json().init(),
    }
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    if let Some(Command::CheckConfig { file }) = &cli.command {
        check_config(file);
        return Ok(());
    }
    let mut config = match (&cli.config, cli.simulate) {
        (Some(path), _) => Config::from_file(path)?,
        (None, true) => Config::simulated(cli.rate)?,
        (None, false) => {
            anyhow::bail!("nothing to capture: pass --simulate or --config FILE (see --help)")
        }
    };
    if let Some(listen) = cli.listen {
        config.listen = listen;
    }
    match cli.log_format {
        Some(LogFormatArg::Human) => config.log.format = LogFormat::Human,
        Some(LogFormatArg::Json) => config.log.format = LogFormat::Json,
        None => {}
    }
    init_logs(&config);
    let listener = tokio::net::TcpListener::bind(config.listen)
        .await
        .with_context(|| format!("cannot listen on {}", config.listen))?;
    let mut daemon = Daemon::new(config);
    if let Some(path) = cli.config {
        daemon = daemon.with_config_file(path);
    }
    daemon.run(listener, shutdown()).await
}

fn check_config(file: &std::path::Path) {
    match Config::from_file(file).and_then(|c| c.security().map(|s| (c, s))) {
        Ok((config, security)) => {
            println!(
                "{}: valid ({} avatars, {} sources, gRPC on {})",
                file.display(),
                config.avatars.len(),
                config.sources.len(),
                config.listen
            );
            for warning in &security.warnings {
                println!("warning: {warning}");
            }
            for (i, source) in config.sources.iter().enumerate() {
                if let mocapd::SourceConfig::Serial { path, .. } = source {
                    if !path.exists() {
                        println!(
                            "note: source[{i}].path {} does not exist now; mocapd opens it when it appears",
                            path.display()
                        );
                    }
                }
            }
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
