//! Errors shared by the floc crates.

use thiserror::Error;

/// A scene that cannot be run as written. Every variant names the key (dotted path into the
/// scene file), the offending value and the bound it breaks.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SceneError {
    /// The text is not a valid scene (syntax, unknown key, wrong type).
    #[error("scene does not parse: {0}")]
    Parse(String),
    /// A value outside its allowed range, or inconsistent with another value.
    #[error("invalid scene: `{key}` = {value}: {bound}")]
    Invalid {
        /// Dotted key path, e.g. `solids.diameter`.
        key: String,
        /// The value as written or derived.
        value: String,
        /// The bound or rule it breaks.
        bound: String,
    },
}

impl SceneError {
    /// Shorthand for [`SceneError::Invalid`].
    pub fn invalid(key: &str, value: impl std::fmt::Display, bound: impl Into<String>) -> Self {
        SceneError::Invalid {
            key: key.to_string(),
            value: value.to_string(),
            bound: bound.into(),
        }
    }

    /// The key this error names, if it names one.
    pub fn key(&self) -> Option<&str> {
        match self {
            SceneError::Invalid { key, .. } => Some(key),
            SceneError::Parse(_) => None,
        }
    }
}
