//! Variable layout and QP assembly for one contact pattern.
//!
//! Clarabel's form: minimize ½ zᵀPz + qᵀz subject to A z + s = b, s ∈ K, with the zero cone for
//! the dynamics (eq. 19) and the nonnegative cone for eq. (20) and (21). Every entry that the
//! pattern makes structurally non-zero is always emitted (even when its value happens to be 0),
//! in the same order, so a solver built once per pattern can be refreshed with `update_A`.

use super::{BaseState, MpcInput, MpcModel, MpcSettings};
use crate::geometry::{rot_x, rot_y, rot_z, GRAVITY_M_S2};
use nalgebra::{Matrix3, Vector2, Vector3};
use pacc_protocol::robot::leg_sign_y;

/// Polygon order of the legs, counter-clockwise seen from above: FL, RL, RR, FR.
pub const CCW_LEGS: [usize; 4] = [0, 2, 3, 1];

/// One touch-down inside the horizon: its (x, y) is a variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landing {
    /// The leg.
    pub leg: usize,
    /// First stage in stance after the swing.
    pub stage: usize,
    /// Index of its x variable (y follows).
    pub var: usize,
}

/// Where everything of one contact pattern sits in the QP.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Horizon.
    pub n_y: usize,
    /// Contact flags per stage.
    pub contacts: Vec<[bool; 4]>,
    /// Feet on the ground at stage 0's start.
    pub stance_now: [bool; 4],
    /// First variable of f_{k,i} (3 values) for stance legs.
    pub force_var: Vec<[Option<usize>; 4]>,
    /// ZMP slack variable of stage k, where the ZMP is constrained.
    pub slack_var: Vec<Option<usize>>,
    /// First variable of x_{k+1}.
    pub state_var: Vec<usize>,
    /// Touch-downs inside the horizon.
    pub landings: Vec<Landing>,
    /// For each stage and leg in stance: the landing that placed the foot (None: the foot has
    /// not left the ground since now, its position is data).
    pub foot_landing: Vec<[Option<usize>; 4]>,
    /// Number of variables.
    pub n_vars: usize,
    /// Number of equality rows (first in A).
    pub n_eq: usize,
    /// Number of inequality rows.
    pub n_ineq: usize,
    /// Whether the forces of the feet on the ground now carry joint torque rows.
    pub torque_limits: bool,
}

/// The world axis (0: x, 1: y) nearest to the trunk's lateral direction at heading `yaw`, and
/// the sign of `leg`'s outward direction along it (legs FL, FR, RL, RR).
pub(crate) fn lateral_axis(yaw: f64, leg: usize) -> (usize, f64) {
    let side = leg_sign_y(leg);
    // The left of the heading is (−sin ψ, cos ψ).
    let (s, c) = yaw.sin_cos();
    let out = [-s * side, c * side];
    if out[0].abs() > out[1].abs() {
        (0, out[0].signum())
    } else {
        (1, out[1].signum())
    }
}

impl Layout {
    /// The layout of a contact plan.
    pub fn new(contacts: &[[bool; 4]], stance_now: [bool; 4], settings: &MpcSettings) -> Self {
        let zmp_enabled = settings.zmp_enabled;
        let n_y = contacts.len();
        let mut n = 0;
        let mut force_var = Vec::with_capacity(n_y);
        let mut slack_var = Vec::with_capacity(n_y);
        let mut state_var = Vec::with_capacity(n_y);
        let mut n_ineq = 0;
        for c in contacts {
            let mut f = [None; 4];
            for leg in 0..4 {
                if c[leg] {
                    f[leg] = Some(n);
                    n += 3;
                    n_ineq += 6;
                }
            }
            force_var.push(f);
            let stance = c.iter().filter(|s| **s).count();
            if zmp_enabled && stance >= 3 {
                slack_var.push(Some(n));
                n += 1;
                n_ineq += stance + 1;
            } else {
                slack_var.push(None);
            }
            state_var.push(n);
            n += 12;
        }
        let mut landings = Vec::new();
        let mut foot_landing = vec![[None; 4]; n_y];
        for leg in 0..4 {
            let mut prev = stance_now[leg];
            let mut current: Option<usize> = None;
            for k in 0..n_y {
                let now = contacts[k][leg];
                if now && !prev {
                    landings.push(Landing {
                        leg,
                        stage: k,
                        var: n,
                    });
                    n += 2;
                    current = Some(landings.len() - 1);
                }
                if now {
                    foot_landing[k][leg] = current;
                }
                prev = now;
            }
        }
        // Foothold box: |ℓ − ℓ_ref| ≤ bound in x and y.
        n_ineq += 4 * landings.len();
        if settings.torque_limits {
            n_ineq += 6 * torque_limited_stages(contacts, stance_now).count();
        }
        if settings.total_normal_force_min_fraction.is_some() {
            n_ineq += contacts
                .iter()
                .filter(|c| min_load_bound_applies(c))
                .count();
        }
        Self {
            n_y,
            contacts: contacts.to_vec(),
            stance_now,
            force_var,
            slack_var,
            state_var,
            landings,
            foot_landing,
            n_vars: n,
            n_eq: 12 * n_y,
            n_ineq,
            torque_limits: settings.torque_limits,
        }
    }

    /// The key identifying this pattern (contacts + stance now).
    pub fn key(contacts: &[[bool; 4]], stance_now: [bool; 4]) -> Vec<u8> {
        let bits = |c: &[bool; 4]| {
            c.iter()
                .enumerate()
                .fold(0u8, |a, (i, b)| a | ((*b as u8) << i))
        };
        let mut k = vec![bits(&stance_now)];
        k.extend(contacts.iter().map(bits));
        k
    }
}

/// The (stage, leg) pairs whose forces are torque-limited: each foot on the ground now, from
/// stage 0 until it lifts (its configuration is known; a foot that lands later is not).
pub fn torque_limited_stages(
    contacts: &[[bool; 4]],
    stance_now: [bool; 4],
) -> impl Iterator<Item = (usize, usize)> + '_ {
    (0..4)
        .filter(move |&leg| stance_now[leg])
        .flat_map(move |leg| {
            contacts
                .iter()
                .take_while(move |c| c[leg])
                .enumerate()
                .map(move |(k, _)| (k, leg))
        })
}

/// Whether a stage with contacts `c` gets the lower bound on its normal forces
/// (`total_normal_force_min_fraction`): at least two feet stand (one foot alone cannot carry
/// the load without tipping the trunk).
fn min_load_bound_applies(c: &[bool; 4]) -> bool {
    c.iter().filter(|s| **s).count() >= 2
}

/// Assembled QP data in triplet form (A) and dense vectors, reused between solves.
#[derive(Debug, Clone, Default)]
pub struct QpData {
    /// A as (row, col, value), always in the same order for a layout.
    pub a: Vec<(usize, usize, f64)>,
    /// b.
    pub b: Vec<f64>,
    /// Diagonal of P.
    pub p_diag: Vec<f64>,
    /// q.
    pub q: Vec<f64>,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// Where stage k's dynamics rows and state columns are.
pub struct StageColumns {
    /// First row of the stage's 12 base-state equations.
    pub row: usize,
    /// First column of x_{k+1}.
    pub next: usize,
    /// First column of x_k (None at k = 0, where x₀ is data moved to b).
    pub prev: Option<usize>,
}

/// What eq. (9)'s base rows need from one solve, whatever the QP layout (the tuned layout here,
/// the naive one in `naive.rs`).
pub struct BaseDynamics<'a> {
    input: &'a MpcInput,
    dt: f64,
    m: f64,
    i_inv: Matrix3<f64>,
    w_eta: Matrix3<f64>,
    x0: [f64; 12],
}

impl<'a> BaseDynamics<'a> {
    /// The rows' data for `input`, `model` and the stage length `dt`.
    pub fn new(input: &'a MpcInput, model: &MpcModel, dt: f64) -> Self {
        Self {
            input,
            dt,
            m: model.mass_kg,
            i_inv: model
                .inertia_b
                .try_inverse()
                .unwrap_or_else(Matrix3::identity),
            w_eta: euler_rate_matrix(&input.x0.theta),
            x0: input.x0.to_array(),
        }
    }

    /// Stage k's rows of eq. (9) that do not depend on how forces and feet are laid out:
    /// x_{k+1} − A x_k with Θ += dt W_η ω and r += dt ṙ, the moment of the nominal total force
    /// (m g over `n_stance` feet) about the linearized CoM, gravity, and the arm disturbance of
    /// eq. (11)–(14) eliminated as d_lin,xy = f⁰ − k̄ (r_k − r⁰), d_ang,z = τ⁰_z − ‖Δ‖² k̄_sy
    /// (ψ_k − ψ⁰). Returns M = dt I⁻¹ Rᵀ, which maps a moment to the ω increment, for the
    /// caller's force and foot columns.
    pub fn rows(
        &self,
        a: &mut Vec<(usize, usize, f64)>,
        b: &mut [f64],
        k: usize,
        at: &StageColumns,
        n_stance: usize,
    ) -> Matrix3<f64> {
        let (input, dt, m, g) = (self.input, self.dt, self.m, GRAVITY_M_S2);
        let row = at.row;
        for i in 0..12 {
            a.push((row + i, at.next + i, 1.0));
        }
        // Coefficients on x_k (moved to b for k = 0).
        let on_xk =
            |a: &mut Vec<(usize, usize, f64)>, b: &mut [f64], r: usize, c: usize, v: f64| match at
                .prev
            {
                Some(xk) => a.push((row + r, xk + c, -v)),
                None => b[row + r] += v * self.x0[c],
            };
        for i in 0..12 {
            on_xk(a, b, i, i, 1.0);
        }
        for i in 0..3 {
            for j in 0..3 {
                on_xk(a, b, i, 6 + j, dt * self.w_eta[(i, j)]); // Θ += dt W ω
            }
            on_xk(a, b, 3 + i, 9 + i, dt); // r += dt ṙ
        }
        let f_total = if n_stance == 0 {
            Vector3::zeros()
        } else {
            Vector3::new(0.0, 0.0, m * g)
        };
        let (roll0, pitch0) = (input.x0.theta.x, input.x0.theta.y);
        let rot = rot_z(input.lin_yaw[k]) * rot_y(pitch0) * rot_x(roll0);
        let mk = dt * self.i_inv * rot.transpose();
        // −(r_k − r̄_k) × F̄: coefficient M S(F̄) on r_k, constant −M S(F̄) r̄.
        let ms_f = mk * skew(&f_total);
        for i in 0..3 {
            for j in 0..3 {
                on_xk(a, b, 6 + i, 3 + j, ms_f[(i, j)]);
            }
        }
        let c_r = -(ms_f * input.lin_r[k]);
        for i in 0..3 {
            b[row + 6 + i] += c_r[i];
        }
        b[row + 11] -= dt * g; // ṙ_z gains dt·g_z, g_z = −9.81
                               // Arm disturbance, eq. (12)/(13): ṙ gains dt·d_lin/m with d_lin,xy = f⁰ − k̄ (r_k − r⁰).
        let d = &input.disturbance;
        for axis in 0..2 {
            on_xk(a, b, 9 + axis, 3 + axis, -dt * d.k_bar_xy[axis] / m);
            b[row + 9 + axis] += dt / m * (d.f0[axis] + d.k_bar_xy[axis] * d.r0[axis]);
        }
        b[row + 11] += dt / m * d.f0.z;
        // ω gains M·d_ang, d_ang,z = τ⁰_z − ‖Δ‖² k̄_sy (ψ_k − ψ⁰).
        let c_psi = d.dist_sq * d.k_bar_xy[1];
        let m_tau = mk * (d.tau0 + Vector3::new(0.0, 0.0, c_psi * d.psi0));
        for i in 0..3 {
            on_xk(a, b, 6 + i, 2, -mk[(i, 2)] * c_psi);
            b[row + 6 + i] += m_tau[i];
        }
        mk
    }
}

/// W_η(Θ): Euler-angle rates from body angular velocity (ZYX), Θ̇ = W_η ω^B (eq. 9).
pub fn euler_rate_matrix(theta: &Vector3<f64>) -> Matrix3<f64> {
    let (sr, cr) = theta.x.sin_cos();
    let (tp, cp) = (theta.y.tan(), theta.y.cos().max(1e-3));
    Matrix3::new(1.0, sr * tp, cr * tp, 0.0, cr, -sr, 0.0, sr / cp, cr / cp)
}

/// Reference position of a stance foot at stage k (its landing's reference or current position).
fn foot_ref_at(layout: &Layout, input: &MpcInput, k: usize, leg: usize) -> Vector3<f64> {
    match layout.foot_landing[k][leg] {
        Some(l) => input.foot_ref[layout.landings[l].stage][leg],
        None => input.feet_now[leg],
    }
}

/// Fills `out` with the QP of `input` for `layout`.
pub fn assemble(
    layout: &Layout,
    input: &MpcInput,
    model: &MpcModel,
    s: &MpcSettings,
    out: &mut QpData,
) {
    let n_y = layout.n_y;
    let dt = s.dt_s;
    let m = model.mass_kg;
    let g = GRAVITY_M_S2;
    out.a.clear();
    out.b.clear();
    out.b.resize(layout.n_eq + layout.n_ineq, 0.0);
    out.p_diag.clear();
    out.p_diag.resize(layout.n_vars, 0.0);
    out.q.clear();
    out.q.resize(layout.n_vars, 0.0);
    let a = &mut out.a;
    let b = &mut out.b;
    let base = BaseDynamics::new(input, model, dt);

    // ---- Dynamics, eq. (9), (10), (19): x_{k+1} − A x_k − B u_k − E ℓ = c_k ----
    for k in 0..n_y {
        let at = StageColumns {
            row: 12 * k,
            next: layout.state_var[k],
            prev: k.checked_sub(1).map(|p| layout.state_var[p]),
        };
        let row = at.row;
        let stance = layout.contacts[k];
        let n_stance = stance.iter().filter(|s| **s).count();
        let f_nom = Vector3::new(0.0, 0.0, m * g / n_stance.max(1) as f64);
        let mk = base.rows(a, b, k, &at, n_stance);
        let r_lin = input.lin_r[k];
        for leg in (0..4).filter(|&l| stance[l]) {
            let fv = layout.force_var[k][leg].expect("stance force");
            let lever = foot_ref_at(layout, input, k, leg) - r_lin;
            let mt = mk * skew(&lever);
            for i in 0..3 {
                for j in 0..3 {
                    a.push((row + 6 + i, fv + j, -mt[(i, j)]));
                }
                a.push((row + 9 + i, fv + i, -dt / m));
            }
            if let Some(l) = layout.foot_landing[k][leg] {
                // (ℓ − ℓ̄) × f̄ = −S(f̄)(ℓ − ℓ̄): coefficient +M S(f̄) on ℓ in the row form.
                let msf = mk * skew(&f_nom);
                let lv = layout.landings[l].var;
                let lref = input.foot_ref[layout.landings[l].stage][leg];
                for i in 0..3 {
                    for j in 0..2 {
                        a.push((row + 6 + i, lv + j, msf[(i, j)]));
                    }
                    b[row + 6 + i] += msf[(i, 0)] * lref.x + msf[(i, 1)] * lref.y;
                }
            }
        }
    }

    // ---- Friction pyramid and force bounds, eq. (20) ----
    let f_max = s.f_max_fraction_of_weight * m * g;
    let mu = model.mu;
    let mut row = layout.n_eq;
    for k in 0..n_y {
        for leg in 0..4 {
            if let Some(fv) = layout.force_var[k][leg] {
                for (axis, sign) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)] {
                    a.push((row, fv + axis, sign));
                    a.push((row, fv + 2, -mu));
                    row += 1;
                }
                a.push((row, fv + 2, -1.0));
                row += 1;
                a.push((row, fv + 2, 1.0));
                b[row] = f_max;
                row += 1;
            }
        }
    }

    // ---- ZMP in the support polygon with slack, eq. (15), (21) ----
    // With m r̈ = Σf + d:  zmp_x = [m g r_x − h Σf_x + (p_ee,z − h) d_x − p_ee,x d_z] / (m g − d_z),
    // d_x = f⁰_x − k̄_x (r_x − r⁰_x): linear in r and f (all arm terms zero in the plain MPC).
    let h = input.zmp_height_m;
    let dist = &input.disturbance;
    let den = m * g - dist.f0.z;
    let lever = dist.p_ee.z - h;
    let zr = [
        (m * g - lever * dist.k_bar_xy[0]) / den,
        (m * g - lever * dist.k_bar_xy[1]) / den,
    ];
    let zc = [
        (lever * (dist.f0.x + dist.k_bar_xy[0] * dist.r0.x) - dist.p_ee.x * dist.f0.z) / den,
        (lever * (dist.f0.y + dist.k_bar_xy[1] * dist.r0.y) - dist.p_ee.y * dist.f0.z) / den,
    ];
    for k in 0..n_y {
        let Some(sv) = layout.slack_var[k] else {
            continue;
        };
        let legs: Vec<usize> = CCW_LEGS
            .iter()
            .copied()
            .filter(|l| layout.contacts[k][*l])
            .collect();
        for e in 0..legs.len() {
            let (la, lb) = (legs[e], legs[(e + 1) % legs.len()]);
            let pa = foot_ref_at(layout, input, k, la);
            let pb = foot_ref_at(layout, input, k, lb);
            let d = Vector2::new(pb.x - pa.x, pb.y - pa.y);
            let nrm = Vector2::new(d.y, -d.x) / d.norm().max(1e-6);
            // n·zmp − n·p_a − ε ≤ −margin
            let mut rhs = -s.zmp_margin_m - (nrm.x * zc[0] + nrm.y * zc[1]);
            match k {
                0 => rhs -= nrm.x * zr[0] * input.x0.r.x + nrm.y * zr[1] * input.x0.r.y,
                _ => {
                    let xv = layout.state_var[k - 1];
                    a.push((row, xv + 3, nrm.x * zr[0]));
                    a.push((row, xv + 4, nrm.y * zr[1]));
                }
            }
            for &leg in &legs {
                let fv = layout.force_var[k][leg].expect("stance force");
                a.push((row, fv, -h / den * nrm.x));
                a.push((row, fv + 1, -h / den * nrm.y));
            }
            // The edge is anchored at its midpoint, so moving either end's foothold moves the
            // edge by half as much (a consistent first-order model of the polygon).
            for (leg, p) in [(la, pa), (lb, pb)] {
                match layout.foot_landing[k][leg] {
                    Some(l) => {
                        let lv = layout.landings[l].var;
                        a.push((row, lv, -0.5 * nrm.x));
                        a.push((row, lv + 1, -0.5 * nrm.y));
                    }
                    None => rhs += 0.5 * (nrm.x * p.x + nrm.y * p.y),
                }
            }
            a.push((row, sv, -1.0));
            b[row] = rhs;
            row += 1;
        }
        a.push((row, sv, -1.0));
        row += 1;
    }
    // ---- Foothold reachability: |ℓ − ℓ_ref| ≤ bound (inwards: ≤ the inward bound) ----
    for l in &layout.landings {
        let r = input.foot_ref[l.stage][l.leg];
        let bound = s.foothold_max_deviation_m;
        let (lat_axis, outward) = lateral_axis(input.lin_yaw[l.stage], l.leg);
        for (axis, refv) in [(0, r.x), (1, r.y)] {
            // Bounds on the moves towards +axis and towards −axis.
            let (mut up, mut down) = (bound, bound);
            if let (Some(inward), true) = (s.foothold_max_inward_m, axis == lat_axis) {
                if outward > 0.0 {
                    down = inward;
                } else {
                    up = inward;
                }
            }
            a.push((row, l.var + axis, 1.0));
            b[row] = refv + up;
            row += 1;
            a.push((row, l.var + axis, -1.0));
            b[row] = -refv + down;
            row += 1;
        }
    }
    // ---- Joint torque limits of the feet on the ground now: |T f| ≤ τ_max ----
    if layout.torque_limits {
        for (k, leg) in torque_limited_stages(&layout.contacts, layout.stance_now) {
            let fv = layout.force_var[k][leg].expect("stance force");
            let t = input.torque_map[leg].unwrap_or_else(Matrix3::zeros);
            for (j, lim) in model.torque_limit_nm.iter().enumerate() {
                for sign in [1.0, -1.0] {
                    for c in 0..3 {
                        a.push((row, fv + c, sign * t[(j, c)]));
                    }
                    b[row] = *lim;
                    row += 1;
                }
            }
        }
    }
    // ---- The stage's load: Σ f_z ≥ c (m g − f⁰_z), eq. (15)'s denominator, on stages with at
    // least two stance feet ----
    if let Some(c) = s.total_normal_force_min_fraction {
        for (k, forces) in layout.force_var.iter().enumerate() {
            if !min_load_bound_applies(&layout.contacts[k]) {
                continue;
            }
            for fv in forces.iter().flatten() {
                a.push((row, fv + 2, -1.0));
            }
            b[row] = -c * den;
            row += 1;
        }
    }
    debug_assert_eq!(row, layout.n_eq + layout.n_ineq);

    // ---- Cost, eq. (17) ----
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
        let xv = layout.state_var[k];
        let xr = input.x_ref[k].to_array();
        for i in 0..12 {
            out.p_diag[xv + i] = 2.0 * w[i];
            out.q[xv + i] = -2.0 * w[i] * xr[i];
        }
        for leg in 0..4 {
            if let Some(fv) = layout.force_var[k][leg] {
                for j in 0..3 {
                    out.p_diag[fv + j] = 2.0 * s.w_force;
                }
            }
        }
        if let Some(sv) = layout.slack_var[k] {
            out.p_diag[sv] = 2.0 * s.w_slack_quadratic;
            out.q[sv] = s.w_slack_linear;
        }
    }
    for l in &layout.landings {
        let r = input.foot_ref[l.stage][l.leg];
        out.p_diag[l.var] = 2.0 * s.w_foothold;
        out.p_diag[l.var + 1] = 2.0 * s.w_foothold;
        out.q[l.var] = -2.0 * s.w_foothold * r.x;
        out.q[l.var + 1] = -2.0 * s.w_foothold * r.y;
    }
}

/// Reads the base states x₁..x_{n_y} out of a solution vector.
pub fn states(layout: &Layout, z: &[f64]) -> Vec<BaseState> {
    layout
        .state_var
        .iter()
        .map(|&v| BaseState::from_slice(&z[v..v + 12]))
        .collect()
}
