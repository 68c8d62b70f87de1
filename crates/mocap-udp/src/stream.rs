//! The UDP stream at run time: a store tap per configured destination, sending on the avatar's
//! writer thread; a task per avatar with leased clients, reading the store's live feed; and the
//! control task of the handshake.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::io;
use std::net::{SocketAddr, UdpSocket as StdUdpSocket};
use std::sync::{Arc, Mutex, PoisonError, Weak};
use std::time::Duration;

use mocap_auth::TokenSet;
use mocap_core::{AvatarId, Frame};
use mocap_store::{AvatarFrames, FrameTap, LiveFeed, Store, TapId};
use tokio::net::UdpSocket;
use tokio::sync::{broadcast::error::RecvError, watch};
use tokio::task::JoinHandle;
use tokio::time::{Instant, MissedTickBehavior};

use crate::config::interface;
use crate::cookie::CookieJar;
use crate::format::{
    AckStatus, Packet, SplitRule, StreamParams, decode, encode_ack, encode_cookie, subscribe_token,
};
use crate::rate::RateLimiter;
use crate::socket;
use crate::stats::{HandshakeCounters, SendCounters, destination_stats};
use crate::{Cidr, Result, UdpConfig, UdpError, UdpStats};

/// Resolves when the shutdown signal turns `true` or its sender is dropped.
pub(crate) async fn stopped(shutdown: &mut watch::Receiver<bool>) {
    let _ = shutdown.wait_for(|&stop| stop).await;
}

/// The next frame of `feed`, or `None` once the shutdown signal turns `true` or the avatar is
/// gone. Frames skipped because the reader fell behind are counted in `counters`.
pub(crate) async fn next_frame(
    feed: &mut LiveFeed,
    shutdown: &mut watch::Receiver<bool>,
    counters: &SendCounters,
) -> Option<Arc<Frame>> {
    loop {
        let item = tokio::select! {
            biased;
            () = stopped(shutdown) => return None,
            item = feed.recv() => item,
        };
        match item {
            Ok(frame) => return Some(frame),
            Err(RecvError::Lagged(n)) => counters.lagged(n),
            Err(RecvError::Closed) => return None,
        }
    }
}

/// Sends every chunk of `frame` with one try each: a full socket buffer drops the rest of the
/// frame (counted), and the sequence still advances so the receiver sees the gap. Returns the
/// first send error, if any, for the caller to report once.
pub(crate) fn send_frame(
    socket: &StdUdpSocket,
    to: SocketAddr,
    split: &SplitRule,
    frame: &Frame,
    sequence: &mut u32,
    buf: &mut Vec<u8>,
    counters: &SendCounters,
) -> Option<io::Error> {
    counters.frame();
    let mut failed = None;
    let chunks = split.chunks();
    for i in 0..chunks {
        split.encode_chunk(frame, i, *sequence, buf);
        *sequence = sequence.wrapping_add(1);
        match socket.send_to(buf, to) {
            Ok(n) => counters.sent(n),
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                let rest = chunks - i;
                counters.dropped(rest as u64);
                #[allow(clippy::cast_possible_truncation, reason = "chunks < 59")]
                {
                    *sequence = sequence.wrapping_add(rest as u32 - 1);
                }
                return failed;
            }
            Err(e) => {
                counters.error();
                failed.get_or_insert(e);
            }
        }
    }
    failed
}

struct Lease {
    avatar: AvatarId,
    split: SplitRule,
    limiter: RateLimiter,
    expires: Instant,
    sequence: u32,
}

struct Shared {
    destinations: Vec<(SocketAddr, AvatarId, SendCounters)>,
    leased: SendCounters,
    handshake: HandshakeCounters,
    leases: Mutex<HashMap<SocketAddr, Lease>>,
}

impl Shared {
    fn leases(&self) -> std::sync::MutexGuard<'_, HashMap<SocketAddr, Lease>> {
        self.leases.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The running UDP stream. Tasks run until the shutdown signal turns `true` (or its sender is
/// dropped); [`UdpStream::join`] waits for them.
pub struct UdpStream {
    shared: Arc<Shared>,
    control_addr: Option<SocketAddr>,
    // Behind a lock so that `join` can take `&self`: the daemon shares the sender with its
    // metrics while it runs.
    tasks: Mutex<Vec<JoinHandle<()>>>,
}

impl std::fmt::Debug for UdpStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UdpStream")
            .field("control_addr", &self.control_addr)
            .field("destinations", &self.shared.destinations.len())
            .finish_non_exhaustive()
    }
}

impl UdpStream {
    /// Validates `config`, opens its sockets and starts its tasks on the current tokio runtime.
    /// Every configured destination's avatar must be in `store`; avatars of run-time requests are
    /// looked up when they come. Run-time subscribes need no token; see
    /// [`UdpStream::start_with_tokens`].
    pub fn start(
        store: Arc<Store>,
        config: &UdpConfig,
        shutdown: &watch::Receiver<bool>,
    ) -> Result<Self> {
        Self::start_with_tokens(store, config, None, shutdown)
    }

    /// [`UdpStream::start`], and with `tokens` every run-time subscribe must also carry a
    /// control token (docs/udp-stream.md, 3.4); one without gets no reply and is counted in
    /// [`crate::HandshakeStats::rejected_token`]. Configured destinations are not affected.
    pub fn start_with_tokens(
        store: Arc<Store>,
        config: &UdpConfig,
        tokens: Option<Arc<TokenSet>>,
        shutdown: &watch::Receiver<bool>,
    ) -> Result<Self> {
        config.validate()?;
        let mut senders = Vec::new();
        for (i, d) in config.destination.iter().enumerate() {
            let key = format!("udp.destination[{i}]");
            let frames = store.avatar(d.avatar)?;
            let iface = interface(&key, d.address.ip(), d.interface.as_deref())?;
            let socket = socket::sender(d.address, d.ttl, iface, d.multicast_loop, &key)?;
            let split = SplitRule::new(d.field_mask()?, config.max_datagram_bytes)?;
            let limiter = RateLimiter::new(u64::from(d.decimation), d.max_rate_hz);
            senders.push((frames, d.address, socket, split, limiter));
        }
        let shared = Arc::new(Shared {
            destinations: config
                .destination
                .iter()
                .map(|d| (d.address, d.avatar, SendCounters::default()))
                .collect(),
            leased: SendCounters::default(),
            handshake: HandshakeCounters::default(),
            leases: Mutex::new(HashMap::new()),
        });
        // Everything that can fail comes before the first tap, so that a refused config leaves
        // nothing sending.
        let mut control_addr = None;
        let mut control = None;
        if let Some(listen) = config.listen {
            let std_socket = StdUdpSocket::bind(listen)
                .map_err(|e| UdpError::io(format!("udp.listen: binding {listen}"), e))?;
            std_socket
                .set_nonblocking(true)
                .map_err(|e| UdpError::io("udp.listen: making the socket non-blocking", e))?;
            let tx = std_socket
                .try_clone()
                .map_err(|e| UdpError::io("udp.listen: sharing the socket", e))?;
            let rx = UdpSocket::from_std(std_socket)
                .map_err(|e| UdpError::io("udp.listen: registering the socket", e))?;
            control_addr = Some(
                rx.local_addr()
                    .map_err(|e| UdpError::io("udp.listen: reading the bound address", e))?,
            );
            control = Some(Control {
                rx,
                tx: Arc::new(tx),
                store,
                allow: config.allow.clone(),
                jar: CookieJar::new(config.cookie_window()?)?,
                lease: config.lease()?,
                max_lease: config.max_lease()?,
                max_leases: config.max_leases,
                max_datagram: config.max_datagram_bytes,
                lease_max_rate_hz: config.lease_max_rate_hz,
                replies_per_second: config.handshake_replies_per_second,
                tokens,
                shared: Arc::clone(&shared),
                shutdown: shutdown.clone(),
                lease_tasks: HashMap::new(),
            });
        }
        let mut taps = Taps::default();
        for (index, (frames, to, socket, split, limiter)) in senders.into_iter().enumerate() {
            let buf = Vec::with_capacity(split.chunk_len(0));
            let tap = DestinationTap {
                index,
                to,
                socket,
                split,
                shared: Arc::clone(&shared),
                state: Mutex::new(SendState {
                    limiter,
                    sequence: 0,
                    buf,
                    warned: false,
                }),
            };
            taps.add(&frames, Arc::new(tap));
        }
        let mut tasks = Vec::new();
        let mut stop = shutdown.clone();
        tasks.push(tokio::spawn(async move {
            stopped(&mut stop).await;
            drop(taps);
        }));
        if let Some(control) = control {
            tasks.push(tokio::spawn(control.run()));
        }
        tracing::info!(
            destinations = config.destination.len(),
            control = ?control_addr,
            "udp stream started"
        );
        Ok(Self {
            shared,
            control_addr,
            tasks: Mutex::new(tasks),
        })
    }

    /// The bound address of the control socket, when `listen` is configured.
    #[must_use]
    pub fn control_addr(&self) -> Option<SocketAddr> {
        self.control_addr
    }

    /// A snapshot of the counters.
    #[must_use]
    pub fn stats(&self) -> UdpStats {
        let now = Instant::now();
        let active_leases = self
            .shared
            .leases()
            .values()
            .filter(|l| l.expires > now)
            .count();
        UdpStats {
            destinations: destination_stats(&self.shared.destinations),
            leased: self.shared.leased.snapshot(),
            active_leases,
            handshake: self.shared.handshake.snapshot(),
        }
    }

    /// Waits until every task has ended (after the shutdown signal).
    pub async fn join(&self) {
        let tasks = std::mem::take(&mut *self.tasks.lock().unwrap_or_else(PoisonError::into_inner));
        for task in tasks {
            let _ = task.await;
        }
    }
}

/// The taps the stream added, removed again when it stops or when this is dropped (the
/// runtime that holds it shut down). Weak, so that an avatar removed by a reload is freed with
/// its ring.
#[derive(Default)]
struct Taps(Vec<(Weak<AvatarFrames>, TapId)>);

impl Drop for Taps {
    fn drop(&mut self) {
        for (frames, id) in self.0.drain(..) {
            if let Some(frames) = frames.upgrade() {
                frames.remove_tap(id);
            }
        }
    }
}

impl Taps {
    fn add(&mut self, frames: &Arc<AvatarFrames>, tap: Arc<dyn FrameTap>) {
        self.0.push((Arc::downgrade(frames), frames.add_tap(tap)));
    }
}

/// One configured destination. It sends on the avatar's writer thread as each frame is stored
/// (a [`FrameTap`]): a live-feed task would add a thread wake-up to every datagram's latency.
/// The socket is non-blocking, so a full buffer drops (counted) rather than delays the pipeline.
struct DestinationTap {
    index: usize,
    to: SocketAddr,
    socket: StdUdpSocket,
    split: SplitRule,
    shared: Arc<Shared>,
    // Only the writer's thread locks it.
    state: Mutex<SendState>,
}

struct SendState {
    limiter: RateLimiter,
    sequence: u32,
    buf: Vec<u8>,
    warned: bool,
}

impl FrameTap for DestinationTap {
    fn on_frame(&self, frame: &Arc<Frame>) {
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        let SendState {
            limiter,
            sequence,
            buf,
            warned,
        } = &mut *state;
        if !limiter.admit(frame) {
            return;
        }
        let counters = &self.shared.destinations[self.index].2;
        let failed = send_frame(
            &self.socket,
            self.to,
            &self.split,
            frame,
            sequence,
            buf,
            counters,
        );
        // Once per destination: the counters tell how often afterwards.
        if let (Some(e), false) = (failed, *warned) {
            *warned = true;
            tracing::warn!(to = %self.to, error = %e, "udp send failed; further errors are only counted");
        }
    }
}

/// Serves the leased clients of one avatar from the control socket.
async fn lease_feed(
    avatar: AvatarId,
    mut feed: LiveFeed,
    socket: Arc<StdUdpSocket>,
    shared: Arc<Shared>,
    mut shutdown: watch::Receiver<bool>,
) {
    let mut buf = Vec::new();
    while let Some(frame) = next_frame(&mut feed, &mut shutdown, &shared.leased).await {
        let now = Instant::now();
        let mut leases = shared.leases();
        for (peer, lease) in leases.iter_mut() {
            if lease.avatar == avatar && lease.expires > now && lease.limiter.admit(&frame) {
                let _ = send_frame(
                    &socket,
                    *peer,
                    &lease.split,
                    &frame,
                    &mut lease.sequence,
                    &mut buf,
                    &shared.leased,
                );
            }
        }
    }
}

struct Control {
    rx: UdpSocket,
    tx: Arc<StdUdpSocket>,
    store: Arc<Store>,
    allow: Vec<Cidr>,
    jar: CookieJar,
    lease: Duration,
    max_lease: Duration,
    max_leases: usize,
    max_datagram: usize,
    lease_max_rate_hz: Option<f64>,
    replies_per_second: u32,
    tokens: Option<Arc<TokenSet>>,
    shared: Arc<Shared>,
    shutdown: watch::Receiver<bool>,
    lease_tasks: HashMap<AvatarId, JoinHandle<()>>,
}

/// Replies allowed in the current one-second window.
struct ReplyBudget {
    window_start: Instant,
    used: u32,
    limit: u32,
}

impl ReplyBudget {
    fn take(&mut self, now: Instant) -> bool {
        if now.saturating_duration_since(self.window_start) >= Duration::from_secs(1) {
            self.window_start = now;
            self.used = 0;
        }
        if self.used < self.limit {
            self.used += 1;
            true
        } else {
            false
        }
    }
}

impl Control {
    async fn run(mut self) {
        let mut buf = vec![0u8; 2048];
        let mut sweep = tokio::time::interval(Duration::from_millis(100));
        sweep.set_missed_tick_behavior(MissedTickBehavior::Delay);
        let mut budget = ReplyBudget {
            window_start: Instant::now(),
            used: 0,
            limit: self.replies_per_second,
        };
        let mut shutdown = self.shutdown.clone();
        loop {
            tokio::select! {
                biased;
                () = stopped(&mut shutdown) => break,
                received = self.rx.recv_from(&mut buf) => {
                    // An error here is an ICMP report about an earlier send: nothing to do.
                    if let Ok((n, peer)) = received {
                        self.handle(&buf[..n], peer, &mut budget);
                    }
                }
                _ = sweep.tick() => self.sweep(),
            }
        }
        for (_, task) in self.lease_tasks.drain() {
            let _ = task.await;
        }
    }

    fn sweep(&self) {
        let now = Instant::now();
        let mut leases = self.shared.leases();
        let before = leases.len();
        leases.retain(|_, l| l.expires > now);
        let expired = before - leases.len();
        if expired > 0 {
            tracing::debug!(expired, "udp leases expired");
        }
        for _ in 0..expired {
            HandshakeCounters::bump(&self.shared.handshake.leases_expired);
        }
    }

    fn reply(&self, bytes: &[u8], peer: SocketAddr) {
        // A full buffer drops the reply; the client retries.
        let _ = self.tx.send_to(bytes, peer);
    }

    fn handle(&mut self, datagram: &[u8], peer: SocketAddr, budget: &mut ReplyBudget) {
        let shared = Arc::clone(&self.shared);
        let counters = &shared.handshake;
        HandshakeCounters::bump(&counters.received);
        // Sources outside the allow list get silence: not even an error reply.
        if !self.allow.iter().any(|net| net.contains(peer.ip())) {
            HandshakeCounters::bump(&counters.rejected_network);
            return;
        }
        let Ok(packet) = decode(datagram) else {
            HandshakeCounters::bump(&counters.malformed);
            return;
        };
        let now = Instant::now();
        match packet {
            Packet::Request(params) => {
                if !budget.take(now) {
                    HandshakeCounters::bump(&counters.throttled);
                    return;
                }
                let cookie = self.jar.mint(peer, now);
                self.reply(&encode_cookie(&params, &cookie), peer);
                HandshakeCounters::bump(&counters.cookies_sent);
            }
            Packet::Subscribe(params, cookie) => {
                if !self.jar.verify(peer, &cookie, now) {
                    HandshakeCounters::bump(&counters.rejected_cookie);
                    return;
                }
                // Silence, like a bad cookie: no reply tells a guesser anything.
                if let Some(tokens) = &self.tokens {
                    let role = subscribe_token(datagram).and_then(|t| tokens.role_of(t));
                    if !role.is_some_and(mocap_auth::Role::may_control) {
                        HandshakeCounters::bump(&counters.rejected_token);
                        return;
                    }
                }
                let (params, status) = self.subscribe(params, peer, now);
                if budget.take(now) {
                    self.reply(&encode_ack(&params, status), peer);
                } else {
                    HandshakeCounters::bump(&counters.throttled);
                }
            }
            Packet::Unsubscribe(params, cookie) => {
                if !self.jar.verify(peer, &cookie, now) {
                    HandshakeCounters::bump(&counters.rejected_cookie);
                    return;
                }
                if self.shared.leases().remove(&peer).is_some() {
                    HandshakeCounters::bump(&counters.leases_cancelled);
                }
                if budget.take(now) {
                    let ended = StreamParams {
                        lease_s: 0,
                        ..params
                    };
                    self.reply(&encode_ack(&ended, AckStatus::Granted), peer);
                }
            }
            Packet::Frame(_) | Packet::Cookie(..) | Packet::Ack(..) => {
                HandshakeCounters::bump(&counters.malformed);
            }
        }
    }

    /// Starts or renews the lease of `peer`; the answer's `lease_s` is the lease granted.
    fn subscribe(
        &mut self,
        params: StreamParams,
        peer: SocketAddr,
        now: Instant,
    ) -> (StreamParams, AckStatus) {
        let counters = &self.shared.handshake;
        let refused = |status| {
            HandshakeCounters::bump(&counters.refused);
            (
                StreamParams {
                    lease_s: 0,
                    ..params
                },
                status,
            )
        };
        let Ok(frames) = self.store.avatar(params.avatar) else {
            return refused(AckStatus::UnknownAvatar);
        };
        let lease = if params.lease_s == 0 {
            self.lease
        } else {
            Duration::from_secs(u64::from(params.lease_s)).min(self.max_lease)
        };
        // The fields were checked by the decoder; the datagram size by the config.
        let Ok(split) = SplitRule::new(params.fields, self.max_datagram) else {
            return refused(AckStatus::Full);
        };
        let limiter = RateLimiter::new(u64::from(params.decimation), self.lease_max_rate_hz);
        {
            let mut leases = self.shared.leases();
            let active = leases.values().filter(|l| l.expires > now).count();
            match leases.entry(peer) {
                Entry::Occupied(mut held) => {
                    let held = held.get_mut();
                    if held.avatar != params.avatar || held.split != split {
                        held.limiter = limiter;
                    }
                    held.avatar = params.avatar;
                    held.split = split;
                    held.expires = now + lease;
                    HandshakeCounters::bump(&counters.leases_renewed);
                }
                Entry::Vacant(slot) => {
                    if active >= self.max_leases {
                        drop(leases);
                        return refused(AckStatus::Full);
                    }
                    slot.insert(Lease {
                        avatar: params.avatar,
                        split,
                        limiter,
                        expires: now + lease,
                        sequence: 0,
                    });
                    HandshakeCounters::bump(&counters.leases_granted);
                }
            }
        }
        // A feed task ends when its avatar is removed; one re-added under the same id needs a
        // new one.
        let running = self
            .lease_tasks
            .get(&params.avatar)
            .is_some_and(|t| !t.is_finished());
        if !running {
            self.lease_tasks.insert(
                params.avatar,
                tokio::spawn(lease_feed(
                    params.avatar,
                    frames.subscribe(),
                    Arc::clone(&self.tx),
                    Arc::clone(&self.shared),
                    self.shutdown.clone(),
                )),
            );
        }
        let granted = u16::try_from(lease.as_secs().max(1)).unwrap_or(u16::MAX);
        tracing::debug!(%peer, avatar = %params.avatar, lease_s = granted, "udp lease granted");
        (
            StreamParams {
                lease_s: granted,
                ..params
            },
            AckStatus::Granted,
        )
    }
}
