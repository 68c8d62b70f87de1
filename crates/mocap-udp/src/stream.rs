//! The UDP stream at run time: a store tap per configured destination and one per avatar with
//! leased clients, each sending on the avatar's writer thread; and the control task of the
//! handshake.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::io;
use std::net::{SocketAddr, UdpSocket as StdUdpSocket};
use std::sync::{Arc, Mutex, PoisonError, Weak};
use std::time::Duration;

use mocap_auth::TokenSet;
use mocap_core::{AvatarId, Frame};
use mocap_store::{AvatarFrames, FrameTap, Store, TapId};
use tokio::net::UdpSocket;
use tokio::sync::watch;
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
            taps.remove_all();
        }));
        let mut control_addr = None;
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
            let control = Control {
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
                lease_taps: HashMap::new(),
            };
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

/// The taps one part of the stream added, removed again when it stops. Weak, so that an avatar
/// removed by a reload is freed with its ring.
#[derive(Default)]
struct Taps(Vec<(Weak<AvatarFrames>, TapId)>);

impl Taps {
    fn add(&mut self, frames: &Arc<AvatarFrames>, tap: Arc<dyn FrameTap>) {
        self.0.push((Arc::downgrade(frames), frames.add_tap(tap)));
    }

    fn remove_all(&mut self) {
        for (frames, id) in self.0.drain(..) {
            if let Some(frames) = frames.upgrade() {
                frames.remove_tap(id);
            }
        }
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

/// The leased clients of one avatar, served from the control socket on the avatar's writer
/// thread, like [`DestinationTap`].
struct LeaseTap {
    avatar: AvatarId,
    socket: Arc<StdUdpSocket>,
    shared: Arc<Shared>,
    buf: Mutex<Vec<u8>>,
}

impl FrameTap for LeaseTap {
    fn on_frame(&self, frame: &Arc<Frame>) {
        // The writer's thread is outside the runtime: this is the same clock the control task
        // reads unless a test pauses it.
        let now = Instant::now();
        let mut buf = self.buf.lock().unwrap_or_else(PoisonError::into_inner);
        let mut leases = self.shared.leases();
        for (peer, lease) in leases.iter_mut() {
            if lease.avatar == self.avatar && lease.expires > now && lease.limiter.admit(frame) {
                let _ = send_frame(
                    &self.socket,
                    *peer,
                    &lease.split,
                    frame,
                    &mut lease.sequence,
                    &mut buf,
                    &self.shared.leased,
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
    lease_taps: HashMap<AvatarId, Taps>,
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
        for (_, mut taps) in self.lease_taps.drain() {
            taps.remove_all();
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
        // One tap per avatar serves all its leases. An avatar removed and added again under the
        // same id is a new ring that needs a tap of its own.
        let tapped = self.lease_taps.get(&params.avatar).is_some_and(|taps| {
            taps.0.iter().any(|(held, _)| {
                held.upgrade()
                    .is_some_and(|held| Arc::ptr_eq(&held, &frames))
            })
        });
        if !tapped {
            let tap = LeaseTap {
                avatar: params.avatar,
                socket: Arc::clone(&self.tx),
                shared: Arc::clone(&self.shared),
                buf: Mutex::new(Vec::new()),
            };
            let taps = self.lease_taps.entry(params.avatar).or_default();
            taps.remove_all();
            taps.add(&frames, Arc::new(tap));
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
