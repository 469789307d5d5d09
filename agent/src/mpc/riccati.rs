//! The Newton system of the interior-point method ([`super::ipm`]) solved stage by stage with a
//! Riccati recursion over the horizon, the method of HPIPM (Frison & Diehl, "HPIPM: a
//! high-performance quadratic programming framework for model predictive control", 2020) and
//! of Rao, Wright & Rawlings ("Application of interior-point methods to model predictive
//! control", 1998), on the stage form of [`super::stage_qp`].
//!
//! The footholds ℓ, shared by the stages after their touch-down, are carried through the
//! recursion as parameters (the cost-to-go ½xᵀPx + xᵀZℓ + ½ℓᵀΞℓ + linear terms): one backward
//! pass and an n_ℓ × n_ℓ Cholesky solve the whole KKT system exactly.

use super::stage_qp::{M12x13, M13x12, Mv, StageQp, Vv, M12, M13, NB, NU, NV, NX, V12, V13};
use nalgebra::{Cholesky, Const, DMatrix, DVector, Dyn, OMatrix, SMatrix};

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

/// x + B_k u.
fn add_b_times(nz: &[(usize, usize, f64)], u: &V13, x: &mut V12) {
    for &(i, j, v) in nz {
        x[i] += v * u[j];
    }
}

/// The R × C block of `m` (`rows` rows, column-major) at (r0, c0), copied column by column.
fn block<const R: usize, const C: usize>(
    m: &[f64],
    rows: usize,
    r0: usize,
    c0: usize,
) -> SMatrix<f64, R, C> {
    let mut out = SMatrix::<f64, R, C>::zeros();
    for (c, col) in out.as_mut_slice().chunks_exact_mut(R).enumerate() {
        let start = rows * (c0 + c) + r0;
        col.copy_from_slice(&m[start..start + R]);
    }
    out
}

/// Rows r0..r0 + R of every column of `m` (`rows` rows, column-major) as an R-row matrix.
fn row_block<const R: usize>(m: &[f64], rows: usize, r0: usize) -> OMatrix<f64, Const<R>, Dyn> {
    let cols = m.len() / rows;
    let mut out = OMatrix::zeros_generic(Const::<R>, Dyn(cols));
    for (c, col) in out.as_mut_slice().chunks_exact_mut(R).enumerate() {
        let start = rows * c + r0;
        col.copy_from_slice(&m[start..start + R]);
    }
    out
}

/// Σ a_i b_i.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// out += α aᵀ b for column-major a (`rows` × ·) and b (`rows` × ·), out (a's columns × b's).
fn add_tr_mul(alpha: f64, a: &[f64], b: &[f64], rows: usize, out: &mut [f64]) {
    let n_a = a.len() / rows;
    for (j, bc) in b.chunks_exact(rows).enumerate() {
        for (i, ac) in a.chunks_exact(rows).enumerate() {
            out[n_a * j + i] += alpha * dot(ac, bc);
        }
    }
}

/// out[:, j] += v · m[:, i] for 12-row column-major matrices (a sparse right factor).
fn add_column(out: &mut [f64], j: usize, m: &[f64], i: usize, v: f64) {
    let src: &[f64; NX] = m[NX * i..NX * (i + 1)].try_into().expect("a column");
    let dst: &mut [f64; NX] = (&mut out[NX * j..NX * (j + 1)])
        .try_into()
        .expect("a column");
    for r in 0..NX {
        dst[r] += v * src[r];
    }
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
    /// Y_k = L⁻¹ S̄_k: the gain is K = −L⁻ᵀ Y, applied as such (never formed).
    y: Vec<M13x12>,
    /// Z_{k+1} and Y^ℓ_k = L⁻¹ Ḡ_k, with Ḡ the inputs' coupling to ℓ.
    z_next: Vec<OMatrix<f64, Const<NX>, Dyn>>,
    y_l: Vec<OMatrix<f64, Const<NU>, Dyn>>,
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

/// The lower Cholesky factor of the symmetric positive-definite `a` (13 × 13, its lower
/// triangle read), right-looking and column by column; None if a pivot is not positive.
fn cholesky(a: &M13) -> Option<M13> {
    let mut l = *a;
    let m: &mut [f64; NU * NU] = l.as_mut_slice().try_into().expect("13 × 13");
    for j in 0..NU {
        let d = m[NU * j + j];
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let d = d.sqrt();
        m[NU * j + j] = d;
        for i in j + 1..NU {
            m[NU * j + i] /= d;
        }
        for c in j + 1..NU {
            let f = m[NU * j + c];
            for i in c..NU {
                m[NU * c + i] -= m[NU * j + i] * f;
            }
        }
        for i in 0..j {
            m[NU * j + i] = 0.0;
        }
    }
    Some(l)
}

/// L⁻¹ b for lower-triangular L (13 × 13), b column-major with 13 rows.
fn forward_sub(l: &M13, b: &mut [f64]) {
    let l: &[f64; NU * NU] = l.as_slice().try_into().expect("13 × 13");
    for col in b.chunks_exact_mut(NU) {
        let col: &mut [f64; NU] = col.try_into().expect("a column");
        for j in 0..NU {
            let x = col[j] / l[NU * j + j];
            col[j] = x;
            for i in j + 1..NU {
                col[i] -= l[NU * j + i] * x;
            }
        }
    }
}

/// L⁻ᵀ b.
fn backward_sub(l: &M13, b: &mut [f64]) {
    let l: &[f64; NU * NU] = l.as_slice().try_into().expect("13 × 13");
    for col in b.chunks_exact_mut(NU) {
        let col: &mut [f64; NU] = col.try_into().expect("a column");
        for i in (0..NU).rev() {
            let mut v = col[i];
            for j in i + 1..NU {
                v -= l[NU * i + j] * col[j];
            }
            col[i] = v / l[NU * i + i];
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
            y: vec![M13x12::zeros(); n],
            z_next: vec![OMatrix::zeros_generic(Const::<NX>, Dyn(n_l)); n],
            y_l: vec![OMatrix::zeros_generic(Const::<NU>, Dyn(n_l)); n],
            schur: None,
        }
    }

    /// Factors H = P + Gᵀ W G with the dynamics (false: not positive definite).
    pub fn factor(&mut self, qp: &StageQp, w: &[f64], used: &[[bool; NU]]) -> bool {
        let (n, n_l) = (qp.n_y, qp.n_l);
        for (h, d) in self.h.iter_mut().zip(&qp.p_stage) {
            let hs = h.as_mut_slice();
            hs.fill(0.0);
            for (i, v) in d.iter().enumerate() {
                hs[NV * i + i] = *v;
            }
        }
        for c in self.h_l.iter_mut() {
            c.as_mut_slice().fill(0.0);
        }
        self.h_ll.fill(0.0);
        self.h_ll.set_diagonal(&qp.p_foothold);
        for (row, &wr) in qp.rows.iter().zip(w) {
            if let Some(k) = row.stage {
                let hk: &mut [f64; NV * NV] = self.h[k].as_mut_slice().try_into().expect("25 × 25");
                for &(i, gi) in &row.stage_entries {
                    let wg = wr * gi;
                    for &(j, gj) in &row.stage_entries {
                        hk[NV * j + i] += wg * gj;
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
        let mut p_next: M12 = block(self.h[n].as_slice(), NV, 0, 0);
        let mut z = row_block::<NX>(self.h_l[n].as_slice(), NV, 0);
        let mut xi = self.h_ll.clone();
        for k in (0..n).rev() {
            self.p[k] = p_next;
            let (nz, bz, hk) = (&qp.a_nz[k], &qp.b_nz[k], self.h[k].as_slice());
            let b_t = &qp.b_t[k];
            // P A = P + P N.
            let mut pa = p_next;
            for &(i, j, v) in nz {
                add_column(pa.as_mut_slice(), j, p_next.as_slice(), i, v);
            }
            // P B, then R̄ = R + Bᵀ (P B).
            let mut pb = M12x13::zeros();
            for &(i, j, v) in bz {
                add_column(pb.as_mut_slice(), j, p_next.as_slice(), i, v);
            }
            let mut rb: M13 = block(hk, NV, NX, NX);
            rb.gemm(1.0, b_t, &pb.fixed_rows::<NB>(NX - NB), 1.0);
            for i in 0..NU {
                rb[(i, i)] += REG;
            }
            let Some(l) = cholesky(&rb) else {
                return false;
            };
            self.l[k] = l;
            // Y = L⁻¹ S̄, P_k = Q + Aᵀ P A − Yᵀ Y (x_0 = 0: not needed at k = 0).
            let mut y: M13x12 = block(hk, NV, NX, 0);
            if k > 0 {
                y.gemm(1.0, b_t, &pa.fixed_rows::<NB>(NX - NB), 1.0);
                forward_sub(&self.l[k], y.as_mut_slice());
                self.y[k] = y;
            }
            if n_l > 0 {
                // T = P E + Z, Ḡ = H_uℓ + Bᵀ T, Yg = L⁻¹ Ḡ,
                // Ξ += Eᵀ T + Zᵀ E − Ygᵀ Yg, Z_k = H_xℓ + Aᵀ T − Yᵀ Yg.
                let e = &qp.e[k];
                let t = p_next * e + &z;
                let mut yg = row_block::<NU>(self.h_l[k].as_slice(), NV, NX);
                yg.gemm(1.0, b_t, &t.fixed_rows::<NB>(NX - NB), 1.0);
                forward_sub(&self.l[k], yg.as_mut_slice());
                let xs = xi.as_mut_slice();
                add_tr_mul(1.0, e.as_slice(), t.as_slice(), NX, xs);
                add_tr_mul(1.0, z.as_slice(), e.as_slice(), NX, xs);
                add_tr_mul(-1.0, yg.as_slice(), yg.as_slice(), NU, xs);
                if k > 0 {
                    let mut zk = row_block::<NX>(self.h_l[k].as_slice(), NV, 0);
                    let zs = zk.as_mut_slice();
                    for (zc, tc) in zs.chunks_exact_mut(NX).zip(t.as_slice().chunks_exact(NX)) {
                        for (a, b) in zc.iter_mut().zip(tc) {
                            *a += b;
                        }
                        for &(i, j, v) in nz {
                            zc[j] += v * tc[i];
                        }
                    }
                    add_tr_mul(-1.0, y.as_slice(), yg.as_slice(), NU, zk.as_mut_slice());
                    self.z_next[k] = std::mem::replace(&mut z, zk);
                } else {
                    self.z_next[k] = z.clone();
                }
                self.y_l[k] = yg;
            }
            if k > 0 {
                let mut qb: M12 = block(hk, NV, 0, 0);
                let (qs, ps) = (qb.as_mut_slice(), pa.as_slice());
                for (qc, pc) in qs.chunks_exact_mut(NX).zip(ps.chunks_exact(NX)) {
                    for (a, b) in qc.iter_mut().zip(pc) {
                        *a += b;
                    }
                    for &(i, j, v) in nz {
                        qc[j] += v * pc[i];
                    }
                }
                // The upper triangle of Q̄ − YᵀY, mirrored: P stays exactly symmetric.
                for j in 0..NX {
                    for i in 0..=j {
                        let yc = y.as_slice();
                        let v = 0.5 * (qb[(i, j)] + qb[(j, i)])
                            - dot(&yc[NU * i..NU * (i + 1)], &yc[NU * j..NU * (j + 1)]);
                        p_next[(i, j)] = v;
                        p_next[(j, i)] = v;
                    }
                }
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
        // Backward: the cost-to-go's linear terms p (in x) and ζ (in ℓ), and w_k = L⁻¹ r̄_k;
        // u_k = −L⁻ᵀ (Y x_k + Y^ℓ ℓ + w_k).
        let mut w = vec![V13::zeros(); n];
        let mut p_vec: V12 = -g_stage[n].fixed_rows::<NX>(0);
        let mut zeta = DVector::zeros(n_l);
        for k in (0..n).rev() {
            let t = self.p[k] * r[k] + p_vec;
            let lk = lin(k);
            let mut wk: V13 = lk.fixed_rows::<NU>(NX).into();
            wk.gemv(1.0, &qp.b_t[k], &t.fixed_rows::<NB>(NX - NB), 1.0);
            forward_sub(&self.l[k], wk.as_mut_slice());
            if n_l > 0 {
                let zs = zeta.as_mut_slice();
                add_tr_mul(1.0, qp.e[k].as_slice(), t.as_slice(), NX, zs);
                add_tr_mul(1.0, self.z_next[k].as_slice(), r[k].as_slice(), NX, zs);
                add_tr_mul(-1.0, self.y_l[k].as_slice(), wk.as_slice(), NU, zs);
            }
            if k > 0 {
                p_vec = lk.fixed_rows::<NX>(0) + a_tr_times(&qp.a_nz[k], &t);
                add_tr_mul(
                    -1.0,
                    self.y[k].as_slice(),
                    wk.as_slice(),
                    NU,
                    p_vec.as_mut_slice(),
                );
            }
            w[k] = wk;
        }
        let l = match &self.schur {
            Some(schur) => -schur.solve(&(zeta - g_l)),
            None => DVector::zeros(0),
        };
        // Forward.
        let mut v = vec![Vv::zeros(); n + 1];
        let mut x = V12::zeros();
        for k in 0..n {
            let mut u = w[k];
            if k > 0 {
                u += self.y[k] * x;
            }
            if n_l > 0 {
                u += &self.y_l[k] * &l;
            }
            backward_sub(&self.l[k], u.as_mut_slice());
            u = -u;
            v[k].fixed_rows_mut::<NX>(0).copy_from(&x);
            v[k].fixed_rows_mut::<NU>(NX).copy_from(&u);
            let mut next = a_times(&qp.a_nz[k], &x) + r[k];
            add_b_times(&qp.b_nz[k], &u, &mut next);
            x = next;
            if n_l > 0 {
                x += &qp.e[k] * &l;
            }
        }
        v[n].fixed_rows_mut::<NX>(0).copy_from(&x);
        // Stationarity in x_{k+1}: (H v)_x + (H_ℓ ℓ)_x − g_x + y_k − A_{k+1}ᵀ y_{k+1} = 0.
        let mut y = vec![V12::zeros(); n];
        let mut y_next = V12::zeros();
        for k in (0..n).rev() {
            let mut hv: V12 = -g_stage[k + 1].fixed_rows::<NX>(0);
            let hs = self.h[k + 1].as_slice();
            for (c, vc) in v[k + 1].iter().enumerate() {
                for (a, b) in hv.iter_mut().zip(&hs[NV * c..NV * c + NX]) {
                    *a += b * vc;
                }
            }
            let hl = self.h_l[k + 1].as_slice();
            for (c, lc) in l.iter().enumerate() {
                for (a, b) in hv.iter_mut().zip(&hl[NV * c..NV * c + NX]) {
                    *a += b * lc;
                }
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
