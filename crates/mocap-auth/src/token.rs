use std::fmt;
use std::path::Path;

use subtle::{ConditionallySelectable, ConstantTimeEq};

use crate::{AuthError, Result};

/// Fewest characters a token may have: 16 random characters are far beyond guessing over a
/// rate-limited network.
pub const MIN_TOKEN_LEN: usize = 16;
/// Most characters a token may have. Every comparison covers this many bytes, so its time does
/// not depend on the presented or the stored token.
pub const MAX_TOKEN_LEN: usize = 256;

/// What a token may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// Every read method; no control method.
    ReadOnly,
    /// Every method, the control ones (calibrate, reset heading, reload) included.
    Control,
}

impl Role {
    /// Whether this role may call a control method.
    #[must_use]
    pub fn may_control(self) -> bool {
        self == Self::Control
    }

    fn code(self) -> u8 {
        match self {
            Self::ReadOnly => 1,
            Self::Control => 2,
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::ReadOnly => "read",
            Self::Control => "control",
        })
    }
}

/// One stored token, zero-padded to [`MAX_TOKEN_LEN`] so every comparison reads the same bytes.
struct Stored {
    bytes: [u8; MAX_TOKEN_LEN],
    len: u16,
    role: Role,
}

/// The tokens the server accepts, each with its role. `Debug` shows counts only, never a token.
pub struct TokenSet {
    tokens: Vec<Stored>,
}

impl fmt::Debug for TokenSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let control = self
            .tokens
            .iter()
            .filter(|t| t.role == Role::Control)
            .count();
        f.debug_struct("TokenSet")
            .field("control", &control)
            .field("read", &(self.tokens.len() - control))
            .finish()
    }
}

impl TokenSet {
    /// Reads and parses a token file (format in the crate documentation). The file's
    /// permissions are not checked here; see [`crate::TokenFile::load`] for that.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| AuthError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse_named(&text, &path.display().to_string())
    }

    /// Parses the text of a token file; errors name the file as `<text>`.
    pub fn parse(text: &str) -> Result<Self> {
        Self::parse_named(text, "<text>")
    }

    pub(crate) fn parse_named(text: &str, file: &str) -> Result<Self> {
        let mut tokens: Vec<Stored> = Vec::new();
        // Line numbers of the tokens, to name the first one of a duplicate.
        let mut lines: Vec<usize> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let bad = |reason: String| AuthError::Line {
                file: file.to_owned(),
                line,
                reason,
            };
            let content = raw.trim();
            if content.is_empty() || content.starts_with('#') {
                continue;
            }
            let mut words = content.split_whitespace();
            let role = match words.next() {
                Some("control") => Role::Control,
                Some("read" | "ro") => Role::ReadOnly,
                Some(other) => {
                    return Err(bad(format!(
                        "unknown role `{other}`; allowed: `control`, `read` (alias `ro`)"
                    )));
                }
                None => continue,
            };
            let Some(token) = words.next() else {
                return Err(bad(format!(
                    "`{role}` without a token; expected `{role} TOKEN`"
                )));
            };
            if words.next().is_some() {
                return Err(bad(
                    "more than `ROLE TOKEN` on the line; a token has no spaces".to_owned(),
                ));
            }
            // The message gives lengths and rules only: the file's text may be a real secret.
            if token.len() < MIN_TOKEN_LEN {
                return Err(bad(format!(
                    "token of {} characters is too short; at least {MIN_TOKEN_LEN} are required",
                    token.len()
                )));
            }
            if token.len() > MAX_TOKEN_LEN {
                return Err(bad(format!(
                    "token of {} characters is too long; at most {MAX_TOKEN_LEN} are allowed",
                    token.len()
                )));
            }
            if !token.bytes().all(|b| b.is_ascii_graphic()) {
                return Err(bad(
                    "token has a character outside printable ASCII; allowed: `!`..`~`".to_owned(),
                ));
            }
            let stored = Stored::new(token.as_bytes(), role);
            if let Some(first) = tokens
                .iter()
                .position(|t| t.len == stored.len && t.bytes == stored.bytes)
            {
                return Err(bad(format!(
                    "duplicate token: the same token is on line {}; every token must be unique",
                    lines[first]
                )));
            }
            tokens.push(stored);
            lines.push(line);
        }
        if tokens.is_empty() {
            return Err(AuthError::Empty {
                file: file.to_owned(),
            });
        }
        Ok(Self { tokens })
    }

    /// The role of `presented`, or `None` when it is no stored token. Every stored token is
    /// compared over all [`MAX_TOKEN_LEN`] bytes, without an early exit, so the time taken
    /// tells neither how much of a token matched nor which token did.
    #[must_use]
    pub fn role_of(&self, presented: &[u8]) -> Option<Role> {
        // The length of a presented token is the presenter's own knowledge, not a secret.
        let presented_len = u16::try_from(presented.len()).ok()?;
        if presented.len() > MAX_TOKEN_LEN {
            return None;
        }
        let mut padded = [0u8; MAX_TOKEN_LEN];
        padded[..presented.len()].copy_from_slice(presented);
        let mut found = 0u8;
        for stored in &self.tokens {
            // OR of XORs over whole words: no branch depends on the bytes.
            let mut diff = 0u64;
            for (a, b) in stored.bytes.chunks_exact(8).zip(padded.chunks_exact(8)) {
                diff |= word(a) ^ word(b);
            }
            let same = diff.ct_eq(&0) & stored.len.ct_eq(&presented_len);
            found.conditional_assign(&stored.role.code(), same);
        }
        match found {
            1 => Some(Role::ReadOnly),
            2 => Some(Role::Control),
            _ => None,
        }
    }

    /// How many tokens there are.
    #[must_use]
    pub fn len(&self) -> usize {
        self.tokens.len()
    }

    /// Whether there are none (never true for a parsed set).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.tokens.is_empty()
    }
}

fn word(bytes: &[u8]) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(bytes);
    u64::from_ne_bytes(w)
}

impl Stored {
    fn new(token: &[u8], role: Role) -> Self {
        let mut bytes = [0u8; MAX_TOKEN_LEN];
        bytes[..token.len()].copy_from_slice(token);
        Self {
            bytes,
            #[allow(clippy::cast_possible_truncation, reason = "at most MAX_TOKEN_LEN")]
            len: token.len() as u16,
            role,
        }
    }
}
