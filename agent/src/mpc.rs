//! The locomotion MPC (paper Sec. III-C-2): single rigid body eq. (9) with foothold dynamics
//! eq. (10), linearized around the reference each solve, friction pyramid and force bounds
//! eq. (20), ZMP inside the stance support polygon with slack eq. (15)/(21), cost eq. (17),
//! solved as a QP by the stage-structured interior point of [`ipm`] (clarabel as the reference
//! and the fallback).
//!
//! ## The QP, and what was eliminated
//! Per stage k = 0..n_y−1 the variables are the base state x_{k+1} = [Θ, r, ω^B, ṙ] (12), the
//! GRF f_{k,i} of the legs in stance at stage k only (swing-foot forces are zero by δ and are
//! not variables), and one ZMP slack ε_k where the ZMP is constrained. The foot positions of
//! eq. (10) are constant in stance, so the stance-foot velocities v_i and the per-stage foot
//! states drop out; in swing only the touch-down point matters to the dynamics, so eq. (10)
//! integrated over a swing, p_td = p_lo + Σ dt·v, leaves one foothold variable (x, y) per
//! touch-down inside the horizon, its z fixed by eq. (3). x₀ is data, not a variable.
//!
//! - [`problem`]: the variable layout of one contact pattern and the assembly of P, q, A, b.
//! - [`solver`]: the solve: the structured interior point, or one clarabel solver per contact
//!   pattern refreshed with `update_*` (the reference, and the fallback).
//! - [`ipm`], [`riccati`], [`stage_qp`]: the structured interior point, its stage-wise Newton
//!   solve, and the QP in stage form.

pub mod ipm;
pub mod problem;
pub mod riccati;
pub mod solver;
pub mod stage_qp;

use nalgebra::{Matrix3, Vector3};
pub use pacc_protocol::controller::{MpcSettings, MpcSolver};
use serde::{Deserialize, Serialize};

/// Base state x = [Θ, r, ω^B, ṙ] of eq. (16), without the feet and the disturbance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BaseState {
    /// Euler angles (roll, pitch, yaw).
    pub theta: Vector3<f64>,
    /// CoM position in the world.
    pub r: Vector3<f64>,
    /// Angular velocity in the trunk frame.
    pub omega_b: Vector3<f64>,
    /// CoM velocity in the world.
    pub v: Vector3<f64>,
}

impl BaseState {
    /// As the 12-vector [Θ, r, ω, ṙ].
    pub fn to_array(&self) -> [f64; 12] {
        let mut a = [0.0; 12];
        for i in 0..3 {
            a[i] = self.theta[i];
            a[3 + i] = self.r[i];
            a[6 + i] = self.omega_b[i];
            a[9 + i] = self.v[i];
        }
        a
    }

    /// From the 12-vector [Θ, r, ω, ṙ].
    pub fn from_slice(a: &[f64]) -> Self {
        Self {
            theta: Vector3::new(a[0], a[1], a[2]),
            r: Vector3::new(a[3], a[4], a[5]),
            omega_b: Vector3::new(a[6], a[7], a[8]),
            v: Vector3::new(a[9], a[10], a[11]),
        }
    }
}

/// Rigid-body numbers the MPC needs.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcModel {
    /// Total mass m.
    pub mass_kg: f64,
    /// Inertia I in the trunk frame.
    pub inertia_b: Matrix3<f64>,
    /// Friction coefficient μ.
    pub mu: f64,
    /// Joint torque limits (hip, thigh, calf) the stance forces must respect, already scaled by
    /// the low-level torque fraction (used when `torque_limits` is set).
    pub torque_limit_nm: [f64; 3],
}

/// The arm disturbance model of the PACC MPC, eq. (11)–(14), (15): all zero for the plain MPC.
///
/// d_lin,x(k) = f⁰_x − k̄_sx (r_x,k − r⁰_x) (and y), d_lin,z = f⁰_z, d_ang = τ⁰ except
/// d_ang,z(k) = τ⁰_z − ‖Δ_er‖² k̄_sy (ψ_k − ψ⁰): eq. (12) with the end-effector held where it is
/// (ṗ̂_ee = 0, so eq. (13) integrates to this), which lets d be eliminated from the states.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbance {
    /// f⁰_ext, world frame.
    pub f0: Vector3<f64>,
    /// τ⁰_ext about the CoM, world frame.
    pub tau0: Vector3<f64>,
    /// k̄_sx, k̄_sy of eq. (14).
    pub k_bar_xy: [f64; 2],
    /// r⁰: the CoM at the solve.
    pub r0: Vector3<f64>,
    /// ψ⁰: the heading at the solve.
    pub psi0: f64,
    /// ‖Δ_er‖², eq. (11).
    pub dist_sq: f64,
    /// The hook p̂_ee in the world (x, y absolute; z above the ground), for eq. (15).
    pub p_ee: Vector3<f64>,
}

/// One solve's data: the measured state, the contact plan and the references.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcInput {
    /// x₀ (eq. 18).
    pub x0: BaseState,
    /// Contact flags δ of each stage.
    pub contacts: Vec<[bool; 4]>,
    /// Whether each foot is on the ground now (a swinging foot with δ₀ = 1 touches down at stage 0).
    pub stance_now: [bool; 4],
    /// Current foot positions in the world.
    pub feet_now: [Vector3<f64>; 4],
    /// Reference foot position of each stage (current position until lift-off, then the
    /// nominal foothold of eq. (1)–(4)).
    pub foot_ref: Vec<[Vector3<f64>; 4]>,
    /// Reference states x^d_1..x^d_{n_y}.
    pub x_ref: Vec<BaseState>,
    /// Reference (linearization) CoM r̄_k and yaw ψ̄_k of stages 0..n_y−1.
    pub lin_r: Vec<Vector3<f64>>,
    /// Reference yaw ψ̄_k of stages 0..n_y−1.
    pub lin_yaw: Vec<f64>,
    /// CoM height above the support for the ZMP (r_z of eq. 15).
    pub zmp_height_m: f64,
    /// The arm's disturbance model (zero in the plain MPC).
    pub disturbance: Disturbance,
    /// Per foot on the ground now: T = Jᵀ Rᵀ at the current leg configuration, so that the
    /// stance torques are τ = −T f for the world-frame GRF f (None: not constrained).
    pub torque_map: [Option<Matrix3<f64>>; 4],
}

impl MpcInput {
    /// The same problem moved by `d` in the world (every position in it; an exact translation).
    pub fn translated(&self, d: Vector3<f64>) -> Self {
        let mut i = self.clone();
        i.x0.r += d;
        i.feet_now.iter_mut().for_each(|p| *p += d);
        for f in &mut i.foot_ref {
            f.iter_mut().for_each(|p| *p += d);
        }
        i.x_ref.iter_mut().for_each(|x| x.r += d);
        i.lin_r.iter_mut().for_each(|r| *r += d);
        i.disturbance.r0 += d;
        // p_ee is absolute in x, y and above the ground in z.
        i.disturbance.p_ee.x += d.x;
        i.disturbance.p_ee.y += d.y;
        i
    }
}

impl MpcPlan {
    /// The plan moved by `d` (footholds and predicted states; forces do not move).
    pub fn translated(mut self, d: Vector3<f64>) -> Self {
        self.footholds.iter_mut().flatten().for_each(|p| *p += d);
        self.states.iter_mut().for_each(|x| x.r += d);
        self
    }
}

/// Solver outcome (not an error: the agent chooses the fallback).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MpcStatus {
    /// Converged.
    Solved,
    /// Converged to reduced accuracy.
    AlmostSolved,
    /// Anything else (infeasible, iteration limit, numerical error).
    Failed,
}

/// The solution of one solve.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcPlan {
    /// Status.
    pub status: MpcStatus,
    /// GRFs in the world per stage and leg (zero for swing legs).
    pub forces: Vec<[Vector3<f64>; 4]>,
    /// Contact flags the plan was made for.
    pub contacts: Vec<[bool; 4]>,
    /// Optimized touch-down point of each leg's next landing inside the horizon.
    pub footholds: [Option<Vector3<f64>>; 4],
    /// Predicted states x₁..x_{n_y}.
    pub states: Vec<BaseState>,
    /// ZMP slack of each stage (0 where not constrained).
    pub zmp_slack: Vec<f64>,
    /// Solver iterations (of the solver that gave the plan).
    pub iterations: u32,
    /// The structured solver did not converge and clarabel solved the problem.
    pub fallback: bool,
    /// Wall time of the solve (setup/update + factor + iterate), for statistics only.
    pub solve_time_s: f64,
}

impl MpcPlan {
    /// The stage of this plan (solved at `t_plan`, stages `dt_s` long) running at time `t`,
    /// clamped to the last stage.
    pub fn stage_at(&self, t_plan: f64, t: f64, dt_s: f64) -> usize {
        let k = ((t - t_plan) / dt_s).floor().max(0.0) as usize;
        k.min(self.forces.len().saturating_sub(1))
    }
}
