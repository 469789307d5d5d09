//! Controller settings of the agents (`[controller]` of the scenario): plain data with the
//! defaults of the paper and of the lab's Quadruped-PyMPC; the maths using them is in `agent`.

use serde::{Deserialize, Serialize};

/// Which gait.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GaitKind {
    /// The paper's crawl (0.5 Hz, duty 0.8).
    #[default]
    Crawl,
    /// A trot (1.4 Hz, duty 0.65).
    Trot,
}

/// Where the walking controller takes the robot's weight to sit, for balance and footholds
/// (RESULTS.md, "the leader walks faster than commanded").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupportModel {
    /// Leg link masses at mid-segment (the CoM 7 mm behind and 4 mm below MuJoCo's), eq. (1)'s
    /// home footholds around the trunk origin, eq. (2)'s hook lever measured from the CoM. The
    /// shipped circuit results were measured with it; a robot with its arm at the back walks
    /// up to 30 % faster than commanded.
    #[default]
    Legacy,
    /// Each leg link's own CoM (MuJoCo's whole-body CoM to 1e-9 m), eq. (1)'s home footholds
    /// centred on that CoM, eq. (2)'s hook lever measured from the ground (the frame of
    /// eq. 15). Carrying leaders walk their commanded speed; on the circuit it does not yet
    /// keep the rope pair up on the stairs.
    Centred,
}

/// Settings of the walking controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WalkSettings {
    /// Gait.
    pub gait: GaitKind,
    /// The body and support model.
    pub support: SupportModel,
    /// Swing apex above the lift-off/touch-down points.
    pub swing_height_m: f64,
    /// The swing foot's forward motion is delayed by this fraction of the swing at both ends
    /// (0: the plain cubic; 0.15: it rises first and lands nearly vertically, for steps).
    pub swing_xy_delay: f64,
    /// The swing target is this far below the predicted foothold; the swing stops where the foot
    /// touches the ground (early touch-down), so a blind robot finds a step that is lower than
    /// predicted. A foot still in the air at its scheduled touch-down keeps searching downwards.
    pub touchdown_search_m: f64,
    /// While a foot searches for the ground after its scheduled touch-down, the gait holds the
    /// next lift-off (at most the search's 0.5 s) instead of lifting another leg on schedule.
    pub late_foot_holds_gait: bool,
    /// A foot searching below its last ground sample (late, stepping down off an edge) is the
    /// ground estimate's sample of its corner: the ground there is at most where the foot is.
    /// The plane then drops and tilts towards it, and the trunk with it, meant to let a front leg
    /// stepping down 13 cm reach the lower pallet (measured on hr-rigid, not kept: RESULTS.md
    /// item 23). False: the corner keeps the sample of its lift-off until the foot lands.
    pub late_foot_lowers_ground: bool,
    /// Follow the ground plane estimated from the feet: trunk height above the plane, trunk
    /// roll/pitch parallel to it, and eq. (3)'s V_z along its inclination (false: flat ground).
    pub terrain_following: bool,
    /// With terrain following, the fraction of the plane's roll and pitch the trunk follows
    /// (1: parallel to the plane; 0.5 climbs and descends the pallet stairs without a fall, 1.0
    /// pitches the nose so far down a step that the robot tumbles).
    pub terrain_attitude_gain: f64,
    /// Trunk height above the ground to hold.
    pub body_height_m: f64,
    /// Eq. (1)'s home footholds p_c moved outwards (away from the trunk's centreline) by this
    /// much on each side. With the blind-stepping settings the feet land inwards of their
    /// targets and the stance narrows (RESULTS.md); the rigid-bar circuits widen it by 5 cm.
    pub stance_widening_m: f64,
    /// The gait starts this long after the first frame (all feet down before).
    pub gait_start_s: f64,
    /// MPC every this many control ticks (5 × 2 ms = 100 Hz).
    pub mpc_period_ticks: u64,
    /// Acceleration limit applied to the velocity command (vx, vy).
    pub max_accel_m_s2: f64,
    /// Angular acceleration limit applied to the heading-rate command.
    pub max_yaw_accel_rad_s2: f64,
    /// The MPC tracks a reference pose integrated from the command, kept within this distance
    /// of the robot (so that drift is corrected but a push is not fought forever).
    pub max_pose_error_m: f64,
    /// Same for the heading.
    pub max_yaw_error_rad: f64,
    /// MPC weights and limits.
    pub mpc: MpcSettings,
    /// Low-level gains.
    pub low_level: LowLevelGains,
}

impl Default for WalkSettings {
    fn default() -> Self {
        Self {
            gait: GaitKind::Crawl,
            support: SupportModel::Legacy,
            swing_height_m: 0.07,
            swing_xy_delay: 0.0,
            touchdown_search_m: 0.0,
            late_foot_holds_gait: false,
            late_foot_lowers_ground: false,
            terrain_following: true,
            terrain_attitude_gain: 0.5,
            body_height_m: 0.33,
            stance_widening_m: 0.0,
            gait_start_s: 0.5,
            mpc_period_ticks: 5,
            max_accel_m_s2: 0.2,
            max_yaw_accel_rad_s2: 0.5,
            max_pose_error_m: 0.1,
            max_yaw_error_rad: 0.2,
            mpc: MpcSettings::default(),
            low_level: LowLevelGains::default(),
        }
    }
}

/// Weights and limits of the MPC (defaults from the lab's Quadruped-PyMPC collaborative variant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcSettings {
    /// Horizon n_y.
    pub horizon: usize,
    /// Model discretization.
    pub dt_s: f64,
    /// Desired ZMP margin inside the support polygon.
    pub zmp_margin_m: f64,
    /// Constrain the ZMP (stages with at least three stance feet).
    pub zmp_enabled: bool,
    /// Weights on (roll, pitch, yaw).
    pub w_theta: [f64; 3],
    /// Weights on the CoM position.
    pub w_pos: [f64; 3],
    /// Weights on the angular velocity.
    pub w_omega: [f64; 3],
    /// Weights on the CoM velocity.
    pub w_vel: [f64; 3],
    /// Weight on each GRF component.
    pub w_force: f64,
    /// Weight on the foothold deviation from eq. (1)–(4).
    pub w_foothold: f64,
    /// Largest foothold deviation (x and y) from eq. (1)–(4) the MPC may choose (reachability).
    pub foothold_max_deviation_m: f64,
    /// Largest deviation inwards, towards the trunk's centreline (None: the same as
    /// `foothold_max_deviation_m`). The bound is on the world axis nearest to the trunk's
    /// lateral direction at the plan's heading of that touch-down. The crawl's ZMP constraint
    /// pulls the front feet inwards to the full bound, which narrows the stance; 0 keeps the
    /// rigid-bar pairs up on the stairs (RESULTS.md). The naive comparison formulation ignores it.
    pub foothold_max_inward_m: Option<f64>,
    /// Linear ZMP slack weight ρ.
    pub w_slack_linear: f64,
    /// Quadratic ZMP slack weight ρ.
    pub w_slack_quadratic: f64,
    /// Largest normal force per foot, as a fraction of m·g.
    pub f_max_fraction_of_weight: f64,
    /// Largest sum of the normal forces of one stage, as a fraction of the load the feet carry
    /// (m·g minus the arm's vertical force, eq. (15)'s denominator). With a front foot still
    /// searching below an edge and the CoM on the diagonal of the other three, the MPC pushed
    /// both diagonal feet to the per-foot bound for the moment and launched the trunk 15 cm
    /// (measured on hr-rigid, not kept: RESULTS.md item 23). None: no bound beyond the per-foot
    /// one.
    pub total_normal_force_max_fraction: Option<f64>,
    /// Smallest sum of the normal forces of a stage with at least two stance feet, as a
    /// fraction of the same load. Descending the last pallet on three feet, the hr-rigid
    /// follower's plan (with the torque rows) kept its first stage's feet at 105–153 N of the
    /// ≈ 275 N load, holding the ZMP in with the horizontal forces at the friction limit, and
    /// put the weight on the next stage instead, re-planning the same at every solve: the trunk
    /// sank 20 cm in 0.35 s (RESULTS.md item 26; kept in `hr-rigid.toml` at 0.8). None: no
    /// bound.
    pub total_normal_force_min_fraction: Option<f64>,
    /// Keep the forces of the feet on the ground now within the joint torque limits
    /// (τ = −Jᵀ Rᵀ f at the current leg configuration, for the stages until each foot lifts).
    pub torque_limits: bool,
    /// Solver tolerances (gap and feasibility).
    pub tolerance: f64,
    /// Solver iteration cap.
    pub max_iterations: u32,
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            horizon: 15,
            dt_s: 0.04,
            zmp_margin_m: 0.04,
            zmp_enabled: true,
            w_theta: [1000.0, 1200.0, 50.0],
            w_pos: [50.0, 50.0, 1500.0],
            w_omega: [20.0, 20.0, 600.0],
            w_vel: [200.0, 200.0, 200.0],
            w_force: 1e-3,
            w_foothold: 300.0,
            foothold_max_deviation_m: 0.03,
            foothold_max_inward_m: None,
            w_slack_linear: 100.0,
            w_slack_quadratic: 1.0,
            f_max_fraction_of_weight: 1.0,
            total_normal_force_max_fraction: None,
            total_normal_force_min_fraction: None,
            torque_limits: false,
            tolerance: 1e-6,
            max_iterations: 60,
        }
    }
}

/// Swing-leg gains (Quadruped-PyMPC defaults) and the torque clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LowLevelGains {
    /// Cartesian stiffness of the swing foot.
    pub kp_swing_n_per_m: f64,
    /// Cartesian damping of the swing foot.
    pub kd_swing_n_s_per_m: f64,
    /// Torques are clipped to this fraction of the actuator limits.
    pub torque_fraction: f64,
    /// Feed the swing spline's acceleration forward through the leg's rigid-body dynamics
    /// (M q̈ + C q̇, trunk taken as fixed) on top of the PD. Off by default: it halves the feet's
    /// lateral landing error but did worse on the stairs (RESULTS.md).
    pub swing_inverse_dynamics: bool,
    /// A swing leg's thigh turned back beyond this angle (rad; the foot folded up towards the
    /// hip) meets a spring and a damper that turn it back, before its momentum carries it over
    /// the top, with the knee above the hip (RESULTS.md). None: no guard.
    pub swing_thigh_guard_rad: Option<f64>,
}

impl Default for LowLevelGains {
    fn default() -> Self {
        Self {
            kp_swing_n_per_m: 500.0,
            kd_swing_n_s_per_m: 10.0,
            torque_fraction: 0.9,
            swing_inverse_dynamics: false,
            swing_thigh_guard_rad: None,
        }
    }
}
