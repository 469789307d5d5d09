//! The walking controller of one robot: gait, footholds, MPC input, and the low-level torques
//! of every control tick from the latest MPC plan. Time is passed in; nothing here blocks.

use crate::arm::ArmWrench;
use crate::estimator::Estimate;
use crate::footholds::{self, FootholdInput};
use crate::gait::{Gait, LegPhase};
use crate::gait_clock::GaitClock;
use crate::geometry::{rot_z, GRAVITY_M_S2};
use crate::legdyn::LegDynamics;
use crate::lowlevel::{clip, stance_torques, swing_torques};
use crate::model::BodyModel;
use crate::mpc::{BaseState, Disturbance, MpcInput, MpcModel, MpcPlan, MpcStatus};
use crate::swing::swing_point;
use crate::terrain::{GroundPlane, TerrainEstimate};
use nalgebra::{Vector2, Vector3};
use pacc_protocol::controller::SupportModel;
pub use pacc_protocol::controller::{GaitKind, WalkSettings};
use pacc_protocol::robot::leg_sign_y;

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
    /// The gait clock holds the next lift-off for a late foot.
    pub gait_held: bool,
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
    /// Rate-limited command and the time it was last updated.
    cmd: ([f64; 3], Option<f64>),
    /// Reference pose (x, y, yaw) integrated from the command, and its time.
    ref_pose: Option<(Vector3<f64>, f64)>,
    /// PACC MPC (arm disturbance model, arm ZMP terms, Δp_a) or plain.
    pacc: bool,
    /// The ground plane from the feet's last contacts.
    terrain: TerrainEstimate,
    /// Per leg: the last ground contact (stance position, lift-off or early touch-down).
    contact_pts: Option<[Vector3<f64>; 4]>,
    /// Per leg: where the swing foot touched down before its scheduled touch-down.
    early_touch: [Option<Vector3<f64>>; 4],
    /// Per leg: the foot has touched the ground since its last lift-off.
    touched: [bool; 4],
    /// Per leg: the last swing target (where a late foot keeps searching downwards).
    swing_target: [Vector3<f64>; 4],
    /// Per leg: where the swing foot stumbled on the face of a step this swing, until it has
    /// risen clear of it.
    stumble: [Option<Vector3<f64>>; 4],
    /// The legs' dynamics for the swing feed-forward (`swing_inverse_dynamics`).
    leg_dynamics: Option<LegDynamics>,
}

/// A foot still in the air at its scheduled touch-down searches downwards at this speed…
const LATE_SEARCH_SPEED_M_S: f64 = 0.4;
/// …for at most this long, then it is taken as standing.
const LATE_SEARCH_MAX_S: f64 = 0.5;
/// A swing foot touching something after this much of its swing…
const STUMBLE_MIN_PROGRESS: f64 = 0.1;
/// …at least this far above its lift-off…
const STUMBLE_MIN_RISE_M: f64 = 0.03;
/// …at least this far (horizontally) from its path point…
const STUMBLE_LAG_M: f64 = 0.03;
/// …and not more than this above that point has hit the face of a step.
const STUMBLE_ABOVE_PATH_M: f64 = 0.01;
/// It backs off the face this far…
const STUMBLE_BACK_OFF_M: f64 = 0.02;
/// …and counts as clear once out of contact this far above the point of contact…
const STUMBLE_RISE_M: f64 = 0.05;
/// …aiming this much higher still.
const STUMBLE_AIM_ABOVE_M: f64 = 0.02;
/// A hind foot lifting off this much higher than the front foot on its side steps down…
const STEP_DOWN_M: f64 = 0.05;
/// …and its swing apex stays at least this far below the hip…
const SWING_HIP_CLEARANCE_M: f64 = 0.12;
/// …but the swing rises at least this high.
const MIN_SWING_HEIGHT_M: f64 = 0.05;

impl Locomotion {
    /// A walking controller for `model`.
    pub fn new(model: BodyModel, settings: WalkSettings, pacc: bool) -> Self {
        let gait = match settings.gait {
            GaitKind::Crawl => Gait::crawl(),
            GaitKind::Trot => Gait::trot(),
        };
        Self {
            clock: GaitClock::new(
                gait,
                settings.gait_start_s,
                settings.late_foot_holds_gait,
                LATE_SEARCH_MAX_S,
            ),
            model,
            settings,
            lift_off: [Vector3::zeros(); 4],
            plan: None,
            cmd: ([0.0; 3], None),
            ref_pose: None,
            pacc,
            terrain: TerrainEstimate::default(),
            contact_pts: None,
            early_touch: [None; 4],
            touched: [true; 4],
            swing_target: [Vector3::zeros(); 4],
            stumble: [None; 4],
            leg_dynamics: None,
        }
    }

    /// The legs' rigid-body dynamics, used for the swing feed-forward when the settings ask
    /// for it (`low_level.swing_inverse_dynamics`).
    pub fn with_leg_dynamics(mut self, dynamics: LegDynamics) -> Self {
        self.leg_dynamics = Some(dynamics);
        self
    }

    /// Eq. (2): Δp_a, the support-polygon correction for the force at the hook, in the
    /// horizontal frame (zero in the plain MPC or without an estimate). The hook's x, y are taken
    /// from the CoM; its height from the CoM (`SupportModel::Legacy`) or from the ground under
    /// it, `ground` (`SupportModel::Centred`): the frame of eq. (15), of which eq. (2) is the
    /// static ZMP shift, the hook force's lever about the ground being its height above it.
    pub fn delta_pa(&self, est: &Estimate, arm: Option<&ArmWrench>, ground: f64) -> Vector2<f64> {
        let Some(w) = arm.filter(|_| self.pacc) else {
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

    fn disturbance(&self, est: &Estimate, arm: Option<&ArmWrench>, ground: f64) -> Disturbance {
        match arm.filter(|_| self.pacc) {
            None => Disturbance::default(),
            Some(w) => Disturbance {
                f0: w.f_world,
                tau0: w.tau_world,
                k_bar_xy: w.k_bar_xy,
                r0: est.com,
                psi0: est.rpy.z,
                dist_sq: (w.tip_world - est.com).norm_squared(),
                p_ee: Vector3::new(w.tip_world.x, w.tip_world.y, w.tip_world.z - ground),
            },
        }
    }

    /// Rate-limits the operator's or the guidance's command (acceleration limits).
    fn smooth_command(&mut self, t: f64, target: [f64; 3]) -> [f64; 3] {
        let (mut c, last) = self.cmd;
        let dt = last.map_or(0.0, |l| (t - l).max(0.0));
        let lim = [
            self.settings.max_accel_m_s2,
            self.settings.max_accel_m_s2,
            self.settings.max_yaw_accel_rad_s2,
        ];
        for i in 0..3 {
            let step = lim[i] * dt;
            c[i] += (target[i] - c[i]).clamp(-step, step);
        }
        self.cmd = (c, Some(t));
        c
    }

    /// Advances the reference pose to `t` with the command, clamped near the robot.
    fn reference_pose(&mut self, est: &Estimate, t: f64, cmd: [f64; 3]) -> (Vector3<f64>, f64) {
        let (mut p, last) = self
            .ref_pose
            .unwrap_or((Vector3::new(est.com.x, est.com.y, est.rpy.z), t));
        let dt = (t - last).max(0.0);
        let v = rot_z(p.z) * Vector3::new(cmd[0], cmd[1], 0.0);
        p.x += dt * v.x;
        p.y += dt * v.y;
        p.z += dt * cmd[2];
        let mut e = Vector2::new(p.x - est.com.x, p.y - est.com.y);
        if e.norm() > self.settings.max_pose_error_m {
            e *= self.settings.max_pose_error_m / e.norm();
        }
        let yaw_err = (p.z - est.rpy.z).clamp(
            -self.settings.max_yaw_error_rad,
            self.settings.max_yaw_error_rad,
        );
        let p = Vector3::new(est.com.x + e.x, est.com.y + e.y, est.rpy.z + yaw_err);
        self.ref_pose = Some((p, t));
        (p, t)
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

    /// Advances the gait clock to `t` (once per tick) and returns the gait time.
    fn advance_clock(&mut self, est: &Estimate, t: f64) -> f64 {
        let blind_steps = self.settings.touchdown_search_m > 0.0;
        let searching =
            std::array::from_fn(|leg| blind_steps && !self.touched[leg] && !est.contact[leg]);
        self.clock.advance(t, searching)
    }

    fn gait(&self) -> &Gait {
        self.clock.gait()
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

    /// The ground under the robot (foot-sole level): the plane estimated from the feet with
    /// terrain following, else flat at the stance feet's mean height.
    fn ground(&self, est: &Estimate, stance: &[bool; 4]) -> GroundPlane {
        match self
            .terrain
            .plane()
            .filter(|_| self.settings.terrain_following)
        {
            Some(mut p) => {
                p.centre.z -= self.model.foot_radius_m;
                p
            }
            None => GroundPlane::flat(self.ground_z(est, stance)),
        }
    }

    /// Eq. (3)'s V_z for the command at heading `yaw` (zero without terrain following).
    fn vertical_velocity(&self, est: &Estimate, cmd: [f64; 3]) -> f64 {
        match self
            .terrain
            .plane()
            .filter(|_| self.settings.terrain_following)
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

    /// The swing feed-forward M q̈ + C q̇ of `leg` on its spline towards `target` at `progress`
    /// (None unless `swing_inverse_dynamics` is set). The spline's acceleration comes from
    /// central differences of its velocity; the trunk is taken as fixed (its own acceleration
    /// and rotation are left to the PD).
    fn swing_feed_forward(
        &self,
        est: &Estimate,
        leg: usize,
        target: &Vector3<f64>,
        height: f64,
        progress: f64,
    ) -> Option<Vector3<f64>> {
        let dynamics = self
            .leg_dynamics
            .as_ref()
            .filter(|_| self.settings.low_level.swing_inverse_dynamics)?;
        let duration = self.gait().swing_s();
        let vel = |s: f64| {
            let (_, v) = swing_point(
                self.lift_off[leg],
                *target,
                height,
                self.settings.swing_xy_delay,
                s,
                duration,
            );
            v
        };
        let (a, b) = ((progress - 1e-3).max(0.0), (progress + 1e-3).min(1.0));
        if b <= a {
            return None;
        }
        let acc_b = est.rot.transpose() * (vel(b) - vel(a)) / ((b - a) * duration);
        dynamics.feed_forward(leg, est.q[leg], est.dq[leg], &est.jac[leg], &acc_b)
    }

    /// Records the feet's ground contacts of this tick and refreshes the plane.
    fn update_terrain(&mut self, est: &Estimate, t: f64, stance: &[bool; 4], late: &[bool; 4]) {
        let lowers = self.settings.late_foot_lowers_ground;
        let pts = self.contact_pts.get_or_insert(est.feet_w);
        for leg in 0..4 {
            if let Some(p) = self.early_touch[leg] {
                pts[leg] = p;
            } else if (stance[leg] && self.touched[leg])
                || (lowers && late[leg] && est.feet_w[leg].z < pts[leg].z)
            {
                // On the ground, or searching below the corner's last sample.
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

    /// The MPC problem for the state `est` at time `t` tracking `cmd` (vx, vy, ψ̇).
    pub fn mpc_input(
        &mut self,
        est: &Estimate,
        t: f64,
        cmd: [f64; 3],
        arm: Option<&ArmWrench>,
    ) -> MpcInput {
        let cmd = self.smooth_command(t, cmd);
        let (pose, _) = self.reference_pose(est, t, cmd);
        let tg = self.advance_clock(est, t);
        let s = &self.settings.mpc;
        let (n, dt) = (s.horizon, s.dt_s);
        // A late foot carries nothing until it finds the ground (at the latest when its search
        // ends); with the hold, the next lift-off waits for it.
        let contacts = self.clock.contact_plan(t, dt, n);
        let late = self.clock.late(t);
        let stance_now: [bool; 4] =
            std::array::from_fn(|l| self.gait().in_stance(l, tg) && late[l].is_none());
        let yaw0 = pose.z;
        let plane = self.ground(est, &stance_now);
        let ground = plane.height_at(est.com.xy());
        let dpa = self.delta_pa(est, arm, ground);
        let (roll_ref, pitch_ref) = if self.settings.terrain_following {
            let g = self.settings.terrain_attitude_gain;
            let (r, p) = plane.trunk_roll_pitch(yaw0);
            (g * r, g * p)
        } else {
            (0.0, 0.0)
        };
        let vel_z = self.vertical_velocity(est, cmd);
        let com_z_ref = ground + self.settings.body_height_m + self.model.com_offset_b.z;
        let x0 = BaseState {
            theta: est.rpy,
            r: est.com,
            omega_b: est.omega_b,
            v: est.com_vel,
        };
        let v_h = Vector3::new(cmd[0], cmd[1], 0.0);
        let mut x_ref = Vec::with_capacity(n);
        let mut lin_r = Vec::with_capacity(n);
        let mut lin_yaw = Vec::with_capacity(n);
        let mut r = Vector3::new(pose.x, pose.y, com_z_ref);
        for k in 0..n {
            let yaw_k = yaw0 + k as f64 * dt * cmd[2];
            lin_yaw.push(if k == 0 { est.rpy.z } else { yaw_k });
            lin_r.push(if k == 0 {
                est.com
            } else {
                Vector3::new(r.x, r.y, com_z_ref)
            });
            let v_w = rot_z(yaw_k) * v_h;
            r += dt * v_w;
            let yaw_next = yaw0 + (k + 1) as f64 * dt * cmd[2];
            x_ref.push(BaseState {
                theta: Vector3::new(roll_ref, pitch_ref, yaw_next),
                r: Vector3::new(r.x, r.y, com_z_ref),
                omega_b: Vector3::new(0.0, 0.0, cmd[2]),
                v: rot_z(yaw_next) * v_h,
            });
        }
        // Reference feet: where they are until lift-off, then eq. (1)-(4) at touch-down.
        let mut foot_ref = vec![[Vector3::zeros(); 4]; n];
        for leg in 0..4 {
            let td_in = self.clock.touch_down_in(t, leg);
            let lo_z = match self.clock.phase(leg) {
                LegPhase::Stance { .. } => est.feet_w[leg].z,
                LegPhase::Swing { .. } => self.lift_off[leg].z,
            };
            let target = match late[leg] {
                // A late foot lands below where it is now searching.
                Some(_) => Vector3::new(
                    self.swing_target[leg].x,
                    self.swing_target[leg].y,
                    est.feet_w[leg].z,
                ),
                None => footholds::world(
                    &self.foothold_input(leg, cmd, lo_z, dpa, vel_z),
                    est.com,
                    est.rpy.z,
                    td_in,
                ),
            };
            let mut landed = false;
            let mut prev = stance_now[leg];
            for k in 0..n {
                let now = contacts[k][leg];
                if now && !prev {
                    landed = true;
                }
                prev = now;
                foot_ref[k][leg] = if landed { target } else { est.feet_w[leg] };
            }
        }
        MpcInput {
            x0,
            contacts,
            stance_now,
            feet_now: est.feet_w,
            foot_ref,
            x_ref,
            lin_r,
            lin_yaw,
            zmp_height_m: (est.com.z - ground).max(0.1),
            disturbance: self.disturbance(est, arm, ground),
            torque_map: std::array::from_fn(|leg| {
                stance_now[leg].then(|| est.jac[leg].transpose() * est.rot.transpose())
            }),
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

    /// Joint torques for this tick, tracking `cmd`, with diagnostics.
    pub fn torques(
        &mut self,
        est: &Estimate,
        t: f64,
        cmd: [f64; 3],
        arm: Option<&ArmWrench>,
    ) -> ([f64; 12], WalkDiag) {
        let cmd = self.smooth_command(t, cmd);
        self.advance_clock(est, t);
        let phases: [LegPhase; 4] = std::array::from_fn(|l| self.clock.phase(l));
        let late = self.clock.late(t);
        // Stance by the schedule: a late foot is due down (the held clock keeps it at the end
        // of its swing).
        let stance: [bool; 4] = std::array::from_fn(|l| {
            late[l].is_some() || matches!(phases[l], LegPhase::Stance { .. })
        });
        let n_stance = stance.iter().filter(|s| **s).count().max(1) as f64;
        let dt = self.settings.mpc.dt_s;
        let horizon_s = self.settings.mpc.horizon as f64 * dt;
        self.update_terrain(est, t, &stance, &late.map(|l| l.is_some()));
        let ground = self.ground(est, &stance).height_at(est.com.xy());
        let dpa = self.delta_pa(est, arm, ground);
        let vel_z = self.vertical_velocity(est, cmd);
        let blind_steps = self.settings.touchdown_search_m > 0.0;
        let plan = self.plan.as_ref().filter(|(tp, _)| t - tp < horizon_s);
        let mut tau = [0.0; 12];
        let mut f_sum = Vector3::zeros();
        for leg in 0..4 {
            let torque = match (phases[leg], late[leg]) {
                (_, Some(into)) => {
                    // Late touch-down: keep lowering the foot until it finds the ground.
                    let mut p = self.swing_target[leg];
                    p.z -= LATE_SEARCH_SPEED_M_S * into;
                    let v = Vector3::new(0.0, 0.0, -LATE_SEARCH_SPEED_M_S);
                    self.swing_leg(est, leg, &p, &v)
                }
                (LegPhase::Stance { .. }, None) => {
                    self.touched[leg] = true;
                    self.early_touch[leg] = None;
                    let nominal =
                        Vector3::new(0.0, 0.0, self.model.mass_kg * GRAVITY_M_S2 / n_stance);
                    let f = plan
                        .and_then(|(tp, p)| {
                            let j = p.stage_at(*tp, t, dt);
                            (j..p.forces.len().min(j + 2))
                                .find(|&j| p.contacts[j][leg])
                                .map(|j| p.forces[j][leg])
                        })
                        .unwrap_or(nominal);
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
                    let heuristic = footholds::world(
                        &self.foothold_input(leg, cmd, self.lift_off[leg].z, dpa, vel_z),
                        est.com,
                        est.rpy.z,
                        remaining_s,
                    );
                    let mut target = plan
                        .and_then(|(_, p)| p.footholds[leg])
                        .unwrap_or(heuristic);
                    target.z -= self.settings.touchdown_search_m;
                    self.swing_target[leg] = target;
                    let height = self.swing_height(est, leg, &target);
                    let (p_nom, v_nom) = swing_point(
                        self.lift_off[leg],
                        target,
                        height,
                        self.settings.swing_xy_delay,
                        progress,
                        self.gait().swing_s(),
                    );
                    let foot = est.feet_w[leg];
                    if progress < STUMBLE_MIN_PROGRESS {
                        self.stumble[leg] = None;
                    } else if blind_steps
                        && est.contact[leg]
                        && self.early_touch[leg].is_none()
                        && self.stumble[leg].is_none()
                        && hits_a_face(&self.lift_off[leg], &p_nom, &foot)
                    {
                        self.stumble[leg] = Some(foot);
                    }
                    if let Some(at) = self.stumble[leg] {
                        if !est.contact[leg] && foot.z > at.z + STUMBLE_RISE_M {
                            self.stumble[leg] = None;
                        }
                    }
                    if progress < 0.5 {
                        self.touched[leg] = false;
                        self.early_touch[leg] = None;
                    } else if blind_steps
                        && est.contact[leg]
                        && self.early_touch[leg].is_none()
                        && self.stumble[leg].is_none()
                    {
                        self.touched[leg] = true;
                        self.early_touch[leg] = Some(foot);
                    }
                    let (p, v) = match (self.early_touch[leg], self.stumble[leg]) {
                        // Early touch-down: hold the foot where it found the ground.
                        (Some(p), _) => (p, Vector3::zeros()),
                        // Stumble reflex: back off the face and straight up until clear of it.
                        (None, Some(at)) => {
                            let back = (self.lift_off[leg].xy() - at.xy())
                                .try_normalize(1e-9)
                                .unwrap_or_else(Vector2::zeros);
                            let xy = at.xy() + STUMBLE_BACK_OFF_M * back;
                            // Aim a little above the height at which it counts as clear.
                            let z = at.z + STUMBLE_RISE_M + STUMBLE_AIM_ABOVE_M;
                            (Vector3::new(xy.x, xy.y, z), Vector3::zeros())
                        }
                        (None, None) => (p_nom, v_nom),
                    };
                    // Only on the spline: a held or backing-off foot has no spline acceleration.
                    let ff = (self.early_touch[leg].is_none() && self.stumble[leg].is_none())
                        .then(|| self.swing_feed_forward(est, leg, &target, height, progress))
                        .flatten();
                    self.swing_leg(est, leg, &p, &v) + ff.unwrap_or_default()
                }
            };
            tau[3 * leg..3 * leg + 3].copy_from_slice(torque.as_slice());
        }
        let clipped = clip(
            &mut tau,
            self.model.torque_limit_nm,
            self.settings.low_level.torque_fraction,
        );
        let h = (est.com.z - ground).max(0.1);
        let m = self.model.mass_kg;
        // Eq. (15) with the arm terms: the true disturbance acts whether or not the MPC models it.
        let zmp = match arm {
            Some(w) => {
                let (d, pz) = (w.f_world, w.tip_world.z - ground);
                let den = m * GRAVITY_M_S2 - d.z;
                Vector2::new(
                    (m * GRAVITY_M_S2 * est.com.x - h * f_sum.x + (pz - h) * d.x
                        - w.tip_world.x * d.z)
                        / den,
                    (m * GRAVITY_M_S2 * est.com.y - h * f_sum.y + (pz - h) * d.y
                        - w.tip_world.y * d.z)
                        / den,
                )
            }
            None => est.com.xy() - h / (m * GRAVITY_M_S2) * f_sum.xy(),
        };
        let diag = WalkDiag {
            zmp,
            zmp_margin_m: polygon_margin(&zmp, &est.feet_w, &stance),
            stance,
            late: late.map(|l| l.is_some()),
            gait_held: self.clock.held(),
            normal_force_n: f_sum.z,
            plan_zmp_slack_m: plan
                .filter(|_| self.settings.mpc.zmp_enabled)
                .and_then(|(tp, p)| {
                    let j = p.stage_at(*tp, t, dt);
                    let constrained = p.contacts.get(j)?.iter().filter(|c| **c).count() >= 3;
                    p.zmp_slack.get(j).copied().filter(|_| constrained)
                }),
            clipped_joints: clipped.iter().filter(|c| **c).count() as u8,
            swing_target: self.swing_target,
        };
        (tau, diag)
    }
}

/// Whether a swing foot at `foot` that touches something has hit the face of a step: it is
/// above the ground it lifted off from (`lift_off`), held back from its path point `path`, and
/// not above that path (a foot landing on a step comes down on it from above).
fn hits_a_face(lift_off: &Vector3<f64>, path: &Vector3<f64>, foot: &Vector3<f64>) -> bool {
    foot.z > lift_off.z + STUMBLE_MIN_RISE_M
        && (path.xy() - foot.xy()).norm() > STUMBLE_LAG_M
        && path.z > foot.z - STUMBLE_ABOVE_PATH_M
}

/// Signed distance of `p` inside the convex polygon of the stance feet (positive inside);
/// None with fewer than three stance feet.
pub fn polygon_margin(
    p: &Vector2<f64>,
    feet: &[Vector3<f64>; 4],
    stance: &[bool; 4],
) -> Option<f64> {
    let legs: Vec<usize> = crate::mpc::problem::CCW_LEGS
        .iter()
        .copied()
        .filter(|l| stance[*l])
        .collect();
    if legs.len() < 3 {
        return None;
    }
    let mut margin = f64::INFINITY;
    for e in 0..legs.len() {
        let a = feet[legs[e]].xy();
        let b = feet[legs[(e + 1) % legs.len()]].xy();
        let d = b - a;
        let n = Vector2::new(d.y, -d.x) / d.norm().max(1e-9);
        margin = margin.min(-n.dot(&(p - a)));
    }
    Some(margin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mpc::naive::standing_estimate;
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
        let loco = Locomotion::new(model.clone(), centred.clone(), true);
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
        let legacy = Locomotion::new(model.clone(), WalkSettings::default(), true);
        let d_legacy = legacy.delta_pa(&est, Some(&w), 0.0);
        assert!((d_legacy.x - d.x - (-est.com.z * fx / (mg - fz))).abs() < 1e-9);
        assert_eq!(
            Locomotion::new(model, centred, false).delta_pa(&est, Some(&w), 0.0),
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
            let mut loco = Locomotion::new(model.clone(), settings.clone(), true);
            let mut pts = est.feet_w;
            for l in raised {
                pts[l].z += dz;
            }
            loco.contact_pts = Some(pts);
            loco.lift_off[leg] = pts[leg];
            let target = pts[leg] - Vector3::new(0.0, 0.0, settings.touchdown_search_m);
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

    /// With `late_foot_lowers_ground`, a hind foot still searching 8 cm below its lift-off after
    /// its scheduled touch-down lowers the ground estimate under the robot (the four corners'
    /// mean by 2 cm, at once); without it the estimate keeps the lift-off sample.
    #[test]
    fn a_late_foot_lowers_the_ground_estimate_only_with_the_setting() {
        let robot = RobotDescription::aliengo();
        let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
        let rl = 2;
        let ground_when_late = |lowers: bool| {
            let settings = WalkSettings {
                touchdown_search_m: 0.1,
                late_foot_lowers_ground: lowers,
                ..WalkSettings::default()
            };
            let mut loco = Locomotion::new(model.clone(), settings, true);
            let mut lifted = false;
            for i in 0..3000 {
                let t = i as f64 * 0.002;
                let mut est = standing_estimate(&robot, &model, t);
                lifted |= matches!(loco.clock.phase(rl), LegPhase::Swing { .. });
                if lifted {
                    // In the air since its lift-off, and below where it lifted off.
                    est.contact[rl] = false;
                    est.feet_w[rl].z -= 0.08;
                }
                let _ = loco.torques(&est, t, [0.1, 0.0, 0.0], None);
                if loco.clock.late(t)[rl].is_some_and(|into| into > 0.02) {
                    let stance = [true; 4];
                    return (
                        loco.ground(&est, &stance).height_at(est.com.xy()),
                        loco.ground_z(&standing_estimate(&robot, &model, t), &stance),
                    );
                }
            }
            panic!("the hind foot never searched late");
        };
        let (kept, level) = ground_when_late(false);
        assert!((kept - level).abs() < 1e-9, "{kept} vs {level}");
        let (lowered, _) = ground_when_late(true);
        let drop = level - lowered;
        assert!((0.015..0.03).contains(&drop), "dropped by {drop} m");
    }

    /// The swing feed-forward acts only when the settings ask for it and the dynamics are given;
    /// it is M q̈ + C q̇ for the spline's acceleration (early in the rise the foot accelerates
    /// upwards, so the torques are not zero).
    #[test]
    fn swing_feed_forward_follows_the_setting_and_the_spline_acceleration() {
        let robot = RobotDescription::aliengo();
        let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Back);
        let est = standing_estimate(&robot, &model, 0.0);
        let leg = 2;
        let target = est.feet_w[leg] + Vector3::new(0.1, 0.0, 0.0);
        let with = |on: bool, dynamics: bool| {
            let mut settings = WalkSettings::default();
            settings.low_level.swing_inverse_dynamics = on;
            let mut loco = Locomotion::new(model.clone(), settings, true);
            if dynamics {
                loco = loco.with_leg_dynamics(LegDynamics::new(&robot));
            }
            loco.lift_off[leg] = est.feet_w[leg];
            loco
        };
        assert!(with(false, true)
            .swing_feed_forward(&est, leg, &target, 0.07, 0.1)
            .is_none());
        assert!(with(true, false)
            .swing_feed_forward(&est, leg, &target, 0.07, 0.1)
            .is_none());
        let loco = with(true, true);
        let rising = loco
            .swing_feed_forward(&est, leg, &target, 0.07, 0.1)
            .unwrap();
        assert!(rising.norm() > 0.05, "{rising}");
        // The same from the spline by hand: a = dv/ds / T at progress 0.1, q̇ = 0.
        let t = loco.gait().swing_s();
        let v = |s: f64| swing_point(est.feet_w[leg], target, 0.07, 0.0, s, t).1;
        let acc_b = est.rot.transpose() * (v(0.101) - v(0.099)) / (0.002 * t);
        let dynamics = LegDynamics::new(&robot);
        let by_hand = dynamics
            .feed_forward(leg, est.q[leg], est.dq[leg], &est.jac[leg], &acc_b)
            .unwrap();
        assert!(
            (rising - by_hand).norm() < 1e-6 * by_hand.norm(),
            "{rising} {by_hand}"
        );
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
}
