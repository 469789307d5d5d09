//! The campaign file: which scenario, how many runs from which seed, what a clean run is, and
//! the settings drawn for every run. Parsed with serde and checked field by field; an error
//! names the field (`draw[2].scale`), as the scenario's errors do.

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What a clean run is ([`super::outcome::verdict`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Success {
    /// Smallest share of ticks with the ZMP inside the support polygon, for every walking robot.
    #[serde(default = "default_zmp_inside_min")]
    pub zmp_inside_min: f64,
    /// Smallest clearance of the payload above the terrain beneath it.
    #[serde(default)]
    pub payload_clearance_min_m: f64,
}

fn default_zmp_inside_min() -> f64 {
    0.99
}

impl Default for Success {
    fn default() -> Self {
        Self {
            zmp_inside_min: default_zmp_inside_min(),
            payload_clearance_min_m: 0.0,
        }
    }
}

/// How one setting is drawn for every run.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// A float, uniform in [a, b].
    Uniform(f64, f64),
    /// An integer, uniform in [a, b] (both included).
    Integer(i64, i64),
    /// The scenario's own value times a factor uniform in [a, b].
    Scale(f64, f64),
    /// The scenario's own value plus an offset uniform in [a, b].
    Offset(f64, f64),
    /// One of these values, each as likely.
    Choice(Vec<toml::Value>),
}

/// One drawn setting: a dotted key into the scenario file (as `pacc sweep --set`) and how its
/// value is drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawSpec {
    /// The key, e.g. `robots.1.start.x_m`.
    pub key: String,
    /// Its distribution.
    pub dist: Distribution,
}

/// A parsed and checked campaign file.
#[derive(Debug, Clone, PartialEq)]
pub struct Campaign {
    /// The scenario file, as written (relative to the campaign file).
    pub scenario: PathBuf,
    /// How many runs.
    pub runs: u32,
    /// The campaign seed: the same seed gives the same draws.
    pub seed: u64,
    /// What a clean run is.
    pub success: Success,
    /// The drawn settings, in the order they are applied.
    pub draws: Vec<DrawSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCampaign {
    scenario: PathBuf,
    runs: u32,
    seed: u64,
    #[serde(default)]
    success: Success,
    #[serde(default)]
    draw: Vec<RawDraw>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDraw {
    key: String,
    uniform: Option<[f64; 2]>,
    integer: Option<[i64; 2]>,
    scale: Option<[f64; 2]>,
    offset: Option<[f64; 2]>,
    choice: Option<Vec<toml::Value>>,
}

/// `invalid campaign field `field`: what`.
fn invalid<T>(field: &str, what: impl std::fmt::Display) -> Result<T> {
    bail!("invalid campaign field `{field}`: {what}")
}

/// Checks a float range: finite, a ≤ b.
fn range(field: &str, [a, b]: [f64; 2]) -> Result<(f64, f64)> {
    if !(a.is_finite() && b.is_finite()) {
        return invalid(field, format!("[{a}, {b}] (must be finite numbers)"));
    }
    if a > b {
        return invalid(
            field,
            format!("[{a}, {b}] (the first must not exceed the second)"),
        );
    }
    Ok((a, b))
}

impl RawDraw {
    fn check(self, field: &str) -> Result<DrawSpec> {
        let key = self.key.trim().to_string();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return invalid(
                &format!("{field}.key"),
                format!(
                    "{:?} (a dotted path such as leader.start_delay_s)",
                    self.key
                ),
            );
        }
        let mut found: Vec<(&str, Distribution)> = Vec::new();
        if let Some(r) = self.uniform {
            let (a, b) = range(&format!("{field}.uniform"), r)?;
            found.push(("uniform", Distribution::Uniform(a, b)));
        }
        if let Some([a, b]) = self.integer {
            if a > b {
                return invalid(
                    &format!("{field}.integer"),
                    format!("[{a}, {b}] (the first must not exceed the second)"),
                );
            }
            found.push(("integer", Distribution::Integer(a, b)));
        }
        if let Some(r) = self.scale {
            let (a, b) = range(&format!("{field}.scale"), r)?;
            found.push(("scale", Distribution::Scale(a, b)));
        }
        if let Some(r) = self.offset {
            let (a, b) = range(&format!("{field}.offset"), r)?;
            found.push(("offset", Distribution::Offset(a, b)));
        }
        if let Some(c) = self.choice {
            if c.is_empty() {
                return invalid(&format!("{field}.choice"), "[] (give at least one value)");
            }
            found.push(("choice", Distribution::Choice(c)));
        }
        match found.len() {
            1 => Ok(DrawSpec {
                key,
                dist: found.remove(0).1,
            }),
            0 => invalid(
                field,
                format!(
                    "{key}: no distribution (give one of uniform, integer, scale, offset, choice)"
                ),
            ),
            _ => {
                let names: Vec<&str> = found.iter().map(|f| f.0).collect();
                invalid(
                    field,
                    format!(
                        "{key}: {} (give exactly one distribution)",
                        names.join(" and ")
                    ),
                )
            }
        }
    }
}

impl Campaign {
    /// Parses and checks a campaign file.
    pub fn from_toml(text: &str) -> Result<Self> {
        let raw: RawCampaign = match toml::from_str(text) {
            Ok(r) => r,
            Err(e) => bail!("invalid campaign: {e}"),
        };
        if raw.runs == 0 {
            return invalid("runs", "0 (must be at least 1)");
        }
        let s = raw.success;
        if !(0.0..=1.0).contains(&s.zmp_inside_min) {
            return invalid(
                "success.zmp_inside_min",
                format!("{} (a share, 0 to 1)", s.zmp_inside_min),
            );
        }
        if !s.payload_clearance_min_m.is_finite() {
            return invalid(
                "success.payload_clearance_min_m",
                format!("{} (must be finite)", s.payload_clearance_min_m),
            );
        }
        let draws = raw
            .draw
            .into_iter()
            .enumerate()
            .map(|(j, d)| d.check(&format!("draw[{j}]")))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            scenario: raw.scenario,
            runs: raw.runs,
            seed: raw.seed,
            success: s,
            draws,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "scenario = \"s.toml\"\nruns = 3\nseed = 5\n";

    fn err(text: &str) -> String {
        format!("{:#}", Campaign::from_toml(text).unwrap_err())
    }

    #[test]
    fn every_distribution_parses_with_the_success_defaults() {
        let c = Campaign::from_toml(&format!(
            "{HEAD}[[draw]]\nkey = \"leader.start_delay_s\"\nuniform = [3, 5.0]\n\
             [[draw]]\nkey = \"seed\"\ninteger = [1, 1000000]\n\
             [[draw]]\nkey = \"payload.mass_kg\"\nscale = [0.8, 1.2]\n\
             [[draw]]\nkey = \"robots.1.start.x_m\"\noffset = [-0.05, 0.05]\n\
             [[draw]]\nkey = \"controller.mpc\"\nchoice = [\"pacc\", \"plain\"]\n"
        ))
        .unwrap();
        assert_eq!((c.runs, c.seed), (3, 5));
        assert_eq!(c.success, Success::default());
        assert_eq!(c.success.zmp_inside_min, 0.99);
        let dists: Vec<&Distribution> = c.draws.iter().map(|d| &d.dist).collect();
        assert_eq!(
            dists,
            [
                &Distribution::Uniform(3.0, 5.0),
                &Distribution::Integer(1, 1_000_000),
                &Distribution::Scale(0.8, 1.2),
                &Distribution::Offset(-0.05, 0.05),
                &Distribution::Choice(vec!["pacc".into(), "plain".into()]),
            ]
        );
        let c = Campaign::from_toml(&format!(
            "{HEAD}[success]\npayload_clearance_min_m = 0.05\n"
        ))
        .unwrap();
        assert_eq!(c.success.payload_clearance_min_m, 0.05);
        assert_eq!(c.success.zmp_inside_min, 0.99);
        assert!(c.draws.is_empty());
    }

    #[test]
    fn a_bad_campaign_file_is_an_error_naming_the_field() {
        let draw = |body: &str| err(&format!("{HEAD}[[draw]]\nkey = \"x.y\"\n{body}\n"));
        let e = draw("uniform = [1.0, 2.0]\nscale = [0.8, 1.2]");
        assert!(
            e.contains("`draw[0]`") && e.contains("uniform and scale"),
            "{e}"
        );
        let e = draw("");
        assert!(
            e.contains("`draw[0]`") && e.contains("no distribution"),
            "{e}"
        );
        let e = draw("uniform = [2.0, 1.0]");
        assert!(e.contains("`draw[0].uniform`"), "{e}");
        let e = draw("integer = [5, 1]");
        assert!(e.contains("`draw[0].integer`"), "{e}");
        let e = draw("choice = []");
        assert!(e.contains("`draw[0].choice`"), "{e}");
        let e = draw("unifrom = [1.0, 2.0]");
        assert!(e.contains("unknown field `unifrom`"), "{e}");
        let e = draw("uniform = [1.0]");
        assert!(e.contains("uniform"), "{e}");
        let e = err(&format!(
            "{HEAD}[[draw]]\nkey = \"a..b\"\nuniform = [1, 2]\n"
        ));
        assert!(e.contains("`draw[0].key`"), "{e}");
        let e = err("scenario = \"s.toml\"\nruns = 0\nseed = 1\n");
        assert!(e.contains("`runs`"), "{e}");
        let e = err("scenario = \"s.toml\"\nseed = 1\n");
        assert!(e.contains("missing field `runs`"), "{e}");
        let e = err(&format!("{HEAD}[success]\nzmp_inside_min = 99.0\n"));
        assert!(e.contains("`success.zmp_inside_min`"), "{e}");
        let e = err(&format!("{HEAD}[success]\nzmp_inside = 0.9\n"));
        assert!(e.contains("unknown field `zmp_inside`"), "{e}");
    }
}
