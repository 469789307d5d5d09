//! The walking controller of one robot: gait, footholds, MPC input, and the low-level torques
//! of every control tick from the latest MPC plan. Time is passed in; nothing here blocks.
//!
//! One idea per module: the command shaping (`command`), the touch-down tracking of blind
//! stepping (`touchdown`), the MPC problem of one solve (`mpc_input`), and the ZMP of eq. (15)
//! with its margin (`zmp`); [`Locomotion::torques`] ties them together every tick.

mod command;
mod mpc_input;
#[cfg(test)]
mod tests;
mod touchdown;
mod zmp;

pub use zmp::polygon_margin;

use crate::arm::ArmWrench;
use crate::estimator::Estimate;
use crate::footholds::{self, FootholdInput};
use crate::gait::{Gait, LegPhase};
use crate::gait_clock::GaitClock;
use crate::geometry::{rot_z, GRAVITY_M_S2};
use crate::lowlevel::{clip, stance_torques, swing_torques};
use crate::model::BodyModel;
use crate::mpc::{Disturbance, MpcModel, MpcPlan, MpcStatus};
use crate::swing::swing_point;
use crate::terrain::{GroundPlane, TerrainEstimate};
use command::CommandShaper;
use nalgebra::{Vector2, Vector3};
pub use pacc_protocol::controller::{GaitKind, WalkSettings};
use pacc_protocol::controller::{MpcKind, SupportModel};
use pacc_protocol::robot::leg_sign_y;
use touchdown::{TouchDowns, LATE_SEARCH_MAX_S};

/// Per-tick diagnostics of the walking controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkDiag {
    /// ZMP of eq. (15) from the applied GRFs.
    pub zmp: Vector2<f64>,
    /// Signed distance of the ZMP inside the stance polygon (None with fewer than 3 stance feet).
    pub zmp_margin_m: Option<f64>,
    /// Legs in stance by the schedule.
    pub stance: [bool; 4],
    /// Legs due down by the schedule whose foot is still searching for the ground (late
    /// touch-down): the MPC plans them as swing legs.
    pub late: [bool; 4],
    /// Total normal force the stance legs are commanded (from the plan, before the torque clip).
    pub normal_force_n: f64,
    /// ZMP slack of the installed plan at its current stage (None: no plan, or the stage has no
    /// ZMP constraint).
    pub plan_zmp_slack_m: Option<f64>,
    /// How many joints had their commanded torque clipped this tick (of 12).
    pub clipped_joints: u8,
    /// Each leg's swing target in the world: the current one for a leg in swing, the last
    /// one for a leg in stance (with the touch-down search's depth; zero before its first
    /// swing).
    pub swing_target: [Vector3<f64>; 4],
}

/// The walking controller.
#[derive(Debug, Clone)]
pub struct Locomotion {
    clock: GaitClock,
    model: BodyModel,
    settings: WalkSettings,
    lift_off: [Vector3<f64>; 4],
    plan: Option<(f64, MpcPlan)>,
    /// The rate-limited command and the reference pose.
    command: CommandShaper,
    /// PACC MPC (arm disturbance model, arm ZMP terms, Δp_a) or plain.
    mpc: MpcKind,
    /// The ground plane from the feet's last contacts.
    terrain: TerrainEstimate,
    /// Per leg: the last ground contact (stance position, lift-off or early touch-down).
    contact_pts: Option<[Vector3<f64>; 4]>,
    /// Per leg: early and late touch-down, the stumble reflex, the last swing target.
    touch: TouchDowns,
}

/// A hind foot lifting off this much higher than the front foot on its side steps down…
const STEP_DOWN_M: f64 = 0.05;
/// …and its swing apex stays at least this far below the hip…
const SWING_HIP_CLEARANCE_M: f64 = 0.12;
/// …but the swing rises at least this high.
const MIN_SWING_HEIGHT_M: f64 = 0.05;

impl Locomotion {
    /// A walking controller for `model`, with the PACC or the plain MPC (`mpc`).
    pub fn new(model: BodyModel, settings: WalkSettings, mpc: MpcKind) -> Self {
        let gait = match settings.gait {
            GaitKind::Crawl => Gait::crawl(),
            GaitKind::Trot => Gait::trot(),
        };
        Self {
            clock: GaitClock::new(gait, settings.gait_start_s, LATE_SEARCH_MAX_S),
            model,
            settings,
            lift_off: [Vector3::zeros(); 4],
            plan: None,
            command: CommandShaper::default(),
            mpc,
            terrain: TerrainEstimate::default(),
            contact_pts: None,
            touch: TouchDowns::default(),
        }
    }

    /// Whether the MPC models the arm (eq. (2), (11)–(15)).
    fn pacc(&self) -> bool {
        self.mpc == MpcKind::Pacc
    }

    /// Eq. (2): Δp_a, the support-polygon correction for the force at the hook, in the
    /// horizontal frame (zero in the plain MPC or without an estimate). The hook's x, y are taken
    /// from the CoM; its height from the CoM (`SupportModel::Legacy`) or from the ground under
    /// it, `ground` (`SupportModel::Centred`): the frame of eq. (15), of which eq. (2) is the
    /// static ZMP shift, the hook force's lever about the ground being its height above it.
    pub fn delta_pa(&self, est: &Estimate, arm: Option<&ArmWrench>, ground: f64) -> Vector2<f64> {
        let Some(w) = arm.filter(|_| self.pacc()) else {
            return Vector2::zeros();
        };
        let rt = rot_z(est.rpy.z).transpose();
        let f = rt * w.f_world;
        let mut p = rt * (w.tip_world - est.com);
        if self.settings.support == SupportModel::Centred {
            p.z = w.tip_world.z - ground;
        }
        let den = self.model.mass_kg * GRAVITY_M_S2 - f.z;
        if den < 1.0 {
            return Vector2::zeros();
        }
        Vector2::new((f.x * p.z - f.z * p.x) / den, (f.y * p.z - f.z * p.y) / den)
    }

    /// Eq. (12)-(14)'s disturbance model (with the payload's gravity stiffness if asked).
    fn disturbance(&self, est: &Estimate, arm: Option<&ArmWrench>, ground: f64) -> Disturbance {
        let gravity = self.settings.mpc.payload_gravity_stiffness;
        match arm.filter(|_| self.pacc()) {
            None => Disturbance::default(),
            Some(w) => Disturbance {
                f0: w.f_world,
                tau0: w.tau_world,
                k_bar_xy: w
                    .k_bar_xy
                    .map(|k| if gravity { k + w.k_gravity } else { k }),
                r0: est.com,
                psi0: est.rpy.z,
                dist_sq: (w.tip_world - est.com).norm_squared(),
                p_ee: Vector3::new(w.tip_world.x, w.tip_world.y, w.tip_world.z - ground),
            },
        }
    }

    /// The settings.
    pub fn settings(&self) -> &WalkSettings {
        &self.settings
    }

    /// The MPC's rigid-body model.
    pub fn mpc_model(&self) -> MpcModel {
        MpcModel {
            mass_kg: self.model.mass_kg,
            inertia_b: self.model.inertia_b,
            mu: self.model.mu,
            torque_limit_nm: self
                .model
                .torque_limit_nm
                .map(|l| l * self.settings.low_level.torque_fraction),
        }
    }

    /// Advances the gait clock to `t` (once per tick) with the asked command `target`, and
    /// returns the shaped command and the gait time. A robot asked for nothing stands still:
    /// the gait pauses with every foot down and the command is zero, so that neither its steps
    /// nor its sway move it or swing the payload; it walks on when asked to.
    fn advance(&mut self, est: &Estimate, t: f64, target: [f64; 3]) -> ([f64; 3], f64) {
        let hold = self.command.record(t, target, self.clock.paused());
        let blind_steps = self.settings.touchdown.searches();
        let searching =
            std::array::from_fn(|leg| blind_steps && !self.touch.touched[leg] && !est.contact[leg]);
        let tg = self.clock.advance(t, searching, hold);
        let cmd = if self.clock.paused() {
            self.command.hold_still(t)
        } else {
            self.command.smooth(&self.settings, t, target)
        };
        (cmd, tg)
    }

    /// Whether the robot stands still (its gait paused, every foot down).
    pub fn standing_still(&self) -> bool {
        self.clock.paused()
    }

    fn gait(&self) -> &Gait {
        self.clock.gait()
    }

    /// Per leg at real time `t`, by the phase of the last tick: how long the gait keeps it on
    /// the ground (None: in swing; a foot searching for the ground counts as on it until its
    /// schedule lifts it again). The state estimator's contact schedule.
    pub fn stance_left_s(&self, t: f64) -> [Option<f64>; 4] {
        let late = self.clock.late(t);
        std::array::from_fn(|l| match self.clock.phase(l) {
            LegPhase::Stance { remaining_s } => Some(remaining_s),
            LegPhase::Swing { .. } if late[l].is_some() => Some(self.gait().stance_s()),
            LegPhase::Swing { .. } => None,
        })
    }

    fn ground_z(&self, est: &Estimate, stance: &[bool; 4]) -> f64 {
        let (mut s, mut n) = (0.0, 0.0);
        for (foot, _) in est.feet_w.iter().zip(stance).filter(|(_, st)| **st) {
            s += foot.z;
            n += 1.0;
        }
        if n > 0.0 {
            s / n - self.model.foot_radius_m
        } else {
            est.base_pos.z - self.settings.body_height_m
        }
    }

    /// The ground under the robot (foot-sole level): the plane estimated from the feet when
    /// following it, else flat at the stance feet's mean height.
    fn ground(&self, est: &Estimate, stance: &[bool; 4]) -> GroundPlane {
        match self
            .terrain
            .plane()
            .filter(|_| self.settings.ground.follows_plane())
        {
            Some(mut p) => {
                p.centre.z -= self.model.foot_radius_m;
                p
            }
            None => GroundPlane::flat(self.ground_z(est, stance)),
        }
    }

    /// Eq. (3)'s V_z for the command at heading `yaw` (zero on flat ground).
    fn vertical_velocity(&self, est: &Estimate, cmd: [f64; 3]) -> f64 {
        match self
            .terrain
            .plane()
            .filter(|_| self.settings.ground.follows_plane())
        {
            Some(p) => {
                p.vertical_velocity((rot_z(est.rpy.z) * Vector3::new(cmd[0], cmd[1], 0.0)).xy())
            }
            None => 0.0,
        }
    }

    /// The swing height for `leg` towards `target`: the settings' height, except for a hind foot
    /// that steps down (the front foot on its side stands more than `STEP_DOWN_M` lower than it
    /// lifted off): its apex stays `SWING_HIP_CLEARANCE_M` below its hip. The trunk is pitched
    /// down over such a step, and the full height would fold the leg against the knee limit so
    /// that the foot misses its touch-down. Front feet lead over unknown ground: always the full
    /// height.
    fn swing_height(&self, est: &Estimate, leg: usize, target: &Vector3<f64>) -> f64 {
        let front = match leg {
            2 | 3 => leg - 2,
            _ => return self.settings.swing_height_m,
        };
        let steps_down = self
            .contact_pts
            .is_some_and(|c| self.lift_off[leg].z - c[front].z > STEP_DOWN_M);
        if !steps_down {
            return self.settings.swing_height_m;
        }
        let hip_z = (est.base_pos + est.rot * self.model.hips_b[leg]).z;
        let top = self.lift_off[leg].z.max(target.z);
        self.settings
            .swing_height_m
            .min(hip_z - SWING_HIP_CLEARANCE_M - top)
            .max(MIN_SWING_HEIGHT_M.min(self.settings.swing_height_m))
    }

    /// Swing-leg torques tracking the foot reference `p`, `v` (world frame).
    fn swing_leg(
        &self,
        est: &Estimate,
        leg: usize,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> Vector3<f64> {
        swing_torques(
            est,
            leg,
            p,
            v,
            &self.settings.low_level,
            self.model.leg_swing_mass_kg,
        )
    }

    /// Records the feet's ground contacts of this tick and refreshes the plane.
    fn update_terrain(&mut self, est: &Estimate, t: f64, stance: &[bool; 4]) {
        let pts = self.contact_pts.get_or_insert(est.feet_w);
        for leg in 0..4 {
            if let Some(p) = self.touch.early_touch[leg] {
                pts[leg] = p;
            } else if stance[leg] && self.touch.touched[leg] {
                // On the ground.
                pts[leg] = est.feet_w[leg];
            }
        }
        let pts = *pts;
        self.terrain.update(t, &pts);
    }

    fn foothold_input(
        &self,
        leg: usize,
        cmd: [f64; 3],
        lift_off_z: f64,
        delta_pa: Vector2<f64>,
        vel_z: f64,
    ) -> FootholdInput {
        let home = self.model.home_feet_b[leg].xy();
        FootholdInput {
            home_h: home + Vector2::new(0.0, self.settings.stance_widening_m * leg_sign_y(leg)),
            vel_h: Vector2::new(cmd[0], cmd[1]),
            yaw_rate: cmd[2],
            duty_factor: self.gait().duty_factor,
            step_frequency_hz: self.gait().step_frequency_hz,
            delta_pa,
            lift_off_z,
            vel_z,
        }
    }

    /// Installs a plan solved from the state at time `t_plan`. A failed plan is ignored (the
    /// previous one keeps running until it is older than the horizon, then the robot stands).
    pub fn set_plan(&mut self, t_plan: f64, plan: MpcPlan) {
        if plan.status != MpcStatus::Failed {
            self.plan = Some((t_plan, plan));
        }
    }

    /// Whether a usable plan (not older than the horizon) exists at `t`, or the gait has not
    /// started yet (when the stance needs no plan). Without one the agent stands instead.
    pub fn has_valid_plan(&self, t: f64) -> bool {
        let horizon_s = self.settings.mpc.horizon as f64 * self.settings.mpc.dt_s;
        let before_gait = self.clock.start().is_none_or(|t0| t < t0);
        before_gait || self.plan.as_ref().is_some_and(|(tp, _)| t - tp < horizon_s)
    }

    /// Joint torques for this tick, tracking `cmd`, with diagnostics: the gait clock and the
    /// ground first, then per leg its stance force (from the plan), late search or swing, then
    /// the torque clip and the ZMP of eq. (15).
    pub fn torques(
        &mut self,
        est: &Estimate,
        t: f64,
        cmd: [f64; 3],
        arm: Option<&ArmWrench>,
    ) -> ([f64; 12], WalkDiag) {
        let (cmd, _) = self.advance(est, t, cmd);
        let phases: [LegPhase; 4] = std::array::from_fn(|l| self.clock.phase(l));
        let late = self.clock.late(t);
        // Stance by the schedule: a late foot is due down.
        let stance: [bool; 4] = std::array::from_fn(|l| {
            late[l].is_some() || matches!(phases[l], LegPhase::Stance { .. })
        });
        let n_stance = stance.iter().filter(|s| **s).count().max(1) as f64;
        self.update_terrain(est, t, &stance);
        let ground = self.ground(est, &stance).height_at(est.com.xy());
        let dpa = self.delta_pa(est, arm, ground);
        let vel_z = self.vertical_velocity(est, cmd);
        let plan = self.plan_now(t);
        let mut tau = [0.0; 12];
        let mut f_sum = Vector3::zeros();
        for leg in 0..4 {
            let torque = match (phases[leg], late[leg]) {
                (_, Some(into)) => {
                    // Late touch-down: keep lowering the foot until it finds the ground.
                    let (p, v) = self.touch.late_reference(leg, into);
                    self.swing_leg(est, leg, &p, &v)
                }
                (LegPhase::Stance { .. }, None) => {
                    self.touch.stance(leg);
                    let nominal =
                        Vector3::new(0.0, 0.0, self.model.mass_kg * GRAVITY_M_S2 / n_stance);
                    let f = plan.force[leg].unwrap_or(nominal);
                    self.lift_off[leg] = est.feet_w[leg];
                    f_sum += f;
                    stance_torques(est, leg, &f)
                }
                (
                    LegPhase::Swing {
                        progress,
                        remaining_s,
                    },
                    None,
                ) => {
                    let planned = plan.foothold.and_then(|f| f[leg]);
                    let (p, v) = self.swing_reference(
                        est,
                        leg,
                        cmd,
                        (dpa, vel_z),
                        planned,
                        (progress, remaining_s),
                    );
                    self.swing_leg(est, leg, &p, &v)
                }
            };
            tau[3 * leg..3 * leg + 3].copy_from_slice(torque.as_slice());
        }
        let clipped = clip(
            &mut tau,
            self.model.torque_limit_nm,
            self.settings.low_level.torque_fraction,
        );
        let zmp = zmp::zmp(est, arm, &f_sum, ground, self.model.mass_kg);
        let diag = WalkDiag {
            zmp,
            zmp_margin_m: polygon_margin(&zmp, &est.feet_w, &stance),
            stance,
            late: late.map(|l| l.is_some()),
            normal_force_n: f_sum.z,
            plan_zmp_slack_m: plan.zmp_slack_m,
            clipped_joints: clipped.iter().filter(|c| **c).count() as u8,
            swing_target: self.touch.swing_target,
        };
        (tau, diag)
    }

    /// What the installed plan (if not older than the horizon) says for time `t`.
    fn plan_now(&self, t: f64) -> PlanNow {
        let dt = self.settings.mpc.dt_s;
        let horizon_s = self.settings.mpc.horizon as f64 * dt;
        let plan = self.plan.as_ref().filter(|(tp, _)| t - tp < horizon_s);
        PlanNow {
            force: std::array::from_fn(|leg| {
                plan.and_then(|(tp, p)| planned_force(p, p.stage_at(*tp, t, dt), leg))
            }),
            foothold: plan.map(|(_, p)| p.footholds),
            zmp_slack_m: plan
                .filter(|_| self.settings.mpc.zmp_enabled)
                .and_then(|(tp, p)| {
                    let j = p.stage_at(*tp, t, dt);
                    let constrained = p.contacts.get(j)?.iter().filter(|c| **c).count() >= 3;
                    p.zmp_slack.get(j).copied().filter(|_| constrained)
                }),
        }
    }

    /// The foot reference of `leg` in swing (`progress`, `remaining_s` to its touch-down): the
    /// spline towards the plan's foothold (else eq. (1)–(4)'s, from `dpa` and `vel_z`), lowered
    /// by the touch-down search, then the touch-down tracking's early touch-down or stumble.
    fn swing_reference(
        &mut self,
        est: &Estimate,
        leg: usize,
        cmd: [f64; 3],
        (dpa, vel_z): (Vector2<f64>, f64),
        planned: Option<Vector3<f64>>,
        (progress, remaining_s): (f64, f64),
    ) -> (Vector3<f64>, Vector3<f64>) {
        let heuristic = footholds::world(
            &self.foothold_input(leg, cmd, self.lift_off[leg].z, dpa, vel_z),
            est.com,
            est.rpy.z,
            remaining_s,
        );
        let mut target = planned.unwrap_or(heuristic);
        target.z -= self.settings.touchdown.depth_m();
        self.touch.swing_target[leg] = target;
        let height = self.swing_height(est, leg, &target);
        let nominal = swing_point(
            self.lift_off[leg],
            target,
            height,
            self.settings.swing_xy_delay,
            progress,
            self.gait().swing_s(),
        );
        self.touch.swing_reference(
            leg,
            progress,
            self.settings.touchdown.searches(),
            est.contact[leg],
            &self.lift_off[leg],
            nominal,
            est.feet_w[leg],
        )
    }
}

/// What the installed plan says for this tick.
struct PlanNow {
    /// Per leg: its planned force (the current stage's, else the next one's if it is in
    /// contact there).
    force: [Option<Vector3<f64>>; 4],
    /// The planned footholds.
    foothold: Option<[Option<Vector3<f64>>; 4]>,
    /// The ZMP slack of the current stage, if it constrains the ZMP.
    zmp_slack_m: Option<f64>,
}

/// The planned force of `leg`: from the plan's stage `j` or the next, the first where the
/// leg is in contact.
fn planned_force(p: &MpcPlan, j: usize, leg: usize) -> Option<Vector3<f64>> {
    (j..p.forces.len().min(j + 2))
        .find(|&j| p.contacts[j][leg])
        .map(|j| p.forces[j][leg])
}
