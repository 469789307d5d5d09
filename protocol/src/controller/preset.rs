//! Named bundles of walk settings (`[controller.walk] preset = "…"`): the preset's settings are
//! applied first, the file's explicit `[controller.walk]` values on top.

use super::{LowLevelGains, MpcSettings, Touchdown, WalkSettings};
use crate::scenario::{invalid, ScenarioError};
use serde::{Deserialize, Serialize};

/// A named bundle of walk settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WalkPreset {
    /// Blind stepping over pallets and rocks (the circuit scenarios): a high swing that rises
    /// before it moves forward and lands nearly vertically, each swing ending at rest on its
    /// predicted foothold (no search), a stance 5 cm wider on each side that the MPC may not
    /// narrow, the planned forces within the joint torque limits, and the thigh guard.
    BlindStepping,
}

impl WalkPreset {
    /// Every preset, for error messages and the defaults file's test.
    pub const ALL: [WalkPreset; 1] = [WalkPreset::BlindStepping];

    /// The preset's name in the scenario file.
    pub fn name(self) -> &'static str {
        match self {
            WalkPreset::BlindStepping => "blind_stepping",
        }
    }

    /// The walk settings of the preset (the defaults elsewhere).
    pub fn settings(self) -> WalkSettings {
        match self {
            WalkPreset::BlindStepping => WalkSettings {
                swing_height_m: 0.18,
                swing_xy_delay: 0.07,
                touchdown: Touchdown::AtFoothold,
                stance_widening_m: 0.05,
                mpc: MpcSettings {
                    foothold_max_inward_m: Some(0.0),
                    torque_limits: true,
                    ..MpcSettings::default()
                },
                low_level: LowLevelGains {
                    swing_thigh_guard_rad: Some(2.6),
                    ..LowLevelGains::default()
                },
                ..WalkSettings::default()
            },
        }
    }
}

/// If the scenario document sets `controller.walk.preset`, replaces its `[controller.walk]`
/// by the preset's settings with the file's values merged over them (tables deeply, other
/// values replaced) and returns true; an unknown preset is an error naming the field.
pub(crate) fn apply_walk_preset(doc: &mut toml::Table) -> Result<bool, ScenarioError> {
    const FIELD: &str = "controller.walk.preset";
    let Some(walk) = doc
        .get_mut("controller")
        .and_then(|c| c.as_table_mut())
        .and_then(|c| c.get_mut("walk"))
        .and_then(|w| w.as_table_mut())
    else {
        return Ok(false);
    };
    let Some(name) = walk.remove("preset") else {
        return Ok(false);
    };
    let known = || {
        WalkPreset::ALL
            .map(|p| format!("\"{}\"", p.name()))
            .join(", ")
    };
    let preset = name
        .as_str()
        .and_then(|n| WalkPreset::ALL.into_iter().find(|p| p.name() == n))
        .ok_or_else(|| invalid(FIELD, format!("{name} (one of {})", known())))?;
    let mut merged =
        toml::Table::try_from(preset.settings()).expect("walk settings serialize to a TOML table");
    merge(&mut merged, std::mem::take(walk));
    *walk = merged;
    Ok(true)
}

/// Merges `over` into `base`: a table into a table key by key, any other value replaced.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}
