//! Why a scenario is refused, and the value checks every `validate` shares.

use thiserror::Error;

/// Why a scenario was refused. Each message carries its cause, and no variant exposes it again
/// as `source`, so an error chain (`{:#}`) prints it once.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {path}: {error}")]
    Io {
        /// The path given.
        path: String,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The TOML is malformed, has an unknown field or a value of the wrong type.
    #[error("invalid scenario: {0}")]
    Parse(toml::de::Error),
    /// A value is out of range or inconsistent with another.
    #[error("invalid scenario field `{field}`: {value}")]
    Invalid {
        /// Path of the field, e.g. `robots[1].start.x_m`.
        field: String,
        /// The bad value and what was expected.
        value: String,
    },
}

impl From<toml::de::Error> for ScenarioError {
    fn from(e: toml::de::Error) -> Self {
        ScenarioError::Parse(e)
    }
}

/// A field error: `field` is the full path, `value` the bad value and what was expected.
pub(crate) fn invalid(field: impl Into<String>, value: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        field: field.into(),
        value: value.into(),
    }
}

/// `v` must be a finite number > 0.
pub(crate) fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("{v} (must be a finite number > 0)")))
    }
}

/// `v` must be a finite number >= 0.
pub(crate) fn non_negative(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("{v} (must be >= 0)")))
    }
}

/// `v` must be finite.
pub(crate) fn finite(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("{v} (must be finite)")))
    }
}
