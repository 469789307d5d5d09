//! MPC solve time on realistic instances (issue 2/4), without MuJoCo.
//!
//! A toy closed loop records the instances: a standing Aliengo + PACC arm commanded to crawl at
//! 0.2 m/s; every 10 ms `Locomotion::mpc_input` builds the problem from the current state, the
//! tuned `Mpc` (as in the agent) solves it, and the single rigid body is integrated 10 ms ahead
//! (explicit Euler, 1 ms steps) under the plan's first-stage forces, picked per leg as
//! `Locomotion::torques` does. Stance feet stay put; a swinging foot moves linearly from its
//! lift-off point to the plan's foothold (or the reference) and lands there.
//!
//! Then, on the recorded instances, one line per result:
//! - (a) the tuned solver, one cached solver per contact pattern (cache warmed once);
//! - (a') the same with the joint torque rows of the stance feet (`mpc.torque_limits`);
//! - (b) the tuned formulation with a new solver each solve;
//! - (c) the naive formulation (`pacc_qp_tools`) with clarabel's default settings (verbose off);
//! - (c') the naive formulation with the tuned clarabel settings, to separate formulation from settings;
//! - (d) the reference: the tuned formulation solved to 1e-8 (200 iterations allowed).
//!
//! Force differences are per instance the largest |f₀,leg − f₀,leg(d)| (Euclidean, N) over
//! the four legs, then the median and the maximum over the instances.
//!
//! `cargo bench -p pacc-qp-tools --bench mpc`

use clarabel::solver::DefaultSettings;
use nalgebra::{Matrix3, Vector3};
use pacc_agent::estimator::standing_estimate;
use pacc_agent::estimator::Estimate;
use pacc_agent::gait::{Gait, LegPhase};
use pacc_agent::geometry::{rot_x, rot_y, rot_z, GRAVITY_M_S2};
use pacc_agent::locomotion::{GaitKind, Locomotion, WalkSettings};
use pacc_agent::model::BodyModel;
use pacc_agent::mpc::problem::{euler_rate_matrix, Layout};
use pacc_agent::mpc::solver::{clarabel_settings, Mpc};
use pacc_agent::mpc::{MpcInput, MpcModel, MpcPlan, MpcSettings, MpcStatus};
use pacc_protocol::controller::MpcKind;
use pacc_protocol::robot::{ArmDescription, RobotDescription};
use pacc_protocol::scenario::ArmMount;
use pacc_qp_tools::{solve_naive, NaiveLayout};
use std::collections::HashSet;
use std::time::Instant;

/// The MPC runs every 10 ms (5 control ticks of 2 ms).
const SOLVE_PERIOD_S: f64 = 0.01;
/// Integration step of the toy rigid body.
const SIM_DT_S: f64 = 0.001;
/// Recorded time: the gait starts 0.5 s in, so 5 s of crawl (2.5 cycles).
const DURATION_S: f64 = 5.5;
/// Commanded forward speed.
const VX_M_S: f64 = 0.2;
/// Timed passes over the instances for the cached solver.
const CACHED_PASSES: usize = 3;

/// Single-rigid-body state.
#[derive(Debug, Clone, Copy)]
struct Body {
    theta: Vector3<f64>,
    r: Vector3<f64>,
    omega_b: Vector3<f64>,
    v: Vector3<f64>,
}

fn rotation(theta: &Vector3<f64>) -> Matrix3<f64> {
    rot_z(theta.z) * rot_y(theta.y) * rot_x(theta.x)
}

/// One explicit Euler step of the rigid body under `forces` at `feet` (world frame).
fn integrate(
    x: &mut Body,
    feet: &[Vector3<f64>; 4],
    forces: &[Vector3<f64>; 4],
    model: &MpcModel,
    dt: f64,
) {
    let rot = rotation(&x.theta);
    let mut f_sum = Vector3::zeros();
    let mut tau = Vector3::zeros();
    for (p, f) in feet.iter().zip(forces) {
        f_sum += f;
        tau += (p - x.r).cross(f);
    }
    let acc = f_sum / model.mass_kg + Vector3::new(0.0, 0.0, -GRAVITY_M_S2);
    let i = model.inertia_b;
    let i_inv = i.try_inverse().expect("inertia");
    let omega_dot = i_inv * (rot.transpose() * tau - x.omega_b.cross(&(i * x.omega_b)));
    let theta_dot = euler_rate_matrix(&x.theta) * x.omega_b;
    x.theta += dt * theta_dot;
    x.r += dt * x.v;
    x.v += dt * acc;
    x.omega_b += dt * omega_dot;
}

/// The estimate consistent with the rigid body and the feet (joints stay at home: `mpc_input`
/// only reads feet_w, com, rpy, omega_b and com_vel).
fn estimate(
    model: &BodyModel,
    home: &Estimate,
    x: &Body,
    feet: &[Vector3<f64>; 4],
    contact: [bool; 4],
    t: f64,
) -> Estimate {
    let rot = rotation(&x.theta);
    let base_pos = x.r - rot * model.com_offset_b;
    Estimate {
        t_s: t,
        rot,
        rpy: x.theta,
        omega_b: x.omega_b,
        base_pos,
        base_vel: x.v - rot * x.omega_b.cross(&model.com_offset_b),
        com: x.r,
        com_vel: x.v,
        q: home.q,
        dq: [[0.0; 3]; 4],
        feet_b: feet.map(|p| rot.transpose() * (p - base_pos)),
        jac: home.jac,
        feet_w: *feet,
        contact,
        // The MPC does not read the foot force sensors.
        foot_force_w: [Vector3::zeros(); 4],
    }
}

/// Stage of the first touch-down of `leg` inside the horizon.
fn landing_stage(input: &MpcInput, leg: usize) -> Option<usize> {
    (0..input.contacts.len()).find(|&k| {
        let prev = if k == 0 {
            input.stance_now[leg]
        } else {
            input.contacts[k - 1][leg]
        };
        input.contacts[k][leg] && !prev
    })
}

struct Recording {
    inputs: Vec<MpcInput>,
    failed: usize,
    com_start: Vector3<f64>,
    com_end: Vector3<f64>,
    z_range: (f64, f64),
    max_roll_pitch: (f64, f64),
    max_slack: f64,
}

/// Runs the toy closed loop and returns the MPC instances it solved.
fn record(robot: &RobotDescription, model: &BodyModel, settings: &WalkSettings) -> Recording {
    let mut loco = Locomotion::new(model.clone(), settings.clone(), MpcKind::Plain);
    let mm = loco.mpc_model();
    let mut mpc = Mpc::new(mm.clone(), settings.mpc.clone());
    let gait = match settings.gait {
        GaitKind::Crawl => Gait::crawl(),
        GaitKind::Trot => Gait::trot(),
    };
    let dt_mpc = settings.mpc.dt_s;
    // The controller's clock starts at the first mpc_input call (t = 0); the gait gait_start_s later.
    let t_gait0 = settings.gait_start_s;
    let home = standing_estimate(robot, model, 0.0);
    let mut x = Body {
        theta: home.rpy,
        r: home.com,
        omega_b: Vector3::zeros(),
        v: Vector3::zeros(),
    };
    let mut feet = home.feet_w;
    let mut lift_off = feet;
    let mut target = feet;
    let mut stance = [true; 4];
    let mut plan: Option<(f64, MpcPlan)> = None;
    let mut rec = Recording {
        inputs: Vec::new(),
        failed: 0,
        com_start: x.r,
        com_end: x.r,
        z_range: (x.r.z, x.r.z),
        max_roll_pitch: (0.0, 0.0),
        max_slack: 0.0,
    };
    let n_solves = (DURATION_S / SOLVE_PERIOD_S).round() as usize;
    let n_sub = (SOLVE_PERIOD_S / SIM_DT_S).round() as usize;
    for step in 0..n_solves {
        let t = step as f64 * SOLVE_PERIOD_S;
        let est = estimate(model, &home, &x, &feet, stance, t);
        let input = loco.mpc_input(&est, t, [VX_M_S, 0.0, 0.0], None);
        let p = mpc.solve(&input);
        if p.status == MpcStatus::Failed {
            rec.failed += 1; // keep flying the previous plan, as the agent does
        } else {
            rec.max_slack = p.zmp_slack.iter().copied().fold(rec.max_slack, f64::max);
            plan = Some((t, p));
        }
        for (leg, tgt) in target.iter_mut().enumerate() {
            if let Some(k) = landing_stage(&input, leg) {
                let fh = plan.as_ref().and_then(|(_, p)| p.footholds[leg]);
                *tgt = fh.unwrap_or(input.foot_ref[k][leg]);
            }
        }
        rec.inputs.push(input);
        for s in 0..n_sub {
            let ts = t + s as f64 * SIM_DT_S;
            let tg = ts - t_gait0;
            for leg in 0..4 {
                let phase = gait.leg_phase(leg, tg);
                let now = matches!(phase, LegPhase::Stance { .. });
                if stance[leg] && !now {
                    lift_off[leg] = feet[leg];
                }
                if !stance[leg] && now {
                    feet[leg] = Vector3::new(target[leg].x, target[leg].y, lift_off[leg].z);
                }
                if let LegPhase::Swing { progress, .. } = phase {
                    let xy =
                        lift_off[leg].xy() + progress * (target[leg].xy() - lift_off[leg].xy());
                    let z = lift_off[leg].z
                        + 4.0 * settings.swing_height_m * progress * (1.0 - progress);
                    feet[leg] = Vector3::new(xy.x, xy.y, z);
                }
                stance[leg] = now;
            }
            let n_stance = stance.iter().filter(|s| **s).count().max(1) as f64;
            let forces: [Vector3<f64>; 4] = std::array::from_fn(|leg| {
                if !stance[leg] {
                    return Vector3::zeros();
                }
                let nominal = Vector3::new(0.0, 0.0, mm.mass_kg * GRAVITY_M_S2 / n_stance);
                plan.as_ref()
                    .and_then(|(tp, p)| {
                        let j = (((ts - tp) / dt_mpc).floor().max(0.0) as usize)
                            .min(p.forces.len() - 1);
                        (j..p.forces.len().min(j + 2))
                            .find(|&j| p.contacts[j][leg])
                            .map(|j| p.forces[j][leg])
                    })
                    .unwrap_or(nominal)
            });
            integrate(&mut x, &feet, &forces, &mm, SIM_DT_S);
        }
        rec.com_end = x.r;
        rec.z_range = (rec.z_range.0.min(x.r.z), rec.z_range.1.max(x.r.z));
        rec.max_roll_pitch = (
            rec.max_roll_pitch.0.max(x.theta.x.abs()),
            rec.max_roll_pitch.1.max(x.theta.y.abs()),
        );
    }
    rec
}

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

/// The agent's cached solver with `settings`: the per-pattern cache warmed once, then
/// `CACHED_PASSES` timed passes over `inputs` (forces kept from the first). Returns the run and
/// the number of solvers built, which the timed passes must not change.
fn cached_passes(mm: &MpcModel, settings: &MpcSettings, inputs: &[MpcInput]) -> (Run, u64) {
    let mut cached = Mpc::new(mm.clone(), settings.clone());
    for inp in inputs {
        cached.solve(inp);
    }
    let builds = cached.builds;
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
    (run, builds)
}

fn main() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
    let settings = WalkSettings::default();
    let s_mpc = settings.mpc.clone();
    let mm = Locomotion::new(model.clone(), settings.clone(), MpcKind::Plain).mpc_model();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("mpc bench: horizon {} × {} s, crawl at {VX_M_S} m/s, one thread; load average at start: {}", s_mpc.horizon, s_mpc.dt_s, load.trim());

    let start = Instant::now();
    let rec = record(&robot, &model, &settings);
    let inputs = &rec.inputs;
    let patterns: HashSet<Vec<u8>> = inputs
        .iter()
        .map(|i| Layout::key(&i.contacts, i.stance_now))
        .collect();
    println!(
        "closed loop: {} instances over {DURATION_S} s ({:.1} s of gait), {} contact patterns, {} failed solves; CoM x {:.3} -> {:.3} m (y {:.3}), z in [{:.3}, {:.3}] m, max |roll| {:.4} |pitch| {:.4} rad, max ZMP slack {:.2e} m ({:.1} s)",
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
        start.elapsed().as_secs_f64()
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

    // (d) reference first: the tuned formulation solved tight, a new solver each time.
    let tight = MpcSettings {
        tolerance: 1e-8,
        max_iterations: 200,
        ..s_mpc.clone()
    };
    let mut d = Run::new();
    for inp in inputs {
        let mut m = Mpc::new(mm.clone(), tight.clone());
        let t = Instant::now();
        let p = m.solve(inp);
        d.times_s.push(t.elapsed().as_secs_f64());
        d.iterations.push(p.iterations as f64);
        d.forces.push(p.forces[0]);
        d.statuses.push(p.status);
    }

    // (a) the agent's solver: warm the per-pattern cache once, then time passes over the instances.
    let (a, builds) = cached_passes(&mm, &s_mpc, inputs);

    // (a') the same with the joint torque rows (`torque_limits`).
    let with_torques = MpcSettings {
        torque_limits: true,
        ..s_mpc.clone()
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
    let (at, _) = cached_passes(&mm, &with_torques, inputs);

    // (b) the tuned formulation, a new solver each solve.
    let mut b = Run::new();
    for inp in inputs {
        let mut m = Mpc::new(mm.clone(), s_mpc.clone());
        let t = Instant::now();
        let p = m.solve(inp);
        b.times_s.push(t.elapsed().as_secs_f64());
        b.iterations.push(p.iterations as f64);
        b.forces.push(p.forces[0]);
        b.statuses.push(p.status);
    }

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

    println!(
        "{} (cache warmed once: {builds} solvers, {CACHED_PASSES} timed passes)",
        a.line("(a)  tuned, cached solver per pattern (agent)", Some(&d))
    );
    println!(
        "{} (m median {:.0} with the torque rows)",
        at.line("(a') tuned, cached, joint torque rows", Some(&d)),
        quantile(&torque_rows, 0.5)
    );
    println!("{}", b.line("(b)  tuned, new solver each solve", Some(&d)));
    println!("{}", c.line("(c)  naive, clarabel defaults", Some(&d)));
    println!(
        "{}",
        c2.line("(c') naive, tuned clarabel settings", Some(&d))
    );
    println!(
        "{}",
        d.line("(d)  reference: tuned, tol 1e-8, new solver", None)
    );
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
    let ta = sorted(&a.times_s);
    let da = sorted(
        &a.forces
            .iter()
            .zip(&d.forces)
            .map(|(x, y)| force_diff(x, y))
            .collect::<Vec<_>>(),
    );
    println!(
        "goal (median <= 1 ms, p99 <= 2 ms, |f0 - f0(d)| <= 1 N) for (a): median {:.3} ms {}, p99 {:.3} ms {}, max force diff {:.3} N {}",
        1e3 * quantile(&ta, 0.5),
        if quantile(&ta, 0.5) <= 1e-3 { "met" } else { "NOT met" },
        1e3 * quantile(&ta, 0.99),
        if quantile(&ta, 0.99) <= 2e-3 { "met" } else { "NOT met" },
        da[da.len() - 1],
        if da[da.len() - 1] <= 1.0 { "met" } else { "NOT met" }
    );
}
