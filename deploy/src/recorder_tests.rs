//! The recorder's CSV files: columns, and the join of telemetry with ground truth.

use super::*;
use pacc_protocol::RobotId;

/// A telemetry message of robot 2 with every field set (shared with the join's tests).
pub(crate) fn telemetry(tick: u64) -> Telemetry {
    Telemetry {
        robot: RobotId(2),
        tick,
        sim_time_s: tick as f64 * 0.002,
        controller: "walk".into(),
        cmd_vel: [0.1, 0.0, 0.02],
        base_pos_m: [0.5, -0.25, 0.42],
        base_vel_m_s: [0.3, 0.01, -0.02],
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
    let dir = temp_dir("columns");
    let mut rec = Recorder::new(&dir, None, None).unwrap();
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

/// A fresh folder for one test's files.
fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir =
        std::env::temp_dir().join(format!("pacc-recorder-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn truth(tick: u64) -> GroundTruth {
    GroundTruth {
        robot: RobotId(2),
        tick,
        sim_time_s: tick as f64 * 0.002,
        base_pos_m: [0.52, -0.2, 0.4],
        base_rpy_rad: [0.01, -0.03, 0.125],
        base_lin_vel_m_s: [0.28, 0.0, 0.5],
        hook_force_world_n: Some([1.0, 2.0, 3.0]),
    }
}

enum Arrival {
    Telemetry(u64),
    Truth(u64),
}

/// Records the messages in order into a fresh folder; returns the telemetry CSV's header and
/// rows, split into cells, and the recorder as it ended.
fn record(name: &str, arrivals: &[Arrival]) -> (Vec<String>, Vec<Vec<String>>, Recorder) {
    let dir = temp_dir(name);
    let mut rec = Recorder::new(&dir, None, None).unwrap();
    for a in arrivals {
        match a {
            Arrival::Telemetry(tick) => rec.telemetry(&telemetry(*tick)),
            Arrival::Truth(tick) => rec.ground_truth(&truth(*tick)),
        }
    }
    rec.finish();
    let text = std::fs::read_to_string(dir.join("robot-2-telemetry.csv")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let cells = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
    let mut lines = text.lines();
    let header = cells(lines.next().unwrap());
    (header, lines.map(cells).collect(), rec)
}

fn cell(header: &[String], row: &[String], name: &str) -> String {
    let i = header.iter().position(|h| h == name).unwrap();
    row[i].clone()
}

#[test]
fn telemetry_and_truth_of_a_tick_give_the_same_row_in_either_arrival_order() {
    use Arrival::{Telemetry as T, Truth as G};
    let (header, truth_first, _) = record("truth-first", &[G(10), T(10), G(20), T(20)]);
    let (_, telemetry_first, rec) = record("telemetry-first", &[T(10), G(10), T(20), G(20)]);
    assert_eq!(truth_first, telemetry_first);
    assert_eq!(truth_first.len(), 2);
    assert_eq!(rec.write_errors, 0);
    assert_eq!(rec.truth_rows[&2].len(), 2);
    let row = &truth_first[0];
    assert_eq!(row.len(), header.len());
    assert_eq!(cell(&header, row, "tick"), "10");
    for (name, value) in [
        ("est_x", "0.5"),
        ("est_y", "-0.25"),
        ("est_z", "0.42"),
        ("est_vx", "0.3"),
        ("est_vz", "-0.02"),
        ("est_yaw", "0.1"),
        ("true_x", "0.52"),
        ("true_z", "0.4"),
        ("true_vx", "0.28"),
        ("true_vy", "0"),
        ("true_vz", "0.5"),
        ("true_roll", "0.01"),
        ("true_pitch", "-0.03"),
        ("true_yaw", "0.125"),
        ("cmd_yaw_rate_rad_s", "0.02"),
        ("zmp_margin_m", "0.05"),
        ("yaw_rad", "0.1"),
    ] {
        assert_eq!(cell(&header, row, name), value, "{name}");
    }
}

#[test]
fn a_telemetry_row_without_its_truth_is_written_at_finish_with_empty_truth_cells() {
    use Arrival::{Telemetry as T, Truth as G};
    let (header, rows, _) = record("missing-truth", &[T(10), G(20), T(20), T(30)]);
    let ticks: Vec<String> = rows.iter().map(|r| cell(&header, r, "tick")).collect();
    assert_eq!(ticks, ["10", "20", "30"], "every row, in tick order");
    for (row, has_truth) in rows.iter().zip([false, true, false]) {
        assert_eq!(row.len(), header.len());
        assert_eq!(cell(&header, row, "est_x"), "0.5");
        for name in ["true_x", "true_vz", "true_yaw"] {
            assert_eq!(cell(&header, row, name).is_empty(), !has_truth, "{name}");
        }
    }
}

#[test]
fn the_telemetry_header_has_as_many_columns_as_a_row_with_or_without_truth() {
    let columns = TELEMETRY_HEADER.split(',').count();
    let t = telemetry(10);
    assert_eq!(
        telemetry_row(&t, Some(&truth(10))).split(',').count(),
        columns
    );
    assert_eq!(telemetry_row(&t, None).split(',').count(), columns);
    let names: Vec<&str> = TELEMETRY_HEADER.split(',').collect();
    let at = names.iter().position(|n| *n == "est_x").unwrap();
    assert_eq!(names[at - 1], "cmd_yaw_rate_rad_s");
    assert_eq!(names[at + 16], "zmp_margin_m");
    assert!(!names.contains(&"base_height_m"));
}
