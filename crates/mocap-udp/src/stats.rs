//! Counters of the senders, updated with relaxed atomics on the send path and read as snapshots.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};

use mocap_core::AvatarId;

/// What one destination (or all leased streams together) was sent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SendStats {
    /// Frames sent (whole or in part).
    pub frames_sent: u64,
    /// Datagrams handed to the socket.
    pub datagrams_sent: u64,
    /// Bytes handed to the socket.
    pub bytes_sent: u64,
    /// Sends the socket refused with an error (e.g. no route, port unreachable).
    pub send_errors: u64,
    /// Datagrams dropped because the socket's buffer was full: a slow path drops, never queues.
    pub dropped: u64,
    /// Frames missed because the sender fell behind the store's live feed.
    pub lagged_frames: u64,
}

#[derive(Debug, Default)]
pub(crate) struct SendCounters {
    frames_sent: AtomicU64,
    datagrams_sent: AtomicU64,
    bytes_sent: AtomicU64,
    send_errors: AtomicU64,
    dropped: AtomicU64,
    lagged_frames: AtomicU64,
}

fn add(counter: &AtomicU64, n: u64) {
    counter.fetch_add(n, Ordering::Relaxed);
}

impl SendCounters {
    pub(crate) fn frame(&self) {
        add(&self.frames_sent, 1);
    }
    pub(crate) fn sent(&self, bytes: usize) {
        add(&self.datagrams_sent, 1);
        add(&self.bytes_sent, bytes as u64);
    }
    pub(crate) fn error(&self) {
        add(&self.send_errors, 1);
    }
    pub(crate) fn dropped(&self, n: u64) {
        add(&self.dropped, n);
    }
    pub(crate) fn lagged(&self, n: u64) {
        add(&self.lagged_frames, n);
    }

    pub(crate) fn snapshot(&self) -> SendStats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        SendStats {
            frames_sent: get(&self.frames_sent),
            datagrams_sent: get(&self.datagrams_sent),
            bytes_sent: get(&self.bytes_sent),
            send_errors: get(&self.send_errors),
            dropped: get(&self.dropped),
            lagged_frames: get(&self.lagged_frames),
        }
    }
}

/// The counters of one configured destination.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DestinationStats {
    /// Where it sends.
    pub address: SocketAddr,
    /// Whose frames.
    pub avatar: AvatarId,
    /// What was sent.
    pub sent: SendStats,
}

/// The counters of the run-time handshake.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HandshakeStats {
    /// Datagrams received on the control socket.
    pub received: u64,
    /// Datagrams ignored because their source is not in the allow list.
    pub rejected_network: u64,
    /// Datagrams that did not decode, or were not a client's message.
    pub malformed: u64,
    /// Cookie replies sent.
    pub cookies_sent: u64,
    /// Requests not answered because the handshake reply rate was exceeded.
    pub throttled: u64,
    /// Subscribes or unsubscribes with a cookie that was forged, expired or for another address.
    pub rejected_cookie: u64,
    /// Subscribes ignored because tokens are configured and the subscribe carried no control
    /// token (none, an unknown one, or a read-only one).
    pub rejected_token: u64,
    /// Leases started.
    pub leases_granted: u64,
    /// Leases renewed before they expired.
    pub leases_renewed: u64,
    /// Leases that ran out.
    pub leases_expired: u64,
    /// Leases ended by the client.
    pub leases_cancelled: u64,
    /// Subscribes refused: unknown avatar, or the lease table full.
    pub refused: u64,
}

#[derive(Debug, Default)]
pub(crate) struct HandshakeCounters {
    pub(crate) received: AtomicU64,
    pub(crate) rejected_network: AtomicU64,
    pub(crate) malformed: AtomicU64,
    pub(crate) cookies_sent: AtomicU64,
    pub(crate) throttled: AtomicU64,
    pub(crate) rejected_cookie: AtomicU64,
    pub(crate) rejected_token: AtomicU64,
    pub(crate) leases_granted: AtomicU64,
    pub(crate) leases_renewed: AtomicU64,
    pub(crate) leases_expired: AtomicU64,
    pub(crate) leases_cancelled: AtomicU64,
    pub(crate) refused: AtomicU64,
}

impl HandshakeCounters {
    pub(crate) fn bump(counter: &AtomicU64) {
        add(counter, 1);
    }

    pub(crate) fn snapshot(&self) -> HandshakeStats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        HandshakeStats {
            received: get(&self.received),
            rejected_network: get(&self.rejected_network),
            malformed: get(&self.malformed),
            cookies_sent: get(&self.cookies_sent),
            throttled: get(&self.throttled),
            rejected_cookie: get(&self.rejected_cookie),
            rejected_token: get(&self.rejected_token),
            leases_granted: get(&self.leases_granted),
            leases_renewed: get(&self.leases_renewed),
            leases_expired: get(&self.leases_expired),
            leases_cancelled: get(&self.leases_cancelled),
            refused: get(&self.refused),
        }
    }
}

/// Snapshots of each destination's counters, in order.
pub(crate) fn destination_stats(
    destinations: &[(SocketAddr, AvatarId, SendCounters)],
) -> Vec<DestinationStats> {
    destinations
        .iter()
        .map(|(address, avatar, c)| DestinationStats {
            address: *address,
            avatar: *avatar,
            sent: c.snapshot(),
        })
        .collect()
}

/// A snapshot of the UDP stream's counters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UdpStats {
    /// Each configured destination, in config order.
    pub destinations: Vec<DestinationStats>,
    /// All leased (run-time requested) streams together.
    pub leased: SendStats,
    /// Leases active now.
    pub active_leases: usize,
    /// The handshake.
    pub handshake: HandshakeStats,
}

/// A snapshot of the VMC sender's counters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VmcStats {
    /// Each configured destination, in config order; a datagram is one OSC bundle.
    pub destinations: Vec<DestinationStats>,
}
