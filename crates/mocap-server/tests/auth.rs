//! Bearer tokens and roles on a real loopback server.

mod support;

use std::sync::Arc;

use mocap_proto::v1::inertial_mocap_client::InertialMocapClient;
use mocap_proto::v1::{CalibrateRequest, ListAvatarsRequest, ReloadRequest, ResetHeadingRequest};
use mocap_server::{CONTROL_METHODS, ServeOptions, TokenSet};
use support::{Server, bearer};
use tonic::Code;
use tonic_health::pb::HealthCheckRequest;
use tonic_health::pb::health_client::HealthClient;

const CONTROL: &str = "control-token-0123456789abcdef";
const READ: &str = "read-token-0123456789abcdef";

async fn server() -> Server {
    let tokens = TokenSet::parse(&format!("control {CONTROL}\nread {READ}\n")).unwrap();
    Server::start(ServeOptions {
        tokens: Some(Arc::new(tokens)),
        ..ServeOptions::default()
    })
    .await
}

#[tokio::test]
async fn missing_token_is_unauthenticated_and_says_what_is_expected() {
    let server = server().await;
    let err = server
        .plain_client()
        .await
        .list_avatars(ListAvatarsRequest {})
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::Unauthenticated, "{err}");
    assert!(err.message().contains("Bearer <token>"), "{err}");
    server.shutdown().await;
}

#[tokio::test]
async fn wrong_token_is_unauthenticated_and_not_echoed() {
    let server = server().await;
    let channel = server.http().connect().await.unwrap();
    let wrong = "wrong-token-0123456789abcdef";
    let mut client = InertialMocapClient::with_interceptor(channel, bearer(wrong));
    let err = client
        .list_avatars(ListAvatarsRequest {})
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::Unauthenticated, "{err}");
    assert!(!err.message().contains(wrong), "{err}");
    server.shutdown().await;
}

#[tokio::test]
async fn malformed_authorization_is_unauthenticated() {
    let server = server().await;
    let channel = server.http().connect().await.unwrap();
    // The right token without the `Bearer` scheme.
    let value: tonic::metadata::MetadataValue<_> = CONTROL.parse().unwrap();
    let mut client =
        InertialMocapClient::with_interceptor(channel, move |mut r: tonic::Request<()>| {
            r.metadata_mut().insert("authorization", value.clone());
            Ok(r)
        });
    let err = client
        .list_avatars(ListAvatarsRequest {})
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::Unauthenticated, "{err}");
    assert!(err.message().contains("malformed"), "{err}");
    assert!(!err.message().contains(CONTROL), "{err}");
    server.shutdown().await;
}

#[tokio::test]
async fn read_token_reads_but_may_not_control() {
    let server = server().await;
    let channel = server.http().connect().await.unwrap();
    let mut client = InertialMocapClient::with_interceptor(channel, bearer(READ));
    client.list_avatars(ListAvatarsRequest {}).await.unwrap();

    let err = client
        .calibrate(CalibrateRequest {
            avatar_id: 1,
            pose: 0,
        })
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::PermissionDenied, "{err}");
    assert!(
        err.message().contains("/mocap.v1.InertialMocap/Calibrate")
            && err.message().contains("control token"),
        "{err}"
    );
    let err = client
        .reset_heading(ResetHeadingRequest { avatar_id: 1 })
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::PermissionDenied, "{err}");
    let err = client.reload(ReloadRequest::default()).await.unwrap_err();
    assert_eq!(err.code(), Code::PermissionDenied, "{err}");
    assert!(err.message().contains("Reload"), "{err}");
    server.shutdown().await;
}

#[tokio::test]
async fn control_token_reaches_the_control_methods() {
    let server = server().await;
    let channel = server.http().connect().await.unwrap();
    let mut client = InertialMocapClient::with_interceptor(channel, bearer(CONTROL));
    client.list_avatars(ListAvatarsRequest {}).await.unwrap();
    // No daemon behind this server: UNIMPLEMENTED proves the call got past the access checks.
    let err = client
        .calibrate(CalibrateRequest {
            avatar_id: 1,
            pose: 0,
        })
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::Unimplemented, "{err}");
    assert_eq!(CONTROL_METHODS.len(), 3);
    server.shutdown().await;
}

#[tokio::test]
async fn health_is_open_without_a_token() {
    let server = server().await;
    let channel = server.http().connect().await.unwrap();
    let reply = HealthClient::new(channel)
        .check(HealthCheckRequest {
            service: "mocap.v1.InertialMocap".to_owned(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(reply.status, 1, "SERVING");
    server.shutdown().await;
}

#[tokio::test]
async fn without_tokens_everything_is_open() {
    let server = Server::start(ServeOptions::default()).await;
    let mut client = server.plain_client().await;
    client.list_avatars(ListAvatarsRequest {}).await.unwrap();
    let err = client
        .calibrate(CalibrateRequest {
            avatar_id: 1,
            pose: 0,
        })
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::Unimplemented, "{err}");
    server.shutdown().await;
}

#[tokio::test]
async fn reflection_needs_a_read_token() {
    use tonic_reflection::pb::v1::server_reflection_client::ServerReflectionClient;
    use tonic_reflection::pb::v1::server_reflection_request::MessageRequest;
    use tonic_reflection::pb::v1::{ServerReflectionRequest, server_reflection_response};

    let server = server().await;
    let list = || {
        tokio_stream::once(ServerReflectionRequest {
            host: String::new(),
            message_request: Some(MessageRequest::ListServices(String::new())),
        })
    };
    let channel = server.http().connect().await.unwrap();
    let err = ServerReflectionClient::new(channel.clone())
        .server_reflection_info(list())
        .await
        .unwrap_err();
    assert_eq!(err.code(), Code::Unauthenticated, "{err}");

    let mut client = ServerReflectionClient::with_interceptor(channel, bearer(READ));
    let mut replies = client
        .server_reflection_info(list())
        .await
        .unwrap()
        .into_inner();
    let reply = replies.message().await.unwrap().unwrap();
    let Some(server_reflection_response::MessageResponse::ListServicesResponse(services)) =
        reply.message_response
    else {
        panic!("expected a service list, got {reply:?}");
    };
    assert!(
        services
            .service
            .iter()
            .any(|s| s.name == "mocap.v1.InertialMocap"),
        "{services:?}"
    );
    server.shutdown().await;
}
