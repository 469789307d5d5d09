//! The paper's pendulum check (Sec. IV-A), spring- and tension-aware: the period at which a
//! rigid bar carried by two robots rings along the carrying axis, predicted from each arm's
//! joint-3 spring (Table II), the third link's length DE (Table I), the bar's mass, and the lean
//! and load the run itself carried the bar under; beside it the paper's 2π√(DE/g), the gait's
//! half cycle (the harmonic a period of ≈ 1 s could also be) and the measured dominant period
//! of the estimated longitudinal arm force (eq. (6)–(8)).
//!
//! # The model
//! Each third link DE (length ℓ) hangs from joint 3 at D, at a lean θ from the vertical towards
//! the bar; the hook E holds the bar through a ball joint. Joints 1 and 2 are taken as rigid (D
//! fixed to the trunk) and the trunks as still. The bar pulls each hook with a mean force W down
//! and H along the arm's outward direction (towards the other robot); joint 3's spring gives
//! τ = −k₃ (q₃ − q₃₀) (eq. (7)). For a small rotation φ about the operating lean θ₀ the link's
//! potential is, to second order,
//!
//!   V(φ) = ½ k₃ φ² + W ℓ (1 − cos(θ₀ + φ)) − H ℓ sin(θ₀ + φ) + (terms linear in φ),
//!
//! the spring's curvature k₃, the weight's W ℓ cos θ₀ and the tension's H ℓ sin θ₀ (the bar's
//! length holds the two hooks' horizontal distance, and H is that constraint's multiplier), so
//! the link's rotational stiffness is κ = k₃ + W ℓ cos θ₀ + H ℓ sin θ₀. A longitudinal bar
//! displacement x turns the link by φ = x / (ℓ cos θ₀), so the link resists it with
//!
//!   k = (k₃ + W ℓ cos θ₀ + H ℓ sin θ₀) / (ℓ cos θ₀)²,
//!
//! and the bar of mass m, held by both links in parallel, rings at T = 2π √(m / (k₁ + k₂)).
//! With k₃ = 0, H = 0, θ₀ = 0 and W = m g / 2 this is the paper's 2π√(DE/g); the spring and
//! the lean only stiffen it: k ≥ (k₃ + W ℓ) / ℓ² whatever θ₀ and H ≥ 0, so with Table II's
//! k₃ the period cannot exceed 2π √(m / Σ (k₃ + W ℓ)/ℓ²) (about 0.93 s for the 7 kg bar). The
//! formula was checked on the physics alone (`sim-server/tests/payload.rs`: both trunks held,
//! unloaded and under the walking pair's load, within 5 %).
//!
//! The lean is the guidance's θ (the third link's angle to gravity, Fig. 3, from the arm's
//! encoders and the estimated attitude), the loads the tip-force estimate; both are means over
//! the same window as the force analysis. A bar held by the simulated human (its hand pins the
//! bar's far end) or a frame of three or more carriers (links not in one plane) is outside the
//! model: no prediction there.

use pacc_protocol::messages::report::Telemetry;
use pacc_protocol::scenario::{ArmMount, LeaderKind, Payload, Scenario};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::TAU;

/// Gravity, as in the sim-server's world.
const G_M_S2: f64 = 9.81;

/// What the check needs of one telemetry row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulated time.
    pub t_s: f64,
    /// The third link's lean from the vertical along the arm's outward direction (guidance θ).
    pub lean_rad: f64,
    /// Estimated arm force along the trunk's heading (horizontal frame).
    pub longitudinal_n: f64,
    /// Estimated arm force, world z (negative: the bar pulls down).
    pub vertical_n: f64,
    /// Legs in stance by the gait schedule.
    pub stance: [bool; 4],
}

impl From<&Telemetry> for Sample {
    fn from(t: &Telemetry) -> Self {
        Self {
            t_s: t.sim_time_s,
            lean_rad: t.guidance_theta_psi_rad[0],
            longitudinal_n: t.arm_force_longitudinal_n,
            vertical_n: t.arm_force_world_n[2],
            stance: t.stance,
        }
    }
}

/// The mean operating point of one arm's third link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkLoad {
    /// Mean lean θ₀ towards the bar.
    pub lean_rad: f64,
    /// Mean pull H along the arm's outward direction.
    pub tension_n: f64,
    /// Mean downward pull W.
    pub weight_n: f64,
}

impl LinkLoad {
    /// The means over `samples` of an arm mounted at `mount` (outward is backwards for a
    /// back-mounted arm); None without samples.
    pub fn mean_of(samples: &[Sample], mount: ArmMount) -> Option<Self> {
        if samples.is_empty() {
            return None;
        }
        let n = samples.len() as f64;
        let outward = match mount {
            ArmMount::Front => 1.0,
            ArmMount::Back => -1.0,
        };
        let mean = |f: fn(&Sample) -> f64| samples.iter().map(f).sum::<f64>() / n;
        Some(Self {
            lean_rad: mean(|s| s.lean_rad),
            tension_n: outward * mean(|s| s.longitudinal_n),
            weight_n: -mean(|s| s.vertical_n),
        })
    }
}

/// The longitudinal stiffness of one third link at the hook (N/m):
/// k = (k₃ + W ℓ cos θ₀ + H ℓ sin θ₀) / (ℓ cos θ₀)² (module doc).
pub fn link_stiffness_n_per_m(de_m: f64, k3_nm_per_rad: f64, load: &LinkLoad) -> f64 {
    let (s, c) = load.lean_rad.sin_cos();
    (k3_nm_per_rad + load.weight_n * de_m * c + load.tension_n * de_m * s) / (de_m * c).powi(2)
}

/// The period of a mass on springs in parallel, 2π √(m / Σ k).
pub fn period_s(mass_kg: f64, stiffnesses_n_per_m: &[f64]) -> f64 {
    TAU * (mass_kg / stiffnesses_n_per_m.iter().sum::<f64>()).sqrt()
}

/// The paper's pendulum period 2π√(DE/g).
pub fn paper_period_s(de_m: f64) -> f64 {
    TAU * (de_m / G_M_S2).sqrt()
}

/// The cycle of the gait as walked: the median time between successive lift-offs of the same
/// leg. None with fewer than two lift-offs of any leg.
pub fn gait_cycle_s(samples: &[Sample]) -> Option<f64> {
    let mut gaps = Vec::new();
    for leg in 0..4 {
        let mut last = None;
        for w in samples.windows(2) {
            if w[0].stance[leg] && !w[1].stance[leg] {
                if let Some(l) = last {
                    gaps.push(w[1].t_s - l);
                }
                last = Some(w[1].t_s);
            }
        }
    }
    if gaps.is_empty() {
        return None;
    }
    gaps.sort_by(f64::total_cmp);
    Some(gaps[gaps.len() / 2])
}

/// One robot's pendulum check, as `metrics.json` reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PendulumCheck {
    /// Mean lean θ₀ of the third link towards the bar (the guidance's θ).
    pub lean_rad: f64,
    /// Mean pull H of the bar on the hook along the arm's outward direction.
    pub tension_n: f64,
    /// Mean downward pull W of the bar on the hook.
    pub load_n: f64,
    /// The bar's period predicted from both carriers' springs, leans and loads (None: the bar
    /// is not carried by two robots).
    pub predicted_period_s: Option<f64>,
    /// The longest period joint 3's spring allows under these loads, at any lean and tension.
    pub longest_period_s: Option<f64>,
    /// The paper's 2π√(DE/g).
    pub paper_period_s: f64,
    /// Half the gait cycle as walked (the crawl's swings come twice per half cycle).
    pub gait_half_cycle_s: Option<f64>,
    /// The measured dominant period of the estimated longitudinal arm force (as `fx_period_s`).
    pub measured_period_s: Option<f64>,
}

/// The check for every robot of a run carrying a rigid bar (empty otherwise), from each
/// robot's telemetry rows at or after `from_s`, in the order of `scenario.robots`.
pub fn check(
    scenario: &Scenario,
    rows: &BTreeMap<u16, Vec<Telemetry>>,
    from_s: f64,
) -> Vec<(u16, PendulumCheck)> {
    let samples = rows
        .iter()
        .map(|(id, r)| (*id, r.iter().map(Sample::from).collect()))
        .collect();
    check_samples(scenario, &samples, from_s)
}

/// [`check`] on the samples of each robot's telemetry.
pub fn check_samples(
    scenario: &Scenario,
    samples: &BTreeMap<u16, Vec<Sample>>,
    from_s: f64,
) -> Vec<(u16, PendulumCheck)> {
    let Payload::RigidBar { mass_kg, .. } = scenario.payload else {
        return Vec::new();
    };
    let de = scenario.arm.segment_m[3];
    let k3 = scenario.arm.stiffness_nm_per_rad[2];
    let per_robot: Vec<(u16, Vec<Sample>, Option<LinkLoad>)> = scenario
        .robots
        .iter()
        .map(|r| {
            let mut s: Vec<Sample> = samples
                .get(&r.id)
                .into_iter()
                .flatten()
                .copied()
                .filter(|s| s.t_s >= from_s)
                .collect();
            s.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
            let load = LinkLoad::mean_of(&s, r.arm_mount);
            (r.id, s, load)
        })
        .collect();
    let two_robots = scenario.leader.kind == LeaderKind::Robot && per_robot.len() == 2;
    let loads: Option<Vec<LinkLoad>> = per_robot.iter().map(|p| p.2).collect();
    let (predicted, longest) = match loads.filter(|_| two_robots) {
        Some(l) => {
            let ks: Vec<f64> = l
                .iter()
                .map(|l| link_stiffness_n_per_m(de, k3, l))
                .collect();
            let hanging: Vec<f64> = l
                .iter()
                .map(|l| (k3 + l.weight_n * de) / (de * de))
                .collect();
            (
                Some(period_s(mass_kg, &ks)),
                Some(period_s(mass_kg, &hanging)),
            )
        }
        None => (None, None),
    };
    per_robot
        .into_iter()
        .filter_map(|(id, s, load)| {
            let load = load?;
            let force: Vec<(f64, f64)> = s.iter().map(|s| (s.t_s, s.longitudinal_n)).collect();
            Some((
                id,
                PendulumCheck {
                    lean_rad: load.lean_rad,
                    tension_n: load.tension_n,
                    load_n: load.weight_n,
                    predicted_period_s: predicted,
                    longest_period_s: longest,
                    paper_period_s: paper_period_s(de),
                    gait_half_cycle_s: gait_cycle_s(&s).map(|c| c / 2.0),
                    measured_period_s: crate::analysis::dominant_period(&force, 0.4, 4.0),
                },
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const DE: f64 = 0.277;
    const K3: f64 = 2.75;

    fn load(lean_rad: f64, tension_n: f64, weight_n: f64) -> LinkLoad {
        LinkLoad {
            lean_rad,
            tension_n,
            weight_n,
        }
    }

    #[test]
    fn without_spring_lean_or_tension_it_is_the_papers_pendulum() {
        let w = 7.0 * G_M_S2 / 2.0;
        let k = link_stiffness_n_per_m(DE, 0.0, &load(0.0, 0.0, w));
        let t = period_s(7.0, &[k, k]);
        assert!((t - paper_period_s(DE)).abs() < 1e-12, "{t}");
        assert!((paper_period_s(DE) - 1.056).abs() < 1e-3);
    }

    #[test]
    fn the_spring_and_the_tension_only_shorten_it() {
        let w = 7.0 * G_M_S2 / 2.0;
        let hanging = link_stiffness_n_per_m(DE, K3, &load(0.0, 0.0, w));
        let t_hanging = period_s(7.0, &[hanging, hanging]);
        // The sprung third link alone, ω² = g/DE + k₃/(m/2 · DE²).
        let sprung = TAU / (G_M_S2 / DE + K3 / (3.5 * DE * DE)).sqrt();
        assert!(
            (t_hanging - sprung).abs() < 1e-12,
            "{t_hanging} vs {sprung}"
        );
        assert!(t_hanging < paper_period_s(DE));
        let mut last = t_hanging;
        for (lean, h) in [(0.1, 5.0), (0.2, 12.0), (0.39, 24.8), (0.65, 41.0)] {
            let k = link_stiffness_n_per_m(DE, K3, &load(lean, h, w));
            let t = period_s(7.0, &[k, k]);
            assert!(t < last, "lean {lean}, H {h}: {t} s after {last} s");
            last = t;
        }
    }

    #[test]
    fn the_held_pairs_load_gives_the_physics_tests_prediction() {
        // `sim-server/tests/payload.rs` held the trunks at the walking pair's load (θ₀ 0.392 rad,
        // H 24.5 N, W 34.1 N per link) and printed 0.802 s for this formula (0.806 s measured).
        let k = link_stiffness_n_per_m(DE, K3, &load(0.392, 24.5, 34.1));
        let t = period_s(7.0, &[k, k]);
        assert!((t - 0.802).abs() < 0.0015, "{t}");
    }

    #[test]
    fn without_a_spring_a_link_hanging_along_the_resultant_is_a_pendulum_of_it() {
        // Leaning exactly along the bar's pull (tan θ₀ = H / W), the link is a pendulum in the
        // field of the resultant: κ = ℓ √(H² + W²).
        let (h, w) = (24.8_f64, 34.3_f64);
        let lean = h.atan2(w);
        let k = link_stiffness_n_per_m(DE, 0.0, &load(lean, h, w));
        let want = DE * h.hypot(w) / (DE * lean.cos()).powi(2);
        assert!((k - want).abs() < 1e-9, "{k} vs {want}");
    }

    fn sample(t_s: f64, lean_rad: f64, longitudinal_n: f64, stance: [bool; 4]) -> Sample {
        Sample {
            t_s,
            lean_rad,
            longitudinal_n,
            vertical_n: -34.0,
            stance,
        }
    }

    #[test]
    fn the_load_is_signed_along_the_arms_outward_direction() {
        let s = [sample(0.0, 0.4, -25.0, [true; 4]); 3];
        let back = LinkLoad::mean_of(&s, ArmMount::Back).unwrap();
        let front = LinkLoad::mean_of(&s, ArmMount::Front).unwrap();
        assert!((back.tension_n - 25.0).abs() < 1e-12 && (front.tension_n + 25.0).abs() < 1e-12);
        assert!((back.weight_n - 34.0).abs() < 1e-12 && (back.lean_rad - 0.4).abs() < 1e-12);
        assert!(LinkLoad::mean_of(&[], ArmMount::Front).is_none());
    }

    /// A crawl-like schedule: each leg swings for 0.4 s of every `cycle_s`, the legs a quarter
    /// cycle apart; rows every 0.02 s.
    fn crawl(cycle_s: f64, seconds: f64) -> Vec<Sample> {
        (0..(seconds / 0.02) as usize)
            .map(|i| {
                let t = i as f64 * 0.02;
                let stance = std::array::from_fn(|leg| {
                    let phase = (t / cycle_s + leg as f64 / 4.0).rem_euclid(1.0);
                    phase >= 0.4 / cycle_s
                });
                sample(t, 0.3, 20.0, stance)
            })
            .collect()
    }

    #[test]
    fn the_gait_cycle_is_the_time_between_a_legs_lift_offs() {
        let c = gait_cycle_s(&crawl(2.0, 20.0)).unwrap();
        assert!((c - 2.0).abs() < 0.021, "{c}");
        let c = gait_cycle_s(&crawl(1.5, 20.0)).unwrap();
        assert!((c - 1.5).abs() < 0.021, "{c}");
        assert_eq!(gait_cycle_s(&crawl(2.0, 1.0)), None);
    }

    fn scenario(extra: &str) -> Scenario {
        Scenario::from_toml(&format!(
            "name = \"p\"\nduration_s = 10.0\n[[robots]]\nid = 0\nrole = \"leader\"\narm_mount = \"back\"\n\
             [[robots]]\nid = 1\nrole = \"follower\"\nstart = {{ x_m = -2.0 }}\n{extra}"
        ))
        .unwrap()
    }

    /// The samples of a robot whose longitudinal force rings at `ring_s` about `mean_n`, with a
    /// gait harmonic beside it, walking a 2 s crawl.
    fn rows(mean_n: f64, ring_s: f64) -> Vec<Sample> {
        crawl(2.0, 30.0)
            .into_iter()
            .map(|s| Sample {
                lean_rad: 0.39,
                longitudinal_n: mean_n
                    + 10.0 * (TAU * s.t_s / ring_s).sin()
                    + 4.0 * (TAU * s.t_s).sin(),
                vertical_n: -34.3,
                ..s
            })
            .collect()
    }

    #[test]
    fn a_rigid_bar_run_gets_the_prediction_the_half_cycle_and_the_measured_period() {
        let s = scenario("[payload]\nkind = \"rigid_bar\"\nmass_kg = 7.0\n");
        let rows = [(0, rows(-24.8, 0.8)), (1, rows(24.8, 0.8))].into();
        let checks = check_samples(&s, &rows, 5.0);
        assert_eq!(checks.len(), 2);
        let k = link_stiffness_n_per_m(DE, K3, &load(0.39, 24.8, 34.3));
        let want = period_s(7.0, &[k, k]);
        for (_, c) in &checks {
            assert!(
                (c.tension_n - 24.8).abs() < 0.5 && (c.load_n - 34.3).abs() < 1e-9,
                "{c:?}"
            );
            let p = c.predicted_period_s.unwrap();
            assert!((p - want).abs() < 0.01, "{p} vs {want}");
            assert!((0.75..0.85).contains(&p), "{p}");
            assert!(c.longest_period_s.unwrap() > p && c.longest_period_s.unwrap() < 0.95);
            assert!((c.gait_half_cycle_s.unwrap() - 1.0).abs() < 0.011, "{c:?}");
            assert!((c.measured_period_s.unwrap() - 0.8).abs() < 0.01, "{c:?}");
        }
    }

    #[test]
    fn no_prediction_without_two_robots_on_a_rigid_bar() {
        let rows = [(0, rows(-20.0, 0.8)), (1, rows(20.0, 0.8))].into();
        let rope = scenario("[payload]\nkind = \"rope\"\nmass_kg = 2.0\nrope_length_m = 0.3\n");
        assert!(check_samples(&rope, &rows, 5.0).is_empty());
        let human = Scenario::from_toml(
            "name = \"h\"\nduration_s = 10.0\n[[robots]]\nid = 1\nrole = \"follower\"\n\
             [payload]\nkind = \"rigid_bar\"\nmass_kg = 7.0\n[leader]\nkind = \"human\"\n",
        )
        .unwrap();
        let checks = check_samples(&human, &rows, 5.0);
        assert_eq!(checks.len(), 1);
        assert_eq!(checks[0].1.predicted_period_s, None);
        assert!(checks[0].1.measured_period_s.is_some());
    }
}
