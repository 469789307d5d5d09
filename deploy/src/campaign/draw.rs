//! The draws of a campaign: run k's value for draw j is a pure function of (campaign seed, k,
//! j), a counter-based hash (splitmix64), so a run draws the same whether it runs alone, in a
//! shard or in the whole campaign. And which runs a shard runs.

use super::spec::{Campaign, Distribution, DrawSpec};
use crate::batch::{apply, lookup};
use anyhow::{bail, Context, Result};
use pacc_protocol::random::{splitmix64, unit};
use pacc_protocol::scenario::Scenario;
use std::fmt;
use std::str::FromStr;

/// The 64 random bits of run `k`, draw `j` of the campaign seeded `seed`.
pub fn bits(seed: u64, k: u32, j: usize) -> u64 {
    splitmix64(splitmix64(splitmix64(seed) ^ u64::from(k)) ^ j as u64)
}

/// An index uniform in 0..n (Lemire's multiply-shift).
fn index(bits: u64, n: u64) -> u64 {
    ((u128::from(bits) * u128::from(n)) >> 64) as u64
}

/// `x` rounded to 4 decimals, so that tables and scenario files read well.
pub fn round4(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

/// The value of `spec` for random `bits`, `base` the scenario document (whose own value
/// `scale` and `offset` need).
pub fn value(spec: &DrawSpec, base: &toml::Table, bits: u64) -> Result<toml::Value> {
    let between = |a: f64, b: f64| a + unit(bits) * (b - a);
    let own = || -> Result<f64> {
        match lookup(base, &spec.key) {
            Some(toml::Value::Float(v)) => Ok(*v),
            Some(toml::Value::Integer(v)) => Ok(*v as f64),
            Some(other) => bail!(
                "{}: the scenario's value is a {}, scale and offset need a number",
                spec.key,
                other.type_str()
            ),
            None => bail!(
                "{}: scale and offset need the scenario's own value, and the scenario has none \
                 (set it in the scenario, or draw it with uniform)",
                spec.key
            ),
        }
    };
    Ok(match &spec.dist {
        Distribution::Uniform(a, b) => toml::Value::Float(round4(between(*a, *b))),
        Distribution::Integer(a, b) => {
            let n = (*b as i128 - *a as i128 + 1) as u64;
            toml::Value::Integer((*a as i128 + index(bits, n) as i128) as i64)
        }
        Distribution::Scale(a, b) => toml::Value::Float(round4(own()? * between(*a, *b))),
        Distribution::Offset(a, b) => toml::Value::Float(round4(own()? + between(*a, *b))),
        Distribution::Choice(values) => values[index(bits, values.len() as u64) as usize].clone(),
    })
}

/// Run `k`'s draws, in the campaign's order: (key, value).
pub fn run_draws(
    c: &Campaign,
    seed: u64,
    base: &toml::Table,
    k: u32,
) -> Result<Vec<(String, toml::Value)>> {
    c.draws
        .iter()
        .enumerate()
        .map(|(j, d)| {
            let v = value(d, base, bits(seed, k, j)).with_context(|| format!("draw[{j}]"))?;
            Ok((d.key.clone(), v))
        })
        .collect()
}

/// The scenario file of run `k` with its `draws`, checked after every draw so that an error
/// names the draw that made it invalid.
pub fn variant(base: &toml::Table, k: u32, draws: &[(String, toml::Value)]) -> Result<String> {
    let mut doc = base.clone();
    for (j, (key, v)) in draws.iter().enumerate() {
        let what = || format!("run {k}, draw[{j}] ({key} = {v})");
        apply(&mut doc, key, v.clone()).with_context(what)?;
        Scenario::from_toml(&toml::to_string(&doc)?).with_context(what)?;
    }
    Ok(toml::to_string(&doc)?)
}

/// Shard `index` of `count` (1-based): the runs k with k % count == index − 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// Which shard, 1..=count.
    pub index: u32,
    /// How many shards.
    pub count: u32,
}

impl Shard {
    /// Whether run `k` is in this shard.
    pub fn has(&self, k: u32) -> bool {
        k % self.count == self.index - 1
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let parse = || -> Option<Shard> {
            let (i, n) = s.split_once('/')?;
            let (index, count) = (i.trim().parse().ok()?, n.trim().parse().ok()?);
            (1..=count)
                .contains(&index)
                .then_some(Shard { index, count })
        };
        parse().ok_or_else(|| format!("{s:?}: expected I/N with 1 <= I <= N, e.g. 2/3"))
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The runs of a campaign of `runs` that `shard` runs (all without one).
pub fn shard_runs(runs: u32, shard: Option<Shard>) -> Vec<u32> {
    (0..runs)
        .filter(|k| shard.is_none_or(|s| s.has(*k)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn campaign() -> (Campaign, toml::Table) {
        let c = Campaign::from_toml(
            "scenario = \"s.toml\"\nruns = 40\nseed = 2027\n\
             [[draw]]\nkey = \"leader.start_delay_s\"\nuniform = [3.0, 5.0]\n\
             [[draw]]\nkey = \"seed\"\ninteger = [1, 3]\n\
             [[draw]]\nkey = \"payload.mass_kg\"\nscale = [0.8, 1.2]\n\
             [[draw]]\nkey = \"robots.0.start.x_m\"\noffset = [-0.05, 0.05]\n\
             [[draw]]\nkey = \"controller.mpc\"\nchoice = [\"pacc\", \"plain\"]\n",
        )
        .unwrap();
        let base: toml::Table =
            "seed = 1\n[payload]\nmass_kg = 7\n[[robots]]\nstart = { x_m = -2.0 }\n"
                .parse()
                .unwrap();
        (c, base)
    }

    #[test]
    fn draws_are_a_pure_function_of_seed_run_and_draw() {
        let (c, base) = campaign();
        let all: Vec<_> = (0..40)
            .map(|k| run_draws(&c, 2027, &base, k).unwrap())
            .collect();
        // The same run again, alone, or within any shard of any count: the same draws.
        for count in 1..=5 {
            for index in 1..=count {
                let s = Shard { index, count };
                for k in shard_runs(40, Some(s)) {
                    assert!(s.has(k));
                    assert_eq!(run_draws(&c, 2027, &base, k).unwrap(), all[k as usize]);
                }
            }
        }
        // Draws do not depend on the number of runs either: run 7 of 10 is run 7 of 40.
        let mut fewer = c.clone();
        fewer.runs = 10;
        assert_eq!(run_draws(&fewer, 2027, &base, 7).unwrap(), all[7]);
        // Another seed draws otherwise; the runs differ from one another.
        assert_ne!(run_draws(&c, 2028, &base, 7).unwrap(), all[7]);
        assert_ne!(all[7], all[8]);
        // Pinned values: a change of the hash would change every shipped campaign.
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        assert_eq!(bits(2027, 7, 0), bits(2027, 7, 0));
        assert_ne!(bits(2027, 7, 0), bits(2027, 0, 7));
    }

    #[test]
    fn every_value_lies_in_its_range_rounded_to_four_decimals() {
        let (c, base) = campaign();
        let (mut ints, mut choices) = (
            std::collections::BTreeSet::new(),
            std::collections::BTreeSet::new(),
        );
        for k in 0..40 {
            let d = run_draws(&c, 2027, &base, k).unwrap();
            let f = |i: usize| d[i].1.as_float().unwrap();
            assert!((3.0..=5.0).contains(&f(0)), "{d:?}");
            assert!((5.6..=8.4).contains(&f(2)), "{d:?}");
            assert!((-2.05..=-1.95).contains(&f(3)), "{d:?}");
            for i in [0, 2, 3] {
                assert_eq!(f(i), round4(f(i)));
                assert!(format!("{}", f(i)).len() <= 7, "{}", f(i));
            }
            ints.insert(d[1].1.as_integer().unwrap());
            choices.insert(d[4].1.as_str().unwrap().to_string());
        }
        // Both ends of an integer range are drawn, and every choice.
        assert_eq!(ints.into_iter().collect::<Vec<_>>(), [1, 2, 3]);
        assert_eq!(choices.len(), 2);
        let wide = DrawSpec {
            key: "seed".into(),
            dist: Distribution::Integer(i64::MIN, i64::MAX),
        };
        assert!(value(&wide, &base, u64::MAX).is_ok());
    }

    #[test]
    fn scale_and_offset_need_the_scenario_value_as_a_number() {
        let (_, base) = campaign();
        for dist in [
            Distribution::Scale(0.8, 1.2),
            Distribution::Offset(-0.1, 0.1),
        ] {
            let spec = |key: &str| DrawSpec {
                key: key.into(),
                dist: dist.clone(),
            };
            let e = format!(
                "{:#}",
                value(&spec("robot.foot_friction"), &base, 1).unwrap_err()
            );
            assert!(
                e.contains("robot.foot_friction") && e.contains("has none"),
                "{e}"
            );
            let e = format!("{:#}", value(&spec("payload"), &base, 1).unwrap_err());
            assert!(e.contains("payload") && e.contains("table"), "{e}");
            assert!(value(&spec("payload.mass_kg"), &base, 1).is_ok());
        }
    }

    #[test]
    fn a_shard_is_i_of_n_one_based() {
        assert_eq!("2/3".parse::<Shard>(), Ok(Shard { index: 2, count: 3 }));
        for bad in ["0/3", "4/3", "1", "a/b", "1/0", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        assert_eq!(shard_runs(7, Some(Shard { index: 2, count: 3 })), [1, 4]);
        assert_eq!(shard_runs(3, None), [0, 1, 2]);
        assert_eq!(Shard { index: 2, count: 3 }.to_string(), "2/3");
    }
}
