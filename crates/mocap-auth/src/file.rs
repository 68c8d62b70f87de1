use std::path::Path;

use crate::{AuthError, Result, TokenSet};

/// A token file read with its permissions checked.
#[derive(Debug)]
pub struct TokenFile {
    /// The tokens.
    pub tokens: TokenSet,
    /// Set when the file can be read by group or others (unix only): a message for the caller
    /// to log as a warning. The tokens are used all the same.
    pub warning: Option<String>,
}

impl TokenFile {
    /// Reads `path` like [`TokenSet::from_file`] and checks that only its owner can read it.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let tokens = TokenSet::from_file(path)?;
        let readable = readable_by_others(path).map_err(|source| AuthError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let warning = readable.then(|| {
            format!(
                "token file {} can be read by group or others; restrict it with `chmod 600`",
                path.display()
            )
        });
        Ok(Self { tokens, warning })
    }
}

/// Whether group or others may read `path` (mode bits `0o044`). Always `false` off unix, where
/// permissions are not mode bits.
pub fn readable_by_others(path: impl AsRef<Path>) -> std::io::Result<bool> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        let mode = std::fs::metadata(path.as_ref())?.permissions().mode();
        Ok(mode & 0o044 != 0)
    }
    #[cfg(not(unix))]
    {
        let _ = std::fs::metadata(path.as_ref())?;
        Ok(false)
    }
}
