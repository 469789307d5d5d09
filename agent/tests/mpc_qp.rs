//! The MPC QP on synthetic states of a standing/crawling robot: physically sensible solutions
//! (weight carried, friction respected, footholds near the nominal ones, ZMP kept inside).

use nalgebra::Vector3;
use pacc_agent::locomotion::Locomotion;
use pacc_agent::model::BodyModel;
use pacc_agent::mpc::solver::Mpc;
use pacc_agent::mpc::MpcStatus;
use pacc_protocol::controller::{MpcKind, WalkSettings};
use pacc_protocol::robot::{ArmDescription, RobotDescription};
use pacc_protocol::scenario::ArmMount;

use pacc_agent::estimator::standing_estimate;

#[test]
fn crawl_plans_carry_the_weight_respect_friction_and_keep_footholds_nominal() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
    let settings = WalkSettings::default();
    let mut loco = Locomotion::new(model.clone(), settings.clone(), MpcKind::Pacc);
    let mut mpc = Mpc::new(loco.mpc_model(), settings.mpc.clone());
    let weight = model.mass_kg * 9.81;
    // The gait starts at t = 0.5 s and the first foot lifts at 0.7 s: a robot standing still at
    // the centre is a state the plans of that time start from.
    for step in 0..12 {
        let t = step as f64 * 0.05;
        let est = standing_estimate(&robot, &model, t);
        let input = loco.mpc_input(&est, t, [0.0; 3], None);
        let plan = mpc.solve(&input);
        assert_eq!(plan.status, MpcStatus::Solved, "t = {t}");
        let fz: f64 = plan.forces[0].iter().map(|f| f.z).sum();
        assert!(
            (fz - weight).abs() < 0.05 * weight,
            "t = {t}: Σfz = {fz}, weight {weight}"
        );
        for (k, stage) in plan.forces.iter().enumerate() {
            for (leg, f) in stage.iter().enumerate() {
                if plan.contacts[k][leg] {
                    assert!(
                        f.z >= -1e-6
                            && f.x.abs() <= 0.5 * f.z + 1e-4
                            && f.y.abs() <= 0.5 * f.z + 1e-4,
                        "t {t} k {k} leg {leg}: {f}"
                    );
                } else {
                    assert_eq!(*f, Vector3::zeros());
                }
            }
        }
        for leg in 0..4 {
            if let Some(p) = plan.footholds[leg] {
                let k = (0..input.contacts.len())
                    .find(|&k| {
                        input.contacts[k][leg]
                            && (k == 0 && !input.stance_now[leg]
                                || k > 0 && !input.contacts[k - 1][leg])
                    })
                    .expect("landing stage");
                let r = input.foot_ref[k][leg];
                let d = ((p.x - r.x).powi(2) + (p.y - r.y).powi(2)).sqrt();
                assert!(
                    d < 0.08,
                    "t = {t} leg {leg}: foothold {p} vs nominal {r} ({d:.3} m)"
                );
            }
        }
        let slack: f64 = plan.zmp_slack.iter().sum();
        assert!(slack < 1e-3, "t = {t}: ZMP slack used {slack}");
    }
}
