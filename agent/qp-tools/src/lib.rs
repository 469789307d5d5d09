//! The NAIVE formulation of the same MPC problem, for comparison with the tuned one of
//! `pacc_agent::mpc::problem` (benchmark `agent/qp-tools/benches/mpc.rs`, dump
//! `pacc-qp-dump --naive`). Not used by the agent. It has no joint torque rows: compare it with `torque_limits` off (the
//! default).
//!
//! Built from the same [`MpcInput`], with the same SRBD linearization, constraints and weights,
//! but with nothing eliminated and ONE sparsity pattern for every contact mode:
//! - per stage k the inputs u_k = [f_k (12 GRFs), v_k (12 foot velocities)] and the full next
//!   state x_{k+1} = [Θ, r, ω^B, ṙ, p_1..p_4] (12 base + 12 foot positions), plus one ZMP slack
//!   ε_k: 49 variables per stage;
//! - eq. (10) p_{k+1} = p_k + dt (1 − δ_{k,i}) v_{k,i} for every foot;
//! - contact enters only through values and bounds: a swing foot's force is held at 0 by
//!   f_z ≤ δ f_max and the pyramid, a stance foot's velocity by |v| ≤ 0;
//! - the foot positions enter the torque rows through the linearization around `foot_ref`:
//!   (p − r) × f ≈ (p̄ − r̄) × f − (r − r̄) × F̄ + (p − p̄) × f̄;
//! - the arm disturbance of [`MpcInput::disturbance`] (zero in the plain MPC) enters the ṙ and
//!   ω rows and the ZMP rows exactly as in problem.rs;
//! - the foothold box |p − p_ref| ≤ `foothold_max_deviation_m` (x, y): four rows per leg and
//!   stage on p_{k+1}, active where k+1 is the landing stage;
//! - four ZMP rows per stage, one per edge of the CCW polygon FL → RL → RR → FR, the row of
//!   edge j starting at leg CCW_LEGS[j]. With three stance feet the row that starts at the swing
//!   foot is inactive and the row that ends at it becomes the diagonal of the support triangle;
//!   with fewer than three (or ZMP disabled) all four are inactive (large right-hand side,
//!   same entries).
//!
//! Where it differs from the tuned QP by modelling (not by accident): a foot touching down at
//! stage 0 sits at its measured position here (p₀ is data) while the tuned QP gives it a
//! foothold variable; swing-foot velocities carry a small cost (1e-4) and a loose bound; the
//! foothold z is a variable weighted like x, y instead of fixed.
//!
//! [`json`] writes one QP and its layouts as JSON, for the dump.

pub mod instances;
pub mod json;

use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{Matrix3, Vector2, Vector3};
use pacc_agent::geometry::GRAVITY_M_S2;
use pacc_agent::mpc::problem::{BaseDynamics, QpData, StageColumns, CCW_LEGS};
use pacc_agent::mpc::solver::{diagonal_csc, triplets_to_csc};
use pacc_agent::mpc::{MpcInput, MpcModel, MpcSettings, MpcStatus};
use std::time::Instant;

/// Weight on each foot-velocity component.
pub const FOOT_VELOCITY_WEIGHT: f64 = 1e-4;
/// Bound on each swing-foot velocity component (loose: never active in a crawl).
pub const SWING_VELOCITY_BOUND_M_S: f64 = 50.0;
/// Right-hand side of an inactive ZMP row.
pub const INACTIVE_ROW_RHS: f64 = 1e3;

/// Variable and row layout of the naive QP (the same for every contact pattern).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NaiveLayout {
    /// Horizon.
    pub n_y: usize,
}

impl NaiveLayout {
    /// Variables per stage: 12 forces, 12 foot velocities, 12 base states, 12 foot positions, 1 slack.
    pub const STAGE_VARS: usize = 49;
    /// Equality rows per stage: 12 base dynamics, 12 foot dynamics.
    pub const STAGE_EQ: usize = 24;
    /// Inequality rows per stage: 4 × 6 friction/force bounds, 12 × 2 velocity bounds, 4 ZMP,
    /// 1 slack ≥ 0, 4 × 4 foothold box.
    pub const STAGE_INEQ: usize = 69;

    /// The layout of a horizon of `n_y` stages.
    pub fn new(n_y: usize) -> Self {
        Self { n_y }
    }
    /// Number of variables n.
    pub fn n_vars(&self) -> usize {
        Self::STAGE_VARS * self.n_y
    }
    /// Number of equality rows (first in A).
    pub fn n_eq(&self) -> usize {
        Self::STAGE_EQ * self.n_y
    }
    /// Number of inequality rows.
    pub fn n_ineq(&self) -> usize {
        Self::STAGE_INEQ * self.n_y
    }
    /// First variable of f_{k,leg} (3 values).
    pub fn force(&self, k: usize, leg: usize) -> usize {
        Self::STAGE_VARS * k + 3 * leg
    }
    /// First variable of v_{k,leg} (3 values).
    pub fn velocity(&self, k: usize, leg: usize) -> usize {
        Self::STAGE_VARS * k + 12 + 3 * leg
    }
    /// First variable of the base state x_{k+1} (12 values).
    pub fn state(&self, k: usize) -> usize {
        Self::STAGE_VARS * k + 24
    }
    /// First variable of the foot position p_{k+1,leg} (3 values).
    pub fn foot(&self, k: usize, leg: usize) -> usize {
        Self::STAGE_VARS * k + 36 + 3 * leg
    }
    /// ZMP slack ε_k.
    pub fn slack(&self, k: usize) -> usize {
        Self::STAGE_VARS * k + 48
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// Whether `leg` touches down at stage `k` (in contact at k, not before).
pub fn lands(input: &MpcInput, k: usize, leg: usize) -> bool {
    let prev = if k == 0 {
        input.stance_now[leg]
    } else {
        input.contacts[k - 1][leg]
    };
    input.contacts[k][leg] && !prev
}

/// Fills `out` with the naive QP of `input` (same conventions as `pacc_agent::mpc::problem::assemble`:
/// A z + s = b, zero cone for the first `n_eq` rows, nonnegative cone for the rest, P diagonal).
pub fn assemble_naive(
    layout: &NaiveLayout,
    input: &MpcInput,
    model: &MpcModel,
    s: &MpcSettings,
    out: &mut QpData,
) {
    let n_y = layout.n_y;
    assert_eq!(input.contacts.len(), n_y, "horizon of the input");
    let dt = s.dt_s;
    let m = model.mass_kg;
    let g = GRAVITY_M_S2;
    out.a.clear();
    out.b.clear();
    out.b.resize(layout.n_eq() + layout.n_ineq(), 0.0);
    out.p_diag.clear();
    out.p_diag.resize(layout.n_vars(), 0.0);
    out.q.clear();
    out.q.resize(layout.n_vars(), 0.0);
    let a = &mut out.a;
    let b = &mut out.b;
    let base = BaseDynamics::new(input, model, dt);

    // ---- Dynamics: base rows as in problem.rs, then the foot rows of eq. (10) ----
    for k in 0..n_y {
        let at = StageColumns {
            row: NaiveLayout::STAGE_EQ * k,
            next: layout.state(k),
            prev: k.checked_sub(1).map(|p| layout.state(p)),
        };
        let row = at.row;
        let xk = at.prev;
        let c = input.contacts[k];
        let n_stance = c.iter().filter(|s| **s).count();
        let f_nom = Vector3::new(0.0, 0.0, m * g / n_stance.max(1) as f64);
        let mk = base.rows(a, b, k, &at, n_stance);
        let r_lin = input.lin_r[k];
        for (leg, &stance) in c.iter().enumerate() {
            let fv = layout.force(k, leg);
            let p_ref = input.foot_ref[k][leg];
            let mt = mk * skew(&(p_ref - r_lin));
            for i in 0..3 {
                for j in 0..3 {
                    a.push((row + 6 + i, fv + j, -mt[(i, j)]));
                }
                a.push((row + 9 + i, fv + i, -dt / m));
            }
            // (p_k − p̄) × f̄ = −S(f̄)(p_k − p̄): +M S(f̄) on p_k in the row form; f̄ is vertical,
            // so only p_x, p_y enter. p₀ is data.
            let f_bar = if stance { f_nom } else { Vector3::zeros() };
            let msf = mk * skew(&f_bar);
            for i in 0..3 {
                for j in 0..2 {
                    match xk {
                        Some(_) => a.push((row + 6 + i, layout.foot(k - 1, leg) + j, msf[(i, j)])),
                        None => b[row + 6 + i] -= msf[(i, j)] * input.feet_now[leg][j],
                    }
                }
                b[row + 6 + i] += msf[(i, 0)] * p_ref.x + msf[(i, 1)] * p_ref.y;
            }
        }
        // p_{k+1} − p_k − dt (1 − δ) v_k = 0
        let vel_coef = |leg: usize| if c[leg] { 0.0 } else { dt };
        for leg in 0..4 {
            for j in 0..3 {
                let r = row + 12 + 3 * leg + j;
                a.push((r, layout.foot(k, leg) + j, 1.0));
                match k {
                    0 => b[r] += input.feet_now[leg][j],
                    _ => a.push((r, layout.foot(k - 1, leg) + j, -1.0)),
                }
                a.push((r, layout.velocity(k, leg) + j, -vel_coef(leg)));
            }
        }
    }

    // ---- Friction pyramid, force bounds, velocity bounds, ZMP ----
    let f_max = s.f_max_fraction_of_weight * m * g;
    let mu = model.mu;
    let h = input.zmp_height_m;
    // ZMP with the arm terms as in problem.rs: zmp = zr ∘ r_xy − (h / den) Σf_xy + zc.
    let dist = &input.disturbance;
    let den = m * g - dist.f0.z;
    let arm_lever = dist.p_ee.z - h;
    let zr = [
        (m * g - arm_lever * dist.k_bar_xy[0]) / den,
        (m * g - arm_lever * dist.k_bar_xy[1]) / den,
    ];
    let zc = [
        (arm_lever * (dist.f0.x + dist.k_bar_xy[0] * dist.r0.x) - dist.p_ee.x * dist.f0.z) / den,
        (arm_lever * (dist.f0.y + dist.k_bar_xy[1] * dist.r0.y) - dist.p_ee.y * dist.f0.z) / den,
    ];
    let mut row = layout.n_eq();
    for k in 0..n_y {
        let c = input.contacts[k];
        for (leg, &stance) in c.iter().enumerate() {
            let fv = layout.force(k, leg);
            for (axis, sign) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)] {
                a.push((row, fv + axis, sign));
                a.push((row, fv + 2, -mu));
                row += 1;
            }
            a.push((row, fv + 2, -1.0));
            row += 1;
            a.push((row, fv + 2, 1.0));
            b[row] = if stance { f_max } else { 0.0 };
            row += 1;
        }
        for (leg, &stance) in c.iter().enumerate() {
            let bound = if stance {
                0.0
            } else {
                SWING_VELOCITY_BOUND_M_S
            };
            for j in 0..3 {
                for sign in [1.0, -1.0] {
                    a.push((row, layout.velocity(k, leg) + j, sign));
                    b[row] = bound;
                    row += 1;
                }
            }
        }
        let stance_ccw: Vec<usize> = CCW_LEGS.iter().copied().filter(|l| c[*l]).collect();
        let stage_active = s.zmp_enabled && stance_ccw.len() >= 3;
        for e in 0..4 {
            let la = CCW_LEGS[e];
            let active = stage_active && c[la];
            let lb = if active {
                let pos = stance_ccw
                    .iter()
                    .position(|l| *l == la)
                    .expect("stance leg");
                stance_ccw[(pos + 1) % stance_ccw.len()]
            } else {
                CCW_LEGS[(e + 1) % 4]
            };
            let (pa, pb) = (input.foot_ref[k][la], input.foot_ref[k][lb]);
            let d = Vector2::new(pb.x - pa.x, pb.y - pa.y);
            let nrm = Vector2::new(d.y, -d.x) / d.norm().max(1e-6);
            // n·zmp − n·p_a − ε ≤ −margin
            let mut rhs = if active {
                -s.zmp_margin_m
            } else {
                INACTIVE_ROW_RHS
            };
            rhs -= nrm.x * zc[0] + nrm.y * zc[1];
            match k {
                0 => rhs -= nrm.x * zr[0] * input.x0.r.x + nrm.y * zr[1] * input.x0.r.y,
                _ => {
                    let xv = layout.state(k - 1);
                    a.push((row, xv + 3, nrm.x * zr[0]));
                    a.push((row, xv + 4, nrm.y * zr[1]));
                }
            }
            for leg in 0..4 {
                let fv = layout.force(k, leg);
                a.push((row, fv, -h / den * nrm.x));
                a.push((row, fv + 1, -h / den * nrm.y));
            }
            // Edge anchored at its midpoint, as in the tuned QP: −½n on both end feet. Every
            // foot gets an entry (zero off the edge) so that the sparsity stays fixed.
            for leg in 0..4 {
                let w = if leg == la || leg == lb { 0.5 } else { 0.0 };
                let w = if la == lb { 2.0 * w } else { w };
                match k {
                    0 => rhs += w * (nrm.x * input.feet_now[leg].x + nrm.y * input.feet_now[leg].y),
                    _ => {
                        let pv = layout.foot(k - 1, leg);
                        a.push((row, pv, -w * nrm.x));
                        a.push((row, pv + 1, -w * nrm.y));
                    }
                }
            }
            a.push((row, layout.slack(k), -1.0));
            b[row] = rhs;
            row += 1;
        }
        a.push((row, layout.slack(k), -1.0));
        row += 1;
        // Foothold reachability |p − p_ref| ≤ bound (x, y) on p_{k+1}, active where stage k+1
        // is the foot's landing stage.
        for leg in 0..4 {
            let landing = k + 1 < n_y && lands(input, k + 1, leg);
            let r = input.foot_ref[(k + 1).min(n_y - 1)][leg];
            let bound = if landing {
                s.foothold_max_deviation_m
            } else {
                INACTIVE_ROW_RHS
            };
            for axis in 0..2 {
                for sign in [1.0, -1.0] {
                    a.push((row, layout.foot(k, leg) + axis, sign));
                    b[row] = sign * r[axis] + bound;
                    row += 1;
                }
            }
        }
    }
    debug_assert_eq!(row, layout.n_eq() + layout.n_ineq());

    // ---- Cost: states, forces, foot velocities, footholds, slack ----
    let w: [f64; 12] = [
        s.w_theta[0],
        s.w_theta[1],
        s.w_theta[2],
        s.w_pos[0],
        s.w_pos[1],
        s.w_pos[2],
        s.w_omega[0],
        s.w_omega[1],
        s.w_omega[2],
        s.w_vel[0],
        s.w_vel[1],
        s.w_vel[2],
    ];
    for k in 0..n_y {
        let xv = layout.state(k);
        let xr = input.x_ref[k].to_array();
        for i in 0..12 {
            out.p_diag[xv + i] = 2.0 * w[i];
            out.q[xv + i] = -2.0 * w[i] * xr[i];
        }
        for leg in 0..4 {
            for j in 0..3 {
                out.p_diag[layout.force(k, leg) + j] = 2.0 * s.w_force;
                out.p_diag[layout.velocity(k, leg) + j] = 2.0 * FOOT_VELOCITY_WEIGHT;
            }
        }
        out.p_diag[layout.slack(k)] = 2.0 * s.w_slack_quadratic;
        out.q[layout.slack(k)] = s.w_slack_linear;
    }
    // Foothold: the foot position at its landing stage k ≥ 1 (p_k, a variable) vs foot_ref.
    for k in 1..n_y {
        for leg in 0..4 {
            if lands(input, k, leg) {
                let pv = layout.foot(k - 1, leg);
                let r = input.foot_ref[k][leg];
                for j in 0..3 {
                    out.p_diag[pv + j] = 2.0 * s.w_foothold;
                    out.q[pv + j] = -2.0 * s.w_foothold * r[j];
                }
            }
        }
    }
}

/// The naive QP of `input`.
pub fn naive_qp(
    input: &MpcInput,
    model: &MpcModel,
    settings: &MpcSettings,
) -> (NaiveLayout, QpData) {
    let layout = NaiveLayout::new(input.contacts.len());
    let mut data = QpData::default();
    assemble_naive(&layout, input, model, settings, &mut data);
    (layout, data)
}

/// Outcome of one naive solve.
#[derive(Debug, Clone, PartialEq)]
pub struct NaiveSolution {
    /// Status.
    pub status: MpcStatus,
    /// GRFs in the world per stage and leg.
    pub forces: Vec<[Vector3<f64>; 4]>,
    /// Foot position at the first touch-down of each leg inside the horizon (stage ≥ 1).
    pub footholds: [Option<Vector3<f64>>; 4],
    /// Solver iterations.
    pub iterations: u32,
    /// Wall time: assembly + solver setup + solve.
    pub solve_time_s: f64,
}

impl NaiveSolution {
    /// The first-stage forces (the ones the robot applies).
    pub fn first_stage_forces(&self) -> [Vector3<f64>; 4] {
        self.forces
            .first()
            .copied()
            .unwrap_or([Vector3::zeros(); 4])
    }
}

/// Assembles the naive QP of `input` and solves it with a new clarabel solver set up with
/// `clarabel`.
pub fn solve_naive(
    input: &MpcInput,
    model: &MpcModel,
    settings: &MpcSettings,
    clarabel: DefaultSettings<f64>,
) -> NaiveSolution {
    let start = Instant::now();
    let (layout, data) = naive_qp(input, model, settings);
    let n_y = layout.n_y;
    let (a, _) = triplets_to_csc(layout.n_eq() + layout.n_ineq(), layout.n_vars(), &data.a);
    let p = diagonal_csc(&data.p_diag);
    let cones = [
        SupportedConeT::ZeroConeT(layout.n_eq()),
        SupportedConeT::NonnegativeConeT(layout.n_ineq()),
    ];
    let mut solver = match DefaultSolver::new(&p, &data.q, &a, &data.b, &cones, clarabel) {
        Ok(s) => s,
        Err(_) => {
            return NaiveSolution {
                status: MpcStatus::Failed,
                forces: vec![[Vector3::zeros(); 4]; n_y],
                footholds: [None; 4],
                iterations: 0,
                solve_time_s: start.elapsed().as_secs_f64(),
            }
        }
    };
    solver.solve();
    let sol = &solver.solution;
    let status = match sol.status {
        SolverStatus::Solved => MpcStatus::Solved,
        SolverStatus::AlmostSolved => MpcStatus::AlmostSolved,
        _ => MpcStatus::Failed,
    };
    let z = &sol.x;
    let v3 = |i: usize| Vector3::new(z[i], z[i + 1], z[i + 2]);
    let forces = (0..n_y)
        .map(|k| std::array::from_fn(|leg| v3(layout.force(k, leg))))
        .collect();
    let footholds = std::array::from_fn(|leg| {
        (1..n_y)
            .find(|&k| lands(input, k, leg))
            .map(|k| v3(layout.foot(k - 1, leg)))
    });
    NaiveSolution {
        status,
        forces,
        footholds,
        iterations: sol.iterations,
        solve_time_s: start.elapsed().as_secs_f64(),
    }
}
