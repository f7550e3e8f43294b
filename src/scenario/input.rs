//! What can go wrong with an input file (a scenario, a sweep file, a folder of robot scenarios, a
//! sweep's journal or shard summary), and the steps every TOML input shares: read the file, parse
//! it (unknown keys and wrong types are parse errors naming the key), then validate its values
//! (a rejected value names the file, the dotted key and the value).

use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// An input file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read.
    #[error("cannot read {what} {}: {source}", path.display())]
    Io {
        /// What the file is, e.g. `"scenario file"`.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not valid TOML (or JSON), has an unknown key or a value of the wrong type.
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message (it names the key and shows the line).
        message: String,
    },
    /// A value is out of range.
    #[error("{}: `{key}` = {value}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Dotted key, e.g. `task.horizon`.
        key: String,
        /// The offending value, as written.
        value: String,
        /// Why it was rejected.
        reason: String,
    },
}

impl InputError {
    /// The dotted key of an [`InputError::Invalid`] error.
    pub fn key(&self) -> Option<&str> {
        match self {
            InputError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }

    /// An [`InputError::Io`] error for `path`.
    pub fn io<'a>(
        what: &'static str,
        path: &'a Path,
    ) -> impl Fn(std::io::Error) -> Self + Copy + 'a {
        move |source| InputError::Io {
            what,
            path: path.to_owned(),
            source,
        }
    }
}

/// A rejected value, before the file name is attached.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// Dotted key.
    pub key: String,
    /// The value, formatted.
    pub value: String,
    /// Why it was rejected.
    pub reason: String,
}

impl Invalid {
    /// `key` rejected with `value` (shown as `{value:?}`) for `reason`.
    pub fn new(
        key: impl Into<String>,
        value: impl std::fmt::Debug,
        reason: impl Into<String>,
    ) -> Self {
        Self {
            key: key.into(),
            value: format!("{value:?}"),
            reason: reason.into(),
        }
    }

    /// The error of the file `path`.
    pub fn into_error(self, path: &Path) -> InputError {
        InputError::Invalid {
            path: path.to_owned(),
            key: self.key,
            value: self.value,
            reason: self.reason,
        }
    }
}

/// A name (of a scenario or a sweep) that can be a folder name: letters, digits and `- _ . +`, not
/// starting with `.`.
pub fn check_name(name: &str) -> Result<(), Invalid> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || "-_.+".contains(c);
    if name.is_empty() || name.starts_with('.') || !name.chars().all(ok_char) {
        return Err(Invalid::new(
            "name",
            name,
            "must be a non-empty folder name of letters, digits and - _ . + (not starting with .)",
        ));
    }
    Ok(())
}

/// An [`InputError::Invalid`] for `key` of the file `path`; the value is shown as `{value:?}`.
pub fn invalid(
    path: &Path,
    key: &str,
    value: impl std::fmt::Debug,
    reason: impl Into<String>,
) -> InputError {
    Invalid::new(key, value, reason).into_error(path)
}

/// The text of the file `path` (`what` it is names it in the error).
pub fn read(what: &'static str, path: &Path) -> Result<String, InputError> {
    std::fs::read_to_string(path).map_err(InputError::io(what, path))
}

/// `text` parsed as TOML into `T`; `path` names it in the error.
pub fn parse_toml<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, InputError> {
    toml::from_str(text).map_err(|e| InputError::Parse {
        path: path.to_owned(),
        message: e.to_string(),
    })
}

/// The name of an input without a `name` key: the file's stem.
pub fn default_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}
