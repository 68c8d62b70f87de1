//! Capacity of the real daemon: how many simulated avatars (17 modules each) `mocapd` sustains at
//! a capture rate while every avatar has live gRPC subscribers, with its CPU and memory.
//!
//! ```text
//! cargo bench --bench capacity -- [--avatars 16,32,64,96] [--subscribers 0,10] [--rate 240]
//!     [--seconds 30] [--warmup 8] [--store-seconds 5] [--streams-per-connection 1]
//! ```
//!
//! For every combination of `--avatars` and `--subscribers` (comma-separated lists) it writes a
//! config of that many `kind = "simulated"` sources, starts the `mocapd` binary, opens
//! avatars × subscribers `SubscribeFrames` streams (each asking for one avatar, all parts and
//! fields), waits `--warmup` s (the suits stand still, then calibrate and walk), and measures over
//! `--seconds` s:
//!
//! - frames/s per avatar, from the daemon's source counters (`ListSources` samples);
//! - messages/s per subscriber and the `skipped` counts of their `FrameUpdate`s;
//! - the daemon's CPU (utime + stime of `/proc/PID/stat`) as % of one core, split by thread name
//!   (`sim-hub-*`: the simulated hubs; `serial-source`: decode, fusion, solver and store;
//!   `tokio-rt-worker`: the gRPC server and live streams), and its `VmRSS` / `VmHWM`;
//! - this client's own CPU (it decodes every message in full).
//!
//! "Sustained": every avatar produces ≥ 99 % of the rate and the subscribers skip ≤ 1 % of the
//! frames. Each stream runs on its own HTTP/2 connection unless `--streams-per-connection` says
//! otherwise.
//!
//! After each configuration with subscribers, as a baseline in the same run (`--baseline false`
//! skips it): the machine's floor for that fan-out. As many loopback TCP connections as there
//! were streams, each written one message of the size the streams carried per frame period by
//! one thread and read in full by tasks on this process's runtime: the kernel's TCP and the
//! reads alone, with no daemon, HTTP/2, protobuf or simulated suits. It holds both ends of every
//! connection, so it needs two file descriptors per stream (`ulimit -n`).

#![allow(missing_docs, reason = "a benchmark binary")]
#![allow(
    clippy::too_many_lines,
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_precision_loss,
    reason = "one linear measurement script; counts are far inside f64's range"
)]

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use mocap_proto::v1::{self as pb, inertial_mocap_client::InertialMocapClient};
use tokio_stream::StreamExt as _;
use tonic::transport::{Channel, Endpoint};

/// `/proc` reports CPU times in `USER_HZ`, 100 on every Linux architecture mocapd runs on.
const CLOCK_TICKS_PER_S: f64 = 100.0;

#[path = "support/args.rs"]
mod args;
use args::arg;

fn list_arg(name: &str, default: &[usize]) -> Vec<usize> {
    let text: String = arg(name, String::new());
    let values: Vec<usize> = text
        .split(',')
        .filter_map(|v| v.trim().parse().ok())
        .collect();
    if values.is_empty() {
        default.to_vec()
    } else {
        values
    }
}

/// The daemon process, killed when dropped.
struct Daemon {
    child: Child,
    address: String,
    _dir: tempfile::TempDir,
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Daemon {
    /// `mocapd --config` with `avatars` simulated suits at `rate_hz`.
    fn spawn(avatars: usize, rate_hz: u32, store_seconds: f64) -> Self {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("temp dir: {e}"));
        let mut config = format!(
            "[store]\nseconds = {store_seconds}\nlive_backlog_frames = 256\n\n[log]\nlevel = \"warn\"\n\n"
        );
        for id in 0..avatars {
            let _ = write!(
                config,
                "[[avatar]]\nid = {id}\nrate_hz = {rate_hz}\n\n[[source]]\nkind = \"simulated\"\navatar = {id}\nseed = {}\n\n",
                id + 1
            );
        }
        let path = dir.path().join("mocapd.toml");
        std::fs::write(&path, config).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .unwrap_or_else(|e| panic!("free port: {e}"))
            .port();
        let address = format!("127.0.0.1:{port}");
        let log = std::fs::File::create(dir.path().join("mocapd.log"))
            .unwrap_or_else(|e| panic!("log file: {e}"));
        let child = Command::new(env!("CARGO_BIN_EXE_mocapd"))
            .arg("--config")
            .arg(&path)
            .args(["--listen", &address])
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("mocapd: {e}"));
        Self {
            child,
            address,
            _dir: dir,
        }
    }

    fn url(&self) -> String {
        format!("http://{}", self.address)
    }

    /// A client once every avatar holds frames.
    async fn client(&self, avatars: usize) -> InertialMocapClient<Channel> {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            if let Ok(mut c) = InertialMocapClient::connect(self.url()).await {
                if let Ok(list) = c.list_avatars(pb::ListAvatarsRequest {}).await {
                    let list = list.into_inner().avatars;
                    if list.len() == avatars && list.iter().all(|a| a.has_frames) {
                        return c;
                    }
                }
            }
            assert!(Instant::now() < deadline, "mocapd did not come up");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
}

/// CPU ticks (utime + stime) of a `/proc/.../stat` line, and the thread's name.
fn stat_ticks(stat: &str) -> Option<(String, u64)> {
    // The name is in parentheses and may hold spaces; the fields after it are space-separated.
    let open = stat.find('(')?;
    let close = stat.rfind(')')?;
    let name = stat[open + 1..close].to_owned();
    let fields: Vec<&str> = stat[close + 2..].split(' ').collect();
    // Fields 14 and 15 of proc(5), counted from the state (field 3) at index 0.
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    Some((name, utime + stime))
}

fn process_ticks(pid: &str) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| stat_ticks(&s))
        .map_or(0, |(_, t)| t)
}

/// CPU ticks per thread, keyed by thread id, with the thread's name.
fn thread_ticks(pid: &str) -> BTreeMap<String, (String, u64)> {
    let mut out = BTreeMap::new();
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return out;
    };
    for task in tasks.flatten() {
        let tid = task.file_name().to_string_lossy().into_owned();
        if let Some(t) = std::fs::read_to_string(task.path().join("stat"))
            .ok()
            .and_then(|s| stat_ticks(&s))
        {
            out.insert(tid, t);
        }
    }
    out
}

/// Threads grouped by name without its trailing digits (`sim-hub-12` → `sim-hub-`).
fn group(name: &str) -> String {
    name.trim_end_matches(|c: char| c.is_ascii_digit())
        .to_owned()
}

/// `VmRSS` and `VmHWM` of a process, MiB.
fn memory_mib(pid: &str) -> (f64, f64) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let kib = |key: &str| {
        status
            .lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (kib("VmRSS:") / 1024.0, kib("VmHWM:") / 1024.0)
}

/// What one subscriber has received so far.
#[derive(Default)]
struct Received {
    messages: AtomicU64,
    skipped: AtomicU64,
    // Largest encoded size seen (sampled), bytes.
    bytes: AtomicU64,
}

/// Opens `per_avatar` streams on every avatar, `per_connection` streams to a connection, all at
/// once; returns the counters of those open within `within`.
async fn subscribe(
    url: &str,
    avatars: usize,
    per_avatar: usize,
    per_connection: usize,
    within: Duration,
) -> Vec<Arc<Received>> {
    let per_connection = per_connection.max(1);
    let streams = avatars * per_avatar;
    let (opened_tx, mut opened) = tokio::sync::mpsc::unbounded_channel();
    for first in (0..streams).step_by(per_connection) {
        let (url, opened_tx) = (url.to_owned(), opened_tx.clone());
        tokio::spawn(async move {
            let Ok(endpoint) = Endpoint::from_shared(url) else {
                return;
            };
            let Ok(channel) = endpoint.tcp_nodelay(true).connect().await else {
                return;
            };
            for index in first..(first + per_connection).min(streams) {
                let avatar = (index / per_avatar) as u32;
                let Ok(response) = InertialMocapClient::new(channel.clone())
                    .subscribe_frames(pb::SubscribeFramesRequest {
                        avatar_ids: vec![avatar],
                        ..pb::SubscribeFramesRequest::default()
                    })
                    .await
                else {
                    continue;
                };
                let mut stream = response.into_inner();
                let counts = Arc::new(Received::default());
                let _ = opened_tx.send(Arc::clone(&counts));
                tokio::spawn(async move {
                    while let Some(Ok(update)) = stream.next().await {
                        let n = counts.messages.fetch_add(1, Ordering::Relaxed) + 1;
                        counts.skipped.fetch_add(update.skipped, Ordering::Relaxed);
                        // Every 256th message: frames before calibration encode smaller (zero
                        // fields are left out), so the first one would understate the size.
                        if n % 256 == 1 {
                            let len = prost::Message::encoded_len(&update) as u64;
                            counts.bytes.fetch_max(len, Ordering::Relaxed);
                        }
                    }
                });
            }
        });
    }
    drop(opened_tx);
    let mut received = Vec::with_capacity(streams);
    let deadline = tokio::time::Instant::now() + within;
    while received.len() < streams {
        match tokio::time::timeout_at(deadline, opened.recv()).await {
            Ok(Some(counts)) => received.push(counts),
            Ok(None) | Err(_) => break,
        }
    }
    received
}

/// The daemon's per-source counters, by avatar: samples read and frames lost on the way (a hub
/// write that timed out, bytes dropped by the pty).
async fn samples(client: &mut InertialMocapClient<Channel>) -> BTreeMap<u32, (u64, u64)> {
    client
        .list_sources(pb::ListSourcesRequest {})
        .await
        .map(|r| {
            r.into_inner()
                .sources
                .into_iter()
                .map(|s| (s.avatar_id, (s.samples, s.frames_lost)))
                .collect()
        })
        .unwrap_or_default()
}

/// The fan-out's floor (see the crate doc): `streams` loopback TCP connections written `bytes`
/// per `1/rate_hz` s each by one thread and read by tasks on this runtime, measured over
/// `window`. Returns messages/s written, messages/s read, and this process's CPU (writer and
/// readers) as % of one core.
async fn tcp_floor(
    streams: usize,
    rate_hz: u32,
    bytes: usize,
    window: Duration,
) -> (f64, f64, f64) {
    use std::io::Write as _;
    use tokio::io::AsyncReadExt as _;
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    let addr = listener.local_addr().unwrap_or_else(|e| panic!("{e}"));
    let read = Arc::new(AtomicU64::new(0));
    let mut writers = Vec::with_capacity(streams);
    for _ in 0..streams {
        let mut client = tokio::net::TcpStream::connect(addr)
            .await
            .unwrap_or_else(|e| panic!("{e}"));
        // Connected, so the accept does not wait.
        let (server, _) = listener.accept().unwrap_or_else(|e| panic!("{e}"));
        let _ = server.set_nodelay(true);
        writers.push(server);
        let read = Arc::clone(&read);
        tokio::spawn(async move {
            let mut buf = vec![0u8; 64 * 1024];
            while let Ok(n) = client.read(&mut buf).await {
                if n == 0 {
                    break;
                }
                read.fetch_add(n as u64, Ordering::Relaxed);
            }
        });
    }
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let written = Arc::new(AtomicU64::new(0));
    let writer = {
        let (stop, written) = (Arc::clone(&stop), Arc::clone(&written));
        std::thread::spawn(move || {
            let message = vec![0x5a_u8; bytes];
            let period = Duration::from_secs_f64(1.0 / f64::from(rate_hz));
            let start = Instant::now();
            let mut tick = 0u32;
            while !stop.load(Ordering::Relaxed) {
                if let Some(wait) = (start + period * tick).checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                for w in &mut writers {
                    if w.write_all(&message).is_ok() {
                        written.fetch_add(1, Ordering::Relaxed);
                    }
                }
                tick += 1;
            }
        })
    };
    tokio::time::sleep(Duration::from_secs(1)).await;
    let own = std::process::id().to_string();
    let counts = || {
        (
            written.load(Ordering::Relaxed),
            read.load(Ordering::Relaxed),
            process_ticks(&own),
            Instant::now(),
        )
    };
    let (w0, r0, c0, t0) = counts();
    tokio::time::sleep(window).await;
    let (w1, r1, c1, t1) = counts();
    stop.store(true, Ordering::Relaxed);
    let _ = tokio::task::spawn_blocking(move || writer.join()).await;
    let seconds = (t1 - t0).as_secs_f64();
    (
        (w1 - w0) as f64 / seconds,
        (r1 - r0) as f64 / bytes.max(1) as f64 / seconds,
        100.0 * (c1 - c0) as f64 / CLOCK_TICKS_PER_S / seconds,
    )
}

/// One measured configuration.
struct Row {
    avatars: usize,
    subscribers: usize,
    streams_open: usize,
    fps_min: f64,
    fps_mean: f64,
    msgs_min: f64,
    msgs_mean: f64,
    skipped_pct: f64,
    skipped_worst_pct: f64,
    frames_lost: u64,
    daemon_cpu_pct: f64,
    threads_pct: BTreeMap<String, f64>,
    rss_mib: f64,
    hwm_mib: f64,
    client_cpu_pct: f64,
    sustained: bool,
    // Bytes of one stream message (the largest sampled), for the baseline.
    message_bytes: usize,
}

async fn measure(
    avatars: usize,
    per_avatar: usize,
    rate_hz: u32,
    window: Duration,
    warmup: Duration,
    store_seconds: f64,
    per_connection: usize,
) -> Row {
    let daemon = Daemon::spawn(avatars, rate_hz, store_seconds);
    let pid = daemon.child.id().to_string();
    let mut client = daemon.client(avatars).await;
    let received = subscribe(
        &daemon.url(),
        avatars,
        per_avatar,
        per_connection,
        Duration::from_secs(30),
    )
    .await;
    tokio::time::sleep(warmup).await;

    let snapshot = |received: &[Arc<Received>]| -> Vec<(u64, u64)> {
        received
            .iter()
            .map(|r| {
                (
                    r.messages.load(Ordering::Relaxed),
                    r.skipped.load(Ordering::Relaxed),
                )
            })
            .collect()
    };
    let own = std::process::id().to_string();
    // Each instant is taken when the counters' reply is in, so a reply slowed by an overloaded
    // machine does not stretch or shrink the window the counts cover.
    let samples0 = samples(&mut client).await;
    let t0 = tokio::time::Instant::now();
    let (cpu0, threads0, own0) = (process_ticks(&pid), thread_ticks(&pid), process_ticks(&own));
    let received0 = snapshot(&received);
    tokio::time::sleep(window).await;
    let received1 = snapshot(&received);
    let samples1 = samples(&mut client).await;
    let t1 = tokio::time::Instant::now();
    let (cpu1, threads1, own1) = (process_ticks(&pid), thread_ticks(&pid), process_ticks(&own));
    let (rss_mib, hwm_mib) = memory_mib(&pid);
    let seconds = (t1 - t0).as_secs_f64();

    let fps: Vec<f64> = samples1
        .iter()
        .map(|(avatar, (s1, _))| {
            let s0 = samples0.get(avatar).map_or(0, |s| s.0);
            s1.saturating_sub(s0) as f64 / seconds
        })
        .collect();
    let frames_lost: u64 = samples1
        .iter()
        .map(|(avatar, (_, g1))| g1.saturating_sub(samples0.get(avatar).map_or(0, |s| s.1)))
        .sum();
    let deltas: Vec<(u64, u64)> = received1
        .iter()
        .zip(&received0)
        .map(|(a, b)| (a.0 - b.0, a.1 - b.1))
        .collect();
    let msgs: Vec<f64> = deltas.iter().map(|d| d.0 as f64 / seconds).collect();
    let pct = |(m, s): (u64, u64)| {
        if m + s == 0 {
            0.0
        } else {
            100.0 * s as f64 / (m + s) as f64
        }
    };
    let total = deltas
        .iter()
        .fold((0, 0), |acc, d| (acc.0 + d.0, acc.1 + d.1));
    let skipped_worst_pct = deltas.iter().map(|&d| pct(d)).fold(0.0, f64::max);
    let core_pct = |ticks: u64| 100.0 * ticks as f64 / CLOCK_TICKS_PER_S / seconds;
    let mut threads_pct: BTreeMap<String, f64> = BTreeMap::new();
    for (tid, (name, t1)) in &threads1 {
        let t0 = threads0.get(tid).map_or(0, |t| t.1);
        *threads_pct.entry(group(name)).or_default() += core_pct(t1.saturating_sub(t0));
    }
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let mean = |v: &[f64]| {
        if v.is_empty() {
            0.0
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let fps_min = min(&fps);
    let row = Row {
        avatars,
        subscribers: per_avatar,
        streams_open: received.len(),
        fps_min,
        fps_mean: mean(&fps),
        msgs_min: if msgs.is_empty() { 0.0 } else { min(&msgs) },
        msgs_mean: mean(&msgs),
        skipped_pct: pct(total),
        skipped_worst_pct,
        frames_lost,
        daemon_cpu_pct: core_pct(cpu1.saturating_sub(cpu0)),
        threads_pct,
        rss_mib,
        hwm_mib,
        client_cpu_pct: core_pct(own1.saturating_sub(own0)),
        // Every avatar at rate, every subscriber open and keeping up, and almost nothing skipped.
        sustained: fps.len() == avatars
            && fps_min >= 0.99 * f64::from(rate_hz)
            && received.len() == avatars * per_avatar
            && (msgs.is_empty() || min(&msgs) >= 0.99 * f64::from(rate_hz))
            && pct(total) <= 1.0,
        message_bytes: received
            .iter()
            .map(|r| r.bytes.load(Ordering::Relaxed) as usize)
            .max()
            .unwrap_or(0),
    };
    drop(received);
    drop(daemon);
    // Let the streams see the daemon go before the next run starts.
    tokio::time::sleep(Duration::from_millis(500)).await;
    row
}

fn main() {
    let avatar_counts = list_arg("--avatars", &[64]);
    let subscriber_counts = list_arg("--subscribers", &[10]);
    let rate_hz: u32 = arg("--rate", 240);
    let window = Duration::from_secs_f64(arg("--seconds", 30.0));
    let warmup = Duration::from_secs_f64(arg("--warmup", 8.0));
    let store_seconds: f64 = arg("--store-seconds", 5.0);
    let per_connection: usize = arg("--streams-per-connection", 1);
    let baseline: bool = arg("--baseline", true);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    println!(
        "mocapd capacity: 17-module simulated avatars at {rate_hz} Hz, store {store_seconds} s, \
         warm-up {:.0} s, window {:.0} s, {per_connection} stream(s) per connection",
        warmup.as_secs_f64(),
        window.as_secs_f64()
    );
    let mut rows = Vec::new();
    for &avatars in &avatar_counts {
        for &subscribers in &subscriber_counts {
            let row = runtime.block_on(measure(
                avatars,
                subscribers,
                rate_hz,
                window,
                warmup,
                store_seconds,
                per_connection,
            ));
            let threads: Vec<String> = row
                .threads_pct
                .iter()
                .filter(|(_, pct)| **pct >= 0.5)
                .map(|(name, pct)| format!("{name} {pct:.1} %"))
                .collect();
            println!(
                "{avatars} avatars x {subscribers} subscribers ({} streams open): frames/s per avatar min {:.1} mean {:.1}, \
                 {} frames lost; msgs/s per subscriber min {:.1} mean {:.1}; skipped {:.3} % (worst subscriber {:.3} %); \
                 daemon CPU {:.1} % of a core [{}]; RSS {:.0} MiB (peak {:.0}); client CPU {:.1} %; {}",
                row.streams_open,
                row.fps_min,
                row.fps_mean,
                row.frames_lost,
                row.msgs_min,
                row.msgs_mean,
                row.skipped_pct,
                row.skipped_worst_pct,
                row.daemon_cpu_pct,
                threads.join(", "),
                row.rss_mib,
                row.hwm_mib,
                row.client_cpu_pct,
                if row.sustained {
                    "sustained"
                } else {
                    "NOT sustained"
                }
            );
            if baseline && subscribers > 0 && row.message_bytes > 0 {
                let streams = avatars * subscribers;
                // Each message on the wire also has gRPC's 5-byte length prefix and an HTTP/2
                // DATA frame's 9-byte header.
                let bytes = row.message_bytes + 14;
                let (written, read, cpu) =
                    runtime.block_on(tcp_floor(streams, rate_hz, bytes, window));
                println!(
                    "  baseline, raw TCP fan-out of the same traffic ({streams} connections x {rate_hz} Hz x {} B, no daemon): \
                     {written:.0} msgs/s written, {read:.0} read (target {}); CPU {cpu:.1} % of a core",
                    bytes,
                    streams * rate_hz as usize,
                );
            }
            rows.push(row);
        }
    }
    println!();
    println!(
        "| avatars | subscribers each | frames/s per avatar (min) | msgs/s per subscriber (min) | skipped % | daemon CPU % | sim hubs % | RSS MiB | client CPU % | sustained |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let sim = r.threads_pct.get("sim-hub-").copied().unwrap_or(0.0);
        println!(
            "| {} | {} | {:.1} | {} | {:.3} | {:.0} | {:.0} | {:.0} | {:.0} | {} |",
            r.avatars,
            r.subscribers,
            r.fps_min,
            if r.subscribers == 0 {
                "—".to_owned()
            } else {
                format!("{:.1}", r.msgs_min)
            },
            r.skipped_pct,
            r.daemon_cpu_pct,
            sim,
            r.rss_mib,
            r.client_cpu_pct,
            if r.sustained { "yes" } else { "no" }
        );
    }
    runtime.shutdown_timeout(Duration::from_secs(1));
}
