//! Run-time stream requests: only from allowed networks, only after the cookie round trip, and
//! only for as long as the lease runs. Every socket is on 127.0.0.1.

mod common;

use std::sync::Arc;
use std::time::Duration;

use common::{drain, receiver, recv, shutdown};
use mocap_core::AvatarId;
use mocap_udp::{
    AckStatus, COOKIE_LEN, FieldMask, Packet, StreamParams, UdpConfig, UdpStream, decode,
    encode_request, encode_subscribe, encode_unsubscribe,
};
use tokio::net::UdpSocket;

const SHORT: Duration = Duration::from_millis(300);

fn params(lease_s: u16) -> StreamParams {
    StreamParams {
        avatar: AvatarId(0),
        fields: FieldMask::ORIENTATION,
        decimation: 1,
        lease_s,
        nonce: 99,
    }
}

fn config(allow: &[&str]) -> UdpConfig {
    UdpConfig {
        listen: Some("127.0.0.1:0".parse().unwrap()),
        allow: allow.iter().map(|s| s.parse().unwrap()).collect(),
        ..UdpConfig::default()
    }
}

/// Requests a cookie; `None` if no reply came.
async fn cookie(client: &UdpSocket, lease_s: u16) -> Option<[u8; COOKIE_LEN]> {
    client
        .send(&encode_request(&params(lease_s)))
        .await
        .unwrap();
    let reply = recv(client, SHORT).await?;
    match decode(&reply) {
        Ok(Packet::Cookie(p, cookie)) if p == params(lease_s) => Some(cookie),
        other => panic!("expected a cookie, got {other:?}"),
    }
}

/// Subscribes; the ack's status and granted lease, or `None` if no reply came.
async fn subscribe(
    client: &UdpSocket,
    cookie: &[u8; COOKIE_LEN],
    lease_s: u16,
) -> Option<(AckStatus, u16)> {
    client
        .send(&encode_subscribe(&params(lease_s), cookie))
        .await
        .unwrap();
    let reply = recv(client, SHORT).await?;
    match decode(&reply) {
        Ok(Packet::Ack(p, status)) => Some((status, p.lease_s)),
        other => panic!("expected an ack, got {other:?}"),
    }
}

/// Frame chunks among `datagrams`.
fn frames(datagrams: &[Vec<u8>]) -> usize {
    datagrams
        .iter()
        .filter(|d| matches!(decode(d), Ok(Packet::Frame(_))))
        .count()
}

async fn client_of(stream: &UdpStream) -> UdpSocket {
    let (client, _) = receiver().await;
    client
        .connect(stream.control_addr().unwrap())
        .await
        .unwrap();
    client
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_round_trip_starts_a_stream_with_frame_ids_and_times() {
    let (store, mut writer) = common::store();
    let (stop, rx) = shutdown();
    let stream = UdpStream::start(Arc::clone(&store), &config(&["127.0.0.0/8"]), &rx).unwrap();
    let client = client_of(&stream).await;
    let cookie = cookie(&client, 5)
        .await
        .expect("a cookie from an allowed network");
    assert_eq!(
        subscribe(&client, &cookie, 5).await,
        Some((AckStatus::Granted, 5))
    );
    common::feed(&mut writer, 0..24, 240.0).await;
    let got = drain(&client, SHORT, 100).await;
    let ids: Vec<u64> = got
        .iter()
        .filter_map(|d| match decode(d) {
            Ok(Packet::Frame(c)) => {
                assert_eq!(
                    c.capture_time.0,
                    common::T0_US + c.frame_id.0 * common::PERIOD_US
                );
                Some(c.frame_id.0)
            }
            _ => None,
        })
        .collect();
    assert_eq!(
        ids,
        (0..24).collect::<Vec<_>>(),
        "one orientation datagram per frame"
    );
    // Counters move after a send returns, which may be after its datagram was read.
    tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    let stats = stream.stats();
    assert_eq!(stats.active_leases, 1);
    assert_eq!(stats.handshake.leases_granted, 1);
    assert_eq!(stats.leased.datagrams_sent, 24);
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_disallowed_network_gets_nothing() {
    let (store, mut writer) = common::store();
    let (stop, rx) = shutdown();
    // The allow list excludes 127.0.0.1, the test's only address.
    let stream =
        UdpStream::start(Arc::clone(&store), &config(&["10.0.0.0/8", "::1/128"]), &rx).unwrap();
    let client = client_of(&stream).await;
    assert_eq!(
        cookie(&client, 5).await,
        None,
        "no cookie outside the allow list"
    );
    // Not even with a cookie guessed, nor with one that would be valid elsewhere.
    client
        .send(&encode_subscribe(&params(5), &[0; COOKIE_LEN]))
        .await
        .unwrap();
    common::feed(&mut writer, 0..12, 240.0).await;
    assert!(drain(&client, SHORT, 10).await.is_empty());
    // Counters move after a send returns, which may be after its datagram was read.
    tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    let stats = stream.stats();
    assert_eq!(stats.handshake.rejected_network, 2);
    assert_eq!(stats.handshake.cookies_sent, 0);
    assert_eq!(stats.active_leases, 0);
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_stream_without_a_valid_cookie() {
    let (store, mut writer) = common::store();
    let (stop, rx) = shutdown();
    let stream = UdpStream::start(Arc::clone(&store), &config(&["127.0.0.0/8"]), &rx).unwrap();
    let client = client_of(&stream).await;
    // Subscribing with no cookie at all, then with a forged one.
    assert_eq!(subscribe(&client, &[0; COOKIE_LEN], 5).await, None);
    let mut forged = cookie(&client, 5).await.unwrap();
    forged[COOKIE_LEN - 1] ^= 0x5a;
    assert_eq!(subscribe(&client, &forged, 5).await, None);
    // A real cookie, but echoed from another port: it is bound to the address it was sent to.
    let real = cookie(&client, 5).await.unwrap();
    let other = client_of(&stream).await;
    assert_eq!(subscribe(&other, &real, 5).await, None);
    common::feed(&mut writer, 0..12, 240.0).await;
    assert_eq!(frames(&drain(&client, SHORT, 10).await), 0);
    assert_eq!(frames(&drain(&other, SHORT, 10).await), 0);
    assert_eq!(stream.stats().handshake.rejected_cookie, 3);
    assert_eq!(stream.stats().active_leases, 0);
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_expired_cookie_is_refused() {
    let (store, _writer) = common::store();
    let (stop, rx) = shutdown();
    let mut cfg = config(&["127.0.0.0/8"]);
    cfg.cookie_window_seconds = 0.1; // accepted for 100..200 ms
    let stream = UdpStream::start(Arc::clone(&store), &cfg, &rx).unwrap();
    let client = client_of(&stream).await;
    let old = cookie(&client, 5).await.unwrap();
    tokio::time::sleep(Duration::from_millis(450)).await;
    assert_eq!(subscribe(&client, &old, 5).await, None);
    assert_eq!(stream.stats().handshake.rejected_cookie, 1);
    // A fresh one works.
    let fresh = cookie(&client, 5).await.unwrap();
    assert_eq!(
        subscribe(&client, &fresh, 5).await,
        Some((AckStatus::Granted, 5))
    );
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lease_expires_unless_renewed_and_ends_on_unsubscribe() {
    let (store, mut writer) = common::store();
    let (stop, rx) = shutdown();
    let stream = UdpStream::start(Arc::clone(&store), &config(&["127.0.0.0/8"]), &rx).unwrap();
    let client = client_of(&stream).await;
    let c = cookie(&client, 1).await.unwrap();
    assert_eq!(
        subscribe(&client, &c, 1).await,
        Some((AckStatus::Granted, 1))
    );
    common::feed(&mut writer, 0..6, 240.0).await;
    assert_eq!(frames(&drain(&client, SHORT, 50).await), 6);
    // Past the 1 s lease, frames stop.
    tokio::time::sleep(Duration::from_millis(1_100)).await;
    common::feed(&mut writer, 6..12, 240.0).await;
    assert_eq!(
        frames(&drain(&client, SHORT, 50).await),
        0,
        "the lease ran out"
    );
    // Counters move after a send returns, which may be after its datagram was read.
    tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    let stats = stream.stats();
    assert_eq!(stats.active_leases, 0);
    assert_eq!(stats.handshake.leases_expired, 1);
    // A new handshake starts it again; an unsubscribe ends it at once.
    let c = cookie(&client, 30).await.unwrap();
    assert_eq!(
        subscribe(&client, &c, 30).await,
        Some((AckStatus::Granted, 30))
    );
    common::feed(&mut writer, 12..15, 240.0).await;
    assert_eq!(frames(&drain(&client, SHORT, 50).await), 3);
    client
        .send(&encode_unsubscribe(&params(30), &c))
        .await
        .unwrap();
    assert!(matches!(
        recv(&client, SHORT).await.map(|d| decode(&d)),
        Some(Ok(Packet::Ack(p, AckStatus::Granted))) if p.lease_s == 0
    ));
    common::feed(&mut writer, 15..18, 240.0).await;
    assert_eq!(frames(&drain(&client, SHORT, 50).await), 0);
    assert_eq!(stream.stats().handshake.leases_cancelled, 1);
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_avatars_and_a_full_table_are_refused() {
    let (store, _writer) = common::store();
    let (stop, rx) = shutdown();
    let mut cfg = config(&["127.0.0.0/8"]);
    cfg.max_leases = 1;
    let stream = UdpStream::start(Arc::clone(&store), &cfg, &rx).unwrap();
    let first = client_of(&stream).await;
    let c = cookie(&first, 5).await.unwrap();
    let unknown = StreamParams {
        avatar: AvatarId(7),
        ..params(5)
    };
    first.send(&encode_subscribe(&unknown, &c)).await.unwrap();
    let reply = recv(&first, SHORT).await.unwrap();
    assert!(matches!(
        decode(&reply),
        Ok(Packet::Ack(_, AckStatus::UnknownAvatar))
    ));
    assert_eq!(
        subscribe(&first, &c, 5).await,
        Some((AckStatus::Granted, 5))
    );
    let second = client_of(&stream).await;
    let c2 = cookie(&second, 5).await.unwrap();
    assert_eq!(subscribe(&second, &c2, 5).await, Some((AckStatus::Full, 0)));
    // Renewing the held lease is not refused.
    assert_eq!(
        subscribe(&first, &c, 5).await,
        Some((AckStatus::Granted, 5))
    );
    assert_eq!(stream.stats().handshake.refused, 2);
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_on_the_control_socket_is_ignored() {
    let (store, _writer) = common::store();
    let (stop, rx) = shutdown();
    let stream = UdpStream::start(Arc::clone(&store), &config(&["127.0.0.0/8"]), &rx).unwrap();
    let client = client_of(&stream).await;
    for junk in [
        &b""[..],
        b"MCUD",
        b"MCUD\x01\x01\x00\x00",
        &[0xff; 64],
        &[0; 1500],
    ] {
        client.send(junk).await.unwrap();
    }
    assert!(drain(&client, SHORT, 10).await.is_empty());
    // Still serving afterwards.
    assert!(cookie(&client, 5).await.is_some());
    assert_eq!(stream.stats().handshake.malformed, 5);
    stop.send(true).unwrap();
    stream.join().await;
}
