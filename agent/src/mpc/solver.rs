//! The MPC's solve: the structured interior point of [`super::ipm`], or clarabel with one solver
//! per contact pattern, kept and refreshed with `update_P/q/A/b` (clarabel has no warm start;
//! rebuilding the KKT symbolic structure each tick is what this saves).
//! Settings per facts.md: qdldl, one thread, iterative refinement off, presolve off (updates
//! need the full structure), tolerances from [`MpcSettings`].

use super::problem::{assemble, states, Layout, QpData};
use super::stage_qp::StageQp;
use super::{ipm, MpcInput, MpcModel, MpcPlan, MpcSettings, MpcStatus};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::Vector3;
use pacc_protocol::controller::MpcSolver;
use std::collections::HashMap;
use std::time::Instant;

/// Solvers kept at most (the crawl cycles through ≈ 200 patterns).
pub const MAX_CACHED_PATTERNS: usize = 512;

struct Cached {
    layout: Layout,
    solver: DefaultSolver<f64>,
    /// CSC index of each triplet of the assembly order.
    a_map: Vec<usize>,
    a_values: Vec<f64>,
    p_values: Vec<f64>,
}

/// The MPC solver: assembles and solves, one cached clarabel solver per pattern.
pub struct Mpc {
    model: MpcModel,
    settings: MpcSettings,
    cache: HashMap<Vec<u8>, Cached>,
    /// The structured solver's layouts per contact pattern.
    layouts: HashMap<Vec<u8>, Layout>,
    data: QpData,
    /// Solves that built a new clarabel solver (cache misses).
    pub builds: u64,
    /// Structured solves that did not converge and went to clarabel.
    pub fallbacks: u64,
}

/// Clarabel settings used for every pattern.
pub fn clarabel_settings(s: &MpcSettings) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: s.max_iterations,
        tol_gap_abs: s.tolerance,
        tol_gap_rel: s.tolerance,
        tol_feas: s.tolerance,
        direct_solve_method: "qdldl".to_string(),
        max_threads: 1,
        iterative_refinement_enable: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        ..DefaultSettings::default()
    }
}

/// CSC of the triplets plus, for each triplet, its index in the CSC value array (duplicates
/// share one entry and are summed).
pub fn triplets_to_csc(
    m: usize,
    n: usize,
    t: &[(usize, usize, f64)],
) -> (CscMatrix<f64>, Vec<usize>) {
    let mut order: Vec<usize> = (0..t.len()).collect();
    order.sort_by_key(|&i| (t[i].1, t[i].0));
    let mut colptr = vec![0usize; n + 1];
    let mut rowval = Vec::with_capacity(t.len());
    let mut nzval: Vec<f64> = Vec::with_capacity(t.len());
    let mut map = vec![0usize; t.len()];
    let mut last: Option<(usize, usize)> = None;
    for &i in &order {
        let (r, c, v) = t[i];
        if last == Some((r, c)) {
            *nzval.last_mut().expect("entry") += v;
        } else {
            rowval.push(r);
            nzval.push(v);
            colptr[c + 1] += 1;
            last = Some((r, c));
        }
        map[i] = nzval.len() - 1;
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    (CscMatrix::new(m, n, colptr, rowval, nzval), map)
}

/// Diagonal P as an upper-triangular CSC.
pub fn diagonal_csc(d: &[f64]) -> CscMatrix<f64> {
    let n = d.len();
    CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), d.to_vec())
}

impl Mpc {
    /// A solver for `model` with `settings`.
    pub fn new(model: MpcModel, settings: MpcSettings) -> Self {
        Self {
            model,
            settings,
            cache: HashMap::new(),
            layouts: HashMap::new(),
            data: QpData::default(),
            builds: 0,
            fallbacks: 0,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The model.
    pub fn model(&self) -> &MpcModel {
        &self.model
    }

    /// Assembles the QP of `input` without solving it (for dumps and benchmarks).
    pub fn assemble(&mut self, input: &MpcInput) -> (Layout, QpData) {
        let layout = Layout::new(&input.contacts, input.stance_now, &self.settings);
        let mut data = QpData::default();
        assemble(&layout, input, &self.model, &self.settings, &mut data);
        (layout, data)
    }

    /// Solves one MPC problem with the configured solver (clarabel where the structured one
    /// does not converge). The problem is solved moved to the CoM's (x, y), so that the
    /// solvers' relative tolerances mean the same wherever the robot walks.
    pub fn solve(&mut self, input: &MpcInput) -> MpcPlan {
        let d = Vector3::new(input.x0.r.x, input.x0.r.y, 0.0);
        self.solve_at_origin(&input.translated(-d)).translated(d)
    }

    fn solve_at_origin(&mut self, input: &MpcInput) -> MpcPlan {
        let start = Instant::now();
        if self.settings.solver == MpcSolver::Riccati {
            if let Some(plan) = self.solve_structured(input, start) {
                return plan;
            }
            self.fallbacks += 1;
            let mut plan = self.solve_clarabel(input, start);
            plan.fallback = true;
            return plan;
        }
        self.solve_clarabel(input, start)
    }

    /// The structured interior point ([`ipm`]); None if it did not converge.
    fn solve_structured(&mut self, input: &MpcInput, start: Instant) -> Option<MpcPlan> {
        let key = Layout::key(&input.contacts, input.stance_now);
        if !self.layouts.contains_key(&key) {
            if self.layouts.len() >= MAX_CACHED_PATTERNS {
                self.layouts.clear();
            }
            let layout = Layout::new(&input.contacts, input.stance_now, &self.settings);
            self.layouts.insert(key.clone(), layout);
        }
        let layout = &self.layouts[&key];
        assemble(layout, input, &self.model, &self.settings, &mut self.data);
        let qp = StageQp::new(layout, &self.data).ok()?;
        let s = &self.settings;
        let r = ipm::solve(layout, &self.data, &qp, s.tolerance, s.max_iterations)?;
        r.converged
            .then(|| plan_from(layout, input, &r.z, MpcStatus::Solved, r.iterations, start))
    }

    /// Clarabel, one cached solver per contact pattern.
    fn solve_clarabel(&mut self, input: &MpcInput, start: Instant) -> MpcPlan {
        let key = Layout::key(&input.contacts, input.stance_now);
        if !self.cache.contains_key(&key) {
            if self.cache.len() >= MAX_CACHED_PATTERNS {
                self.cache.clear();
            }
            let layout = Layout::new(&input.contacts, input.stance_now, &self.settings);
            assemble(&layout, input, &self.model, &self.settings, &mut self.data);
            let m = layout.n_eq + layout.n_ineq;
            let (a, a_map) = triplets_to_csc(m, layout.n_vars, &self.data.a);
            let p = diagonal_csc(&self.data.p_diag);
            let cones = [
                SupportedConeT::ZeroConeT(layout.n_eq),
                SupportedConeT::NonnegativeConeT(layout.n_ineq),
            ];
            let solver = match DefaultSolver::new(
                &p,
                &self.data.q,
                &a,
                &self.data.b,
                &cones,
                clarabel_settings(&self.settings),
            ) {
                Ok(s) => s,
                // A setup error (bad dimensions or settings) is reported as a failed solve.
                Err(_) => return failed_plan(input, start),
            };
            self.builds += 1;
            let a_values = a.nzval.clone();
            self.cache.insert(
                key.clone(),
                Cached {
                    layout,
                    solver,
                    a_map,
                    a_values,
                    p_values: self.data.p_diag.clone(),
                },
            );
        } else {
            let c = self.cache.get_mut(&key).expect("cached");
            assemble(
                &c.layout,
                input,
                &self.model,
                &self.settings,
                &mut self.data,
            );
            c.a_values.iter_mut().for_each(|v| *v = 0.0);
            for (t, &(_, _, v)) in self.data.a.iter().enumerate() {
                c.a_values[c.a_map[t]] += v;
            }
            c.p_values.copy_from_slice(&self.data.p_diag);
            let ok = c.solver.update_A(&c.a_values).is_ok()
                && c.solver.update_P(&c.p_values).is_ok()
                && c.solver.update_q(&self.data.q).is_ok()
                && c.solver.update_b(&self.data.b).is_ok();
            if !ok {
                return failed_plan(input, start);
            }
        }
        let c = self.cache.get_mut(&key).expect("cached");
        c.solver.solve();
        let sol = &c.solver.solution;
        let status = match sol.status {
            SolverStatus::Solved => MpcStatus::Solved,
            SolverStatus::AlmostSolved => MpcStatus::AlmostSolved,
            _ => MpcStatus::Failed,
        };
        plan_from(&c.layout, input, &sol.x, status, sol.iterations, start)
    }
}

/// The plan of solution `z` of `layout`'s QP.
fn plan_from(
    layout: &Layout,
    input: &MpcInput,
    z: &[f64],
    status: MpcStatus,
    iterations: u32,
    start: Instant,
) -> MpcPlan {
    let forces = layout
        .force_var
        .iter()
        .map(|fv| {
            std::array::from_fn(|leg| match fv[leg] {
                Some(v) => Vector3::new(z[v], z[v + 1], z[v + 2]),
                None => Vector3::zeros(),
            })
        })
        .collect();
    let mut footholds = [None; 4];
    for l in &layout.landings {
        if footholds[l.leg].is_none() {
            let r = input.foot_ref[l.stage][l.leg];
            footholds[l.leg] = Some(Vector3::new(z[l.var], z[l.var + 1], r.z));
        }
    }
    MpcPlan {
        status,
        forces,
        contacts: input.contacts.clone(),
        footholds,
        states: states(layout, z),
        zmp_slack: layout
            .slack_var
            .iter()
            .map(|s| s.map_or(0.0, |v| z[v]))
            .collect(),
        iterations,
        fallback: false,
        solve_time_s: start.elapsed().as_secs_f64(),
    }
}

fn failed_plan(input: &MpcInput, start: Instant) -> MpcPlan {
    let n = input.contacts.len();
    MpcPlan {
        status: MpcStatus::Failed,
        forces: vec![[Vector3::zeros(); 4]; n],
        contacts: input.contacts.clone(),
        footholds: [None; 4],
        states: Vec::new(),
        zmp_slack: vec![0.0; n],
        iterations: 0,
        fallback: false,
        solve_time_s: start.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::standing_estimate;
    use crate::locomotion::{Locomotion, WalkSettings};
    use crate::model::BodyModel;
    use crate::mpc::problem::torque_limited_stages;
    use pacc_protocol::controller::{MpcKind, MpcSolver};
    use pacc_protocol::robot::{leg_sign_y, ArmDescription, RobotDescription};
    use pacc_protocol::scenario::ArmMount;

    /// An Aliengo with the PACC arm standing in its home pose, its crawl controller started at
    /// t = 0 with a 0.2 m/s command.
    struct Walking {
        robot: RobotDescription,
        body: BodyModel,
        settings: WalkSettings,
        loco: Locomotion,
    }

    impl Walking {
        const CMD: [f64; 3] = [0.2, 0.0, 0.0];

        fn new() -> Self {
            let robot = RobotDescription::aliengo();
            let body = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
            let settings = WalkSettings::default();
            let mut loco = Locomotion::new(body.clone(), settings.clone(), MpcKind::Plain);
            let _ = loco.mpc_input(&standing_estimate(&robot, &body, 0.0), 0.0, Self::CMD, None);
            Self {
                robot,
                body,
                settings,
                loco,
            }
        }

        /// The MPC problem at controller time `t` (the robot still in its home pose).
        fn input_at(&mut self, t: f64) -> MpcInput {
            let est = standing_estimate(&self.robot, &self.body, t);
            self.loco.mpc_input(&est, t, Self::CMD, None)
        }
    }

    /// The largest |τ_j| of the torque-limited forces of `plan` (τ = −T f).
    fn largest_torque(input: &MpcInput, plan: &MpcPlan) -> f64 {
        torque_limited_stages(&input.contacts, input.stance_now)
            .map(|(k, leg)| {
                let t = input.torque_map[leg].expect("map of a foot on the ground");
                (t * plan.forces[k][leg]).amax()
            })
            .fold(0.0, f64::max)
    }

    /// With `torque_limits` set, the forces of the feet on the ground respect limits that the
    /// free plan exceeds; without it the same limits are ignored.
    #[test]
    fn torque_rows_keep_the_stance_forces_within_the_joint_limits() {
        let mut w = Walking::new();
        let (body, settings) = (w.body.clone(), w.settings.clone());
        let t = 1.3;
        let input = w.input_at(t);
        assert!(input.stance_now.iter().filter(|s| **s).count() >= 3);
        let free = Mpc::new(w.loco.mpc_model(), settings.mpc.clone()).solve(&input);
        assert_eq!(free.status, MpcStatus::Solved);
        let worst = largest_torque(&input, &free);
        assert!(worst > 1.0, "{worst} N·m");
        let limit = 0.8 * worst;
        let model = MpcModel {
            torque_limit_nm: [limit; 3],
            ..w.loco.mpc_model()
        };
        let ignored = Mpc::new(model.clone(), settings.mpc.clone()).solve(&input);
        assert!((largest_torque(&input, &ignored) - worst).abs() < 1e-6);
        let limited = MpcSettings {
            torque_limits: true,
            ..settings.mpc.clone()
        };
        let plan = Mpc::new(model, limited).solve(&input);
        assert_eq!(plan.status, MpcStatus::Solved);
        let got = largest_torque(&input, &plan);
        assert!(got <= limit + 1e-3, "{got} > {limit} N·m");
        // The body is still carried: the first stage's forces hold its weight up.
        let fz: f64 = plan.forces[0].iter().map(|f| f.z).sum();
        assert!(fz > 0.8 * body.mass_kg * 9.81, "{fz} N");
    }

    /// The walking plan at t = 1.3 s with the trunk moving vertically at `v_z`, solved free and
    /// with `bounded` settings: the weight m·g and each plan's per-stage normal-force sums, and
    /// the bounded plan's contacts.
    fn normal_force_sums(
        v_z: f64,
        bounded: impl Fn(MpcSettings) -> MpcSettings,
    ) -> (f64, Vec<f64>, Vec<f64>, Vec<[bool; 4]>) {
        let mut w = Walking::new();
        let (body, settings) = (w.body.clone(), w.settings.clone());
        let mut input = w.input_at(1.3);
        input.x0.v.z = v_z;
        let sums = |plan: &MpcPlan| -> Vec<f64> {
            plan.forces
                .iter()
                .map(|f| f.iter().map(|f| f.z).sum())
                .collect()
        };
        let free = Mpc::new(w.loco.mpc_model(), settings.mpc.clone()).solve(&input);
        assert_eq!(free.status, MpcStatus::Solved);
        let plan = Mpc::new(w.loco.mpc_model(), bounded(settings.mpc.clone())).solve(&input);
        assert_eq!(plan.status, MpcStatus::Solved);
        (body.mass_kg * 9.81, sums(&free), sums(&plan), plan.contacts)
    }

    /// A trunk rising at 0.5 m/s makes the free plan carry less than 0.7 m·g at its first stage
    /// (it lets the trunk decelerate under gravity); with `total_normal_force_min_fraction =
    /// 0.9` no stage with two or more stance feet carries less than 0.9 m·g.
    #[test]
    fn the_normal_force_floor_holds_every_stage_up() {
        let (weight, free, got, contacts) = normal_force_sums(0.5, |s| MpcSettings {
            total_normal_force_min_fraction: Some(0.9),
            ..s
        });
        assert!(free[0] < 0.7 * weight, "{} N of {weight} N", free[0]);
        for (k, sum) in got.iter().enumerate() {
            if contacts[k].iter().filter(|c| **c).count() >= 2 {
                assert!(*sum >= 0.9 * weight - 1e-3, "stage {k}: {got:?}");
            }
        }
        assert!(got[0] < 0.95 * weight, "{} N", got[0]);
    }

    /// How far each landing of `plan` moved its foothold inwards (towards the trunk's
    /// centreline, heading +x) from eq. (1)–(4)'s, for the legs landing inside the horizon.
    fn inward_moves(input: &MpcInput, plan: &MpcPlan) -> Vec<f64> {
        (0..4)
            .filter_map(|leg| {
                let p = plan.footholds[leg]?;
                let r = input.foot_ref[input.contacts.len() - 1][leg];
                Some(leg_sign_y(leg) * (r.y - p.y))
            })
            .collect()
    }

    /// The crawl's plan moves a foothold inwards (here by 1 cm; walking with the bar on the
    /// circuit, the front feet by the full 3 cm); with `foothold_max_inward_m = 0` none moves
    /// inwards.
    #[test]
    fn the_inward_bound_keeps_the_footholds_from_moving_inwards() {
        let mut w = Walking::new();
        let settings = w.settings.clone();
        let mut moved = Vec::new();
        let mut bounded = Vec::new();
        for t in [1.3, 1.8, 2.3, 2.8] {
            let input = w.input_at(t);
            let free = Mpc::new(w.loco.mpc_model(), settings.mpc.clone()).solve(&input);
            moved.extend(inward_moves(&input, &free));
            let mpc = MpcSettings {
                foothold_max_inward_m: Some(0.0),
                ..settings.mpc.clone()
            };
            let plan = Mpc::new(w.loco.mpc_model(), mpc).solve(&input);
            assert_eq!(plan.status, MpcStatus::Solved);
            bounded.extend(inward_moves(&input, &plan));
        }
        let bound = settings.mpc.foothold_max_deviation_m;
        assert!(!moved.is_empty() && moved.len() == bounded.len());
        assert!(
            moved.iter().any(|m| *m > 0.005),
            "free inward moves {moved:?}"
        );
        assert!(moved.iter().all(|m| *m <= bound + 1e-6), "{moved:?}");
        assert!(
            bounded.iter().all(|m| *m <= 1e-6),
            "inward moves with the bound at 0: {bounded:?}"
        );
    }

    /// Solved tight, the structured interior point gives clarabel's solution (within 0.01 N on
    /// every force of every stage) on the crawl's problems over two gait cycles, without a
    /// fallback: its Newton systems are the QP's, exactly.
    #[test]
    fn the_structured_solver_agrees_with_clarabel() {
        let mut w = Walking::new();
        let settings = w.settings.mpc.clone();
        let exact = MpcSettings {
            tolerance: 1e-9,
            ..settings.clone()
        };
        let mut structured = Mpc::new(w.loco.mpc_model(), exact);
        let tight = MpcSettings {
            solver: MpcSolver::Clarabel,
            tolerance: 1e-9,
            max_iterations: 200,
            ..settings
        };
        let mut reference = Mpc::new(w.loco.mpc_model(), tight);
        let mut worst = 0.0f64;
        for i in 0..120 {
            let input = w.input_at(0.5 + 0.02 * i as f64);
            let a = structured.solve(&input);
            let b = reference.solve(&input);
            assert_eq!((a.status, b.status), (MpcStatus::Solved, MpcStatus::Solved));
            assert!(!a.fallback);
            for (fa, fb) in a.forces.iter().zip(&b.forces) {
                for leg in 0..4 {
                    worst = worst.max((fa[leg] - fb[leg]).amax());
                }
            }
        }
        assert_eq!(structured.fallbacks, 0);
        assert!(worst < 0.01, "{worst} N");
    }

    #[test]
    fn the_outward_axis_follows_the_heading() {
        use crate::mpc::problem::lateral_axis;
        use std::f64::consts::{FRAC_PI_2, PI};
        // Heading +x: the left legs (FL, RL) point to +y, the right ones to −y.
        assert_eq!(lateral_axis(0.0, 0), (1, 1.0));
        assert_eq!(lateral_axis(0.0, 3), (1, -1.0));
        // Heading −x (the return lane): mirrored.
        assert_eq!(lateral_axis(PI, 2), (1, -1.0));
        assert_eq!(lateral_axis(-PI, 1), (1, 1.0));
        // Heading +y: the left is −x.
        assert_eq!(lateral_axis(FRAC_PI_2, 0), (0, -1.0));
        assert_eq!(lateral_axis(FRAC_PI_2, 1), (0, 1.0));
    }
}
