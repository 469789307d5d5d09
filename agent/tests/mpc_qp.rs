//! The MPC QP on synthetic states of a standing/crawling robot: physically sensible solutions
//! (weight carried, friction respected, footholds near the nominal ones, ZMP kept inside).

use nalgebra::Vector3;
use pacc_agent::estimator::Estimate;
use pacc_agent::kinematics::LegKinematics;
use pacc_agent::locomotion::Locomotion;
use pacc_agent::model::BodyModel;
use pacc_agent::mpc::solver::Mpc;
use pacc_agent::mpc::MpcStatus;
use pacc_protocol::controller::WalkSettings;
use pacc_protocol::robot::{ArmDescription, RobotDescription};
use pacc_protocol::scenario::ArmMount;

fn standing_estimate(model: &BodyModel, robot: &RobotDescription, t: f64) -> Estimate {
    let kin = LegKinematics::new(robot);
    let rot = nalgebra::Matrix3::identity();
    let base = Vector3::new(0.0, 0.0, robot.home_base_height_m());
    let q = [robot.home_q_rad; 4];
    let mut feet_b = [Vector3::zeros(); 4];
    let mut jac = [nalgebra::Matrix3::zeros(); 4];
    for leg in 0..4 {
        let (p, j) = kin.foot_and_jacobian(leg, q[leg]);
        feet_b[leg] = p;
        jac[leg] = j;
    }
    Estimate {
        t_s: t,
        rot,
        rpy: Vector3::zeros(),
        omega_b: Vector3::zeros(),
        base_pos: base,
        base_vel: Vector3::zeros(),
        com: base + model.com_offset_b,
        com_vel: Vector3::zeros(),
        q,
        dq: [[0.0; 3]; 4],
        feet_b,
        jac,
        feet_w: feet_b.map(|p| base + p),
        contact: [true; 4],
    }
}

#[test]
fn crawl_plans_carry_the_weight_respect_friction_and_keep_footholds_nominal() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
    let settings = WalkSettings::default();
    let mut loco = Locomotion::new(model.clone(), settings.clone(), true);
    let mut mpc = Mpc::new(loco.mpc_model(), settings.mpc.clone());
    let weight = model.mass_kg * 9.81;
    // The gait starts at t = 0.5 s and the first foot lifts at 0.7 s: a robot standing still at
    // the centre is a state the plans of that time start from.
    for step in 0..12 {
        let t = step as f64 * 0.05;
        let est = standing_estimate(&model, &robot, t);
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

#[test]
#[ignore]
fn debug_print_plan() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
    let settings = WalkSettings::default();
    let mut loco = Locomotion::new(model.clone(), settings.clone(), true);
    let mut mpc = Mpc::new(loco.mpc_model(), settings.mpc.clone());
    let t: f64 = std::env::var("T")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.55);
    let est = standing_estimate(&model, &robot, 0.0);
    let _ = loco.mpc_input(&est, 0.0, [0.0; 3], None);
    let est = standing_estimate(&model, &robot, t);
    let input = loco.mpc_input(&est, t, [0.0; 3], None);
    let plan = mpc.solve(&input);
    println!(
        "status {:?} it {} x0 {:?}",
        plan.status, plan.iterations, input.x0
    );
    for k in 0..plan.forces.len() {
        let fz: f64 = plan.forces[k].iter().map(|f| f.z).sum();
        let s = plan.states[k];
        println!("k {k} c {:?} fz {fz:.1} r {:.4} {:.4} {:.4} th {:.4} {:.4} {:.4} v {:.3} {:.3} {:.3} slack {:.4}", input.contacts[k],
            s.r.x, s.r.y, s.r.z, s.theta.x, s.theta.y, s.theta.z, s.v.x, s.v.y, s.v.z, plan.zmp_slack[k]);
    }
    println!("footholds {:?}", plan.footholds);
}

#[test]
#[ignore]
fn debug_print_loaded_plan() {
    use pacc_agent::arm::ArmModel;
    let robot = RobotDescription::aliengo();
    let arm_desc = ArmDescription::pacc();
    let model = BodyModel::new(&robot, &arm_desc, ArmMount::Front);
    let settings = WalkSettings::default();
    let mut loco = Locomotion::new(
        model.clone(),
        settings.clone(),
        std::env::var("PLAIN").is_err(),
    );
    let mut mpc = Mpc::new(loco.mpc_model(), settings.mpc.clone());
    let t: f64 = std::env::var("T")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.55);
    let arm = ArmModel::new(&arm_desc, ArmMount::Front);
    let est0 = standing_estimate(&model, &robot, 0.0);
    let mut w = arm
        .wrench(
            [0.0, 0.7, 0.0],
            [0.0; 3],
            &est0.rot,
            &est0.base_pos,
            &model.com_offset_b,
        )
        .unwrap();
    w.f_world = Vector3::new(0.0, 0.0, -34.0);
    w.tau_world = w.tip_rel_com_b.cross(&w.f_world);
    println!("wrench {w:?}");
    let _ = loco.mpc_input(&est0, 0.0, [0.0; 3], Some(&w));
    let est = standing_estimate(&model, &robot, t);
    let input = loco.mpc_input(&est, t, [0.0; 3], Some(&w));
    println!("dist {:?}", input.disturbance);
    let plan = mpc.solve(&input);
    println!(
        "status {:?} it {} x0 {:?}",
        plan.status, plan.iterations, input.x0
    );
    for k in 0..plan.forces.len() {
        let fz: f64 = plan.forces[k].iter().map(|f| f.z).sum();
        let fx: f64 = plan.forces[k].iter().map(|f| f.x).sum();
        let s = plan.states[k];
        println!("k {k} c {:?} fz {fz:.1} fx {fx:.1} r {:.4} {:.4} {:.4} th {:.4} {:.4} v {:.3} {:.3} {:.3} slack {:.4}", input.contacts[k],
            s.r.x, s.r.y, s.r.z, s.theta.x, s.theta.y, s.v.x, s.v.y, s.v.z, plan.zmp_slack[k]);
    }
    println!("footholds {:?}", plan.footholds);
}
