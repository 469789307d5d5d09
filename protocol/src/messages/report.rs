//! Recording traffic: agent telemetry and reports, sim ground truth and the sim's report.
//! No agent subscribes to any of these; the leader reads the leader robot's own telemetry (its
//! pose) to follow waypoints closed loop, as an operator watching that robot would.

use crate::ids::RobotId;
use crate::scenario::{Role, StepMode};
use serde::{Deserialize, Serialize};

/// What an agent's controller is doing at one tick (published every few ticks).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "json-schema", derive(schemars::JsonSchema))]
pub struct Telemetry {
    /// The robot.
    pub robot: RobotId,
    /// Tick of the sensor frame the values were computed from.
    pub tick: u64,
    /// Simulated time.
    pub sim_time_s: f64,
    /// Name of the active controller ("stand", "crawl", ...).
    pub controller: String,
    /// The velocity command being tracked (vx, vy, yaw rate).
    pub cmd_vel: [f64; 3],
    /// Estimated trunk origin in the world (the agent's state estimate).
    pub base_pos_m: [f64; 3],
    /// Estimated trunk linear velocity in the world.
    pub base_vel_m_s: [f64; 3],
    /// ZMP margin inside the stance polygon (None when standing or with < 3 stance feet).
    pub zmp_margin_m: Option<f64>,
    /// ZMP (x, y) in the world (walking only).
    pub zmp_xy_m: Option<[f64; 2]>,
    /// Arm tip force estimate f_ext of eq. (6)–(8), world frame.
    pub arm_force_world_n: [f64; 3],
    /// Arm moment τ_ext about the CoM of eq. (8), world frame.
    pub arm_moment_world_nm: [f64; 3],
    /// Estimated force along the longitudinal axis of the horizontal frame.
    pub arm_force_longitudinal_n: f64,
    /// Estimated moment in the sagittal plane of the horizontal frame (about its y axis).
    pub arm_moment_sagittal_nm: f64,
    /// Guidance angles: θ (third link to gravity) and ψ (joint 1).
    pub guidance_theta_psi_rad: [f64; 2],
    /// Status of the latest MPC plan ("solved", "almost", "failed", "" without MPC).
    pub mpc_status: String,
    /// Legs in stance by the schedule (FL, FR, RL, RR).
    pub stance: [bool; 4],
    /// The feet's contact sensors as the agent read them on this tick (FL, FR, RL, RR).
    pub foot_contact: [bool; 4],
    /// Legs due down by the schedule whose foot is still searching for the ground after its
    /// scheduled touch-down (late touch-down; the MPC plans them as swing legs).
    pub late_feet: [bool; 4],
    /// Total normal force commanded to the stance feet (from the MPC plan, before the torque
    /// clip); None without the walking controller.
    pub normal_force_n: Option<f64>,
    /// ZMP slack ε of eq. (21) in the installed plan's current stage (None: no plan, or a stage
    /// without the ZMP constraint).
    pub mpc_zmp_slack_m: Option<f64>,
    /// Joints whose commanded torque was clipped at the limit on this tick (of 12).
    pub clipped_joints: u8,
    /// Estimated foot positions (x, y, z) in the world (FL, FR, RL, RR): the leg kinematics
    /// from the estimated base pose.
    pub feet_m: [[f64; 3]; 4],
    /// CoM (x, y) in the world.
    pub com_xy_m: [f64; 2],
    /// Estimated heading (trunk yaw) in the world.
    pub yaw_rad: f64,
    /// The ground's force on each foot in the world (x, y, z; FL, FR, RL, RR): the foot force
    /// sensors rotated by the estimated attitude.
    pub foot_force_w_n: [[f64; 3]; 4],
    /// Each leg's swing target in the world (x, y, z; FL, FR, RL, RR): the current one for a
    /// leg in swing, the last one for a leg in stance, the touch-down search's depth included
    /// (None without the walking controller).
    pub swing_target_m: Option<[[f64; 3]; 4]>,
    /// The joint angles the agent read on this tick (hip, thigh, knee per leg; FL, FR, RL, RR).
    pub joint_q_rad: [[f64; 3]; 4],
    /// The joint velocities the agent read on this tick.
    pub joint_dq_rad_s: [[f64; 3]; 4],
    /// The joint torques the agent commanded on this tick (after the clip).
    pub joint_tau_nm: [[f64; 3]; 4],
}

/// An agent's end-of-run report, on `pacc/<world>/robot/<id>/report`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentReport {
    /// The robot.
    pub robot: RobotId,
    /// Sensor frames answered.
    pub ticks_answered: u64,
    /// Messages refused (undecodable, invalid, or for another robot).
    pub bad_messages: u64,
    /// Ticks at which the agent had to wait past its timeout for a velocity command.
    pub cmd_vel_timeouts: u64,
    /// Real time: times the sensor data went stale and the agent made its robot safe.
    pub stale_sensor_events: u64,
    /// Times the agent started over from the robot's current state (a new episode, joining a
    /// running one, sensor data back after being stale).
    pub reinits: u64,
    /// Median MPC solve time (None when no MPC ran).
    pub mpc_solve_ms_median: Option<f64>,
    /// 99th percentile MPC solve time.
    pub mpc_solve_ms_p99: Option<f64>,
    /// MPC solves that failed.
    pub mpc_failures: u64,
    /// Structured MPC solves that did not converge and were solved again by clarabel.
    pub mpc_solver_fallbacks: u64,
    /// MPC solves that ran.
    pub mpc_solves: u64,
    /// Ticks spent in the stand fallback (no usable MPC plan).
    pub stand_fallback_ticks: u64,
    /// Joint-ticks with the commanded torque clipped at the limit, summed over the 12 joints.
    pub clipped_joint_ticks: u64,
    /// Smallest ZMP margin over ticks with ≥ 3 stance feet.
    pub zmp_margin_min_m: Option<f64>,
    /// 5th percentile of the ZMP margin over those ticks.
    pub zmp_margin_p5_m: Option<f64>,
    /// Fraction of those ticks with the ZMP inside the support polygon.
    pub zmp_inside_fraction: Option<f64>,
    /// Lockstep: ticks whose due MPC plan had not arrived when the tick came, so the agent (and
    /// with it the whole lockstep world) waited for the solver.
    pub plan_wait_ticks: u64,
    /// Wall time of those waits, summed.
    pub plan_wait_ms_total: f64,
    /// The longest of those waits (None: none).
    pub plan_wait_ms_max: Option<f64>,
}

/// [`GroundTruth`] is published every this many control ticks (its ticks are multiples of it).
pub const GROUND_TRUTH_EVERY_TICKS: u64 = 10;

/// Simulator ground truth of one robot (published every few ticks, for recording).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "json-schema", derive(schemars::JsonSchema))]
pub struct GroundTruth {
    /// The robot.
    pub robot: RobotId,
    /// Tick.
    pub tick: u64,
    /// Simulated time.
    pub sim_time_s: f64,
    /// Trunk position in the world.
    pub base_pos_m: [f64; 3],
    /// Trunk orientation (roll, pitch, yaw).
    pub base_rpy_rad: [f64; 3],
    /// Trunk linear velocity in the world.
    pub base_lin_vel_m_s: [f64; 3],
    /// True force the payload applies on this robot's hook, world frame (None without payload).
    pub hook_force_world_n: Option<[f64; 3]>,
}

/// Simulator ground truth of the payload and the simulated human, on `pacc/<world>/diag/payload`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "json-schema", derive(schemars::JsonSchema))]
pub struct PayloadTruth {
    /// Tick.
    pub tick: u64,
    /// Simulated time.
    pub sim_time_s: f64,
    /// Payload body position.
    pub pos_m: [f64; 3],
    /// Lowest point of the payload.
    pub bottom_z_m: f64,
    /// Smallest height of the payload above the terrain beneath it (floor, pallet or rock).
    pub clearance_m: f64,
    /// Whether it touches the ground or the terrain.
    pub touching_ground: bool,
    /// The human's hand (x, y, z, heading), when a human leads.
    pub human: Option<[f64; 4]>,
}

/// What the payload did over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PayloadStats {
    /// "rigid_bar" or "rope".
    pub kind: String,
    /// Lowest point of the payload over the run (world z).
    pub min_height_m: f64,
    /// Smallest height of the payload above the terrain beneath it over the run (on the
    /// circuit, a pallet under the payload counts as the ground).
    pub min_clearance_m: f64,
    /// Whether it ever touched the ground or the terrain.
    pub touched_ground: bool,
    /// Ticks it spent touching.
    pub touching_ticks: u64,
}

/// The first tick at which a robot counted as fallen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FallPoint {
    /// Simulated time.
    pub time_s: f64,
    /// Trunk position (world).
    pub pos_m: [f64; 3],
}

/// Per-robot statistics the sim-server gathers from ground truth over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotStats {
    /// The robot.
    pub robot: RobotId,
    /// Its role in the scenario.
    pub role: Role,
    /// When and where it first fell, the trunk below the fall height or tilted past the fall
    /// angle (None: it did not fall).
    pub fall: Option<FallPoint>,
    /// Horizontal distance from start to end.
    pub distance_m: f64,
    /// Minimum trunk height over the run.
    pub min_base_height_m: f64,
    /// Mean trunk height over the run.
    pub mean_base_height_m: f64,
    /// Largest |roll|.
    pub max_abs_roll_rad: f64,
    /// Largest |pitch|.
    pub max_abs_pitch_rad: f64,
    /// Yaw change from start to end (unwrapped).
    pub yaw_change_rad: f64,
    /// Lateral drift: displacement along the start heading's left axis.
    pub lateral_drift_m: f64,
    /// Mean forward velocity (trunk velocity along its heading).
    pub mean_vx_m_s: f64,
    /// Ticks stepped without this robot's command for that tick.
    pub missed_ticks: u64,
    /// Command messages from this robot's key the sim-server refused.
    pub bad_messages: u64,
    /// Ticks the robot spent in the safe mode (sitting down under damping: its agent lost, its
    /// commands stale, or the agent asking for it).
    pub damped_ticks: u64,
    /// Times the robot went into the safe mode (a run of safe ticks counts once).
    pub safe_stops: u64,
    /// Lockstep: median wall time from publishing this robot's sensor frame for a tick to
    /// receiving its command for that tick, in µs (None in real time or without a command).
    pub round_trip_us_median: Option<f64>,
    /// 99th percentile of that round trip, in µs.
    pub round_trip_us_p99: Option<f64>,
    /// The robot's final generalized position (base xyz, quaternion wxyz, 12 legs, 3 arm joints).
    pub final_qpos: Vec<f64>,
}

/// The sim-server's end-of-run report, on `pacc/<world>/diag/report`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimReport {
    /// Scenario name.
    pub scenario: String,
    /// Whether the run reached its duration.
    pub completed: bool,
    /// Why it stopped early, if it did.
    pub stop_reason: Option<String>,
    /// Simulated time reached.
    pub sim_time_s: f64,
    /// Wall time of the stepping loop.
    pub wall_time_s: f64,
    /// Step mode.
    pub step_mode: StepMode,
    /// Control ticks stepped.
    pub ticks: u64,
    /// Physics steps taken.
    pub physics_steps: u64,
    /// Messages on keys the sim-server reads that it refused and could not attribute to a robot.
    pub bad_messages_unattributed: u64,
    /// Per-robot statistics.
    pub robots: Vec<RobotStats>,
    /// The payload's statistics (None without payload).
    pub payload: Option<PayloadStats>,
    /// On the circuit: whether the leader passed the stairs, turned and crossed the rocks.
    pub circuit_completed: Option<bool>,
}
