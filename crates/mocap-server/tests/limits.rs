//! Request size and rate limits, and option checks, on a real loopback server.

mod support;

use std::sync::Arc;

use mocap_proto::v1::inertial_mocap_client::InertialMocapClient;
use mocap_proto::v1::{ListAvatarsRequest, SubscribeFramesRequest};
use mocap_server::{RateLimit, ServeOptions, ServerError};
use support::Server;
use tonic::Code;

#[tokio::test]
async fn rate_limit_gives_resource_exhausted_naming_the_limit() {
    let server = Server::start(ServeOptions {
        rate_limit: Some(RateLimit {
            requests_per_second: 0.5,
            burst: 3,
        }),
        ..ServeOptions::default()
    })
    .await;
    let mut client = server.plain_client().await;
    for _ in 0..3 {
        client.list_avatars(ListAvatarsRequest {}).await.unwrap();
    }
    let err = client
        .list_avatars(ListAvatarsRequest {})
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::ResourceExhausted, "{err}");
    assert!(
        err.message().contains("0.5 requests per second") && err.message().contains("burst 3"),
        "{err}"
    );
    server.shutdown().await;
}

#[tokio::test]
async fn rate_limit_refills_over_time() {
    let server = Server::start(ServeOptions {
        rate_limit: Some(RateLimit {
            requests_per_second: 20.0,
            burst: 1,
        }),
        ..ServeOptions::default()
    })
    .await;
    let mut client = server.plain_client().await;
    client.list_avatars(ListAvatarsRequest {}).await.unwrap();
    let err = client
        .list_avatars(ListAvatarsRequest {})
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::ResourceExhausted, "{err}");
    // One token refills in 50 ms.
    tokio::time::sleep(std::time::Duration::from_millis(120)).await;
    client.list_avatars(ListAvatarsRequest {}).await.unwrap();
    server.shutdown().await;
}

#[tokio::test]
async fn rate_limit_is_per_client_address_over_tls_too() {
    let ca = support::Ca::new("mocapd test CA");
    let pem = ca.server();
    let server = Server::start(ServeOptions {
        tls: Some(mocap_server::TlsOptions::new(pem.cert, pem.key)),
        rate_limit: Some(RateLimit {
            requests_per_second: 0.1,
            burst: 1,
        }),
        ..ServeOptions::default()
    })
    .await;
    let client_from = |source: &str| {
        server
            .https()
            .local_address(Some(source.parse().unwrap()))
            .tls_config(support::client_tls(&ca))
            .unwrap()
    };
    let mut first = InertialMocapClient::new(client_from("127.0.0.1").connect().await.unwrap());
    first.list_avatars(ListAvatarsRequest {}).await.unwrap();
    let err = first.list_avatars(ListAvatarsRequest {}).await.unwrap_err();
    assert_eq!(err.code(), Code::ResourceExhausted, "{err}");
    // Another loopback address has a bucket of its own.
    let mut second = InertialMocapClient::new(client_from("127.0.0.2").connect().await.unwrap());
    second.list_avatars(ListAvatarsRequest {}).await.unwrap();
    server.shutdown().await;
}

#[tokio::test]
async fn oversize_request_is_refused() {
    let server = Server::start(ServeOptions {
        max_message_bytes: 4096,
        ..ServeOptions::default()
    })
    .await;
    let mut client = server.plain_client().await;
    // 5000 packed varints of 3 bytes: 15 KB, well over 4 KiB.
    let request = SubscribeFramesRequest {
        avatar_ids: (0..5000).map(|i| 100_000 + i).collect(),
        ..SubscribeFramesRequest::default()
    };
    let err = client.subscribe_frames(request).await.unwrap_err();
    assert_eq!(err.code(), Code::OutOfRange, "{err}");
    // The connection stays usable for requests within the limit.
    client.list_avatars(ListAvatarsRequest {}).await.unwrap();
    server.shutdown().await;
}

async fn option_error(options: ServeOptions) -> String {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let result = mocap_server::serve_with_options(
        listener,
        Arc::new(mocap_store::Store::new()),
        None,
        options,
        std::future::pending(),
    )
    .await;
    match result {
        Err(e @ ServerError::Option { .. }) => e.to_string(),
        other => panic!("expected an option error, got {other:?}"),
    }
}

#[tokio::test]
async fn bad_limits_are_refused_naming_the_option() {
    let err = option_error(ServeOptions {
        rate_limit: Some(RateLimit {
            requests_per_second: 0.0,
            burst: 10,
        }),
        ..ServeOptions::default()
    })
    .await;
    assert!(err.contains("rate_limit.requests_per_second"), "{err}");

    let err = option_error(ServeOptions {
        rate_limit: Some(RateLimit {
            requests_per_second: 10.0,
            burst: 0,
        }),
        ..ServeOptions::default()
    })
    .await;
    assert!(err.contains("rate_limit.burst"), "{err}");

    let err = option_error(ServeOptions {
        max_message_bytes: 10,
        ..ServeOptions::default()
    })
    .await;
    assert!(
        err.contains("max_message_bytes") && err.contains("1024"),
        "{err}"
    );

    let err = option_error(ServeOptions {
        max_concurrent_streams: Some(0),
        ..ServeOptions::default()
    })
    .await;
    assert!(err.contains("max_concurrent_streams"), "{err}");
}

#[test]
fn defaults_are_the_loopback_setting() {
    let options = ServeOptions::default();
    assert!(options.tls.is_none() && options.tokens.is_none() && options.rate_limit.is_none());
    assert_eq!(
        options.max_message_bytes,
        mocap_server::DEFAULT_MAX_MESSAGE_BYTES
    );
    options.validate().unwrap();
}
