//! Tests of the controller settings: every field's check, the walk presets, and the commented
//! defaults file.

use super::*;
use crate::scenario::Scenario;

const BASE: &str = r#"
name = "t"
duration_s = 2.0
[[robots]]
id = 0
role = "leader"
"#;

const DEFAULTS_FILE: &str = include_str!("../../../deploy/scenarios/controller-defaults.toml");

fn parse(extra: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml(&format!("{BASE}{extra}"))
}

fn field_of(extra: &str) -> String {
    match parse(extra) {
        Err(ScenarioError::Invalid { field, .. }) => field,
        other => panic!("expected a field error for {extra:?}, got {other:?}"),
    }
}

/// A bad value of each field that had no check before is refused, naming its full path.
#[test]
fn a_bad_value_of_each_newly_checked_field_names_it() {
    for (section, line, field) in [
        (
            "controller.walk",
            "swing_xy_delay = 0.5",
            "controller.walk.swing_xy_delay",
        ),
        (
            "controller.walk",
            "swing_xy_delay = -0.1",
            "controller.walk.swing_xy_delay",
        ),
        (
            "controller.walk",
            "touchdown = { search_depth_m = -0.1 }",
            "controller.walk.touchdown.search_depth_m",
        ),
        (
            "controller.walk",
            "touchdown = { search_depth_m = 0.0 }",
            "controller.walk.touchdown.search_depth_m",
        ),
        (
            "controller.walk",
            "gait_start_s = -1.0",
            "controller.walk.gait_start_s",
        ),
        (
            "controller.walk.mpc",
            "w_theta = [1.0, -1.0, 1.0]",
            "controller.walk.mpc.w_theta[1]",
        ),
        (
            "controller.walk.mpc",
            "w_pos = [1.0, 1.0, nan]",
            "controller.walk.mpc.w_pos[2]",
        ),
        (
            "controller.walk.mpc",
            "w_omega = [-1.0, 1.0, 1.0]",
            "controller.walk.mpc.w_omega[0]",
        ),
        (
            "controller.walk.mpc",
            "w_vel = [1.0, -2.0, 1.0]",
            "controller.walk.mpc.w_vel[1]",
        ),
        (
            "controller.walk.mpc",
            "w_force = -1.0",
            "controller.walk.mpc.w_force",
        ),
        (
            "controller.walk.mpc",
            "w_foothold = inf",
            "controller.walk.mpc.w_foothold",
        ),
        (
            "controller.walk.mpc",
            "foothold_max_deviation_m = -0.01",
            "controller.walk.mpc.foothold_max_deviation_m",
        ),
        (
            "controller.walk.mpc",
            "w_slack_linear = -1.0",
            "controller.walk.mpc.w_slack_linear",
        ),
        (
            "controller.walk.mpc",
            "w_slack_quadratic = -1.0",
            "controller.walk.mpc.w_slack_quadratic",
        ),
        (
            "controller.walk.mpc",
            "max_iterations = 0",
            "controller.walk.mpc.max_iterations",
        ),
        (
            "controller.walk.low_level",
            "kp_swing_n_per_m = -1.0",
            "controller.walk.low_level.kp_swing_n_per_m",
        ),
        (
            "controller.walk.low_level",
            "kd_swing_n_s_per_m = nan",
            "controller.walk.low_level.kd_swing_n_s_per_m",
        ),
        (
            "controller.walk.low_level",
            "torque_fraction = 1.5",
            "controller.walk.low_level.torque_fraction",
        ),
        (
            "controller.walk.low_level",
            "torque_fraction = 0.0",
            "controller.walk.low_level.torque_fraction",
        ),
        (
            "controller.walk.low_level",
            "swing_thigh_guard_rad = -2.6",
            "controller.walk.low_level.swing_thigh_guard_rad",
        ),
        (
            "controller.guidance",
            "theta_deg = [-1.0, 25.0]",
            "controller.guidance.theta_deg[0]",
        ),
        (
            "controller.guidance",
            "theta_deg = [25.0, 10.0]",
            "controller.guidance.theta_deg[1]",
        ),
        (
            "controller.guidance",
            "psi_deg = [10.0, nan]",
            "controller.guidance.psi_deg[1]",
        ),
        (
            "controller.guidance",
            "velocity_m_s = [0.1, -0.2]",
            "controller.guidance.velocity_m_s[1]",
        ),
        (
            "controller.guidance",
            "yaw_rate_rad_s = [inf, 0.4]",
            "controller.guidance.yaw_rate_rad_s[0]",
        ),
        (
            "controller.guidance",
            "theta_shift_deg = nan",
            "controller.guidance.theta_shift_deg",
        ),
        (
            "controller.guidance",
            "filter_hz = 0.0",
            "controller.guidance.filter_hz",
        ),
    ] {
        assert_eq!(field_of(&format!("[{section}]\n{line}\n")), field, "{line}");
    }
}

#[test]
fn a_touchdown_search_reads_as_a_depth() {
    let s = parse("[controller.walk]\ntouchdown = { search_depth_m = 0.1 }\n").unwrap();
    assert_eq!(s.controller.walk.touchdown, Touchdown::Search(0.1));
    assert!(s.controller.walk.touchdown.searches());
    assert_eq!(s.controller.walk.touchdown.depth_m(), 0.1);
    let s = parse("[controller.walk]\ntouchdown = \"at_foothold\"\n").unwrap();
    assert_eq!(s.controller.walk.touchdown, Touchdown::AtFoothold);
    assert_eq!(s.controller.walk.touchdown.depth_m(), 0.0);
}

#[test]
fn the_ground_is_flat_or_the_followed_plane() {
    let s = parse("[controller.walk]\nground = \"flat\"\n").unwrap();
    assert_eq!(s.controller.walk.ground, GroundModel::Flat);
    assert!(!s.controller.walk.ground.follows_plane());
    let s =
        parse("[controller.walk]\nground = { follow_plane = { attitude_gain = 1.0 } }\n").unwrap();
    assert_eq!(
        s.controller.walk.ground,
        GroundModel::FollowPlane { attitude_gain: 1.0 }
    );
    assert!(parse("[controller.walk]\nground = { follow_plane = { gain = 1.0 } }\n").is_err());
}

/// The preset's settings come first, the file's own values on top, in nested tables too.
#[test]
fn a_preset_applies_under_the_files_values() {
    let s = parse(
        "[controller.walk]\npreset = \"blind_stepping\"\nswing_height_m = 0.2\n\
         [controller.walk.mpc]\ntotal_normal_force_min_fraction = 0.8\n",
    )
    .unwrap();
    let expected = WalkSettings {
        swing_height_m: 0.2,
        mpc: MpcSettings {
            total_normal_force_min_fraction: Some(0.8),
            ..WalkPreset::BlindStepping.settings().mpc
        },
        ..WalkPreset::BlindStepping.settings()
    };
    assert_eq!(s.controller.walk, expected);
    assert_ne!(expected, WalkSettings::default());
}

#[test]
fn an_unknown_preset_or_field_beside_a_preset_is_refused() {
    assert_eq!(
        field_of("[controller.walk]\npreset = \"moonwalk\"\n"),
        "controller.walk.preset"
    );
    let err = parse("[controller.walk]\npreset = \"blind_stepping\"\ncolour = 3\n").unwrap_err();
    assert!(matches!(err, ScenarioError::Parse(_)), "{err}");
    assert!(err.to_string().contains("colour"), "{err}");
    // A preset's values are checked like the file's.
    assert_eq!(
        field_of("[controller.walk]\npreset = \"blind_stepping\"\nswing_xy_delay = 0.9\n"),
        "controller.walk.swing_xy_delay"
    );
}

/// The leaves of a TOML table as (dotted key, value).
fn leaves(t: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => leaves(sub, &key, out),
            v => out.push((key, v.clone())),
        }
    }
}

fn leaves_of<T: serde::Serialize>(v: &T) -> Vec<(String, toml::Value)> {
    let mut out = Vec::new();
    leaves(&toml::Table::try_from(v).unwrap(), "", &mut out);
    out
}

/// `deploy/scenarios/controller-defaults.toml` is the defaults: it parses to
/// `ControllerSpec::default()`, sets every leaf the defaults have, shows every optional leaf
/// commented out, and lists each preset's changes.
#[test]
fn the_defaults_file_is_the_defaults() {
    let doc: toml::Table = toml::from_str(DEFAULTS_FILE).unwrap();
    let section = doc["controller"].as_table().unwrap().clone();
    let parsed: ControllerSpec = section.clone().try_into().unwrap();
    assert_eq!(parsed, ControllerSpec::default());
    let mut in_file = Vec::new();
    leaves(&section, "", &mut in_file);
    let in_file: Vec<String> = in_file.into_iter().map(|(k, _)| k).collect();
    for (key, _) in leaves_of(&ControllerSpec::default()) {
        assert!(
            in_file.contains(&key),
            "controller.{key} is not in the defaults file"
        );
    }
    // The optional settings (None by default), with every option set.
    let mut all = ControllerSpec::default();
    all.walk.mpc.foothold_max_inward_m = Some(0.0);
    all.walk.mpc.total_normal_force_min_fraction = Some(0.8);
    all.walk.low_level.swing_thigh_guard_rad = Some(2.6);
    all.guidance.theta_shift_deg = Some(10.0);
    for (key, _) in leaves_of(&all) {
        let name = key.rsplit('.').next().unwrap();
        assert!(
            in_file.contains(&key) || DEFAULTS_FILE.contains(&format!("# {name} = ")),
            "controller.{key} is neither set nor shown commented out in the defaults file"
        );
    }
    // Each preset: every setting it changes, as `#   <preset>: <key> = <value>`.
    let defaults = leaves_of(&WalkSettings::default());
    for preset in WalkPreset::ALL {
        let mut changed = 0;
        for (key, value) in leaves_of(&preset.settings()) {
            if defaults.iter().any(|(k, v)| *k == key && *v == value) {
                continue;
            }
            changed += 1;
            let line = format!("#   {}: {key} = {value}", preset.name());
            assert!(DEFAULTS_FILE.contains(&line), "missing {line:?}");
        }
        let listed = DEFAULTS_FILE
            .matches(&format!("#   {}: ", preset.name()))
            .count();
        assert_eq!(
            listed,
            changed,
            "{} lists settings it does not change",
            preset.name()
        );
    }
}

/// Every variant's message holds its cause, and no source repeats it: the `{:#}`-style chain
/// (each error, then its sources) shows the cause once.
#[test]
fn an_error_chain_shows_its_cause_once() {
    fn chain(e: &dyn std::error::Error) -> String {
        let mut s = e.to_string();
        let mut next = e.source();
        while let Some(c) = next {
            s = format!("{s}: {c}");
            next = c.source();
        }
        s
    }
    let io = Scenario::from_path("/nonexistent/scenario.toml").unwrap_err();
    let text = chain(&io);
    let cause = "No such file or directory";
    assert!(text.contains("/nonexistent/scenario.toml"), "{text}");
    assert_eq!(text.matches(&cause).count(), 1, "{text}");
    let parse = Scenario::from_toml(&BASE.replace("duration_s = 2.0", "duration_s = \"long\""))
        .unwrap_err();
    let text = chain(&parse);
    assert!(text.contains("duration_s"), "{text}");
    assert_eq!(text.matches("invalid type").count(), 1, "{text}");
    let invalid = field_of("[controller.walk]\nswing_xy_delay = 0.5\n");
    assert_eq!(invalid, "controller.walk.swing_xy_delay");
}
