//! End-to-end latency of the real pipeline on a pseudo-terminal: from the moment a hub's SAMPLE
//! frame is written into the pty to (a) the frame being readable in the store (a live-feed
//! subscriber wakes with it), (b) a gRPC `SubscribeFrames` message carrying it arriving at a
//! tonic client over loopback and (c) its UDP datagrams (docs/udp-stream.md, all fields: two
//! chunks) arriving at a configured loopback destination, first chunk and whole frame. Decode,
//! fusion (VQF) and the skeleton solver all run, as in the daemon. Prints p50/p99/p99.9/max.
//!
//! `cargo bench --bench latency -- [--frames N] [--rate HZ]` (default 100000 frames at 1000 Hz).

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

    fn len(&self) -> usize {
        self.lock().len()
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

fn main() {
    let frames: u64 = arg("--frames", 100_000);
    let rate: u64 = arg("--rate", 1000);
    let period = Duration::from_secs_f64(1.0 / rate as f64);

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
    let store_reader = {
        let stored = stored.clone();
        let mut feed = frames_of_avatar.subscribe();
        std::thread::spawn(move || {
            while let Ok(frame) = feed.blocking_recv() {
                if stored.record(frame.frame_id.0) as u64 == frames {
                    break;
                }
            }
        })
    };

    // (b) gRPC: a server and a subscribing client on a runtime of their own.
    let streamed = Arrivals::default();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    let (listening_tx, listening_rx) = std::sync::mpsc::channel();
    {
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
    }
    let _ = listening_rx.recv();

    // (c) UDP: a configured destination on loopback, read by a plain blocking thread.
    let (udp_first, udp_whole) = (Arrivals::default(), Arrivals::default());
    let receiver = std::net::UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    receiver
        .set_read_timeout(Some(Duration::from_secs(1)))
        .unwrap_or_else(|e| panic!("{e}"));
    let udp_config = UdpConfig {
        destination: vec![DestinationConfig::unicast(
            receiver.local_addr().unwrap_or_else(|e| panic!("{e}")),
            AvatarId(0),
        )],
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
    let deadline = Instant::now() + Duration::from_secs(10);
    while stored.len() < encoded.len() && Instant::now() < deadline {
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
    let latencies = |arrivals: &Arrivals| -> Vec<f64> {
        let at = arrivals.lock();
        written
            .iter()
            .enumerate()
            .filter_map(|(k, w)| {
                at.get(&(k as u64))
                    .map(|t| t.saturating_duration_since(*w).as_secs_f64() * 1e6)
            })
            .collect()
    };
    let s = stats.snapshot();
    println!(
        "{frames} frames of 17 modules (IMU + MAG, {} bytes each) at {rate} Hz; source: {} samples, {} gaps, {} CRC failures",
        encoded[0].len(),
        s.samples,
        s.gaps,
        s.crc_failures
    );
    for (label, arrivals) in [
        ("pty write -> readable in the store", &stored),
        ("pty write -> gRPC stream message received", &streamed),
        ("pty write -> first UDP datagram received", &udp_first),
        ("pty write -> whole frame received over UDP", &udp_whole),
    ] {
        percentiles(label, latencies(arrivals));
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
