//! The `/metrics` endpoint on loopback, asked by a real HTTP client and by raw requests.

use std::sync::Arc;
use std::time::Duration;

use bytes::Bytes;
use http_body_util::{BodyExt, Empty};
use hyper::client::conn::http1;
use hyper::{Method, Request, StatusCode};
use hyper_util::rt::TokioIo;
use mocap_metrics::{CONTENT_TYPE_TEXT_0_0_4, Registry, serve_metrics};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::oneshot;
use tokio::task::JoinHandle;
use tokio::time::timeout;

const LIMIT: Duration = Duration::from_secs(10);

struct Server {
    addr: std::net::SocketAddr,
    stop: oneshot::Sender<()>,
    task: JoinHandle<mocap_metrics::Result<()>>,
}

async fn start() -> Server {
    let registry = Arc::new(Registry::new());
    let frames = registry
        .counter("mocap_frames_total", "Frames published.")
        .unwrap_or_else(|e| panic!("{e}"));
    frames.inc_by(3);
    let listener = TcpListener::bind("127.0.0.1:0")
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    let addr = listener.local_addr().unwrap_or_else(|e| panic!("{e}"));
    let (stop, stopped) = oneshot::channel::<()>();
    let task = tokio::spawn(serve_metrics(listener, registry, async move {
        let _ = stopped.await;
    }));
    Server { addr, stop, task }
}

async fn stop(server: Server) {
    let _ = server.stop.send(());
    let result = timeout(LIMIT, server.task)
        .await
        .unwrap_or_else(|_| panic!("serve_metrics did not stop"));
    assert!(matches!(result, Ok(Ok(()))), "{result:?}");
}

type Sender = http1::SendRequest<Empty<Bytes>>;

async fn client(addr: std::net::SocketAddr) -> Sender {
    let stream = TcpStream::connect(addr)
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    let (sender, connection) = http1::handshake(TokioIo::new(stream))
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    tokio::spawn(connection);
    sender
}

async fn send(sender: &mut Sender, method: Method, path: &str) -> (StatusCode, String, String) {
    let request = Request::builder()
        .method(method)
        .uri(path)
        .header("host", "localhost")
        .body(Empty::new())
        .unwrap_or_else(|e| panic!("{e}"));
    let response = timeout(LIMIT, sender.send_request(request))
        .await
        .unwrap_or_else(|_| panic!("no answer"))
        .unwrap_or_else(|e| panic!("{e}"));
    let status = response.status();
    let content_type = response
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_owned();
    let body = response
        .into_body()
        .collect()
        .await
        .unwrap_or_else(|e| panic!("{e}"))
        .to_bytes();
    (
        status,
        content_type,
        String::from_utf8_lossy(&body).into_owned(),
    )
}

#[tokio::test]
async fn get_metrics_answers_the_exposition_with_keep_alive() {
    let server = start().await;
    let mut sender = client(server.addr).await;
    // Three requests on one connection: keep-alive.
    for _ in 0..3 {
        let (status, content_type, body) = send(&mut sender, Method::GET, "/metrics").await;
        assert_eq!(status, StatusCode::OK);
        assert_eq!(content_type, CONTENT_TYPE_TEXT_0_0_4);
        assert!(
            body.contains("# TYPE mocap_frames_total counter\nmocap_frames_total 3\n"),
            "{body}"
        );
    }
    let (status, _, body) = send(&mut sender, Method::GET, "/metrics?x=1").await;
    assert_eq!(status, StatusCode::OK);
    assert!(body.contains("mocap_frames_total 3"));
    let (status, content_type, body) = send(&mut sender, Method::HEAD, "/metrics").await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(content_type, CONTENT_TYPE_TEXT_0_0_4);
    assert!(body.is_empty());
    drop(sender);
    stop(server).await;
}

#[tokio::test]
async fn other_paths_are_404_and_other_methods_405() {
    let server = start().await;
    let mut sender = client(server.addr).await;
    for path in ["/", "/metric", "/metrics/", "/favicon.ico"] {
        let (status, _, _) = send(&mut sender, Method::GET, path).await;
        assert_eq!(status, StatusCode::NOT_FOUND, "{path}");
    }
    for method in [Method::POST, Method::PUT, Method::DELETE, Method::OPTIONS] {
        let (status, _, _) = send(&mut sender, method.clone(), "/metrics").await;
        assert_eq!(status, StatusCode::METHOD_NOT_ALLOWED, "{method}");
    }
    // The connection survives all of them.
    let (status, _, _) = send(&mut sender, Method::GET, "/metrics").await;
    assert_eq!(status, StatusCode::OK);
    drop(sender);
    stop(server).await;
}

async fn raw(addr: std::net::SocketAddr, request: &[u8]) -> String {
    let mut stream = TcpStream::connect(addr)
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    stream
        .write_all(request)
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    let mut answer = Vec::new();
    // The server closes the connection after the answer, so this read ends.
    timeout(LIMIT, stream.read_to_end(&mut answer))
        .await
        .unwrap_or_else(|_| panic!("connection not closed after {request:?}"))
        .unwrap_or_else(|e| panic!("{e}"));
    String::from_utf8_lossy(&answer).into_owned()
}

#[tokio::test]
async fn connection_close_is_honoured() {
    let server = start().await;
    let answer = raw(
        server.addr,
        b"GET /metrics HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n",
    )
    .await;
    assert!(answer.starts_with("HTTP/1.1 200 OK\r\n"), "{answer}");
    assert!(
        answer
            .to_ascii_lowercase()
            .contains("content-type: text/plain; version=0.0.4; charset=utf-8\r\n"),
        "{answer}"
    );
    assert!(answer.ends_with("mocap_frames_total 3\n"), "{answer}");
    // HTTP/1.0 without keep-alive closes too.
    let answer = raw(server.addr, b"GET /metrics HTTP/1.0\r\n\r\n").await;
    assert!(answer.starts_with("HTTP/1.0 200 OK\r\n"), "{answer}");
    stop(server).await;
}

#[tokio::test]
async fn malformed_requests_get_an_error_and_the_server_goes_on() {
    let server = start().await;
    for garbage in [
        &b"\x00\x01\x02 garbage\r\n\r\n"[..],
        b"GET /metrics HTTP/9.9\r\n\r\n",
        b"GET\r\n\r\n",
        b"GET /metrics HTTP/1.1\r\nHost: x\r\nContent-Length: nope\r\n\r\n",
    ] {
        let answer = raw(server.addr, garbage).await;
        assert!(
            answer.is_empty()
                || answer.starts_with("HTTP/1.1 4")
                || answer.starts_with("HTTP/1.1 5"),
            "{garbage:?}: {answer}"
        );
    }
    // A client that connects and goes away without a byte.
    drop(TcpStream::connect(server.addr).await);
    let mut sender = client(server.addr).await;
    let (status, _, _) = send(&mut sender, Method::GET, "/metrics").await;
    assert_eq!(status, StatusCode::OK);
    drop(sender);
    stop(server).await;
}

#[tokio::test]
async fn shutdown_closes_idle_keep_alive_connections() {
    let server = start().await;
    let mut sender = client(server.addr).await;
    let (status, _, _) = send(&mut sender, Method::GET, "/metrics").await;
    assert_eq!(status, StatusCode::OK);
    // The client keeps its connection open; shutdown must still end promptly.
    stop(server).await;
}
