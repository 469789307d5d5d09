//! Typed ids from which every key expression is built.

use serde::{Deserialize, Serialize};
use std::fmt;
use thiserror::Error;

/// Why an id string was refused.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum IdError {
    /// A world name must be 1–64 characters of `[A-Za-z0-9_-]`, so that it is one key chunk.
    #[error("invalid world name {0:?}: use 1-64 characters of A-Z, a-z, 0-9, '_' or '-'")]
    World(String),
    /// A robot id did not parse as an unsigned integer.
    #[error("invalid robot id {0:?}: expected an integer 0..=65535")]
    Robot(String),
}

/// The name of one simulated (or real) world. Several worlds can share one Zenoh network: every
/// key starts with `pacc/<world>/`, so they never see each other's traffic.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct WorldName(String);

impl WorldName {
    /// Checks and wraps a world name.
    pub fn new(name: impl Into<String>) -> Result<Self, IdError> {
        let name = name.into();
        let ok = !name.is_empty()
            && name.len() <= 64
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if ok {
            Ok(Self(name))
        } else {
            Err(IdError::World(name))
        }
    }

    /// The name as a key chunk.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl TryFrom<String> for WorldName {
    type Error = IdError;
    fn try_from(value: String) -> Result<Self, Self::Error> {
        Self::new(value)
    }
}

impl From<WorldName> for String {
    fn from(value: WorldName) -> Self {
        value.0
    }
}

impl fmt::Display for WorldName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The id of one robot, unique within a world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
#[cfg_attr(feature = "json-schema", derive(schemars::JsonSchema))]
pub struct RobotId(pub u16);

impl RobotId {
    /// The id as an index into per-robot arrays.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl fmt::Display for RobotId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

impl std::str::FromStr for RobotId {
    type Err = IdError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        // Reject signs and leading zeros so that a key chunk maps to exactly one id.
        if s.is_empty()
            || (s.len() > 1 && s.starts_with('0'))
            || !s.bytes().all(|b| b.is_ascii_digit())
        {
            return Err(IdError::Robot(s.to_string()));
        }
        s.parse::<u16>()
            .map(RobotId)
            .map_err(|_| IdError::Robot(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_names_are_single_chunks() {
        assert!(WorldName::new("pacc-test_01").is_ok());
        for bad in ["", "a/b", "a*", "a b", "$x", &"x".repeat(65)] {
            assert!(WorldName::new(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn robot_ids_parse_canonically() {
        assert_eq!("0".parse::<RobotId>(), Ok(RobotId(0)));
        assert_eq!("65535".parse::<RobotId>(), Ok(RobotId(65535)));
        for bad in ["", "-1", "+1", "01", "65536", "1a", " 1"] {
            assert!(bad.parse::<RobotId>().is_err(), "{bad:?} accepted");
        }
    }
}
