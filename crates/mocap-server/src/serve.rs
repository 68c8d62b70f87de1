use std::future::Future;
use std::sync::Arc;

use mocap_proto::v1::inertial_mocap_server::InertialMocapServer;
use mocap_store::Store;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::watch;
use tokio_stream::StreamExt as _;
use tokio_stream::wrappers::TcpListenerStream;
use tonic::transport::{Certificate, Identity, Server, ServerTlsConfig};

use crate::fanout::MocapRouter;
use crate::guard::GuardLayer;
use crate::{Control, MocapService, Result, ServeOptions, ServerError, TlsOptions};

/// Accepted connections with Nagle's algorithm off: a live frame is one small write that must
/// not wait for the previous one's acknowledgement.
fn incoming(listener: TcpListener) -> impl tokio_stream::Stream<Item = std::io::Result<TcpStream>> {
    TcpListenerStream::new(listener).map(|accepted| {
        let stream = accepted?;
        stream.set_nodelay(true)?;
        Ok(stream)
    })
}

/// Serves `mocap.v1.InertialMocap`, `grpc.health.v1.Health` and server reflection (v1 and
/// v1alpha, so every `grpcurl` works without proto files) on `listener` until `shutdown`
/// completes. Live subscriptions end first, so the server then drains and returns.
pub async fn serve(
    listener: TcpListener,
    store: Arc<Store>,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<()> {
    serve_with(listener, store, None, shutdown).await
}

/// [`serve`] with the daemon's [`Control`] for calibration and source statistics.
pub async fn serve_with(
    listener: TcpListener,
    store: Arc<Store>,
    control: Option<Arc<dyn Control>>,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<()> {
    serve_with_options(listener, store, control, ServeOptions::default(), shutdown).await
}

/// [`serve_with`] under `options`: TLS or mutual TLS, bearer tokens, message size and rate
/// limits, HTTP/2 stream and keepalive limits. The options are checked first; a bad one is an
/// error naming it, before anything is served.
pub async fn serve_with_options(
    listener: TcpListener,
    store: Arc<Store>,
    control: Option<Arc<dyn Control>>,
    options: ServeOptions,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<()> {
    options.validate()?;
    let decode = options.max_message_bytes;
    let encode = options.max_response_bytes;
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut service = MocapService::new(store, control, stop_rx);
    if let Some(stats) = &options.stream_stats {
        service = service.with_stream_stats(Arc::clone(stats));
    }

    let (health_reporter, health_service) = tonic_health::server::health_reporter();
    health_reporter
        .set_serving::<InertialMocapServer<MocapService>>()
        .await;
    let reflection_v1 = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(mocap_proto::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()?;
    let reflection_v1alpha = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(mocap_proto::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1alpha()?;

    let mut builder = Server::builder()
        .max_concurrent_streams(options.max_concurrent_streams)
        .http2_keepalive_interval(options.http2_keepalive_interval)
        .http2_keepalive_timeout(Some(options.http2_keepalive_timeout));
    if let Some(tls) = &options.tls {
        builder = builder
            .tls_config(tls_config(tls))
            .map_err(ServerError::Tls)?;
    }
    tracing::info!(
        tls = options.tls.is_some(),
        mutual_tls = options.tls.as_ref().is_some_and(|t| t.client_ca_pem.is_some()),
        tokens = options.tokens.as_ref().map_or(0, |t| t.len()),
        rate_limit = ?options.rate_limit,
        max_message_bytes = decode,
        "grpc server options"
    );
    let guard = GuardLayer::new(options.tokens, options.rate_limit);

    let shutdown = async move {
        shutdown.await;
        health_reporter
            .set_not_serving::<InertialMocapServer<MocapService>>()
            .await;
        // Ends every live subscription so the graceful drain can finish.
        let _ = stop_tx.send(true);
    };
    builder
        .layer(guard)
        .add_service(
            health_service
                .max_decoding_message_size(decode)
                .max_encoding_message_size(encode),
        )
        .add_service(
            reflection_v1
                .max_decoding_message_size(decode)
                .max_encoding_message_size(encode),
        )
        .add_service(
            reflection_v1alpha
                .max_decoding_message_size(decode)
                .max_encoding_message_size(encode),
        )
        .add_service(MocapRouter::new(service, decode, encode))
        .serve_with_incoming_shutdown(incoming(listener), shutdown)
        .await?;
    Ok(())
}

fn tls_config(tls: &TlsOptions) -> ServerTlsConfig {
    let mut config = ServerTlsConfig::new()
        .identity(Identity::from_pem(&tls.cert_chain_pem, &tls.key_pem))
        .timeout(tls.handshake_timeout);
    if let Some(ca) = &tls.client_ca_pem {
        config = config.client_ca_root(Certificate::from_pem(ca));
    }
    config
}
