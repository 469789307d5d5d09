//! The structured interior point against clarabel on the bench's instances: the 550 problems of
//! the toy crawl near the origin and the same problems moved 10 m along x and y.

use nalgebra::Vector3;
use pacc_agent::locomotion::{Locomotion, WalkSettings};
use pacc_agent::model::BodyModel;
use pacc_agent::mpc::solver::Mpc;
use pacc_agent::mpc::{MpcSettings, MpcSolver, MpcStatus};
use pacc_protocol::controller::MpcKind;
use pacc_protocol::robot::{ArmDescription, RobotDescription};
use pacc_protocol::scenario::ArmMount;
use pacc_qp_tools::instances::record;

/// At the agent's settings, every first-stage force is within 1 N of clarabel's 1e-8 solution
/// (issue 2/6's accuracy goal), every solve converges without the fallback, and the footholds
/// agree within 5 mm (a sixth of the ±3 cm foothold box, below the swing foot's tracking error).
#[test]
fn the_structured_solver_matches_clarabel_on_every_bench_instance() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
    let settings = WalkSettings::default();
    assert_eq!(settings.mpc.solver, MpcSolver::Riccati);
    let mm = Locomotion::new(model.clone(), settings.clone(), MpcKind::Plain).mpc_model();
    let near = record(&robot, &model, &settings).inputs;
    let far: Vec<_> = near
        .iter()
        .map(|i| i.translated(Vector3::new(10.0, 10.0, 0.0)))
        .collect();
    let tight = MpcSettings {
        solver: MpcSolver::Clarabel,
        tolerance: 1e-8,
        max_iterations: 200,
        ..settings.mpc.clone()
    };
    let mut structured = Mpc::new(mm.clone(), settings.mpc.clone());
    let mut reference = Mpc::new(mm, tight);
    let (mut worst_force, mut worst_foothold) = (0.0f64, 0.0f64);
    for input in near.iter().chain(&far) {
        let a = structured.solve(input);
        let b = reference.solve(input);
        assert_eq!(b.status, MpcStatus::Solved);
        assert_eq!(a.status, MpcStatus::Solved);
        assert!(!a.fallback);
        for leg in 0..4 {
            worst_force = worst_force.max((a.forces[0][leg] - b.forces[0][leg]).norm());
            if let (Some(p), Some(q)) = (a.footholds[leg], b.footholds[leg]) {
                worst_foothold = worst_foothold.max((p - q).norm());
            }
        }
    }
    assert_eq!(structured.fallbacks, 0);
    assert!(worst_force <= 1.0, "{worst_force} N");
    assert!(worst_foothold <= 5e-3, "{worst_foothold} m");
}
