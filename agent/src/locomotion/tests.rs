//! Tests of the walking controller.
use super::touchdown::hits_a_face;
use super::*;
use crate::estimator::standing_estimate;
use pacc_protocol::robot::{ArmDescription, RobotDescription};
use pacc_protocol::scenario::ArmMount;

/// Eq. (2) with `SupportModel::Centred` against the ZMP of a body standing still under its
/// weight and the hook force, with moments taken about the ground.
#[test]
fn delta_pa_is_the_static_zmp_shift_with_the_hook_height_above_the_ground() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Back);
    let centred = WalkSettings {
        support: SupportModel::Centred,
        ..WalkSettings::default()
    };
    let loco = Locomotion::new(model.clone(), centred.clone(), MpcKind::Pacc);
    let est = standing_estimate(&robot, &model, 0.0);
    let (fx, fz, behind, height) = (-20.0, -30.0, 0.4, 0.55);
    let tip = Vector3::new(est.com.x - behind, est.com.y, height);
    let w = ArmWrench {
        f_tip_b: Vector3::zeros(),
        f_world: Vector3::new(fx, 0.0, fz),
        tau_world: Vector3::zeros(),
        tip_world: tip,
        tip_rel_com_b: tip - est.com,
        k_bar_xy: [0.0; 2],
        k_gravity: 0.0,
    };
    // x = (m g x_c + h_tip f_x − x_tip f_z) / (m g − f_z).
    let mg = model.mass_kg * GRAVITY_M_S2;
    let zmp = (mg * est.com.x + height * fx - tip.x * fz) / (mg - fz);
    let d = loco.delta_pa(&est, Some(&w), 0.0);
    assert!(
        (d.x - (zmp - est.com.x)).abs() < 1e-9,
        "{d} vs {}",
        zmp - est.com.x
    );
    assert!(d.y.abs() < 1e-9);
    // On a 0.2 m step the same hook, 0.2 m lower above its ground, shifts the ZMP less.
    let d_step = loco.delta_pa(&est, Some(&w), 0.2);
    assert!((d_step.x - d.x - (-0.2 * fx / (mg - fz))).abs() < 1e-9);
    // The legacy support model measures the hook's height from the CoM instead.
    let legacy = Locomotion::new(model.clone(), WalkSettings::default(), MpcKind::Pacc);
    let d_legacy = legacy.delta_pa(&est, Some(&w), 0.0);
    assert!((d_legacy.x - d.x - (-est.com.z * fx / (mg - fz))).abs() < 1e-9);
    assert_eq!(
        Locomotion::new(model, centred, MpcKind::Plain).delta_pa(&est, Some(&w), 0.0),
        Vector2::zeros()
    );
}

/// A hind foot lifting off 8 cm above the front foot on its side (a step down) keeps its apex
/// `SWING_HIP_CLEARANCE_M` below its hip; level ground, a step up and front feet keep the
/// settings' height.
#[test]
fn swing_apex_stays_below_the_hip_only_for_a_hind_foot_stepping_down() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Back);
    let settings = WalkSettings {
        swing_height_m: 0.18,
        ..WalkSettings::default()
    };
    let est = standing_estimate(&robot, &model, 0.0);
    let height = |raised: [usize; 2], dz: f64, leg: usize| {
        let mut loco = Locomotion::new(model.clone(), settings.clone(), MpcKind::Pacc);
        let mut pts = est.feet_w;
        for l in raised {
            pts[l].z += dz;
        }
        loco.contact_pts = Some(pts);
        loco.lift_off[leg] = pts[leg];
        let target = pts[leg] - Vector3::new(0.0, 0.0, settings.touchdown.depth_m());
        (loco.swing_height(&est, leg, &target), pts[leg].z)
    };
    let (rl, fl) = (2, 0);
    let hip_z = (est.base_pos + est.rot * model.hips_b[rl]).z;
    let (h, lo_z) = height([2, 3], 0.08, rl);
    assert!(h < settings.swing_height_m - 0.01, "{h}");
    assert!(
        (lo_z + h - (hip_z - SWING_HIP_CLEARANCE_M)).abs() < 1e-9,
        "{h}"
    );
    assert_eq!(height([2, 3], 0.0, rl).0, settings.swing_height_m);
    assert_eq!(height([0, 1], 0.08, rl).0, settings.swing_height_m);
    assert_eq!(height([2, 3], 0.08, fl).0, settings.swing_height_m);
    // A step far higher than the hip allows still lifts the foot the minimum.
    assert_eq!(height([2, 3], 0.3, rl).0, MIN_SWING_HEIGHT_M);
}

/// The stumble test: a touch above the lift-off, held back from and below the path, is a step
/// face; a touch on the way down onto a step, one at the lift-off height, or one on the path
/// is not.
#[test]
fn a_swing_foot_held_back_below_its_path_has_hit_a_face() {
    let lift_off = Vector3::new(0.0, 0.0, 0.02);
    let rising_path = Vector3::new(0.06, 0.0, 0.15);
    assert!(hits_a_face(
        &lift_off,
        &rising_path,
        &Vector3::new(0.01, 0.0, 0.10)
    ));
    // Landing on a step: the path already goes below the foot.
    let descending_path = Vector3::new(0.12, 0.0, 0.05);
    assert!(!hits_a_face(
        &lift_off,
        &descending_path,
        &Vector3::new(0.07, 0.0, 0.18)
    ));
    // Still at the ground it left, or on its path.
    assert!(!hits_a_face(
        &lift_off,
        &rising_path,
        &Vector3::new(0.01, 0.0, 0.04)
    ));
    assert!(!hits_a_face(
        &lift_off,
        &rising_path,
        &Vector3::new(0.05, 0.0, 0.12)
    ));
}

#[test]
fn polygon_margin_is_positive_inside_and_negative_outside() {
    let feet = [
        Vector3::new(0.2, 0.1, 0.0),
        Vector3::new(0.2, -0.1, 0.0),
        Vector3::new(-0.2, 0.1, 0.0),
        Vector3::new(-0.2, -0.1, 0.0),
    ];
    let m = polygon_margin(&Vector2::new(0.0, 0.0), &feet, &[true; 4]).unwrap();
    assert!((m - 0.1).abs() < 1e-12);
    let m = polygon_margin(&Vector2::new(0.0, 0.15), &feet, &[true; 4]).unwrap();
    assert!((m + 0.05).abs() < 1e-12);
    // Without FL the triangle FR–RL–RR: the centre lies on the FR–RL diagonal.
    let m = polygon_margin(&Vector2::new(0.0, 0.0), &feet, &[false, true, true, true]).unwrap();
    assert!(m.abs() < 1e-12);
    assert_eq!(
        polygon_margin(&Vector2::zeros(), &feet, &[true, false, false, true]),
        None
    );
}

/// A robot stopped after walking stands still on four feet (its gait paused, its command
/// zero) once its averaged command is zero; asked to walk, it steps again; a command
/// flickering about zero does not start it. Before its first command it steps in place.
#[test]
fn a_robot_stopped_stands_still_and_walks_on_when_asked() {
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Back);
    let est = standing_estimate(&robot, &model, 0.0);
    let mut loco = Locomotion::new(model, WalkSettings::default(), MpcKind::Pacc);
    let tick = 0.002;
    let run = |loco: &mut Locomotion, from: f64, until: f64, cmd: &dyn Fn(f64) -> [f64; 3]| {
        let (mut stepped, mut t) = (false, from);
        while t < until {
            let (_, diag) = loco.torques(&est, t, cmd(t), None);
            stepped |= !diag.stance.iter().all(|s| *s);
            t += tick;
        }
        stepped
    };
    // Before its first command it steps in place, as the gait starts.
    assert!(run(&mut loco, 0.0, 3.0, &|_| [0.0; 3]));
    assert!(!loco.standing_still());
    // Walking at 0.1 m/s, it steps.
    assert!(run(&mut loco, 3.0, 6.0, &|_| [0.1, 0.0, 0.0]));
    // Stopped: within the averaging window and the wait for four feet down, it stands…
    run(&mut loco, 6.0, 8.5, &|_| [0.0; 3]);
    assert!(loco.standing_still());
    // …and plans on four feet, whatever small command it is asked for.
    let input = loco.mpc_input(&est, 8.5, [0.01, 0.0, 0.0], None);
    assert!(input.contacts.iter().all(|c| c.iter().all(|s| *s)));
    // A command flickering ±0.03 m/s about zero (a payload swinging at the guidance's dead
    // zone) does not start it…
    let flicker = |t: f64| {
        [
            0.03 * (std::f64::consts::TAU * t / 0.8).sin().signum(),
            0.0,
            0.0,
        ]
    };
    assert!(!run(&mut loco, 8.5, 14.0, &flicker));
    assert!(loco.standing_still());
    // …the operator's smallest key step does, within a second.
    run(&mut loco, 14.0, 15.0, &|_| [0.05, 0.0, 0.0]);
    assert!(!loco.standing_still());
}
