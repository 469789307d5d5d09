//! The MPC's QP in stage form, for the Riccati recursion of [`super::riccati`].
//!
//! The QP of [`super::problem`] is an optimal-control problem: stage k holds v_k = (x_k, u_k)
//! with u_k the stance forces and the ZMP slack (eq. 19: x_{k+1} = A_k x_k + B_k u_k + E_k ℓ + c_k),
//! and every inequality row of eq. (20)/(21) touches one stage only; the footholds ℓ are shared
//! by the stages after their touch-down. [`StageQp::new`] reads these blocks back from the
//! assembled QP (the same data clarabel gets) and refuses a layout without the structure.

use super::problem::{Layout, QpData};
use nalgebra::{Const, DVector, Dyn, OMatrix, SMatrix, SVector};

/// Base state size.
pub const NX: usize = 12;
/// Stage input slots: 4 legs × 3 force components, then the ZMP slack.
pub const NU: usize = 13;
/// Stage vector v_k = (x_k, u_k).
pub const NV: usize = NX + NU;

pub(super) type M12 = SMatrix<f64, NX, NX>;
pub(super) type M12x13 = SMatrix<f64, NX, NU>;
pub(super) type M13x12 = SMatrix<f64, NU, NX>;
pub(super) type M13 = SMatrix<f64, NU, NU>;
pub(super) type Mv = SMatrix<f64, NV, NV>;
/// Rows of x that the inputs move in one step (ω, ṙ).
pub(super) const NB: usize = 6;
pub(super) type V12 = SVector<f64, NX>;
pub(super) type V13 = SVector<f64, NU>;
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
pub(super) struct Row {
    pub(super) stage: Option<usize>,
    pub(super) stage_entries: Vec<(usize, f64)>,
    pub(super) foothold_entries: Vec<(usize, f64)>,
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
    pub(super) a_nz: Vec<Vec<(usize, usize, f64)>>,
    /// The non-zeros of B_k as (row, column, value): only rows ω, ṙ (forces do not move Θ and
    /// r within one step, eq. 9), four per force (its moment and its acceleration).
    pub(super) b_nz: Vec<Vec<(usize, usize, f64)>>,
    /// The same rows, transposed and dense: B̃ᵀ (13 × 6), for the products with matrices.
    pub(super) b_t: Vec<SMatrix<f64, NU, NB>>,
    /// E_k (12 × n_ℓ).
    pub(super) e: Vec<OMatrix<f64, Const<NX>, Dyn>>,
    pub(super) rows: Vec<Row>,
    /// The diagonal of P per stage and on the footholds.
    pub(super) p_stage: Vec<Vv>,
    pub(super) p_foothold: DVector<f64>,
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
                    Slot::Stage { k: s, i: j } if s == k + 1 && j < NX => {
                        next_coeff[k][(i, j)] += v
                    }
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
        if next_coeff
            .iter()
            .any(|m| (m - M12::identity()).amax() > 0.0)
        {
            return Err(NotStaged("x_{k+1} without a unit coefficient".into()));
        }
        if b.iter().any(|b| b.fixed_rows::<NB>(0).amax() > 0.0) {
            return Err(NotStaged("an input moves Θ or r within one step".into()));
        }
        let b_nz = b
            .iter()
            .map(|b| {
                let mut nz = Vec::new();
                for j in 0..NU {
                    for i in NX - NB..NX {
                        if b[(i, j)] != 0.0 {
                            nz.push((i, j, b[(i, j)]));
                        }
                    }
                }
                nz
            })
            .collect();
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
            b_t: b
                .iter()
                .map(|b| b.fixed_rows::<NB>(NX - NB).transpose())
                .collect(),
            b_nz,
            e,
            rows,
            p_stage,
            p_foothold,
        })
    }
}
