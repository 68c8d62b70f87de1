//! The gRPC service of mocapd, `mocap.v1.InertialMocap`: the seven interfaces 10-1..10-7 of
//! T/UWA 022.3-2023 over the time-indexed store, whole-frame reads, live subscriptions, avatar
//! listing and the body model; plus `grpc.health.v1` and server reflection.
//!
//! - [`MocapService`] implements the service over a [`mocap_store::Store`].
//! - [`serve`] runs it, with health and reflection, on a bound listener until a shutdown future
//!   completes; live subscriptions end cleanly when it does. [`serve_with_options`] adds what an
//!   exposed server needs ([`ServeOptions`], docs/security.md): TLS or mutual TLS
//!   ([`TlsOptions`]), bearer tokens with roles ([`TokenSet`], [`Role`]; the methods that need a
//!   control token are [`CONTROL_METHODS`]), request size and per-client rate limits
//!   ([`RateLimit`]), HTTP/2 stream and keepalive limits.
//! - [`Control`] is what the daemon provides for calibration and source statistics.
//! - [`convert`] turns core types into API messages and requests into core types, with the
//!   precise gRPC status for every bad argument.

mod control;
pub mod convert;
mod error;
mod fanout;
mod guard;
mod options;
mod serve;
mod service;
mod stream_stats;
mod subscribe;

pub use control::{Control, ControlFuture};
pub use error::{Result, ServerError};
pub use guard::CONTROL_METHODS;
/// Bearer tokens and roles, for building [`ServeOptions::tokens`].
pub use mocap_auth::{Role, TokenSet};
pub use options::{
    DEFAULT_HTTP2_KEEPALIVE_INTERVAL, DEFAULT_HTTP2_KEEPALIVE_TIMEOUT,
    DEFAULT_MAX_CONCURRENT_STREAMS, DEFAULT_MAX_MESSAGE_BYTES, DEFAULT_MAX_RESPONSE_BYTES,
    DEFAULT_TLS_HANDSHAKE_TIMEOUT, RateLimit, ServeOptions, TlsOptions,
};
pub use serve::{serve, serve_with, serve_with_options};
pub use service::MocapService;
pub use stream_stats::{AvatarStreamStats, StreamStats};
