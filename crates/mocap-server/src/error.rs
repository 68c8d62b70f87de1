use std::path::PathBuf;

use thiserror::Error;

/// Errors of running the server.
#[derive(Debug, Error)]
pub enum ServerError {
    /// The transport failed (bind, accept, HTTP/2).
    #[error("gRPC transport: {0}")]
    Transport(#[from] tonic::transport::Error),
    /// Server reflection could not be built from the descriptor set.
    #[error("server reflection: {0}")]
    Reflection(#[from] tonic_reflection::server::Error),
    /// The TLS certificate chain, key or client CA could not be used.
    #[error(
        "TLS: the certificate chain, key or client CA is not usable PEM (certificates, and a PKCS#8, PKCS#1 or SEC1 key): {0}"
    )]
    Tls(#[source] tonic::transport::Error),
    /// A file named in the options could not be read.
    #[error("reading {path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A serve option is out of range.
    #[error("serve option {key}: {reason}")]
    Option {
        /// The option.
        key: &'static str,
        /// What is wrong and what is allowed.
        reason: String,
    },
}

/// Result of this crate.
pub type Result<T, E = ServerError> = std::result::Result<T, E>;
