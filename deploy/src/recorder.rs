//! The recorder's time series: one CSV per robot of the agents' telemetry, and one of the
//! sim-server's ground truth. It observes only; nothing it writes goes back into control.

use pacc_protocol::messages::report::{GroundTruth, PayloadTruth, Telemetry};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Header of `robot-<id>-telemetry.csv`.
pub const TELEMETRY_HEADER: &str =
    "tick,sim_time_s,controller,cmd_vx_m_s,cmd_vy_m_s,cmd_yaw_rate_rad_s,base_height_m,zmp_margin_m,zmp_x_m,zmp_y_m,stance_fl,stance_fr,stance_rl,stance_rr,contact_fl,contact_fr,contact_rl,contact_rr,com_x_m,com_y_m,yaw_rad,fl_x_m,fl_y_m,fl_z_m,fr_x_m,fr_y_m,fr_z_m,rl_x_m,rl_y_m,rl_z_m,rr_x_m,rr_y_m,rr_z_m,arm_fx_n,arm_fy_n,arm_fz_n,arm_mx_nm,arm_my_nm,arm_mz_nm,force_longitudinal_n,moment_sagittal_nm,theta_rad,psi_rad,mpc_status,late_fl,late_fr,late_rl,late_rr,normal_force_n,mpc_zmp_slack_m,clipped_joints,fl_fx_n,fl_fy_n,fl_fz_n,fr_fx_n,fr_fy_n,fr_fz_n,rl_fx_n,rl_fy_n,rl_fz_n,rr_fx_n,rr_fy_n,rr_fz_n,fl_target_x_m,fl_target_y_m,fl_target_z_m,fr_target_x_m,fr_target_y_m,fr_target_z_m,rl_target_x_m,rl_target_y_m,rl_target_z_m,rr_target_x_m,rr_target_y_m,rr_target_z_m,fl_hip_q_rad,fl_thigh_q_rad,fl_knee_q_rad,fr_hip_q_rad,fr_thigh_q_rad,fr_knee_q_rad,rl_hip_q_rad,rl_thigh_q_rad,rl_knee_q_rad,rr_hip_q_rad,rr_thigh_q_rad,rr_knee_q_rad,fl_hip_dq_rad_s,fl_thigh_dq_rad_s,fl_knee_dq_rad_s,fr_hip_dq_rad_s,fr_thigh_dq_rad_s,fr_knee_dq_rad_s,rl_hip_dq_rad_s,rl_thigh_dq_rad_s,rl_knee_dq_rad_s,rr_hip_dq_rad_s,rr_thigh_dq_rad_s,rr_knee_dq_rad_s,fl_hip_tau_nm,fl_thigh_tau_nm,fl_knee_tau_nm,fr_hip_tau_nm,fr_thigh_tau_nm,fr_knee_tau_nm,rl_hip_tau_nm,rl_thigh_tau_nm,rl_knee_tau_nm,rr_hip_tau_nm,rr_thigh_tau_nm,rr_knee_tau_nm";
/// Header of `robot-<id>-ground-truth.csv`.
pub const GROUND_TRUTH_HEADER: &str =
    "tick,sim_time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,vx_m_s,vy_m_s,vz_m_s,hook_fx_n,hook_fy_n,hook_fz_n";
/// Header of `payload.csv`.
pub const PAYLOAD_HEADER: &str =
    "tick,sim_time_s,x_m,y_m,z_m,bottom_z_m,clearance_m,touching_ground,human_x_m,human_y_m,human_z_m,human_yaw_rad";

/// An MCAP recording (Foxglove opens it): one JSON channel per robot and message kind, plus the
/// payload, stamped with simulated time.
struct Mcap {
    writer: mcap::Writer<BufWriter<File>>,
    schema: u16,
    channels: BTreeMap<String, u16>,
    sequence: u32,
}

impl Mcap {
    fn create(path: &Path) -> Option<Self> {
        let mut writer = mcap::Writer::new(BufWriter::new(File::create(path).ok()?)).ok()?;
        let schema = writer
            .add_schema("pacc.json", "jsonschema", br#"{"type":"object"}"#)
            .ok()?;
        Some(Self {
            writer,
            schema,
            channels: BTreeMap::new(),
            sequence: 0,
        })
    }

    fn write<T: serde::Serialize>(&mut self, topic: &str, t_s: f64, msg: &T) -> bool {
        let channel = match self.channels.get(topic) {
            Some(c) => *c,
            None => match self
                .writer
                .add_channel(self.schema, topic, "json", &BTreeMap::new())
            {
                Ok(c) => {
                    self.channels.insert(topic.to_string(), c);
                    c
                }
                Err(_) => return false,
            },
        };
        let Ok(data) = serde_json::to_vec(msg) else {
            return false;
        };
        self.sequence += 1;
        let ns = (t_s.max(0.0) * 1e9) as u64;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        let ok = self.writer.write_to_known_channel(&header, &data).is_ok();
        // Bound what a killed recorder loses: close the chunk now and then.
        if self.sequence.is_multiple_of(2000) {
            let _ = self.writer.flush();
        }
        ok
    }
}

/// Writes the CSVs and the MCAP recording of a run into its output folder.
pub struct Recorder {
    mcap: Option<Mcap>,
    dir: PathBuf,
    payload: Option<BufWriter<File>>,
    /// (t, longitudinal force) per robot, for the analysis.
    pub force_series: BTreeMap<u16, Vec<(f64, f64)>>,
    /// Telemetry rows per robot (for the plots).
    pub rows: BTreeMap<u16, Vec<Telemetry>>,
    telemetry: BTreeMap<u16, BufWriter<File>>,
    truth: BTreeMap<u16, BufWriter<File>>,
    /// Rows that could not be written (disk full…), reported at the end.
    pub write_errors: u64,
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v}")).unwrap_or_default()
}

impl Recorder {
    /// A recorder writing into `dir`.
    pub fn new(dir: &Path) -> Self {
        Self {
            mcap: Mcap::create(&dir.join("run.mcap")),
            dir: dir.to_path_buf(),
            payload: None,
            force_series: BTreeMap::new(),
            rows: BTreeMap::new(),
            telemetry: BTreeMap::new(),
            truth: BTreeMap::new(),
            write_errors: 0,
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

    /// Records one telemetry message.
    pub fn telemetry(&mut self, t: &Telemetry) {
        if let Some(m) = self.mcap.as_mut() {
            if !m.write(&format!("/robot/{}/telemetry", t.robot), t.sim_time_s, t) {
                self.write_errors += 1;
            }
        }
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
            t.base_height_m,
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
        let row = format!(
            "{row},{},{},{}",
            forces.join(","),
            targets.join(","),
            joints.join(",")
        );
        self.force_series
            .entry(t.robot.0)
            .or_default()
            .push((t.sim_time_s, t.arm_force_longitudinal_n));
        self.rows.entry(t.robot.0).or_default().push(t.clone());
        let ok = Self::file(
            &self.dir,
            &mut self.telemetry,
            t.robot.0,
            "telemetry",
            TELEMETRY_HEADER,
        )
        .is_some_and(|f| writeln!(f, "{row}").is_ok());
        if !ok {
            self.write_errors += 1;
        }
    }

    /// Records one ground-truth message.
    pub fn ground_truth(&mut self, g: &GroundTruth) {
        if let Some(m) = self.mcap.as_mut() {
            if !m.write(&format!("/robot/{}/ground_truth", g.robot), g.sim_time_s, g) {
                self.write_errors += 1;
            }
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
    }

    /// Records one payload ground-truth message.
    pub fn payload(&mut self, p: &PayloadTruth) {
        if let Some(m) = self.mcap.as_mut() {
            if !m.write("/payload", p.sim_time_s, p) {
                self.write_errors += 1;
            }
        }
        if self.payload.is_none() {
            let f = File::create(self.dir.join("payload.csv"))
                .ok()
                .map(BufWriter::new);
            self.payload = f.and_then(|mut f| writeln!(f, "{PAYLOAD_HEADER}").ok().map(|_| f));
        }
        let h = p.human;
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
        if let Some(mut m) = self.mcap.take() {
            if m.writer.finish().is_err() {
                self.write_errors += 1;
            }
        }
        self.flush();
    }

    /// Flushes every file.
    pub fn flush(&mut self) {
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
mod tests {
    use super::*;
    use pacc_protocol::RobotId;

    fn telemetry(tick: u64) -> Telemetry {
        Telemetry {
            robot: RobotId(2),
            tick,
            sim_time_s: tick as f64 * 0.002,
            controller: "walk".into(),
            cmd_vel: [0.1, 0.0, 0.02],
            base_height_m: 0.42,
            zmp_margin_m: Some(0.05),
            zmp_xy_m: None,
            arm_force_world_n: [-12.0, 1.0, -30.0],
            arm_moment_world_nm: [0.0, 9.0, 0.0],
            arm_force_longitudinal_n: -12.0,
            arm_moment_sagittal_nm: 9.0,
            guidance_theta_psi_rad: [0.2, -0.1],
            mpc_status: "solved".into(),
            stance: [true, false, true, true],
            foot_contact: [true, false, false, true],
            late_feet: [false, false, true, false],
            normal_force_n: Some(281.5),
            mpc_zmp_slack_m: None,
            clipped_joints: 2,
            feet_m: [
                [0.7, 0.13, 0.02],
                [0.72, -0.13, 0.11],
                [0.2, 0.13, 0.18],
                [0.21, -0.14, 0.02],
            ],
            com_xy_m: [0.45, 0.0],
            yaw_rad: 0.1,
            foot_force_w_n: [
                [-2.5, 0.5, 80.0],
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0],
                [3.0, -1.5, 75.0],
            ],
            swing_target_m: Some([
                [0.9, 0.14, -0.08],
                [0.72, -0.13, -0.1],
                [0.4, 0.13, 0.05],
                [0.21, -0.14, -0.1],
            ]),
            joint_q_rad: [
                [0.0, 0.67, -1.3],
                [-0.05, 0.8, -1.5],
                [0.1, 2.61, -2.78],
                [0.0, 0.67, -1.3],
            ],
            joint_dq_rad_s: [
                [0.0, 0.5, -1.0],
                [0.25, -13.3, 2.0],
                [0.0, 0.0, 0.0],
                [-0.5, 1.0, 0.125],
            ],
            joint_tau_nm: [
                [1.0, -8.5, 20.0],
                [0.0, 4.25, -3.0],
                [-2.0, -30.0, 44.4],
                [0.5, 0.0, 12.0],
            ],
        }
    }

    #[test]
    fn telemetry_rows_have_the_header_columns_with_the_feet_contacts_forces_targets_and_joints() {
        let dir = std::env::temp_dir().join(format!("pacc-recorder-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut rec = Recorder::new(&dir);
        rec.telemetry(&telemetry(100));
        // Without the walking controller there are no swing targets: empty cells.
        rec.telemetry(&Telemetry {
            swing_target_m: None,
            ..telemetry(110)
        });
        rec.finish();
        assert_eq!(rec.write_errors, 0);
        let text = std::fs::read_to_string(dir.join("robot-2-telemetry.csv")).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header.join(","), TELEMETRY_HEADER);
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 2);
        let col = |row: &[&str], name: &str| {
            let i = header.iter().position(|h| *h == name).unwrap();
            row[i].to_string()
        };
        for row in &rows {
            assert_eq!(row.len(), header.len(), "{row:?}");
            assert_eq!(col(row, "fr_z_m"), "0.11");
            assert_eq!(col(row, "rl_z_m"), "0.18");
            assert_eq!(col(row, "rr_y_m"), "-0.14");
            assert_eq!(col(row, "contact_fl"), "1");
            assert_eq!(col(row, "contact_rl"), "0");
            assert_eq!(col(row, "stance_fr"), "0");
            assert_eq!(col(row, "late_rl"), "1");
            assert_eq!(col(row, "clipped_joints"), "2");
            assert_eq!(col(row, "fl_fx_n"), "-2.5");
            assert_eq!(col(row, "fr_fz_n"), "0");
            assert_eq!(col(row, "rr_fy_n"), "-1.5");
            assert_eq!(col(row, "rr_fz_n"), "75");
            assert_eq!(col(row, "fl_hip_q_rad"), "0");
            assert_eq!(col(row, "rl_thigh_q_rad"), "2.61");
            assert_eq!(col(row, "rl_knee_q_rad"), "-2.78");
            assert_eq!(col(row, "fr_thigh_dq_rad_s"), "-13.3");
            assert_eq!(col(row, "rr_knee_dq_rad_s"), "0.125");
            assert_eq!(col(row, "fr_thigh_tau_nm"), "4.25");
            assert_eq!(col(row, "rl_knee_tau_nm"), "44.4");
            assert_eq!(col(row, "rr_knee_tau_nm"), "12");
        }
        assert_eq!(col(&rows[1], "tick"), "110");
        assert_eq!(col(&rows[0], "fl_target_x_m"), "0.9");
        assert_eq!(col(&rows[0], "fr_target_z_m"), "-0.1");
        assert_eq!(col(&rows[0], "rr_target_y_m"), "-0.14");
        assert_eq!(col(&rows[1], "fl_target_x_m"), "");
        assert_eq!(col(&rows[1], "rr_target_z_m"), "");
    }
}
