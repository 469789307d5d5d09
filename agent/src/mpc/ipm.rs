//! A primal-dual interior-point method for the MPC's QP (Mehrotra's predictor-corrector, as in
//! Wright, "Primal-Dual Interior-Point Methods", 1997, ch. 10, and CVXOPT's `coneqp` for the
//! nonnegative orthant), with the Newton systems solved stage-wise by [`super::riccati`].
//!
//! min ½ zᵀPz + qᵀz s.t. E z = e (eq. 19), G z + s = h, s ≥ 0 (eq. 20, 21). Eliminating s and
//! the inequality multipliers λ leaves (P + Gᵀ W G) Δz + Eᵀ Δy = g, E Δz = r with W = Λ S⁻¹.

use super::problem::{Layout, QpData};
use super::riccati::Factor;
use super::stage_qp::{Slot, StageQp, Vv, NU, NX};
use nalgebra::{DVector, SVector};

/// Fraction of the largest feasible step taken.
const STEP_FRACTION: f64 = 0.99;

/// The outcome of one solve.
#[derive(Debug, Clone, PartialEq)]
pub struct IpmResult {
    /// The primal solution in the QP's variable order.
    pub z: Vec<f64>,
    /// Iterations run.
    pub iterations: u32,
    /// Whether the residuals and the gap met the tolerance.
    pub converged: bool,
}

/// The structured QP with its constraint triplets split into equalities and inequalities.
struct Problem<'a> {
    qp: &'a StageQp,
    eq: Vec<(usize, usize, f64)>,
    ineq: Vec<(usize, usize, f64)>,
    used: Vec<[bool; NU]>,
}

impl Problem<'_> {
    fn e_times(&self, z: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for &(r, c, v) in &self.eq {
            out[r] += v * z[c];
        }
    }

    fn g_times(&self, z: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for &(r, c, v) in &self.ineq {
            out[r] += v * z[c];
        }
    }

    /// out += Eᵀ y + Gᵀ λ.
    fn add_transposed(&self, y: &[f64], lam: &[f64], out: &mut [f64]) {
        for &(r, c, v) in &self.eq {
            out[c] += v * y[r];
        }
        for &(r, c, v) in &self.ineq {
            out[c] += v * lam[r];
        }
    }

    /// Solves H Δz + Eᵀ Δy = g, E Δz = r with the factorization; returns (Δz, Δy).
    fn solve(&self, f: &Factor, g: &[f64], r: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let qp = self.qp;
        let mut g_stage = vec![Vv::zeros(); qp.n_y + 1];
        let mut g_l = DVector::zeros(qp.n_l);
        for (v, &gv) in g.iter().enumerate() {
            match qp.slots[v] {
                Slot::Stage { k, i } => g_stage[k][i] = gv,
                Slot::Foothold(j) => g_l[j] = gv,
            }
        }
        let r_stage: Vec<SVector<f64, NX>> = (0..qp.n_y)
            .map(|k| SVector::from_column_slice(&r[NX * k..NX * (k + 1)]))
            .collect();
        let step = f.solve(qp, &g_stage, &g_l, &r_stage);
        let dz = qp
            .slots
            .iter()
            .map(|s| match *s {
                Slot::Stage { k, i } => step.v[k][i],
                Slot::Foothold(j) => step.l[j],
            })
            .collect();
        let dy = step.y.iter().flat_map(|y| y.iter().copied()).collect();
        (dz, dy)
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The largest α with v + α dv ≥ 0 (infinite if dv ≥ 0).
fn max_step(v: &[f64], dv: &[f64]) -> f64 {
    v.iter()
        .zip(dv)
        .filter(|(_, d)| **d < 0.0)
        .fold(f64::INFINITY, |a, (x, d)| a.min(-x / d))
}

/// Solves the QP of `layout` and `data` (`qp` its stage form) to `tol` in at most `max_iter`
/// iterations. None: a Newton system could not be factored.
pub fn solve(
    layout: &Layout,
    data: &QpData,
    qp: &StageQp,
    tol: f64,
    max_iter: u32,
) -> Option<IpmResult> {
    let (n, n_eq, m) = (layout.n_vars, layout.n_eq, layout.n_ineq);
    let (eq, ineq): (Vec<_>, Vec<_>) = data.a.iter().partition(|t| t.0 < n_eq);
    let ineq = ineq.into_iter().map(|(r, c, v)| (r - n_eq, c, v)).collect();
    let used = (0..layout.n_y)
        .map(|k| {
            let mut u = [false; NU];
            for leg in 0..4 {
                if layout.force_var[k][leg].is_some() {
                    u[3 * leg..3 * leg + 3].fill(true);
                }
            }
            u[NU - 1] = layout.slack_var[k].is_some();
            u
        })
        .collect();
    let pr = Problem { qp, eq, ineq, used };
    let (e, h) = data.b.split_at(n_eq);
    let q = &data.q;
    let p = &data.p_diag;

    // Start (CVXOPT): the least-squares point of W = I, s and λ shifted into the interior.
    let mut f = Factor::new(qp);
    if !f.factor(qp, &vec![1.0; m], &pr.used) {
        return None;
    }
    let mut g = q.iter().map(|v| -v).collect::<Vec<_>>();
    for &(r, c, v) in &pr.ineq {
        g[c] += v * h[r];
    }
    let (mut z, mut y) = pr.solve(&f, &g, e);
    let mut s = vec![0.0; m];
    pr.g_times(&z, &mut s);
    s.iter_mut().zip(h).for_each(|(s, h)| *s = h - *s);
    let mut lam: Vec<f64> = s.iter().map(|v| -v).collect();
    for v in [&mut s, &mut lam] {
        let low = v.iter().copied().fold(f64::INFINITY, f64::min);
        if low <= 0.0 {
            v.iter_mut().for_each(|x| *x += 1.0 - low);
        }
    }

    let (q_norm, e_norm, h_norm) = (inf_norm(q), inf_norm(e), inf_norm(h));
    let mut r_d = vec![0.0; n];
    let mut r_e = vec![0.0; n_eq];
    let mut r_i = vec![0.0; m];
    let mut gdz = vec![0.0; m];
    for it in 0..=max_iter {
        // Residuals.
        for i in 0..n {
            r_d[i] = p[i] * z[i] + q[i];
        }
        pr.add_transposed(&y, &lam, &mut r_d);
        pr.e_times(&z, &mut r_e);
        r_e.iter_mut().zip(e).for_each(|(r, e)| *r -= e);
        pr.g_times(&z, &mut r_i);
        for i in 0..m {
            r_i[i] += s[i] - h[i];
        }
        let gap: f64 = s.iter().zip(&lam).map(|(a, b)| a * b).sum();
        let pobj: f64 = (0..n).map(|i| (0.5 * p[i] * z[i] + q[i]) * z[i]).sum();
        if inf_norm(&r_e) <= tol * (1.0 + e_norm)
            && inf_norm(&r_i) <= tol * (1.0 + h_norm)
            && inf_norm(&r_d) <= tol * (1.0 + q_norm)
            && (gap <= tol || gap <= tol * pobj.abs())
        {
            return Some(IpmResult {
                z,
                iterations: it,
                converged: true,
            });
        }
        if it == max_iter || !gap.is_finite() {
            break;
        }
        let mu = gap / m as f64;
        let w: Vec<f64> = lam.iter().zip(&s).map(|(l, s)| l / s).collect();
        if !f.factor(qp, &w, &pr.used) {
            return None;
        }
        let neg_re: Vec<f64> = r_e.iter().map(|v| -v).collect();
        // One Newton direction for the complementarity target r_c.
        let direction = |r_c: &[f64], gdz: &mut Vec<f64>| {
            let t: Vec<f64> = (0..m).map(|i| (lam[i] * r_i[i] - r_c[i]) / s[i]).collect();
            let mut g: Vec<f64> = r_d.iter().map(|v| -v).collect();
            for &(r, c, v) in &pr.ineq {
                g[c] -= v * t[r];
            }
            let (dz, dy) = pr.solve(&f, &g, &neg_re);
            pr.g_times(&dz, gdz);
            let ds: Vec<f64> = (0..m).map(|i| -r_i[i] - gdz[i]).collect();
            let dl: Vec<f64> = (0..m).map(|i| -(r_c[i] + lam[i] * ds[i]) / s[i]).collect();
            (dz, dy, ds, dl)
        };
        // Predictor (affine scaling).
        let rc: Vec<f64> = s.iter().zip(&lam).map(|(a, b)| a * b).collect();
        let (_, _, ds, dl) = direction(&rc, &mut gdz);
        let alpha = max_step(&s, &ds).min(max_step(&lam, &dl)).min(1.0);
        let mu_aff: f64 = (0..m)
            .map(|i| (s[i] + alpha * ds[i]) * (lam[i] + alpha * dl[i]))
            .sum::<f64>()
            / m as f64;
        let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
        // Corrector: centring plus the second-order term.
        let rc: Vec<f64> = (0..m)
            .map(|i| s[i] * lam[i] + ds[i] * dl[i] - sigma * mu)
            .collect();
        let (dz, dy, ds, dl) = direction(&rc, &mut gdz);
        let alpha = (STEP_FRACTION * max_step(&s, &ds).min(max_step(&lam, &dl))).min(1.0);
        for i in 0..n {
            z[i] += alpha * dz[i];
        }
        for i in 0..n_eq {
            y[i] += alpha * dy[i];
        }
        for i in 0..m {
            s[i] += alpha * ds[i];
            lam[i] += alpha * dl[i];
        }
    }
    Some(IpmResult {
        z,
        iterations: max_iter,
        converged: false,
    })
}
