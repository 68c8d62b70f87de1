//! Bearer tokens of mocapd: the token file, the two roles and a constant-time lookup.
//!
//! - [`TokenSet::from_file`] / [`TokenSet::parse`] read the token file (format below);
//!   [`TokenSet::role_of`] tells the [`Role`] of a presented token, comparing against every
//!   stored token in constant time.
//! - [`readable_by_others`] tells whether a secret file (token file, TLS key) can be read by
//!   group or others; [`TokenFile::warning`] carries that finding for the caller to log.
//! - Errors are [`AuthError`], with the file, the line and what is allowed.
//!
//! # Token file
//!
//! One token a line, `ROLE TOKEN`, separated by spaces or tabs:
//!
//! ```text
//! # operators: may calibrate, reset the heading and reload
//! control 3f9c1a0e7b2d4c58a6e1f0b9d2c7a4e3
//! # dashboards: read only
//! read    9b1e44c0d7a34f2e8c5a6b1d0e9f7a21
//! ```
//!
//! - `ROLE` is `control` (every method) or `read` (alias `ro`; every method but the control
//!   ones).
//! - `TOKEN` is at least [`MIN_TOKEN_LEN`] characters of printable ASCII without spaces; every
//!   token appears once.
//! - `#` starts a comment line; blank lines are ignored.

mod error;
mod file;
mod token;

pub use error::{AuthError, Result};
pub use file::{TokenFile, readable_by_others};
pub use token::{MAX_TOKEN_LEN, MIN_TOKEN_LEN, Role, TokenSet};
