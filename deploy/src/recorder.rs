//! The recorder's time series: one CSV per robot of the agents' telemetry, and one of the
//! sim-server's ground truth. It observes only; nothing it writes goes back into control.

use pacc_protocol::messages::report::{GroundTruth, Telemetry};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Header of `robot-<id>-telemetry.csv`.
pub const TELEMETRY_HEADER: &str =
    "tick,sim_time_s,controller,cmd_vx_m_s,cmd_vy_m_s,cmd_yaw_rate_rad_s,base_height_m,zmp_margin_m,zmp_x_m,zmp_y_m,stance_fl,stance_fr,stance_rl,stance_rr,com_x_m,com_y_m,fl_x_m,fl_y_m,fr_x_m,fr_y_m,rl_x_m,rl_y_m,rr_x_m,rr_y_m";
/// Header of `robot-<id>-ground-truth.csv`.
pub const GROUND_TRUTH_HEADER: &str =
    "tick,sim_time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,vx_m_s,vy_m_s,vz_m_s";

/// Writes the CSVs of a run into its output folder.
pub struct Recorder {
    dir: PathBuf,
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
            dir: dir.to_path_buf(),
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
        if !map.contains_key(&id) {
            let mut f =
                BufWriter::new(File::create(dir.join(format!("robot-{id}-{what}.csv"))).ok()?);
            writeln!(f, "{header}").ok()?;
            map.insert(id, f);
        }
        map.get_mut(&id)
    }

    /// Records one telemetry message.
    pub fn telemetry(&mut self, t: &Telemetry) {
        let zmp = t.zmp_xy_m;
        let s = t.stance.map(|b| u8::from(b));
        let feet: Vec<String> = t
            .feet_xy_m
            .iter()
            .map(|f| format!("{},{}", f[0], f[1]))
            .collect();
        let row = format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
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
            t.com_xy_m[0],
            t.com_xy_m[1],
            feet.join(",")
        );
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
        let [x, y, z] = g.base_pos_m;
        let [r, p, yaw] = g.base_rpy_rad;
        let [vx, vy, vz] = g.base_lin_vel_m_s;
        let row = format!(
            "{},{},{x},{y},{z},{r},{p},{yaw},{vx},{vy},{vz}",
            g.tick, g.sim_time_s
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

    /// Flushes every file.
    pub fn flush(&mut self) {
        for f in self.telemetry.values_mut().chain(self.truth.values_mut()) {
            if f.flush().is_err() {
                self.write_errors += 1;
            }
        }
    }
}
