//! End-to-end latency of the real pipeline on a pseudo-terminal: from the moment a hub's SAMPLE
//! frame is written into the pty to (a) the frame being readable in the store (a live-feed
//! subscriber wakes with it), (b) a gRPC `SubscribeFrames` message carrying it arriving at a
//! tonic client over loopback and (c) its UDP datagrams (docs/udp-stream.md, all fields: two
//! chunks) arriving at a configured loopback destination, first chunk and whole frame. Decode,
//! fusion (VQF) and the skeleton solver all run, as in the daemon. Prints p50/p99/p99.9/max.
//!
//! First, as a baseline in the same run, the machine's floor for the UDP path: the same writes
//! into a pty read by a relay thread that only counts bytes and sends two datagrams per
//! complete SAMPLE frame to a receiving thread (no decode, fusion, solver or store), so what is
//! left is the kernel's pty, loopback and thread wake-ups. `--baseline false` skips it.
//!
//! `cargo bench --bench latency -- [--frames N] [--rate HZ] [--paths store,grpc,udp]` (default
//! 100000 frames at 1000 Hz, all three paths at once). `--paths` measures only the outputs named:
//! each path's receiver is a thread or task competing for the same cores, so `--paths udp` shows
//! the UDP path as a deployment that streams only UDP sees it.

#![allow(missing_docs, reason = "a benchmark binary")]
#![allow(
    clippy::too_many_lines,
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_precision_loss,
    reason = "one linear measurement script; counts and indices are far inside f64's range"
)]

use std::collections::HashMap;
use std::io::Write as _;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mocap_core::{AvatarId, BodyDimensions, DEFAULT_MODULE_LAYOUT};
use mocap_fusion::FusionConfig;
use mocap_ingest::{HubEvent, SerialConfig, SourceStats, run_serial};
use mocap_proto::v1::{self as pb, inertial_mocap_client::InertialMocapClient};
use mocap_sim::{
    HubOptions, NoiseLevel, ProceduralMotion, VirtualHub, VirtualSuit, random_mountings,
};
use mocap_solver::SolverConfig;
use mocap_store::{AvatarSpec, Store};
use mocap_udp::{DestinationConfig, Packet, UdpConfig, UdpStream};
use mocapd::AvatarPipeline;
use serialport::{SerialPort as _, TTYPort};
use tokio_stream::StreamExt as _;

#[path = "support/args.rs"]
mod args;
use args::arg;

/// When each frame id arrived at one output, shared with the thread or task that receives it.
#[derive(Clone, Default)]
struct Arrivals(Arc<Mutex<HashMap<u64, Instant>>>);

impl Arrivals {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, Instant>> {
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Records `frame_id` as arrived now; returns how many frames have arrived.
    fn record(&self, frame_id: u64) -> usize {
        let now = Instant::now();
        let mut at = self.lock();
        at.entry(frame_id).or_insert(now);
        at.len()
    }
}

fn percentiles(label: &str, mut us: Vec<f64>) {
    us.sort_by(f64::total_cmp);
    let at = |p: f64| us[((us.len() as f64 - 1.0) * p).round() as usize];
    println!(
        "{label}: n = {}, p50 = {:.1} µs, p99 = {:.1} µs, p99.9 = {:.1} µs, max = {:.1} µs",
        us.len(),
        at(0.5),
        at(0.99),
        at(0.999),
        us[us.len() - 1]
    );
}

/// Writes `encoded` into the pty, one per `period`; returns when each write started.
fn write_paced(master: &mut TTYPort, encoded: &[Vec<u8>], period: Duration) -> Vec<Instant> {
    let mut written = Vec::with_capacity(encoded.len());
    let start = Instant::now();
    for (k, bytes) in encoded.iter().enumerate() {
        let due = start + period.mul_f64(k as f64);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        written.push(Instant::now());
        master.write_all(bytes).unwrap_or_else(|e| panic!("{e}"));
    }
    written
}

/// Latencies, µs, of the frames that arrived, by their index in `written`.
fn latencies(written: &[Instant], arrivals: &Arrivals) -> Vec<f64> {
    let at = arrivals.lock();
    written
        .iter()
        .enumerate()
        .filter_map(|(k, w)| {
            at.get(&(k as u64))
                .map(|t| t.saturating_duration_since(*w).as_secs_f64() * 1e6)
        })
        .collect()
}

/// The floor of the UDP path (see the crate doc): pty → relay thread → two datagrams → receiving
/// thread, with the same writes and pacing as the pipeline's run.
fn relay_floor(encoded: &[Vec<u8>], period: Duration) -> Vec<f64> {
    let (mut master, slave) = TTYPort::pair().unwrap_or_else(|e| panic!("{e}"));
    let path = slave.name().unwrap_or_default();
    drop(slave);
    // Opened as the serial source opens a hub port: raw, with a read timeout.
    let mut port = serialport::new(path, 921_600)
        .timeout(Duration::from_millis(50))
        .open_native()
        .unwrap_or_else(|e| panic!("{e}"));
    let receiver = std::net::UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    receiver
        .set_read_timeout(Some(Duration::from_secs(1)))
        .unwrap_or_else(|e| panic!("{e}"));
    let to = receiver.local_addr().unwrap_or_else(|e| panic!("{e}"));
    let arrivals = Arrivals::default();
    let receiving = {
        let arrivals = arrivals.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            while let Ok(n) = receiver.recv(&mut buf) {
                if n >= 9 && buf[8] == 1 {
                    let k = u64::from_le_bytes(buf[..8].try_into().unwrap_or_default());
                    arrivals.record(k);
                }
            }
        })
    };
    let lengths: Vec<usize> = encoded.iter().map(Vec::len).collect();
    let relay = std::thread::spawn(move || {
        let sender = std::net::UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
        let mut buf = [0u8; 8192];
        let mut datagram = [0u8; 1400];
        let (mut pending, mut k, mut idle) = (0usize, 0usize, 0u32);
        // Ends after every frame, or after 20 read timeouts in a row (bytes lost).
        while k < lengths.len() && idle < 20 {
            match std::io::Read::read(&mut port, &mut buf) {
                Ok(n) => {
                    idle = 0;
                    pending += n;
                    while k < lengths.len() && pending >= lengths[k] {
                        pending -= lengths[k];
                        datagram[..8].copy_from_slice(&(k as u64).to_le_bytes());
                        for chunk in 0..2u8 {
                            datagram[8] = chunk;
                            let _ = sender.send_to(&datagram, to);
                        }
                        k += 1;
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => idle += 1,
                Err(_) => break,
            }
        }
    });
    std::thread::sleep(Duration::from_millis(200));
    let written = write_paced(&mut master, encoded, period);
    let _ = relay.join();
    let _ = receiving.join();
    latencies(&written, &arrivals)
}

fn main() {
    let frames: u64 = arg("--frames", 100_000);
    let rate: u64 = arg("--rate", 1000);
    let period = Duration::from_secs_f64(1.0 / rate as f64);
    let paths: String = arg("--paths", "store,grpc,udp".to_owned());
    let measures = |path: &str| paths.split(',').any(|p| p.trim() == path);
    let baseline: bool = arg("--baseline", true);

    // The hub's frames, encoded beforehand so the writer only writes.
    let dims = BodyDimensions::default();
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let suit = VirtualSuit::new(
        ProceduralMotion::new(&dims).with_hold(2.0),
        dims.clone(),
        layout.clone(),
        &random_mountings(layout.len(), 1),
    );
    let mut hub = VirtualHub::new(
        suit,
        HubOptions {
            rate_hz: rate as f32,
            noise: NoiseLevel::Default,
            ..HubOptions::default()
        },
    );
    hub.start(mocap_wire::Content::IMU_MAG);
    let mut hello = Vec::new();
    hub.hello(0, &mut hello).unwrap_or_else(|e| panic!("{e}"));
    let encoded: Vec<Vec<u8>> = (0..frames)
        .map(|tick| {
            let mut out = Vec::new();
            hub.sample(tick, &mut out).unwrap_or_else(|e| panic!("{e}"));
            out
        })
        .collect();

    let floor = baseline.then(|| relay_floor(&encoded, period));

    let store = Arc::new(Store::new());
    let mut spec = AvatarSpec::new(AvatarId(0), rate as f32, 5.0);
    spec.live_backlog_frames = 4096;
    let writer = store.add_avatar(spec).unwrap_or_else(|e| panic!("{e}"));
    let frames_of_avatar = Arc::clone(writer.frames());
    let (mut pipeline, _handle) = AvatarPipeline::new(
        writer,
        &FusionConfig::default(),
        true,
        SolverConfig::default(),
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"));

    let (mut master, slave) = TTYPort::pair().unwrap_or_else(|e| panic!("{e}"));
    let slave_path = slave.name().unwrap_or_default();
    drop(slave);
    let stop = Arc::new(AtomicBool::new(false));
    let stats = Arc::new(SourceStats::new());
    let source = {
        let (stop, stats) = (Arc::clone(&stop), Arc::clone(&stats));
        let mut config = SerialConfig::new(slave_path);
        config.rate_hz = rate as f64;
        std::thread::spawn(move || {
            run_serial(&config, &stats, &stop, |event| {
                if let HubEvent::Sample(s) = event {
                    pipeline.on_sample(&s);
                }
            });
        })
    };
    while !stats.snapshot().connected {
        std::thread::sleep(Duration::from_millis(5));
    }

    // (a) The store: a live-feed subscriber on its own thread.
    let stored = Arrivals::default();
    let store_reader = measures("store").then(|| {
        let stored = stored.clone();
        let mut feed = frames_of_avatar.subscribe();
        std::thread::spawn(move || {
            while let Ok(frame) = feed.blocking_recv() {
                if stored.record(frame.frame_id.0) as u64 == frames {
                    break;
                }
            }
        })
    });

    // (b) gRPC: a server and a subscribing client on a runtime of their own.
    let streamed = Arrivals::default();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    let (listening_tx, listening_rx) = std::sync::mpsc::channel();
    if measures("grpc") {
        let store = Arc::clone(&store);
        let streamed = streamed.clone();
        rt.spawn(async move {
            let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
                .await
                .unwrap_or_else(|e| panic!("{e}"));
            let addr = listener.local_addr().unwrap_or_else(|e| panic!("{e}"));
            tokio::spawn(mocap_server::serve(listener, store, std::future::pending()));
            let mut client = InertialMocapClient::connect(format!("http://{addr}"))
                .await
                .unwrap_or_else(|e| panic!("{e}"));
            let mut stream = client
                .subscribe_frames(pb::SubscribeFramesRequest::default())
                .await
                .unwrap_or_else(|e| panic!("{e}"))
                .into_inner();
            let _ = listening_tx.send(());
            while let Some(Ok(update)) = stream.next().await {
                if let Some(stamp) = update.frame.and_then(|f| f.stamp) {
                    streamed.record(stamp.frame_id);
                }
            }
        });
        let _ = listening_rx.recv();
    }

    // (c) UDP: a configured destination on loopback, read by a plain blocking thread.
    let (udp_first, udp_whole) = (Arrivals::default(), Arrivals::default());
    let receiver = std::net::UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    receiver
        .set_read_timeout(Some(Duration::from_secs(1)))
        .unwrap_or_else(|e| panic!("{e}"));
    let udp_config = UdpConfig {
        destination: if measures("udp") {
            vec![DestinationConfig::unicast(
                receiver.local_addr().unwrap_or_else(|e| panic!("{e}")),
                AvatarId(0),
            )]
        } else {
            Vec::new()
        },
        ..UdpConfig::default()
    };
    let (udp_stop, udp_stopped) = tokio::sync::watch::channel(false);
    let udp_stream = {
        let _runtime = rt.enter();
        UdpStream::start(Arc::clone(&store), &udp_config, &udp_stopped)
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let udp_reader = {
        let (first, whole) = (udp_first.clone(), udp_whole.clone());
        std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            // Ends on the read timeout once the datagrams stop.
            while let Ok(n) = receiver.recv(&mut buf) {
                if let Ok(Packet::Frame(chunk)) = mocap_udp::decode(&buf[..n]) {
                    if chunk.chunk_index == 0 {
                        first.record(chunk.frame_id.0);
                    }
                    if chunk.chunk_index + 1 == chunk.chunk_count {
                        whole.record(chunk.frame_id.0);
                    }
                }
            }
        })
    };
    std::thread::sleep(Duration::from_millis(200));

    // The hub: HELLO, then one SAMPLE per period, each write timed.
    master.write_all(&hello).unwrap_or_else(|e| panic!("{e}"));
    let written = write_paced(&mut master, &encoded, period);
    let deadline = Instant::now() + Duration::from_secs(10);
    while stats.snapshot().samples < frames && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    stop.store(true, Ordering::Relaxed);
    drop(master);
    let _ = source.join();
    drop(store_reader);
    let _ = udp_stop.send(true);
    let _ = udp_reader.join();

    // Frame id k is the k-th sample after the first one the source read.
    let s = stats.snapshot();
    println!(
        "{frames} frames of 17 modules (IMU + MAG, {} bytes each) at {rate} Hz; source: {} samples, {} gaps, {} CRC failures",
        encoded[0].len(),
        s.samples,
        s.gaps,
        s.crc_failures
    );
    if let Some(floor) = floor {
        percentiles(
            "floor (baseline relay, no pipeline): pty write -> second datagram received",
            floor,
        );
    }
    println!("paths measured together: {paths}");
    for (label, arrivals) in [
        ("pty write -> readable in the store", &stored),
        ("pty write -> gRPC stream message received", &streamed),
        ("pty write -> first UDP datagram received", &udp_first),
        ("pty write -> whole frame received over UDP", &udp_whole),
    ] {
        let us = latencies(&written, arrivals);
        if !us.is_empty() {
            percentiles(label, us);
        }
    }
    let sent = udp_stream.stats();
    for d in &sent.destinations {
        println!(
            "udp destination {}: {} frames, {} datagrams sent, {} dropped, {} send errors, {} lagged frames",
            d.address,
            d.sent.frames_sent,
            d.sent.datagrams_sent,
            d.sent.dropped,
            d.sent.send_errors,
            d.sent.lagged_frames
        );
    }
    rt.block_on(udp_stream.join());
    rt.shutdown_timeout(Duration::from_secs(1));
}
