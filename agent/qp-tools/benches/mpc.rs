//! MPC solve time on realistic instances (issues 2/4 and 2/6), without MuJoCo.
//!
//! The instances are recorded by `pacc_qp_tools::instances` (a toy closed loop of the crawl at
//! 0.2 m/s, 550 problems), once as recorded near the origin and once moved 10 m along x and y
//! (the same problems, exactly translated: the "far" set). Then, one line per result:
//! - (a) clarabel, tuned formulation, one cached solver per contact pattern (cache warmed once);
//! - (a') the same with the joint torque rows of the stance feet (`mpc.torque_limits`);
//! - (b) clarabel, the tuned formulation with a new solver each solve;
//! - (c) the naive formulation (`pacc_qp_tools`) with clarabel's default settings (verbose off);
//! - (c') the naive formulation with the tuned clarabel settings, to separate formulation from settings;
//! - (d) the reference: clarabel on the tuned formulation solved to 1e-8 (200 iterations allowed);
//! - (e) the structured interior point (`mpc.solver = "riccati"`, the agent's default);
//! - tolerance sweeps of (a) and (e), on both sets.
//!
//! Force differences are per instance the largest |f₀,leg − f₀,leg(d)| (Euclidean, N) over
//! the four legs, then the median and the maximum over the instances.
//!
//! `cargo bench -p pacc-qp-tools --bench mpc`

use clarabel::solver::DefaultSettings;
use nalgebra::Vector3;
use pacc_agent::locomotion::{Locomotion, WalkSettings};
use pacc_agent::model::BodyModel;
use pacc_agent::mpc::problem::Layout;
use pacc_agent::mpc::solver::{clarabel_settings, Mpc};
use pacc_agent::mpc::{MpcInput, MpcModel, MpcSettings, MpcSolver, MpcStatus};
use pacc_protocol::controller::MpcKind;
use pacc_protocol::robot::{ArmDescription, RobotDescription};
use pacc_protocol::scenario::ArmMount;
use pacc_qp_tools::instances::{landing_stage, record, DURATION_S, VX_M_S};
use pacc_qp_tools::{solve_naive, NaiveLayout};
use std::collections::HashSet;
use std::time::Instant;

/// Timed passes over the instances for the cached solvers.
const CACHED_PASSES: usize = 3;

/// Sorted copy.
fn sorted(v: &[f64]) -> Vec<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s
}

/// The p-quantile (nearest rank) of sorted samples.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    let i = ((p * n as f64).ceil() as usize).clamp(1, n) - 1;
    sorted[i]
}

/// Largest force difference over the legs of one instance, in newtons.
fn force_diff(a: &[Vector3<f64>; 4], b: &[Vector3<f64>; 4]) -> f64 {
    (0..4).map(|l| (a[l] - b[l]).norm()).fold(0.0, f64::max)
}

/// What one method produced on the instances.
struct Run {
    times_s: Vec<f64>,
    iterations: Vec<f64>,
    forces: Vec<[Vector3<f64>; 4]>,
    statuses: Vec<MpcStatus>,
}

impl Run {
    fn new() -> Self {
        Self {
            times_s: Vec::new(),
            iterations: Vec::new(),
            forces: Vec::new(),
            statuses: Vec::new(),
        }
    }

    fn status_summary(&self) -> String {
        let count = |s| self.statuses.iter().filter(|x| **x == s).count();
        format!(
            "Solved {} AlmostSolved {} Failed {}",
            count(MpcStatus::Solved),
            count(MpcStatus::AlmostSolved),
            count(MpcStatus::Failed)
        )
    }

    /// One line: timing, iterations, statuses, and the force difference to `reference`.
    fn line(&self, label: &str, reference: Option<&Run>) -> String {
        let t = sorted(&self.times_s);
        let it = sorted(&self.iterations);
        let mean = t.iter().sum::<f64>() / t.len() as f64;
        let mut s = format!(
            "{label}: median {:.3} ms  p99 {:.3} ms  max {:.3} ms  mean {:.3} ms | iterations median {:.0} p99 {:.0} max {:.0} | {} solves ({})",
            1e3 * quantile(&t, 0.5),
            1e3 * quantile(&t, 0.99),
            1e3 * t[t.len() - 1],
            1e3 * mean,
            quantile(&it, 0.5),
            quantile(&it, 0.99),
            it[it.len() - 1],
            t.len(),
            self.status_summary()
        );
        if let Some(r) = reference {
            let d = sorted(
                &self
                    .forces
                    .iter()
                    .zip(&r.forces)
                    .map(|(a, b)| force_diff(a, b))
                    .collect::<Vec<_>>(),
            );
            s += &format!(
                " | |f0 - f0(d)| median {:.4} N  p99 {:.4} N  max {:.4} N",
                quantile(&d, 0.5),
                quantile(&d, 0.99),
                d[d.len() - 1]
            );
        }
        s
    }
}

/// The agent's solver with `settings`: the per-pattern caches warmed once, then
/// `CACHED_PASSES` timed passes over `inputs` (forces kept from the first). Returns the run and
/// the number of clarabel solvers built, which the timed passes must not change, and the
/// structured solver's fallbacks to clarabel in the timed passes.
fn cached_passes(mm: &MpcModel, settings: &MpcSettings, inputs: &[MpcInput]) -> (Run, u64, u64) {
    let mut cached = Mpc::new(mm.clone(), settings.clone());
    for inp in inputs {
        cached.solve(inp);
    }
    let builds = cached.builds;
    let fallbacks = cached.fallbacks;
    let mut run = Run::new();
    for pass in 0..CACHED_PASSES {
        for inp in inputs {
            let t = Instant::now();
            let p = cached.solve(inp);
            run.times_s.push(t.elapsed().as_secs_f64());
            run.iterations.push(p.iterations as f64);
            if pass == 0 {
                run.forces.push(p.forces[0]);
            }
            run.statuses.push(p.status);
        }
    }
    assert_eq!(cached.builds, builds, "the warmed cache rebuilt a solver");
    (run, builds, cached.fallbacks - fallbacks)
}

/// `settings` on `inputs` with a new solver each solve (no cache), each solve timed.
fn fresh_solvers(mm: &MpcModel, settings: &MpcSettings, inputs: &[MpcInput]) -> Run {
    let mut run = Run::new();
    for inp in inputs {
        let mut m = Mpc::new(mm.clone(), settings.clone());
        let t = Instant::now();
        let p = m.solve(inp);
        run.times_s.push(t.elapsed().as_secs_f64());
        run.iterations.push(p.iterations as f64);
        run.forces.push(p.forces[0]);
        run.statuses.push(p.status);
    }
    run
}

/// The reference (d) on `inputs`: clarabel to 1e-8, a new solver each solve.
fn reference(mm: &MpcModel, s_mpc: &MpcSettings, inputs: &[MpcInput]) -> Run {
    let tight = MpcSettings {
        solver: MpcSolver::Clarabel,
        tolerance: 1e-8,
        max_iterations: 200,
        ..s_mpc.clone()
    };
    fresh_solvers(mm, &tight, inputs)
}

/// Whether `run` meets the goal against `reference`: median ≤ 1 ms, p99 ≤ 2 ms, ≤ 1 N.
fn goal(label: &str, run: &Run, reference: &Run) -> String {
    let t = sorted(&run.times_s);
    let d = run
        .forces
        .iter()
        .zip(&reference.forces)
        .map(|(x, y)| force_diff(x, y))
        .fold(0.0, f64::max);
    let met = |ok: bool| if ok { "met" } else { "NOT met" };
    format!(
        "goal (median <= 1 ms, p99 <= 2 ms, |f0 - f0(d)| <= 1 N) for {label}: median {:.3} ms {}, p99 {:.3} ms {}, max force diff {:.3} N {}",
        1e3 * quantile(&t, 0.5),
        met(quantile(&t, 0.5) <= 1e-3),
        1e3 * quantile(&t, 0.99),
        met(quantile(&t, 0.99) <= 2e-3),
        d,
        met(d <= 1.0)
    )
}

fn main() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
    let settings = WalkSettings::default();
    let s_mpc = settings.mpc.clone();
    let clarabel = MpcSettings {
        solver: MpcSolver::Clarabel,
        ..s_mpc.clone()
    };
    let structured = MpcSettings {
        solver: MpcSolver::Riccati,
        ..s_mpc.clone()
    };
    let mm = Locomotion::new(model.clone(), settings.clone(), MpcKind::Plain).mpc_model();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("mpc bench: horizon {} × {} s, crawl at {VX_M_S} m/s, one thread; load average at start: {}", s_mpc.horizon, s_mpc.dt_s, load.trim());

    let start = Instant::now();
    let rec = record(&robot, &model, &settings);
    let inputs = &rec.inputs;
    let far_shift = Vector3::new(10.0, 10.0, 0.0);
    let far: Vec<MpcInput> = inputs.iter().map(|i| i.translated(far_shift)).collect();
    let patterns: HashSet<Vec<u8>> = inputs
        .iter()
        .map(|i| Layout::key(&i.contacts, i.stance_now))
        .collect();
    println!(
        "closed loop: {} instances over {DURATION_S} s ({:.1} s of gait), {} contact patterns, {} failed solves; CoM x {:.3} -> {:.3} m (y {:.3}), z in [{:.3}, {:.3}] m, max |roll| {:.4} |pitch| {:.4} rad, max ZMP slack {:.2e} m ({:.1} s); far set: the same moved by ({}, {}) m",
        inputs.len(),
        DURATION_S - settings.gait_start_s,
        patterns.len(),
        rec.failed,
        rec.com_start.x,
        rec.com_end.x,
        rec.com_end.y,
        rec.z_range.0,
        rec.z_range.1,
        rec.max_roll_pitch.0,
        rec.max_roll_pitch.1,
        rec.max_slack,
        start.elapsed().as_secs_f64(),
        far_shift.x,
        far_shift.y
    );

    // Sizes.
    let (mut ns, mut ms): (Vec<f64>, Vec<f64>) = inputs
        .iter()
        .map(|i| {
            let l = Layout::new(&i.contacts, i.stance_now, &s_mpc);
            (l.n_vars as f64, (l.n_eq + l.n_ineq) as f64)
        })
        .unzip();
    ns = sorted(&ns);
    ms = sorted(&ms);
    println!(
        "sizes tuned: n median {:.0} (min {:.0}, max {:.0}), m median {:.0} (min {:.0}, max {:.0})",
        quantile(&ns, 0.5),
        ns[0],
        ns[ns.len() - 1],
        quantile(&ms, 0.5),
        ms[0],
        ms[ms.len() - 1]
    );
    let nl = NaiveLayout::new(s_mpc.horizon);
    println!(
        "sizes naive: n {} m {} ({} equality + {} inequality), the same for every instance",
        nl.n_vars(),
        nl.n_eq() + nl.n_ineq(),
        nl.n_eq(),
        nl.n_ineq()
    );

    // (d) reference first, on both sets.
    let d = reference(&mm, &s_mpc, inputs);
    let d_far = reference(&mm, &s_mpc, &far);

    // (a) clarabel as the agent ran it: warm the per-pattern cache once, then timed passes.
    let (a, builds, _) = cached_passes(&mm, &clarabel, inputs);
    // (e) the structured interior point.
    let (e, _, e_fallbacks) = cached_passes(&mm, &structured, inputs);

    // (a') the same with the joint torque rows (`torque_limits`).
    let with_torques = MpcSettings {
        torque_limits: true,
        ..clarabel.clone()
    };
    let torque_rows: Vec<f64> = sorted(
        &inputs
            .iter()
            .map(|i| {
                let l = Layout::new(&i.contacts, i.stance_now, &with_torques);
                (l.n_eq + l.n_ineq) as f64
            })
            .collect::<Vec<_>>(),
    );
    let (at, _, _) = cached_passes(&mm, &with_torques, inputs);

    // (b) the tuned formulation, a new clarabel solver each solve.
    let b = fresh_solvers(&mm, &clarabel, inputs);

    // (c) the naive formulation with clarabel's defaults (printing off), (c') with the tuned settings.
    let naive = |cl: &dyn Fn() -> DefaultSettings<f64>| {
        let mut r = Run::new();
        for inp in inputs {
            let settings = cl();
            let t = Instant::now();
            let sol = solve_naive(inp, &mm, &s_mpc, settings);
            r.times_s.push(t.elapsed().as_secs_f64());
            r.iterations.push(sol.iterations as f64);
            r.forces.push(sol.first_stage_forces());
            r.statuses.push(sol.status);
        }
        r
    };
    let c = naive(&|| DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    });
    let c2 = naive(&|| clarabel_settings(&s_mpc));

    // The far set.
    let (a_far, _, _) = cached_passes(&mm, &clarabel, &far);
    let (e_far, _, e_far_fallbacks) = cached_passes(&mm, &structured, &far);

    println!(
        "{} (cache warmed once: {builds} solvers, {CACHED_PASSES} timed passes)",
        a.line("(a)  clarabel, tuned, cached solver per pattern", Some(&d))
    );
    println!(
        "{} (m median {:.0} with the torque rows)",
        at.line("(a') clarabel, tuned, cached, joint torque rows", Some(&d)),
        quantile(&torque_rows, 0.5)
    );
    println!(
        "{}",
        b.line("(b)  clarabel, tuned, new solver each solve", Some(&d))
    );
    println!("{}", c.line("(c)  naive, clarabel defaults", Some(&d)));
    println!(
        "{}",
        c2.line("(c') naive, tuned clarabel settings", Some(&d))
    );
    println!(
        "{}",
        d.line(
            "(d)  reference: clarabel, tuned, tol 1e-8, new solver",
            None
        )
    );
    println!(
        "{} ({e_fallbacks} fallbacks to clarabel in the timed passes)",
        e.line("(e)  structured interior point (agent)", Some(&d))
    );
    println!("{}", a_far.line("far (a)  clarabel, cached", Some(&d_far)));
    println!(
        "{} ({e_far_fallbacks} fallbacks)",
        e_far.line("far (e)  structured", Some(&d_far))
    );
    println!("{}", d_far.line("far (d)  reference", None));
    // Where the naive QP differs by modelling: a foot touching down at stage 0 keeps its
    // measured position there (p₀ is data) while the tuned QP optimizes that foothold.
    let stage0_td: Vec<bool> = inputs
        .iter()
        .map(|i| (0..4).any(|l| landing_stage(i, l) == Some(0)))
        .collect();
    for (label, which) in [("with", true), ("without", false)] {
        let diffs: Vec<f64> = (0..inputs.len())
            .filter(|&i| stage0_td[i] == which)
            .map(|i| force_diff(&c.forces[i], &d.forces[i]))
            .collect();
        if diffs.is_empty() {
            continue;
        }
        let diffs = sorted(&diffs);
        println!(
            "(c) vs (d) on the {} instances {label} a stage-0 touch-down: |f0 - f0(d)| median {:.4} N  max {:.4} N",
            diffs.len(),
            quantile(&diffs, 0.5),
            diffs[diffs.len() - 1]
        );
    }

    // Tolerance sweeps: the loosest tolerance whose worst force error stays within 1 N.
    for (name, base) in [("clarabel", &clarabel), ("structured", &structured)] {
        for tol in [1e-4, 3e-5, 1e-5, 3e-6, 1e-6] {
            let s = MpcSettings {
                tolerance: tol,
                ..base.clone()
            };
            for (set, inp, reference) in [("near", inputs, &d), ("far", &far, &d_far)] {
                let (r, _, fb) = cached_passes(&mm, &s, inp);
                println!(
                    "{} ({fb} fallbacks)",
                    r.line(
                        &format!("sweep {name} tol {tol:.0e} {set}"),
                        Some(reference)
                    )
                );
            }
        }
    }

    println!("{}", goal("(a) clarabel", &a, &d));
    println!("{}", goal("(e) structured", &e, &d));
    println!("{}", goal("far (e) structured", &e_far, &d_far));
}
