//! `[terrain]`: the ground.

use super::{finite, invalid, positive, ScenarioError};
use serde::{Deserialize, Serialize};

/// The ground.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Terrain {
    /// Flat ground.
    #[default]
    Flat,
    /// The pallet stair obstacle (paper Fig. 4).
    Stairs {
        /// Distance from the world origin to the first pallet along x.
        start_x_m: f64,
    },
    /// A seeded rock field.
    Rocks {
        /// Distance from the world origin to the field along x.
        start_x_m: f64,
        /// Length of the field along x.
        length_m: f64,
        /// Largest rock height.
        max_height_m: f64,
    },
    /// The paper's two-stage circuit: stairs, turn around, rocks.
    Circuit,
}

impl Terrain {
    /// Checks every value; the error names the first bad field (`terrain.…`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        match self {
            Terrain::Flat | Terrain::Circuit => {}
            Terrain::Stairs { start_x_m } => finite("terrain.start_x_m", *start_x_m)?,
            Terrain::Rocks {
                start_x_m,
                length_m,
                max_height_m,
            } => {
                finite("terrain.start_x_m", *start_x_m)?;
                positive("terrain.length_m", *length_m)?;
                positive("terrain.max_height_m", *max_height_m)?;
                if *max_height_m > 0.15 {
                    return Err(invalid(
                        "terrain.max_height_m",
                        format!("{max_height_m} (at most 0.15 m)"),
                    ));
                }
            }
        }
        Ok(())
    }
}
