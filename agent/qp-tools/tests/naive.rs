//! The naive QP against the tuned one.

use clarabel::solver::DefaultSettings;
use pacc_agent::estimator::standing_estimate;
use pacc_agent::locomotion::{Locomotion, WalkSettings};
use pacc_agent::model::BodyModel;
use pacc_agent::mpc::solver::Mpc;
use pacc_agent::mpc::{MpcSettings, MpcStatus};
use pacc_protocol::controller::MpcKind;
use pacc_protocol::robot::ArmDescription;
use pacc_protocol::robot::RobotDescription;
use pacc_protocol::scenario::ArmMount;
use pacc_qp_tools::{lands, solve_naive};

/// Both formulations solved tight give the same first-stage forces, except where a foot
/// touches down at stage 0 (p₀ is data here, a foothold variable in the tuned QP).
#[test]
fn naive_and_tuned_agree_on_the_first_stage_forces() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
    let settings = WalkSettings::default();
    let tight = MpcSettings {
        tolerance: 1e-8,
        max_iterations: 200,
        ..settings.mpc.clone()
    };
    let mut loco = Locomotion::new(model.clone(), settings.clone(), MpcKind::Plain);
    let mm = loco.mpc_model();
    let mut mpc = Mpc::new(mm.clone(), tight.clone());
    let cmd = [0.2, 0.0, 0.0];
    let _ = loco.mpc_input(&standing_estimate(&robot, &model, 0.0), 0.0, cmd, None);
    let mut compared = 0;
    for step in 1..=24 {
        let t = 0.1 * step as f64;
        let input = loco.mpc_input(&standing_estimate(&robot, &model, t), t, cmd, None);
        if (0..4).any(|l| lands(&input, 0, l)) {
            continue;
        }
        let tuned = mpc.solve(&input);
        let naive = solve_naive(
            &input,
            &mm,
            &tight,
            DefaultSettings {
                verbose: false,
                ..DefaultSettings::default()
            },
        );
        assert_eq!(tuned.status, MpcStatus::Solved, "t = {t}");
        assert_eq!(naive.status, MpcStatus::Solved, "t = {t}");
        for leg in 0..4 {
            let d = (tuned.forces[0][leg] - naive.first_stage_forces()[leg]).norm();
            assert!(
                d < 0.05,
                "t = {t} leg {leg}: tuned {} naive {} ({d} N)",
                tuned.forces[0][leg],
                naive.forces[0][leg]
            );
        }
        compared += 1;
    }
    assert!(compared >= 20, "{compared} instances compared");
}
