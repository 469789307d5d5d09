//! Dumps one tick's MPC QP as JSON (P, q, A, b as CSC/vectors, cones, sizes, variable layout)
//! for debugging and for comparing solvers:
//!
//! ```text
//! pacc-qp-dump [--t-s 0.9] [--vx 0.2] [--naive] > qp.json
//! ```
//!
//! The instance is the one of `agent/tests/mpc_qp.rs`: an Aliengo with the PACC arm standing
//! still at the origin in its home pose, default `WalkSettings` (crawl), the controller started
//! at time 0 so that the gait starts `gait_start_s` later; `--t-s` is the GAIT time of the
//! dumped tick (the controller time is `gait_start_s + t`).

use clap::Parser;
use pacc_agent::estimator::standing_estimate;
use pacc_agent::locomotion::Locomotion;
use pacc_agent::model::BodyModel;
use pacc_agent::mpc::solver::Mpc;
use pacc_protocol::controller::MpcKind;
use pacc_protocol::controller::WalkSettings;
use pacc_protocol::robot::{ArmDescription, RobotDescription};
use pacc_protocol::scenario::ArmMount;
use pacc_qp_tools::json::{naive_layout_json, qp_json, tuned_layout_json};
use pacc_qp_tools::naive_qp;

#[derive(Parser, Debug)]
#[command(about = "Dump one tick's MPC QP (clarabel form) as JSON on stdout")]
struct Args {
    /// Gait time of the tick, seconds since the gait started.
    #[arg(long, default_value_t = 0.9)]
    t_s: f64,
    /// Commanded forward velocity (rate-limited by the controller as in the agent).
    #[arg(long, default_value_t = 0.2)]
    vx: f64,
    /// Dump the naive formulation (all inputs and states, one sparsity pattern) instead of the tuned one.
    #[arg(long)]
    naive: bool,
}

fn main() {
    let args = Args::parse();
    let robot = RobotDescription::aliengo();
    let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
    let settings = WalkSettings::default();
    let mut loco = Locomotion::new(model.clone(), settings.clone(), MpcKind::Pacc);
    let cmd = [args.vx, 0.0, 0.0];
    let _ = loco.mpc_input(&standing_estimate(&robot, &model, 0.0), 0.0, cmd, None);
    let t = settings.gait_start_s + args.t_s;
    let input = loco.mpc_input(&standing_estimate(&robot, &model, t), t, cmd, None);
    let meta = format!(
        "{{\"t_s\":{t:?},\"gait_time_s\":{:?},\"vx_cmd\":{:?}}}",
        args.t_s, args.vx
    );
    let json = if args.naive {
        let (layout, data) = naive_qp(&input, &loco.mpc_model(), &settings.mpc);
        qp_json(
            "naive",
            layout.n_eq(),
            layout.n_ineq(),
            &data,
            &naive_layout_json(&layout, &input),
            &meta,
        )
    } else {
        let (layout, data) = Mpc::new(loco.mpc_model(), settings.mpc.clone()).assemble(&input);
        qp_json(
            "tuned",
            layout.n_eq,
            layout.n_ineq,
            &data,
            &tuned_layout_json(&layout),
            &meta,
        )
    };
    println!("{json}");
}
