use std::fmt;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use mocap_auth::TokenSet;

use crate::{Result, ServerError, StreamStats};

/// Default [`ServeOptions::max_message_bytes`]: requests are a few dozen bytes.
pub const DEFAULT_MAX_MESSAGE_BYTES: usize = 64 * 1024;
/// Default [`ServeOptions::max_response_bytes`]: a frame is a few KiB; this only stops a runaway.
pub const DEFAULT_MAX_RESPONSE_BYTES: usize = 4 * 1024 * 1024;
/// Default [`ServeOptions::max_concurrent_streams`] per connection.
pub const DEFAULT_MAX_CONCURRENT_STREAMS: u32 = 256;
/// Default [`ServeOptions::http2_keepalive_interval`].
pub const DEFAULT_HTTP2_KEEPALIVE_INTERVAL: Duration = Duration::from_secs(30);
/// Default [`ServeOptions::http2_keepalive_timeout`].
pub const DEFAULT_HTTP2_KEEPALIVE_TIMEOUT: Duration = Duration::from_secs(20);
/// Default [`TlsOptions::handshake_timeout`].
pub const DEFAULT_TLS_HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(10);

/// How the server is exposed: transport security, who may call what, and the limits that keep
/// one client from starving the others. [`Default`] is the loopback setting: plaintext, no
/// tokens (every method open), no rate limit, and the size, stream and keepalive limits below.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// TLS, and mutual TLS when a client CA is given. `None`: plaintext HTTP/2.
    pub tls: Option<TlsOptions>,
    /// Bearer tokens. `None`: every method is open to everyone who can connect.
    pub tokens: Option<Arc<TokenSet>>,
    /// Largest request message accepted, in bytes; larger ones are refused with
    /// `RESOURCE_EXHAUSTED`. Default [`DEFAULT_MAX_MESSAGE_BYTES`].
    pub max_message_bytes: usize,
    /// Largest response message sent, in bytes. Default [`DEFAULT_MAX_RESPONSE_BYTES`].
    pub max_response_bytes: usize,
    /// Requests per client IP address. `None`: unlimited.
    pub rate_limit: Option<RateLimit>,
    /// Most concurrent HTTP/2 streams (calls, live subscriptions included) per connection.
    /// Default [`DEFAULT_MAX_CONCURRENT_STREAMS`]; `None`: the HTTP/2 library's default.
    pub max_concurrent_streams: Option<u32>,
    /// How often an idle connection is pinged, so dead clients (and their subscriptions) are
    /// noticed. Default [`DEFAULT_HTTP2_KEEPALIVE_INTERVAL`]; `None`: never.
    pub http2_keepalive_interval: Option<Duration>,
    /// How long a keepalive ping may go unanswered before the connection is closed.
    /// Default [`DEFAULT_HTTP2_KEEPALIVE_TIMEOUT`].
    pub http2_keepalive_timeout: Duration,
    /// Where live subscriptions count what they send and skip; `None`: counted privately.
    pub stream_stats: Option<Arc<StreamStats>>,
}

impl Default for ServeOptions {
    fn default() -> Self {
        Self {
            tls: None,
            tokens: None,
            max_message_bytes: DEFAULT_MAX_MESSAGE_BYTES,
            max_response_bytes: DEFAULT_MAX_RESPONSE_BYTES,
            rate_limit: None,
            max_concurrent_streams: Some(DEFAULT_MAX_CONCURRENT_STREAMS),
            http2_keepalive_interval: Some(DEFAULT_HTTP2_KEEPALIVE_INTERVAL),
            http2_keepalive_timeout: DEFAULT_HTTP2_KEEPALIVE_TIMEOUT,
            stream_stats: None,
        }
    }
}

impl ServeOptions {
    /// Checks every limit, naming the field and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &'static str, reason: String| Err(ServerError::Option { key, reason });
        if self.max_message_bytes < 1024 {
            return bad(
                "max_message_bytes",
                format!("{} is below the minimum of 1024", self.max_message_bytes),
            );
        }
        if self.max_response_bytes < 1024 {
            return bad(
                "max_response_bytes",
                format!("{} is below the minimum of 1024", self.max_response_bytes),
            );
        }
        if self.max_concurrent_streams == Some(0) {
            return bad(
                "max_concurrent_streams",
                "0 would refuse every call; use at least 1".to_owned(),
            );
        }
        if let Some(rate) = &self.rate_limit {
            rate.validate()?;
        }
        if let Some(tls) = &self.tls
            && tls.handshake_timeout.is_zero()
        {
            return bad(
                "tls.handshake_timeout",
                "must be longer than zero".to_owned(),
            );
        }
        Ok(())
    }
}

/// A token bucket per client IP address: `burst` requests at once, refilled at
/// `requests_per_second`. Every call counts once, a live subscription included; over the limit
/// a call is answered `RESOURCE_EXHAUSTED`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimit {
    /// Sustained requests per second per client IP; more than 0.
    pub requests_per_second: f64,
    /// Requests a client may make at once after being idle; at least 1.
    pub burst: u32,
}

impl RateLimit {
    /// Checks the fields, naming the one out of range.
    pub fn validate(&self) -> Result<()> {
        if !(self.requests_per_second.is_finite() && self.requests_per_second > 0.0) {
            return Err(ServerError::Option {
                key: "rate_limit.requests_per_second",
                reason: format!(
                    "{} is not allowed; use a number above 0",
                    self.requests_per_second
                ),
            });
        }
        if self.burst == 0 {
            return Err(ServerError::Option {
                key: "rate_limit.burst",
                reason: "0 would refuse every call; use at least 1".to_owned(),
            });
        }
        Ok(())
    }
}

/// The server's certificate and key, and the CA that client certificates must chain to for
/// mutual TLS. PEM text. `Debug` never shows the key.
#[derive(Clone)]
pub struct TlsOptions {
    /// The server's certificate chain, leaf first (PEM).
    pub cert_chain_pem: Vec<u8>,
    /// The server's private key (PEM: PKCS#8, PKCS#1 or SEC1).
    pub key_pem: Vec<u8>,
    /// CA certificates (PEM) for client certificates. When set, every client must present a
    /// certificate signed by one of them (mutual TLS).
    pub client_ca_pem: Option<Vec<u8>>,
    /// Longest a TLS handshake may take before the connection is dropped.
    /// Default [`DEFAULT_TLS_HANDSHAKE_TIMEOUT`].
    pub handshake_timeout: Duration,
}

impl fmt::Debug for TlsOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("TlsOptions")
            .field("cert_chain_pem_bytes", &self.cert_chain_pem.len())
            .field("key_pem", &"<redacted>")
            .field("mutual_tls", &self.client_ca_pem.is_some())
            .field("handshake_timeout", &self.handshake_timeout)
            .finish()
    }
}

impl TlsOptions {
    /// TLS with this certificate chain and key, without client certificates.
    #[must_use]
    pub fn new(cert_chain_pem: impl Into<Vec<u8>>, key_pem: impl Into<Vec<u8>>) -> Self {
        Self {
            cert_chain_pem: cert_chain_pem.into(),
            key_pem: key_pem.into(),
            client_ca_pem: None,
            handshake_timeout: DEFAULT_TLS_HANDSHAKE_TIMEOUT,
        }
    }

    /// Requires client certificates signed by `client_ca_pem` (mutual TLS).
    #[must_use]
    pub fn with_client_ca(mut self, client_ca_pem: impl Into<Vec<u8>>) -> Self {
        self.client_ca_pem = Some(client_ca_pem.into());
        self
    }

    /// Reads the PEM files; errors name the file. Whether the key file can be read by others
    /// is for the caller to check (`mocap_auth::readable_by_others`).
    pub fn from_files(cert_chain: &Path, key: &Path, client_ca: Option<&Path>) -> Result<Self> {
        let read = |path: &Path| {
            std::fs::read(path).map_err(|source| ServerError::File {
                path: path.to_path_buf(),
                source,
            })
        };
        let mut tls = Self::new(read(cert_chain)?, read(key)?);
        if let Some(ca) = client_ca {
            tls.client_ca_pem = Some(read(ca)?);
        }
        Ok(tls)
    }
}
