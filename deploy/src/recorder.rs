//! The recorder's time series: one CSV per robot of the agents' telemetry, and one of the
//! sim-server's ground truth. It observes only; nothing it writes goes back into control.
//!
//! Each telemetry row carries the agent's state estimate and the simulator's truth of the same
//! tick side by side: the row waits for its truth ([`crate::truth_join`]) before it is written.

use crate::truth_join::{Joined, TruthJoin};
use crate::view::View;
use crate::view_teleop::OperatorOut;
use pacc_protocol::messages::report::{GroundTruth, PayloadTruth, Telemetry};
use pacc_protocol::messages::scene::{BodyPoses, SceneModel};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Header of `robot-<id>-telemetry.csv`. The `est_*` cells are the agent's state estimate, the
/// `true_*` cells the simulator's truth of the same tick (empty when it did not arrive).
pub const TELEMETRY_HEADER: &str =
    "tick,sim_time_s,controller,cmd_vx_m_s,cmd_vy_m_s,cmd_yaw_rate_rad_s,est_x,est_y,est_z,est_vx,est_vy,est_vz,est_yaw,true_x,true_y,true_z,true_vx,true_vy,true_vz,true_roll,true_pitch,true_yaw,zmp_margin_m,zmp_x_m,zmp_y_m,stance_fl,stance_fr,stance_rl,stance_rr,contact_fl,contact_fr,contact_rl,contact_rr,com_x_m,com_y_m,yaw_rad,fl_x_m,fl_y_m,fl_z_m,fr_x_m,fr_y_m,fr_z_m,rl_x_m,rl_y_m,rl_z_m,rr_x_m,rr_y_m,rr_z_m,arm_fx_n,arm_fy_n,arm_fz_n,arm_mx_nm,arm_my_nm,arm_mz_nm,force_longitudinal_n,moment_sagittal_nm,theta_rad,psi_rad,mpc_status,late_fl,late_fr,late_rl,late_rr,normal_force_n,mpc_zmp_slack_m,clipped_joints,fl_fx_n,fl_fy_n,fl_fz_n,fr_fx_n,fr_fy_n,fr_fz_n,rl_fx_n,rl_fy_n,rl_fz_n,rr_fx_n,rr_fy_n,rr_fz_n,fl_target_x_m,fl_target_y_m,fl_target_z_m,fr_target_x_m,fr_target_y_m,fr_target_z_m,rl_target_x_m,rl_target_y_m,rl_target_z_m,rr_target_x_m,rr_target_y_m,rr_target_z_m,fl_hip_q_rad,fl_thigh_q_rad,fl_knee_q_rad,fr_hip_q_rad,fr_thigh_q_rad,fr_knee_q_rad,rl_hip_q_rad,rl_thigh_q_rad,rl_knee_q_rad,rr_hip_q_rad,rr_thigh_q_rad,rr_knee_q_rad,fl_hip_dq_rad_s,fl_thigh_dq_rad_s,fl_knee_dq_rad_s,fr_hip_dq_rad_s,fr_thigh_dq_rad_s,fr_knee_dq_rad_s,rl_hip_dq_rad_s,rl_thigh_dq_rad_s,rl_knee_dq_rad_s,rr_hip_dq_rad_s,rr_thigh_dq_rad_s,rr_knee_dq_rad_s,fl_hip_tau_nm,fl_thigh_tau_nm,fl_knee_tau_nm,fr_hip_tau_nm,fr_thigh_tau_nm,fr_knee_tau_nm,rl_hip_tau_nm,rl_thigh_tau_nm,rl_knee_tau_nm,rr_hip_tau_nm,rr_thigh_tau_nm,rr_knee_tau_nm";
/// Header of `robot-<id>-ground-truth.csv`.
pub const GROUND_TRUTH_HEADER: &str =
    "tick,sim_time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,vx_m_s,vy_m_s,vz_m_s,hook_fx_n,hook_fy_n,hook_fz_n";
/// Header of `payload.csv`.
pub const PAYLOAD_HEADER: &str =
    "tick,sim_time_s,x_m,y_m,z_m,bottom_z_m,clearance_m,touching_ground,human_x_m,human_y_m,human_z_m,human_yaw_rad";

/// Writes the CSVs and the MCAP recording of a run into its output folder.
pub struct Recorder {
    /// `run.mcap` and the live Foxglove server (None if the MCAP file could not be made).
    view: Option<View>,
    dir: PathBuf,
    payload: Option<BufWriter<File>>,
    /// (t, longitudinal force) per robot, for the analysis.
    pub force_series: BTreeMap<u16, Vec<(f64, f64)>>,
    /// Telemetry rows per robot (for the plots and the estimator metrics).
    pub rows: BTreeMap<u16, Vec<Telemetry>>,
    /// Ground-truth records per robot (to compare the agents' estimates with).
    pub truth_rows: BTreeMap<u16, Vec<GroundTruth>>,
    /// The simulated human's hand (time, x, y, z, heading), for the moment it stops.
    pub hand: Vec<(f64, [f64; 4])>,
    joins: BTreeMap<u16, TruthJoin>,
    telemetry: BTreeMap<u16, BufWriter<File>>,
    truth: BTreeMap<u16, BufWriter<File>>,
    /// Rows that could not be written (disk full…), reported at the end.
    pub write_errors: u64,
    /// Simulated time of the last periodic flush.
    flushed_at_s: f64,
}

/// The recorder writes its files out this often (simulated seconds).
const FLUSH_EVERY_S: f64 = 1.0;

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v}")).unwrap_or_default()
}

/// One row of `robot-<id>-telemetry.csv`: the telemetry, with the truth of its tick (empty
/// truth cells without one).
fn telemetry_row(t: &Telemetry, g: Option<&GroundTruth>) -> String {
    let zmp = t.zmp_xy_m;
    let s = t.stance.map(u8::from);
    let c = t.foot_contact.map(u8::from);
    let feet: Vec<String> = t
        .feet_m
        .iter()
        .map(|f| format!("{},{},{}", f[0], f[1], f[2]))
        .collect();
    let row = format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        t.tick,
        t.sim_time_s,
        t.controller,
        t.cmd_vel[0],
        t.cmd_vel[1],
        t.cmd_vel[2],
        estimate_and_truth(t, g),
        opt(t.zmp_margin_m),
        opt(zmp.map(|z| z[0])),
        opt(zmp.map(|z| z[1])),
        s[0],
        s[1],
        s[2],
        s[3],
        c[0],
        c[1],
        c[2],
        c[3],
        t.com_xy_m[0],
        t.com_xy_m[1],
        t.yaw_rad,
        feet.join(","),
    );
    let f = t.arm_force_world_n;
    let m = t.arm_moment_world_nm;
    let row = format!(
        "{row},{},{},{},{},{},{},{},{},{},{},{}",
        f[0],
        f[1],
        f[2],
        m[0],
        m[1],
        m[2],
        t.arm_force_longitudinal_n,
        t.arm_moment_sagittal_nm,
        t.guidance_theta_psi_rad[0],
        t.guidance_theta_psi_rad[1],
        t.mpc_status
    );
    let late = t.late_feet.map(u8::from);
    let row = format!(
        "{row},{},{},{},{},{},{},{}",
        late[0],
        late[1],
        late[2],
        late[3],
        opt(t.normal_force_n),
        opt(t.mpc_zmp_slack_m),
        t.clipped_joints
    );
    let forces: Vec<String> = t
        .foot_force_w_n
        .iter()
        .map(|f| format!("{},{},{}", f[0], f[1], f[2]))
        .collect();
    let targets: Vec<String> = match &t.swing_target_m {
        Some(ts) => ts
            .iter()
            .map(|p| format!("{},{},{}", p[0], p[1], p[2]))
            .collect(),
        None => vec![",,".to_string(); 4],
    };
    let joints: Vec<String> = [&t.joint_q_rad, &t.joint_dq_rad_s, &t.joint_tau_nm]
        .iter()
        .flat_map(|v| v.iter().flatten())
        .map(|x| x.to_string())
        .collect();
    format!(
        "{row},{},{},{}",
        forces.join(","),
        targets.join(","),
        joints.join(",")
    )
}

/// The `est_*` and `true_*` cells: the estimated position, velocity and heading, then the
/// true position, velocity and attitude.
fn estimate_and_truth(t: &Telemetry, g: Option<&GroundTruth>) -> String {
    let [x, y, z] = t.base_pos_m;
    let [vx, vy, vz] = t.base_vel_m_s;
    let est = format!("{x},{y},{z},{vx},{vy},{vz},{}", t.yaw_rad);
    let truth = match g {
        Some(g) => {
            let [x, y, z] = g.base_pos_m;
            let [vx, vy, vz] = g.base_lin_vel_m_s;
            let [r, p, yaw] = g.base_rpy_rad;
            format!("{x},{y},{z},{vx},{vy},{vz},{r},{p},{yaw}")
        }
        None => ",".repeat(8),
    };
    format!("{est},{truth}")
}

impl Recorder {
    /// A recorder writing into `dir`, and serving the run live on Foxglove's WebSocket on
    /// loopback `live_port` if given (an error if that server cannot start), whose clients'
    /// Teleop panel drives `teleop` if given.
    pub fn new(
        dir: &Path,
        live_port: Option<u16>,
        teleop: Option<OperatorOut>,
    ) -> anyhow::Result<Self> {
        let mcap = dir.join("run.mcap");
        let view = match View::new(Some(&mcap), live_port, teleop) {
            Ok(v) => Some(v),
            Err(e) if live_port.is_some() => return Err(e),
            Err(e) => {
                tracing::warn!("no run.mcap: {e:#}");
                None
            }
        };
        Ok(Self {
            view,
            dir: dir.to_path_buf(),
            payload: None,
            force_series: BTreeMap::new(),
            rows: BTreeMap::new(),
            truth_rows: BTreeMap::new(),
            hand: Vec::new(),
            joins: BTreeMap::new(),
            telemetry: BTreeMap::new(),
            truth: BTreeMap::new(),
            write_errors: 0,
            flushed_at_s: 0.0,
        })
    }

    /// The live Foxglove server's port, if one serves the run.
    pub fn live_port(&self) -> Option<u16> {
        self.view.as_ref().and_then(View::live_port)
    }

    /// Records what the scene's bodies look like (for the 3D view).
    pub fn scene_model(&mut self, m: SceneModel) {
        if let Some(v) = self.view.as_mut() {
            v.scene_model(m);
        }
    }

    /// Records where every body is (for the 3D view); once a simulated second, writes out
    /// every file, so that a recorder killed outright loses at most that last second.
    pub fn body_poses(&mut self, p: BodyPoses) {
        let t = p.sim_time_s;
        if let Some(v) = self.view.as_mut() {
            v.body_poses(p);
        }
        if t >= self.flushed_at_s + FLUSH_EVERY_S {
            self.flushed_at_s = t;
            if let Some(Err(e)) = self.view.as_mut().map(View::flush) {
                tracing::warn!("{e:#}");
                self.write_errors += 1;
            }
            self.flush_files();
        }
    }

    fn file<'a>(
        dir: &Path,
        map: &'a mut BTreeMap<u16, BufWriter<File>>,
        id: u16,
        what: &str,
        header: &str,
    ) -> Option<&'a mut BufWriter<File>> {
        if let std::collections::btree_map::Entry::Vacant(e) = map.entry(id) {
            let mut f =
                BufWriter::new(File::create(dir.join(format!("robot-{id}-{what}.csv"))).ok()?);
            writeln!(f, "{header}").ok()?;
            e.insert(f);
        }
        map.get_mut(&id)
    }

    /// Records one telemetry message; its CSV row is written once the truth of its tick is in.
    pub fn telemetry(&mut self, t: &Telemetry) {
        if let Some(v) = self.view.as_mut() {
            v.telemetry(t);
        }
        self.force_series
            .entry(t.robot.0)
            .or_default()
            .push((t.sim_time_s, t.arm_force_longitudinal_n));
        self.rows.entry(t.robot.0).or_default().push(t.clone());
        let ready = self
            .joins
            .entry(t.robot.0)
            .or_default()
            .telemetry(t.clone());
        self.write_telemetry(t.robot.0, ready);
    }

    /// Writes joined rows to the robot's telemetry CSV.
    fn write_telemetry(&mut self, id: u16, rows: Vec<Joined>) {
        if rows.is_empty() {
            return;
        }
        let file = Self::file(
            &self.dir,
            &mut self.telemetry,
            id,
            "telemetry",
            TELEMETRY_HEADER,
        );
        let Some(f) = file else {
            self.write_errors += rows.len() as u64;
            return;
        };
        for (t, g) in &rows {
            if writeln!(f, "{}", telemetry_row(t, g.as_ref())).is_err() {
                self.write_errors += 1;
            }
        }
    }

    /// Records one ground-truth message, and writes the telemetry rows that waited for it.
    pub fn ground_truth(&mut self, g: &GroundTruth) {
        if let Some(v) = self.view.as_mut() {
            v.ground_truth(g);
        }
        let [x, y, z] = g.base_pos_m;
        let [r, p, yaw] = g.base_rpy_rad;
        let [vx, vy, vz] = g.base_lin_vel_m_s;
        let h = g.hook_force_world_n;
        let row = format!(
            "{},{},{x},{y},{z},{r},{p},{yaw},{vx},{vy},{vz},{},{},{}",
            g.tick,
            g.sim_time_s,
            opt(h.map(|h| h[0])),
            opt(h.map(|h| h[1])),
            opt(h.map(|h| h[2]))
        );
        let ok = Self::file(
            &self.dir,
            &mut self.truth,
            g.robot.0,
            "ground-truth",
            GROUND_TRUTH_HEADER,
        )
        .is_some_and(|f| writeln!(f, "{row}").is_ok());
        if !ok {
            self.write_errors += 1;
        }
        self.truth_rows.entry(g.robot.0).or_default().push(*g);
        let ready = self.joins.entry(g.robot.0).or_default().truth(*g);
        self.write_telemetry(g.robot.0, ready);
    }

    /// Records one payload ground-truth message.
    pub fn payload(&mut self, p: &PayloadTruth) {
        if let Some(v) = self.view.as_mut() {
            v.payload(p);
        }
        if self.payload.is_none() {
            let f = File::create(self.dir.join("payload.csv"))
                .ok()
                .map(BufWriter::new);
            self.payload = f.and_then(|mut f| writeln!(f, "{PAYLOAD_HEADER}").ok().map(|_| f));
        }
        let h = p.human;
        if let Some(hand) = h {
            self.hand.push((p.sim_time_s, hand));
        }
        let ok = self.payload.as_mut().is_some_and(|f| {
            writeln!(
                f,
                "{},{},{},{},{},{},{},{},{},{},{},{}",
                p.tick,
                p.sim_time_s,
                p.pos_m[0],
                p.pos_m[1],
                p.pos_m[2],
                p.bottom_z_m,
                p.clearance_m,
                u8::from(p.touching_ground),
                opt(h.map(|h| h[0])),
                opt(h.map(|h| h[1])),
                opt(h.map(|h| h[2])),
                opt(h.map(|h| h[3]))
            )
            .is_ok()
        });
        if !ok {
            self.write_errors += 1;
        }
    }

    /// Finishes the MCAP recording (writes its summary and index).
    pub fn finish(&mut self) {
        if let Some(mut v) = self.view.take() {
            if let Err(e) = v.finish() {
                tracing::warn!("{e:#}");
                self.write_errors += 1;
            }
        }
        self.flush();
    }

    /// Writes every telemetry row still waiting for its truth, then flushes every file (the end
    /// of a run, Ctrl-C included).
    pub fn flush(&mut self) {
        let held: Vec<(u16, Vec<Joined>)> = self
            .joins
            .iter_mut()
            .map(|(id, j)| (*id, j.drain()))
            .collect();
        for (id, rows) in held {
            self.write_telemetry(id, rows);
        }
        self.flush_files();
    }

    /// Flushes the CSV files as they stand (rows waiting for their truth stay waiting).
    fn flush_files(&mut self) {
        for f in self
            .telemetry
            .values_mut()
            .chain(self.truth.values_mut())
            .chain(self.payload.iter_mut())
        {
            if f.flush().is_err() {
                self.write_errors += 1;
            }
        }
    }
}

#[cfg(test)]
#[path = "recorder_tests.rs"]
pub(crate) mod tests;
