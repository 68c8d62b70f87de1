//! Run-time subscribes when the daemon has bearer tokens: only a control token starts a
//! stream; without one, or with a read-only one, the client gets silence and the stats count it.

mod common;

use std::sync::Arc;
use std::time::Duration;

use common::{drain, receiver, recv, shutdown};
use mocap_auth::TokenSet;
use mocap_core::AvatarId;
use mocap_udp::{
    AckStatus, CLIENT_MESSAGE_LEN, COOKIE_LEN, FieldMask, MAX_SUBSCRIBE_TOKEN_LEN, Packet,
    StreamParams, UdpConfig, UdpStream, decode, encode_request, encode_subscribe,
    encode_subscribe_with_token, subscribe_token,
};
use tokio::net::UdpSocket;

const SHORT: Duration = Duration::from_millis(300);
const CONTROL: &str = "control-token-0123456789abcdef";
const READ: &str = "read-token-0123456789abcdef";

fn params() -> StreamParams {
    StreamParams {
        avatar: AvatarId(0),
        fields: FieldMask::ORIENTATION,
        decimation: 1,
        lease_s: 5,
        nonce: 7,
    }
}

fn tokens() -> Arc<TokenSet> {
    Arc::new(TokenSet::parse(&format!("control {CONTROL}\nread {READ}\n")).unwrap())
}

async fn start() -> (
    UdpStream,
    UdpSocket,
    tokio::sync::watch::Sender<bool>,
    mocap_store::FrameWriter,
) {
    let (store, writer) = common::store();
    let (stop, rx) = shutdown();
    let config = UdpConfig {
        listen: Some("127.0.0.1:0".parse().unwrap()),
        allow: vec!["127.0.0.0/8".parse().unwrap()],
        ..UdpConfig::default()
    };
    let stream = UdpStream::start_with_tokens(store, &config, Some(tokens()), &rx).unwrap();
    let (client, _) = receiver().await;
    client
        .connect(stream.control_addr().unwrap())
        .await
        .unwrap();
    (stream, client, stop, writer)
}

async fn cookie(client: &UdpSocket) -> [u8; COOKIE_LEN] {
    client.send(&encode_request(&params())).await.unwrap();
    let reply = recv(client, SHORT).await.expect("a cookie reply");
    match decode(&reply) {
        Ok(Packet::Cookie(_, cookie)) => cookie,
        other => panic!("expected a cookie, got {other:?}"),
    }
}

#[test]
fn the_token_trailer_round_trips_and_bad_lengths_do_not_decode() {
    let cookie = [3; COOKIE_LEN];
    let datagram = encode_subscribe_with_token(&params(), &cookie, CONTROL.as_bytes()).unwrap();
    assert_eq!(datagram.len(), CLIENT_MESSAGE_LEN + 2 + CONTROL.len());
    assert_eq!(
        decode(&datagram).unwrap(),
        Packet::Subscribe(params(), cookie)
    );
    assert_eq!(subscribe_token(&datagram), Some(CONTROL.as_bytes()));
    let plain = encode_subscribe(&params(), &cookie);
    assert_eq!(subscribe_token(&plain), None);

    // A length field that does not match the bytes that follow.
    let mut cut = datagram.clone();
    cut.pop();
    assert!(decode(&cut).is_err());
    assert_eq!(subscribe_token(&cut), None);
    let mut long = datagram;
    long.push(0);
    assert!(decode(&long).is_err());

    assert!(encode_subscribe_with_token(&params(), &cookie, b"").is_err());
    let too_long = vec![b'a'; MAX_SUBSCRIBE_TOKEN_LEN + 1];
    let err = encode_subscribe_with_token(&params(), &cookie, &too_long).unwrap_err();
    assert!(err.to_string().contains("1..=256"), "{err}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_control_token_starts_the_stream() {
    let (stream, client, stop, mut writer) = start().await;
    let cookie = cookie(&client).await;
    let subscribe = encode_subscribe_with_token(&params(), &cookie, CONTROL.as_bytes()).unwrap();
    client.send(&subscribe).await.unwrap();
    let reply = recv(&client, SHORT).await.expect("an ack");
    assert!(
        reply.len() < subscribe.len(),
        "a reply is smaller than its request"
    );
    assert!(matches!(
        decode(&reply),
        Ok(Packet::Ack(_, AckStatus::Granted))
    ));
    common::feed(&mut writer, 0..4, 240.0).await;
    let got = drain(&client, SHORT, 10).await;
    assert!(
        got.iter()
            .any(|d| matches!(decode(d), Ok(Packet::Frame(_)))),
        "frames flow after a control-token subscribe"
    );
    assert_eq!(stream.stats().handshake.rejected_token, 0);
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_token_a_wrong_token_or_a_read_token_gets_nothing() {
    let (stream, client, stop, mut writer) = start().await;
    let cookie = cookie(&client).await;
    let attempts = [
        encode_subscribe(&params(), &cookie),
        encode_subscribe_with_token(&params(), &cookie, b"wrong-token-0123456789abcdef").unwrap(),
        encode_subscribe_with_token(&params(), &cookie, READ.as_bytes()).unwrap(),
    ];
    for attempt in &attempts {
        client.send(attempt).await.unwrap();
        assert_eq!(
            recv(&client, SHORT).await,
            None,
            "no reply without a control token"
        );
    }
    common::feed(&mut writer, 0..4, 240.0).await;
    assert!(drain(&client, SHORT, 10).await.is_empty(), "no frames");
    let stats = stream.stats();
    assert_eq!(stats.handshake.rejected_token, 3);
    assert_eq!(stats.handshake.leases_granted, 0);
    assert_eq!(stats.active_leases, 0);
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_tokens_a_token_trailer_is_accepted_and_ignored() {
    let (store, _writer) = common::store();
    let (stop, rx) = shutdown();
    let config = UdpConfig {
        listen: Some("127.0.0.1:0".parse().unwrap()),
        allow: vec!["127.0.0.0/8".parse().unwrap()],
        ..UdpConfig::default()
    };
    let stream = UdpStream::start(store, &config, &rx).unwrap();
    let (client, _) = receiver().await;
    client
        .connect(stream.control_addr().unwrap())
        .await
        .unwrap();
    let cookie = cookie(&client).await;
    client
        .send(&encode_subscribe_with_token(&params(), &cookie, READ.as_bytes()).unwrap())
        .await
        .unwrap();
    let reply = recv(&client, SHORT).await.expect("an ack");
    assert!(matches!(
        decode(&reply),
        Ok(Packet::Ack(_, AckStatus::Granted))
    ));
    stop.send(true).unwrap();
    stream.join().await;
}
