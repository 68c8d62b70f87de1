use std::path::PathBuf;

use thiserror::Error;

/// Errors of reading a token file.
#[derive(Debug, Error)]
pub enum AuthError {
    /// The file could not be read.
    #[error("token file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A line is not `ROLE TOKEN` with an allowed role and token.
    #[error("token file {file}, line {line}: {reason}")]
    Line {
        /// The file (`<text>` when parsed from a string).
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// The file holds no token at all.
    #[error(
        "token file {file}: no tokens; expected lines `control TOKEN` or `read TOKEN` (alias `ro`)"
    )]
    Empty {
        /// The file.
        file: String,
    },
}

/// Result of this crate.
pub type Result<T, E = AuthError> = std::result::Result<T, E>;
