//! The Newton system of the interior-point method ([`super::ipm`]) solved stage by stage with a
//! Riccati recursion over the horizon, the method of HPIPM (Frison & Diehl, "HPIPM: a
//! high-performance quadratic programming framework for model predictive control", 2020) and
//! of Rao, Wright & Rawlings ("Application of interior-point methods to model predictive
//! control", 1998).
//!
//! The QP of [`super::problem`] is an optimal-control problem: stage k holds v_k = (x_k, u_k)
//! with u_k the stance forces and the ZMP slack (eq. 19: x_{k+1} = A_k x_k + B_k u_k + E_k ℓ + c_k),
//! and every inequality row of eq. (20)/(21) touches one stage only. The footholds ℓ are shared
//! by the stages after their touch-down; they are eliminated by a Schur complement: the OCP's
//! solution is affine in ℓ, so one factorization, 1 + n_ℓ back-substitutions and an
//! n_ℓ × n_ℓ Cholesky solve the whole KKT system exactly.

use super::problem::{Layout, QpData};
use nalgebra::{
    Cholesky, Const, DMatrix, DVector, Dim, Dyn, Matrix, OMatrix, SMatrix, SVector, StorageMut,
};

/// Base state size.
pub const NX: usize = 12;
/// Stage input slots: 4 legs × 3 force components, then the ZMP slack.
pub const NU: usize = 13;
/// Stage vector v_k = (x_k, u_k).
pub const NV: usize = NX + NU;

type M12 = SMatrix<f64, NX, NX>;
type M12x13 = SMatrix<f64, NX, NU>;
type M13x12 = SMatrix<f64, NU, NX>;
type M13 = SMatrix<f64, NU, NU>;
type Mv = SMatrix<f64, NV, NV>;
type Mb = SMatrix<f64, NB, NU>;
/// Rows of x that the inputs move in one step (ω, ṙ).
const NB: usize = 6;
type V12 = SVector<f64, NX>;
type V13 = SVector<f64, NU>;
/// One stage's vector (x_k, u_k).
pub type Vv = SVector<f64, NV>;

/// Where a QP variable sits in the stage structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// Slot `i` of v_k (0..12: x_k, 12..25: u_k).
    Stage {
        /// The stage.
        k: usize,
        /// The slot.
        i: usize,
    },
    /// Foothold coordinate j.
    Foothold(usize),
}

/// Why a QP does not have the stage structure (a layout this solver does not know).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NotStaged(pub String);

/// One inequality row: its stage (None: footholds only) and its entries.
#[derive(Debug, Clone)]
struct Row {
    stage: Option<usize>,
    stage_entries: Vec<(usize, f64)>,
    foothold_entries: Vec<(usize, f64)>,
}

/// The QP of one solve in stage form.
#[derive(Debug, Clone)]
pub struct StageQp {
    /// Horizon N.
    pub n_y: usize,
    /// Number of foothold coordinates n_ℓ.
    pub n_l: usize,
    /// Slot of each QP variable.
    pub slots: Vec<Slot>,
    /// A_k − I as (row, column, value) (A_0 is never used: x_0 = 0 in the Newton system).
    a_nz: Vec<Vec<(usize, usize, f64)>>,
    /// The rows of B_k on (ω, ṙ): forces do not move Θ and r within one step (eq. 9).
    bt: Vec<Mb>,
    /// E_k (12 × n_ℓ).
    e: Vec<OMatrix<f64, Const<NX>, Dyn>>,
    rows: Vec<Row>,
    /// The diagonal of P per stage and on the footholds.
    p_stage: Vec<Vv>,
    p_foothold: DVector<f64>,
}

impl StageQp {
    /// The stage form of an assembled QP, or why it has none.
    pub fn new(layout: &Layout, data: &QpData) -> Result<Self, NotStaged> {
        let n_y = layout.n_y;
        let mut slots = vec![Slot::Foothold(usize::MAX); layout.n_vars];
        for k in 0..n_y {
            for i in 0..NX {
                slots[layout.state_var[k] + i] = Slot::Stage { k: k + 1, i };
            }
            for leg in 0..4 {
                if let Some(v) = layout.force_var[k][leg] {
                    for j in 0..3 {
                        slots[v + j] = Slot::Stage {
                            k,
                            i: NX + 3 * leg + j,
                        };
                    }
                }
            }
            if let Some(v) = layout.slack_var[k] {
                slots[v] = Slot::Stage { k, i: NV - 1 };
            }
        }
        let mut n_l = 0;
        for l in &layout.landings {
            slots[l.var] = Slot::Foothold(n_l);
            slots[l.var + 1] = Slot::Foothold(n_l + 1);
            n_l += 2;
        }
        if slots.contains(&Slot::Foothold(usize::MAX)) {
            return Err(NotStaged("a variable outside the stage layout".into()));
        }
        let mut a = vec![M12::zeros(); n_y];
        let mut b = vec![M12x13::zeros(); n_y];
        let mut e = vec![OMatrix::zeros_generic(Const::<NX>, Dyn(n_l)); n_y];
        let mut rows: Vec<Row> = (0..layout.n_ineq)
            .map(|_| Row {
                stage: None,
                stage_entries: Vec::new(),
                foothold_entries: Vec::new(),
            })
            .collect();
        // The dynamics rows hold x_{k+1} − A x_k − B u_k − E ℓ (x_0's terms are in b).
        let mut next_coeff = vec![M12::zeros(); n_y];
        for &(r, c, v) in &data.a {
            if r < layout.n_eq {
                let (k, i) = (r / NX, r % NX);
                match slots[c] {
                    Slot::Stage { k: s, i: j } if s == k + 1 && j < NX => next_coeff[k][(i, j)] += v,
                    Slot::Stage { k: s, i: j } if s == k && j < NX => a[k][(i, j)] -= v,
                    Slot::Stage { k: s, i: j } if s == k => b[k][(i, j - NX)] -= v,
                    Slot::Foothold(j) => e[k][(i, j)] -= v,
                    _ => return Err(NotStaged(format!("dynamics row {r} spans stages"))),
                }
            } else {
                let row = &mut rows[r - layout.n_eq];
                match slots[c] {
                    Slot::Stage { k, i } => {
                        if row.stage.is_some_and(|s| s != k) {
                            return Err(NotStaged(format!("inequality row {r} spans stages")));
                        }
                        row.stage = Some(k);
                        row.stage_entries.push((i, v));
                    }
                    Slot::Foothold(j) => row.foothold_entries.push((j, v)),
                }
            }
        }
        if next_coeff.iter().any(|m| (m - M12::identity()).amax() > 0.0) {
            return Err(NotStaged("x_{k+1} without a unit coefficient".into()));
        }
        if b.iter().any(|b| b.fixed_rows::<NB>(0).amax() > 0.0) {
            return Err(NotStaged("an input moves Θ or r within one step".into()));
        }
        let bt = b.iter().map(|b| b.fixed_rows::<NB>(NX - NB).into()).collect();
        let a_nz = a
            .iter()
            .enumerate()
            .map(|(k, a)| {
                let mut nz = Vec::new();
                if k > 0 {
                    for j in 0..NX {
                        for i in 0..NX {
                            let v = a[(i, j)] - if i == j { 1.0 } else { 0.0 };
                            if v != 0.0 {
                                nz.push((i, j, v));
                            }
                        }
                    }
                }
                nz
            })
            .collect();
        let mut p_stage = vec![Vv::zeros(); n_y + 1];
        let mut p_foothold = DVector::zeros(n_l);
        for (v, &p) in data.p_diag.iter().enumerate() {
            match slots[v] {
                Slot::Stage { k, i } => p_stage[k][i] = p,
                Slot::Foothold(j) => p_foothold[j] = p,
            }
        }
        Ok(Self {
            n_y,
            n_l,
            slots,
            a_nz,
            bt,
            e,
            rows,
            p_stage,
            p_foothold,
        })
    }
}

/// x ↦ A_k x with A_k = I + N.
fn a_times(nz: &[(usize, usize, f64)], x: &V12) -> V12 {
    let mut out = *x;
    for &(i, j, v) in nz {
        out[i] += v * x[j];
    }
    out
}

/// x ↦ A_kᵀ x.
fn a_tr_times(nz: &[(usize, usize, f64)], x: &V12) -> V12 {
    let mut out = *x;
    for &(i, j, v) in nz {
        out[j] += v * x[i];
    }
    out
}

/// B_k u (rows ω, ṙ only).
fn b_times(bt: &Mb, u: &V13) -> V12 {
    let mut out = V12::zeros();
    out.fixed_rows_mut::<NB>(NX - NB).copy_from(&(bt * u));
    out
}

/// B_kᵀ t.
fn b_tr_times(bt: &Mb, t: &V12) -> V13 {
    bt.tr_mul(&t.fixed_rows::<NB>(NX - NB).into_owned())
}

/// The factorization of one Newton system (fixed barrier weights W), its buffers reused from
/// one interior-point iteration to the next. The footholds ℓ are carried through the
/// recursion as parameters: the cost-to-go is ½xᵀP x + xᵀZ ℓ + ½ℓᵀΞ ℓ + linear terms.
pub struct Factor {
    h: Vec<Mv>,
    /// H between v_k and ℓ (25 × n_ℓ).
    h_l: Vec<OMatrix<f64, Const<NV>, Dyn>>,
    h_ll: DMatrix<f64>,
    /// Riccati P_{k+1} for k = 0..N−1 (P_N is Q_N).
    p: Vec<M12>,
    /// Cholesky factor L_k of the reduced input Hessian R̄_k = L Lᵀ.
    l: Vec<M13>,
    k_gain: Vec<M13x12>,
    /// Z_{k+1}, Ḡ_k (the inputs' coupling to ℓ) and K^ℓ_k = −R̄⁻¹ Ḡ.
    z_next: Vec<OMatrix<f64, Const<NX>, Dyn>>,
    g_bar: Vec<OMatrix<f64, Const<NU>, Dyn>>,
    k_l: Vec<OMatrix<f64, Const<NU>, Dyn>>,
    /// Cholesky of Ξ_0 + H_ℓℓ, the footholds' reduced Hessian.
    schur: Option<Cholesky<f64, Dyn>>,
}

/// Regularization added to each stage's reduced input Hessian (padding slots get 1).
const REG: f64 = 1e-10;

/// The Newton step's solution.
pub struct Step {
    /// v_k per stage (x_0 = 0).
    pub v: Vec<Vv>,
    /// Δℓ.
    pub l: DVector<f64>,
    /// Δy per dynamics block.
    pub y: Vec<V12>,
}

/// L⁻¹ b for lower-triangular L (13 × 13), b with any number of columns.
fn forward_sub<C: Dim, S: StorageMut<f64, Const<NU>, C>>(
    l: &M13,
    b: &mut Matrix<f64, Const<NU>, C, S>,
) {
    for mut col in b.column_iter_mut() {
        for j in 0..NU {
            let x = col[j] / l[(j, j)];
            col[j] = x;
            for i in j + 1..NU {
                col[i] -= l[(i, j)] * x;
            }
        }
    }
}

/// L⁻ᵀ b.
fn backward_sub<C: Dim, S: StorageMut<f64, Const<NU>, C>>(
    l: &M13,
    b: &mut Matrix<f64, Const<NU>, C, S>,
) {
    for mut col in b.column_iter_mut() {
        for i in (0..NU).rev() {
            let mut v = col[i];
            for j in i + 1..NU {
                v -= l[(j, i)] * col[j];
            }
            col[i] = v / l[(i, i)];
        }
    }
}

impl Factor {
    /// Buffers for `qp`.
    pub fn new(qp: &StageQp) -> Self {
        let (n, n_l) = (qp.n_y, qp.n_l);
        Self {
            h: vec![Mv::zeros(); n + 1],
            h_l: vec![OMatrix::zeros_generic(Const::<NV>, Dyn(n_l)); n + 1],
            h_ll: DMatrix::zeros(n_l, n_l),
            p: vec![M12::zeros(); n],
            l: vec![M13::zeros(); n],
            k_gain: vec![M13x12::zeros(); n],
            z_next: vec![OMatrix::zeros_generic(Const::<NX>, Dyn(n_l)); n],
            g_bar: vec![OMatrix::zeros_generic(Const::<NU>, Dyn(n_l)); n],
            k_l: vec![OMatrix::zeros_generic(Const::<NU>, Dyn(n_l)); n],
            schur: None,
        }
    }

    /// Factors H = P + Gᵀ W G with the dynamics (false: not positive definite).
    pub fn factor(&mut self, qp: &StageQp, w: &[f64], used: &[[bool; NU]]) -> bool {
        let (n, n_l) = (qp.n_y, qp.n_l);
        for (h, d) in self.h.iter_mut().zip(&qp.p_stage) {
            h.fill(0.0);
            h.set_diagonal(d);
        }
        for c in self.h_l.iter_mut() {
            c.fill(0.0);
        }
        self.h_ll.fill(0.0);
        self.h_ll.set_diagonal(&qp.p_foothold);
        for (row, &wr) in qp.rows.iter().zip(w) {
            if let Some(k) = row.stage {
                let hk = &mut self.h[k];
                for &(i, gi) in &row.stage_entries {
                    for &(j, gj) in &row.stage_entries {
                        hk[(i, j)] += wr * gi * gj;
                    }
                    for &(j, gj) in &row.foothold_entries {
                        self.h_l[k][(i, j)] += wr * gi * gj;
                    }
                }
            }
            for &(i, gi) in &row.foothold_entries {
                for &(j, gj) in &row.foothold_entries {
                    self.h_ll[(i, j)] += wr * gi * gj;
                }
            }
        }
        // Unused input slots (swing legs, no slack) are decoupled unit variables.
        for (k, u) in used.iter().enumerate() {
            for (i, &on) in u.iter().enumerate() {
                if !on {
                    self.h[k][(NX + i, NX + i)] = 1.0;
                }
            }
        }
        let mut p_next: M12 = self.h[n].fixed_view::<NX, NX>(0, 0).into();
        let mut z: OMatrix<f64, Const<NX>, Dyn> = self.h_l[n].fixed_rows::<NX>(0).into_owned();
        let mut xi = self.h_ll.clone();
        for k in (0..n).rev() {
            self.p[k] = p_next;
            let (nz, bt, hk) = (&qp.a_nz[k], &qp.bt[k], &self.h[k]);
            // P A = P + P N.
            let mut pa = p_next;
            for &(i, j, v) in nz {
                for r in 0..NX {
                    pa[(r, j)] += p_next[(r, i)] * v;
                }
            }
            let pb: M12x13 = p_next.fixed_columns::<NB>(NX - NB) * bt;
            let mut rb: M13 =
                hk.fixed_view::<NU, NU>(NX, NX) + bt.tr_mul(&pb.fixed_rows::<NB>(NX - NB));
            for i in 0..NU {
                rb[(i, i)] += REG;
            }
            let Some(c) = Cholesky::new(rb) else {
                return false;
            };
            self.l[k] = c.unpack();
            // Y = L⁻¹ S̄, K = −L⁻ᵀ Y, P_k = Q + Aᵀ P A − Yᵀ Y (x_0 = 0: not needed at k = 0).
            let mut y: M13x12 =
                hk.fixed_view::<NU, NX>(NX, 0) + bt.tr_mul(&pa.fixed_rows::<NB>(NX - NB));
            if k > 0 {
                forward_sub(&self.l[k], &mut y);
                let mut kg = -y;
                backward_sub(&self.l[k], &mut kg);
                self.k_gain[k] = kg;
            }
            if n_l > 0 {
                // T = P E + Z, Ḡ = H_uℓ + Bᵀ T, Yg = L⁻¹ Ḡ, K^ℓ = −L⁻ᵀ Yg,
                // Ξ += Eᵀ T + Zᵀ E − Ygᵀ Yg, Z_k = H_xℓ + Aᵀ T − Yᵀ Yg.
                let e = &qp.e[k];
                let t = p_next * e + &z;
                let g_bar = self.h_l[k].fixed_rows::<NU>(NX)
                    + bt.tr_mul(&t.fixed_rows::<NB>(NX - NB));
                let mut yg = g_bar.clone();
                forward_sub(&self.l[k], &mut yg);
                let mut kl = -&yg;
                backward_sub(&self.l[k], &mut kl);
                xi += e.tr_mul(&t) + z.tr_mul(e) - yg.tr_mul(&yg);
                if k > 0 {
                    let mut zk = self.h_l[k].fixed_rows::<NX>(0) + &t;
                    for &(i, j, v) in nz {
                        for c in 0..n_l {
                            zk[(j, c)] += v * t[(i, c)];
                        }
                    }
                    zk -= y.tr_mul(&yg);
                    self.z_next[k] = std::mem::replace(&mut z, zk);
                } else {
                    self.z_next[k] = z.clone();
                }
                self.g_bar[k] = g_bar;
                self.k_l[k] = kl;
            }
            if k > 0 {
                let mut qb: M12 = hk.fixed_view::<NX, NX>(0, 0) + pa;
                for &(i, j, v) in nz {
                    for c in 0..NX {
                        qb[(j, c)] += v * pa[(i, c)];
                    }
                }
                let pk = qb - y.tr_mul(&y);
                p_next = 0.5 * (pk + pk.transpose());
            }
        }
        self.schur = None;
        if n_l > 0 {
            let m = 0.5 * (&xi + xi.transpose());
            match Cholesky::new(m) {
                Some(c) => self.schur = Some(c),
                None => return false,
            }
        }
        true
    }

    /// Solves H Δz + Eᵀ Δy = g, E Δz = r in stage form: `g` per stage and on the footholds,
    /// `r` per dynamics block. It is min ½ΔzᵀHΔz − gᵀΔz s.t. x_{k+1} = A x_k + B u_k + E ℓ + r_k.
    pub fn solve(&self, qp: &StageQp, g_stage: &[Vv], g_l: &DVector<f64>, r: &[V12]) -> Step {
        let (n, n_l) = (qp.n_y, qp.n_l);
        let lin = |k: usize| -g_stage[k];
        // Backward: the cost-to-go's linear terms p (in x) and ζ (in ℓ), the feed-forward kk.
        let mut kk = vec![V13::zeros(); n];
        let mut p_vec: V12 = -g_stage[n].fixed_rows::<NX>(0);
        let mut zeta = DVector::zeros(n_l);
        for k in (0..n).rev() {
            let t = self.p[k] * r[k] + p_vec;
            let lk = lin(k);
            let rb: V13 = lk.fixed_rows::<NU>(NX) + b_tr_times(&qp.bt[k], &t);
            let mut kv = rb;
            forward_sub(&self.l[k], &mut kv);
            backward_sub(&self.l[k], &mut kv);
            kk[k] = -kv;
            if n_l > 0 {
                zeta += qp.e[k].tr_mul(&t) + self.z_next[k].tr_mul(&r[k])
                    + self.g_bar[k].tr_mul(&kk[k]);
            }
            if k > 0 {
                p_vec = lk.fixed_rows::<NX>(0)
                    + a_tr_times(&qp.a_nz[k], &t)
                    + self.k_gain[k].tr_mul(&rb);
            }
        }
        let l = match &self.schur {
            Some(schur) => -schur.solve(&(zeta - g_l)),
            None => DVector::zeros(0),
        };
        // Forward.
        let mut v = vec![Vv::zeros(); n + 1];
        let mut x = V12::zeros();
        for k in 0..n {
            let mut u = kk[k];
            if k > 0 {
                u += self.k_gain[k] * x;
            }
            if n_l > 0 {
                u += &self.k_l[k] * &l;
            }
            v[k].fixed_rows_mut::<NX>(0).copy_from(&x);
            v[k].fixed_rows_mut::<NU>(NX).copy_from(&u);
            x = a_times(&qp.a_nz[k], &x) + b_times(&qp.bt[k], &u) + r[k];
            if n_l > 0 {
                x += &qp.e[k] * &l;
            }
        }
        v[n].fixed_rows_mut::<NX>(0).copy_from(&x);
        // Stationarity in x_{k+1}: (H v)_x + (H_ℓ ℓ)_x − g_x + y_k − A_{k+1}ᵀ y_{k+1} = 0.
        let mut y = vec![V12::zeros(); n];
        let mut y_next = V12::zeros();
        for k in (0..n).rev() {
            let h = &self.h[k + 1];
            let mut hv: V12 =
                h.fixed_view::<NX, NV>(0, 0) * v[k + 1] - g_stage[k + 1].fixed_rows::<NX>(0);
            if n_l > 0 {
                hv += self.h_l[k + 1].fixed_rows::<NX>(0) * &l;
            }
            let mut yk: V12 = -hv;
            if k + 1 < n {
                yk += a_tr_times(&qp.a_nz[k + 1], &y_next);
            }
            y[k] = yk;
            y_next = yk;
        }
        Step { v, l, y }
    }
}
