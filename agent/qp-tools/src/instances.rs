//! The bench's MPC instances, recorded in a toy closed loop (no MuJoCo): a standing Aliengo +
//! PACC arm commanded to crawl at 0.2 m/s; every 10 ms `Locomotion::mpc_input` builds the
//! problem from the current state, the agent's `Mpc` solves it, and the single rigid body is
//! integrated 10 ms ahead (explicit Euler, 1 ms steps) under the plan's first-stage forces,
//! picked per leg as `Locomotion::torques` does. Stance feet stay put; a swinging foot moves
//! linearly from its lift-off point to the plan's foothold (or the reference) and lands there.

use nalgebra::{Matrix3, Vector3};
use pacc_agent::estimator::{standing_estimate, Estimate};
use pacc_agent::gait::{Gait, LegPhase};
use pacc_agent::geometry::{rot_x, rot_y, rot_z, GRAVITY_M_S2};
use pacc_agent::locomotion::{GaitKind, Locomotion, WalkSettings};
use pacc_agent::model::BodyModel;
use pacc_agent::mpc::problem::euler_rate_matrix;
use pacc_agent::mpc::solver::Mpc;
use pacc_agent::mpc::{MpcInput, MpcModel, MpcPlan, MpcSettings, MpcStatus};
use pacc_protocol::controller::{MpcKind, MpcSolver};
use pacc_protocol::robot::RobotDescription;

/// The MPC runs every 10 ms (5 control ticks of 2 ms).
pub const SOLVE_PERIOD_S: f64 = 0.01;
/// Integration step of the toy rigid body.
const SIM_DT_S: f64 = 0.001;
/// Recorded time: the gait starts 0.5 s in, so 5 s of crawl (2.5 cycles).
pub const DURATION_S: f64 = 5.5;
/// Commanded forward speed.
pub const VX_M_S: f64 = 0.2;

/// Single-rigid-body state.
#[derive(Debug, Clone, Copy)]
struct Body {
    theta: Vector3<f64>,
    r: Vector3<f64>,
    omega_b: Vector3<f64>,
    v: Vector3<f64>,
}

fn rotation(theta: &Vector3<f64>) -> Matrix3<f64> {
    rot_z(theta.z) * rot_y(theta.y) * rot_x(theta.x)
}

/// One explicit Euler step of the rigid body under `forces` at `feet` (world frame).
fn integrate(
    x: &mut Body,
    feet: &[Vector3<f64>; 4],
    forces: &[Vector3<f64>; 4],
    model: &MpcModel,
    dt: f64,
) {
    let rot = rotation(&x.theta);
    let mut f_sum = Vector3::zeros();
    let mut tau = Vector3::zeros();
    for (p, f) in feet.iter().zip(forces) {
        f_sum += f;
        tau += (p - x.r).cross(f);
    }
    let acc = f_sum / model.mass_kg + Vector3::new(0.0, 0.0, -GRAVITY_M_S2);
    let i = model.inertia_b;
    let i_inv = i.try_inverse().expect("inertia");
    let omega_dot = i_inv * (rot.transpose() * tau - x.omega_b.cross(&(i * x.omega_b)));
    let theta_dot = euler_rate_matrix(&x.theta) * x.omega_b;
    x.theta += dt * theta_dot;
    x.r += dt * x.v;
    x.v += dt * acc;
    x.omega_b += dt * omega_dot;
}

/// The estimate consistent with the rigid body and the feet (joints stay at home: `mpc_input`
/// only reads feet_w, com, rpy, omega_b and com_vel).
fn estimate(
    model: &BodyModel,
    home: &Estimate,
    x: &Body,
    feet: &[Vector3<f64>; 4],
    contact: [bool; 4],
    t: f64,
) -> Estimate {
    let rot = rotation(&x.theta);
    let base_pos = x.r - rot * model.com_offset_b;
    Estimate {
        t_s: t,
        rot,
        rpy: x.theta,
        omega_b: x.omega_b,
        base_pos,
        base_vel: x.v - rot * x.omega_b.cross(&model.com_offset_b),
        com: x.r,
        com_vel: x.v,
        q: home.q,
        dq: [[0.0; 3]; 4],
        feet_b: feet.map(|p| rot.transpose() * (p - base_pos)),
        jac: home.jac,
        feet_w: *feet,
        contact,
        // The MPC does not read the foot force sensors.
        foot_force_w: [Vector3::zeros(); 4],
    }
}

/// Stage of the first touch-down of `leg` inside the horizon.
pub fn landing_stage(input: &MpcInput, leg: usize) -> Option<usize> {
    (0..input.contacts.len()).find(|&k| {
        let prev = if k == 0 {
            input.stance_now[leg]
        } else {
            input.contacts[k - 1][leg]
        };
        input.contacts[k][leg] && !prev
    })
}

/// What the toy closed loop recorded.
pub struct Recording {
    /// The instances, in order.
    pub inputs: Vec<MpcInput>,
    /// Failed solves.
    pub failed: usize,
    /// CoM at the start.
    pub com_start: Vector3<f64>,
    /// CoM at the end.
    pub com_end: Vector3<f64>,
    /// CoM height range.
    pub z_range: (f64, f64),
    /// Largest |roll|, |pitch|.
    pub max_roll_pitch: (f64, f64),
    /// Largest ZMP slack.
    pub max_slack: f64,
}

/// Runs the toy closed loop and returns the MPC instances it solved.
pub fn record(robot: &RobotDescription, model: &BodyModel, settings: &WalkSettings) -> Recording {
    let mut loco = Locomotion::new(model.clone(), settings.clone(), MpcKind::Plain);
    let mm = loco.mpc_model();
    // Recorded with clarabel, the reference solver, so that the instances do not depend on the
    // solver under test.
    let reference = MpcSettings {
        solver: MpcSolver::Clarabel,
        ..settings.mpc.clone()
    };
    let mut mpc = Mpc::new(mm.clone(), reference);
    let gait = match settings.gait {
        GaitKind::Crawl => Gait::crawl(),
        GaitKind::Trot => Gait::trot(),
    };
    let dt_mpc = settings.mpc.dt_s;
    // The controller's clock starts at the first mpc_input call (t = 0); the gait gait_start_s later.
    let t_gait0 = settings.gait_start_s;
    let home = standing_estimate(robot, model, 0.0);
    let mut x = Body {
        theta: home.rpy,
        r: home.com,
        omega_b: Vector3::zeros(),
        v: Vector3::zeros(),
    };
    let mut feet = home.feet_w;
    let mut lift_off = feet;
    let mut target = feet;
    let mut stance = [true; 4];
    let mut plan: Option<(f64, MpcPlan)> = None;
    let mut rec = Recording {
        inputs: Vec::new(),
        failed: 0,
        com_start: x.r,
        com_end: x.r,
        z_range: (x.r.z, x.r.z),
        max_roll_pitch: (0.0, 0.0),
        max_slack: 0.0,
    };
    let n_solves = (DURATION_S / SOLVE_PERIOD_S).round() as usize;
    let n_sub = (SOLVE_PERIOD_S / SIM_DT_S).round() as usize;
    for step in 0..n_solves {
        let t = step as f64 * SOLVE_PERIOD_S;
        let est = estimate(model, &home, &x, &feet, stance, t);
        let input = loco.mpc_input(&est, t, [VX_M_S, 0.0, 0.0], None);
        let p = mpc.solve(&input);
        if p.status == MpcStatus::Failed {
            rec.failed += 1; // keep flying the previous plan, as the agent does
        } else {
            rec.max_slack = p.zmp_slack.iter().copied().fold(rec.max_slack, f64::max);
            plan = Some((t, p));
        }
        for (leg, tgt) in target.iter_mut().enumerate() {
            if let Some(k) = landing_stage(&input, leg) {
                let fh = plan.as_ref().and_then(|(_, p)| p.footholds[leg]);
                *tgt = fh.unwrap_or(input.foot_ref[k][leg]);
            }
        }
        rec.inputs.push(input);
        for s in 0..n_sub {
            let ts = t + s as f64 * SIM_DT_S;
            let tg = ts - t_gait0;
            for leg in 0..4 {
                let phase = gait.leg_phase(leg, tg);
                let now = matches!(phase, LegPhase::Stance { .. });
                if stance[leg] && !now {
                    lift_off[leg] = feet[leg];
                }
                if !stance[leg] && now {
                    feet[leg] = Vector3::new(target[leg].x, target[leg].y, lift_off[leg].z);
                }
                if let LegPhase::Swing { progress, .. } = phase {
                    let xy =
                        lift_off[leg].xy() + progress * (target[leg].xy() - lift_off[leg].xy());
                    let z = lift_off[leg].z
                        + 4.0 * settings.swing_height_m * progress * (1.0 - progress);
                    feet[leg] = Vector3::new(xy.x, xy.y, z);
                }
                stance[leg] = now;
            }
            let n_stance = stance.iter().filter(|s| **s).count().max(1) as f64;
            let forces: [Vector3<f64>; 4] = std::array::from_fn(|leg| {
                if !stance[leg] {
                    return Vector3::zeros();
                }
                let nominal = Vector3::new(0.0, 0.0, mm.mass_kg * GRAVITY_M_S2 / n_stance);
                plan.as_ref()
                    .and_then(|(tp, p)| {
                        let j = (((ts - tp) / dt_mpc).floor().max(0.0) as usize)
                            .min(p.forces.len() - 1);
                        (j..p.forces.len().min(j + 2))
                            .find(|&j| p.contacts[j][leg])
                            .map(|j| p.forces[j][leg])
                    })
                    .unwrap_or(nominal)
            });
            integrate(&mut x, &feet, &forces, &mm, SIM_DT_S);
        }
        rec.com_end = x.r;
        rec.z_range = (rec.z_range.0.min(x.r.z), rec.z_range.1.max(x.r.z));
        rec.max_roll_pitch = (
            rec.max_roll_pitch.0.max(x.theta.x.abs()),
            rec.max_roll_pitch.1.max(x.theta.y.abs()),
        );
    }
    rec
}
