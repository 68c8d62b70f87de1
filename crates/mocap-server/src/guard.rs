//! The access layer over every service: a token bucket per client IP, then the bearer token and
//! its role. A refused call is answered with a gRPC status without reaching a service.

use std::collections::HashMap;
use std::net::{IpAddr, Ipv4Addr};
use std::sync::{Arc, Mutex, PoisonError};
use std::task::{Context, Poll};

use futures_util::future::{Either, Ready, ready};
use mocap_auth::{Role, TokenSet};
use tokio::time::Instant;
use tonic::Status;
use tonic::body::Body;
use tonic::transport::server::TcpConnectInfo;

use crate::RateLimit;

/// Methods that change the daemon's state: they need a [`Role::Control`] token.
pub const CONTROL_METHODS: [&str; 3] = [
    "/mocap.v1.InertialMocap/Calibrate",
    "/mocap.v1.InertialMocap/ResetHeading",
    "/mocap.v1.InertialMocap/Reload",
];

/// Methods under this prefix are open without a token, so probes need no secret.
const HEALTH_PREFIX: &str = "/grpc.health.v1.Health/";

/// Clients tracked before idle (full) buckets are forgotten.
const MAX_TRACKED_CLIENTS: usize = 16_384;

struct Bucket {
    tokens: f64,
    last: Instant,
}

struct Buckets {
    limit: RateLimit,
    clients: HashMap<IpAddr, Bucket>,
}

impl Buckets {
    fn refill(limit: RateLimit, bucket: &mut Bucket, now: Instant) {
        let elapsed_s = now.saturating_duration_since(bucket.last).as_secs_f64();
        bucket.tokens =
            (bucket.tokens + elapsed_s * limit.requests_per_second).min(f64::from(limit.burst));
        bucket.last = now;
    }

    fn admit(&mut self, ip: IpAddr, now: Instant) -> bool {
        let limit = self.limit;
        if self.clients.len() >= MAX_TRACKED_CLIENTS && !self.clients.contains_key(&ip) {
            // A full bucket holds no information: forget those clients.
            self.clients.retain(|_, b| {
                Self::refill(limit, b, now);
                b.tokens < f64::from(limit.burst)
            });
        }
        let bucket = self.clients.entry(ip).or_insert(Bucket {
            tokens: f64::from(limit.burst),
            last: now,
        });
        Self::refill(limit, bucket, now);
        if bucket.tokens >= 1.0 {
            bucket.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

struct GuardState {
    tokens: Option<Arc<TokenSet>>,
    buckets: Option<Mutex<Buckets>>,
}

/// The tower layer of the access checks.
#[derive(Clone)]
pub(crate) struct GuardLayer {
    state: Arc<GuardState>,
}

impl GuardLayer {
    pub(crate) fn new(tokens: Option<Arc<TokenSet>>, rate_limit: Option<RateLimit>) -> Self {
        Self {
            state: Arc::new(GuardState {
                tokens,
                buckets: rate_limit.map(|limit| {
                    Mutex::new(Buckets {
                        limit,
                        clients: HashMap::new(),
                    })
                }),
            }),
        }
    }
}

impl<S> tower::Layer<S> for GuardLayer {
    type Service = Guard<S>;

    fn layer(&self, inner: S) -> Guard<S> {
        Guard {
            inner,
            state: Arc::clone(&self.state),
        }
    }
}

/// [`GuardLayer`] over a service.
#[derive(Clone)]
pub(crate) struct Guard<S> {
    inner: S,
    state: Arc<GuardState>,
}

/// The client's IP address. Over TLS tonic inserts the TCP connection's info as well. Without
/// one (not over TCP) every such client shares one bucket.
fn peer_ip<B>(request: &http::Request<B>) -> IpAddr {
    request
        .extensions()
        .get::<TcpConnectInfo>()
        .and_then(TcpConnectInfo::remote_addr)
        .map_or(IpAddr::V4(Ipv4Addr::UNSPECIFIED), |addr| addr.ip())
}

/// The token of an `authorization: Bearer <token>` header.
fn bearer<B>(request: &http::Request<B>) -> Result<&[u8], Status> {
    const EXPECTED: &str = "this server needs `authorization: Bearer <token>` metadata";
    let Some(value) = request.headers().get(http::header::AUTHORIZATION) else {
        return Err(Status::unauthenticated(format!(
            "no authorization metadata; {EXPECTED}"
        )));
    };
    let bytes = value.as_bytes();
    let scheme = b"bearer ";
    if bytes.len() <= scheme.len() || !bytes[..scheme.len()].eq_ignore_ascii_case(scheme) {
        return Err(Status::unauthenticated(format!(
            "malformed authorization metadata; {EXPECTED}"
        )));
    }
    Ok(bytes[scheme.len()..].trim_ascii())
}

impl GuardState {
    fn check<B>(&self, request: &http::Request<B>) -> Result<Option<Role>, Status> {
        if let Some(buckets) = &self.buckets {
            let mut buckets = buckets.lock().unwrap_or_else(PoisonError::into_inner);
            if !buckets.admit(peer_ip(request), Instant::now()) {
                let limit = buckets.limit;
                return Err(Status::resource_exhausted(format!(
                    "rate limit: at most {} requests per second per client address (burst {}); retry later",
                    limit.requests_per_second, limit.burst
                )));
            }
        }
        let Some(tokens) = &self.tokens else {
            return Ok(None);
        };
        let method = request.uri().path();
        if method.starts_with(HEALTH_PREFIX) {
            return Ok(None);
        }
        let Some(role) = tokens.role_of(bearer(request)?) else {
            return Err(Status::unauthenticated(
                "the bearer token is not valid for this server",
            ));
        };
        if !role.may_control() && CONTROL_METHODS.contains(&method) {
            return Err(Status::permission_denied(format!(
                "{method} needs a control token; this token is read-only"
            )));
        }
        Ok(Some(role))
    }
}

impl<S, B> tower::Service<http::Request<B>> for Guard<S>
where
    S: tower::Service<http::Request<B>, Response = http::Response<Body>>,
{
    type Response = http::Response<Body>;
    type Error = S::Error;
    type Future = Either<Ready<Result<Self::Response, Self::Error>>, S::Future>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), Self::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, mut request: http::Request<B>) -> Self::Future {
        match self.state.check(&request) {
            Ok(role) => {
                if let Some(role) = role {
                    // Services may read who is calling.
                    request.extensions_mut().insert(role);
                }
                Either::Right(self.inner.call(request))
            }
            Err(status) => Either::Left(ready(Ok(status.into_http()))),
        }
    }
}
