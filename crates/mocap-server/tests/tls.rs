//! TLS and mutual TLS on a real loopback server with certificates made by the test.

mod support;

use mocap_proto::v1::ListAvatarsRequest;
use mocap_proto::v1::inertial_mocap_client::InertialMocapClient;
use mocap_server::{ServeOptions, ServerError, TlsOptions};
use support::{Ca, Server, client_tls};

fn tls_options(ca: &Ca) -> TlsOptions {
    let server = ca.server();
    TlsOptions::new(server.cert, server.key)
}

#[tokio::test]
async fn tls_handshake_and_call_work() {
    let ca = Ca::new("mocapd test CA");
    let server = Server::start(ServeOptions {
        tls: Some(tls_options(&ca)),
        ..ServeOptions::default()
    })
    .await;
    let channel = server
        .https()
        .tls_config(client_tls(&ca))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut client = InertialMocapClient::new(channel);
    let avatars = client
        .list_avatars(ListAvatarsRequest {})
        .await
        .unwrap()
        .into_inner();
    assert_eq!(avatars.avatars.len(), 1);
    server.shutdown().await;
}

#[tokio::test]
async fn plaintext_client_to_the_tls_port_fails() {
    let ca = Ca::new("mocapd test CA");
    let server = Server::start(ServeOptions {
        tls: Some(tls_options(&ca)),
        ..ServeOptions::default()
    })
    .await;
    // The TCP connect itself may succeed; the first call cannot.
    match server.http().connect().await {
        Err(_) => {}
        Ok(channel) => {
            let err = InertialMocapClient::new(channel)
                .list_avatars(ListAvatarsRequest {})
                .await
                .unwrap_err();
            // The transport fails under the call; tonic reports that as UNKNOWN or UNAVAILABLE.
            assert!(
                matches!(err.code(), tonic::Code::Unknown | tonic::Code::Unavailable),
                "{err:?}"
            );
        }
    }
    server.shutdown().await;
}

#[tokio::test]
async fn client_not_trusting_the_server_ca_fails() {
    let ca = Ca::new("mocapd test CA");
    let other = Ca::new("another CA");
    let server = Server::start(ServeOptions {
        tls: Some(tls_options(&ca)),
        ..ServeOptions::default()
    })
    .await;
    let connected = server
        .https()
        .tls_config(client_tls(&other))
        .unwrap()
        .connect()
        .await;
    assert!(
        connected.is_err(),
        "a server certificate of an untrusted CA was accepted"
    );
    server.shutdown().await;
}

fn mtls_options(ca: &Ca) -> ServeOptions {
    ServeOptions {
        tls: Some(tls_options(ca).with_client_ca(ca.pem())),
        ..ServeOptions::default()
    }
}

#[tokio::test]
async fn mutual_tls_accepts_a_ca_signed_client_certificate() {
    let ca = Ca::new("mocapd test CA");
    let server = Server::start(mtls_options(&ca)).await;
    let channel = server
        .https()
        .tls_config(client_tls(&ca).identity(ca.client("dashboard").identity()))
        .unwrap()
        .connect()
        .await
        .unwrap();
    InertialMocapClient::new(channel)
        .list_avatars(ListAvatarsRequest {})
        .await
        .unwrap();
    server.shutdown().await;
}

/// The connect or, with TLS 1.3 where the server checks the client's certificate after the
/// client considers the handshake done, the first call fails with the server's TLS `alert`.
async fn refused(server: &Server, tls: tonic::transport::ClientTlsConfig, alert: &str) {
    let failure = match server.https().tls_config(tls).unwrap().connect().await {
        Err(e) => format!("{e:?}"),
        Ok(channel) => {
            let err = InertialMocapClient::new(channel)
                .list_avatars(ListAvatarsRequest {})
                .await
                .unwrap_err();
            assert!(
                matches!(err.code(), tonic::Code::Unknown | tonic::Code::Unavailable),
                "{err:?}"
            );
            format!("{err:?}")
        }
    };
    assert!(
        failure.contains(alert),
        "expected the alert {alert}: {failure}"
    );
}

#[tokio::test]
async fn mutual_tls_refuses_a_client_without_certificate() {
    let ca = Ca::new("mocapd test CA");
    let server = Server::start(mtls_options(&ca)).await;
    refused(&server, client_tls(&ca), "CertificateRequired").await;
    server.shutdown().await;
}

#[tokio::test]
async fn mutual_tls_refuses_a_certificate_of_another_ca() {
    let ca = Ca::new("mocapd test CA");
    let other = Ca::new("another CA");
    let server = Server::start(mtls_options(&ca)).await;
    refused(
        &server,
        client_tls(&ca).identity(other.client("intruder").identity()),
        "UnknownCA",
    )
    .await;
    server.shutdown().await;
}

#[tokio::test]
async fn invalid_pem_is_an_error_before_serving() {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let result = mocap_server::serve_with_options(
        listener,
        std::sync::Arc::new(mocap_store::Store::new()),
        None,
        ServeOptions {
            tls: Some(TlsOptions::new("not a certificate", "not a key")),
            ..ServeOptions::default()
        },
        std::future::pending(),
    )
    .await;
    let err = result.unwrap_err();
    assert!(matches!(err, ServerError::Tls(_)), "{err}");
    assert!(err.to_string().contains("PEM"), "{err}");
}

#[tokio::test]
async fn tls_files_are_read_and_missing_ones_named() {
    let ca = Ca::new("mocapd test CA");
    let pem = ca.server();
    let dir = std::env::temp_dir().join(format!("mocap-server-tls-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cert = dir.join("server.pem");
    let key = dir.join("server.key");
    std::fs::write(&cert, &pem.cert).unwrap();
    std::fs::write(&key, &pem.key).unwrap();
    let tls = TlsOptions::from_files(&cert, &key, None).unwrap();
    assert_eq!(tls.cert_chain_pem, pem.cert.as_bytes());
    let shown = format!("{tls:?}");
    assert!(!shown.contains("PRIVATE KEY"), "{shown}");

    let missing = dir.join("absent-ca.pem");
    let err = TlsOptions::from_files(&cert, &key, Some(&missing)).unwrap_err();
    assert!(err.to_string().contains("absent-ca.pem"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
