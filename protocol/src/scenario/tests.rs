//! The scenario parser's and validator's tests.
use super::*;

const BASE: &str = r#"
name = "t"
duration_s = 2.0
[[robots]]
id = 0
role = "leader"
[[robots]]
id = 1
role = "follower"
start = { x_m = -1.2 }
"#;

fn field_of(text: &str) -> String {
    match Scenario::from_toml(text) {
        Err(ScenarioError::Invalid { field, .. }) => field,
        other => panic!("expected a field error, got {other:?}"),
    }
}

#[test]
fn minimal_scenario_gets_defaults() {
    let s = Scenario::from_toml(BASE).unwrap();
    assert_eq!(s.step_mode, StepMode::Lockstep);
    assert_eq!(s.physics_steps_per_tick(), 2);
    assert_eq!(s.total_ticks(), 1000);
    assert_eq!(s.leader_robot(), Some(0));
    assert_eq!(s.robot, RobotDescription::aliengo());
    assert_eq!(s.payload, Payload::None);
}

#[test]
fn bad_values_name_their_field() {
    assert_eq!(
        field_of(&BASE.replace("duration_s = 2.0", "duration_s = -1.0")),
        "duration_s"
    );
    assert_eq!(
        field_of(&BASE.replace(
            "duration_s = 2.0",
            "duration_s = 2.0\ncontrol_dt_s = 0.0025"
        )),
        "control_dt_s"
    );
    assert_eq!(field_of(&BASE.replace("id = 1", "id = 0")), "robots[1].id");
    assert_eq!(
        field_of(&BASE.replace("x_m = -1.2", "x_m = -0.3")),
        "robots[1].start"
    );
    assert_eq!(
        field_of(&BASE.replace("role = \"leader\"", "role = \"follower\"")),
        "robots[].role"
    );
    assert_eq!(
        field_of(&format!(
            "{BASE}[payload]\nkind = \"rigid_bar\"\nmass_kg = 0.0\n"
        )),
        "payload.mass_kg"
    );
    assert_eq!(
        field_of(&format!("{BASE}[leader]\nrobot = 1\n")),
        "leader.robot"
    );
    assert_eq!(
        field_of(&format!(
            "{BASE}[[leader.segments]]\nduration_s = 1.0\nvx_m_s = 5.0\n"
        )),
        "leader.segments[0].vx_m_s"
    );
    assert_eq!(
        field_of(&format!("{BASE}[robot]\nthigh_length_m = 0.0\n")),
        "robot.thigh_length_m"
    );
    assert_eq!(
        field_of(&format!("{BASE}[arm]\nsegment_m = [0.1, 0.1, -0.2, 0.2]\n")),
        "arm.segment_m[2]"
    );
    assert_eq!(
        field_of(&format!("{BASE}[arm]\nspring_ref_rad = [0.0, -0.5, nan]\n")),
        "arm.spring_ref_rad[2]"
    );
    assert_eq!(
        field_of(&format!("{BASE}[terrain]\nkind = \"rocks\"\nstart_x_m = 1.0\nlength_m = 2.0\nmax_height_m = 0.5\n")),
        "terrain.max_height_m"
    );
    assert_eq!(
        field_of(&format!(
            "{BASE}[controller.walk]\nstance_widening_m = -0.05\n"
        )),
        "controller.walk.stance_widening_m"
    );
    assert_eq!(
        field_of(&format!(
            "{BASE}[controller.walk.mpc]\nfoothold_max_inward_m = -0.01\n"
        )),
        "controller.walk.mpc.foothold_max_inward_m"
    );
    for bad in ["0.0", "1.2"] {
        assert_eq!(
            field_of(&format!(
                "{BASE}[controller.walk.mpc]\ntotal_normal_force_min_fraction = {bad}\n"
            )),
            "controller.walk.mpc.total_normal_force_min_fraction"
        );
    }
    assert_eq!(
        field_of(&format!(
            "{BASE}[controller.walk]\nground = {{ follow_plane = {{ attitude_gain = 1.5 }} }}\n"
        )),
        "controller.walk.ground.follow_plane.attitude_gain"
    );
}

#[test]
fn unknown_fields_and_variants_are_parse_errors_naming_the_key() {
    for (text, needle) in [
        (
            BASE.replace("duration_s = 2.0", "duration_s = 2.0\ncolour = 3"),
            "colour",
        ),
        (
            BASE.replace(
                "duration_s = 2.0",
                "duration_s = 2.0\nstep_mode = \"sometimes\"",
            ),
            "sometimes",
        ),
        (format!("{BASE}[payload]\nkind = \"piano\"\n"), "piano"),
        (
            BASE.replace("duration_s = 2.0", "duration_s = \"long\""),
            "duration_s",
        ),
    ] {
        let err = Scenario::from_toml(&text).unwrap_err();
        assert!(matches!(err, ScenarioError::Parse(_)), "{err}");
        assert!(
            err.to_string().contains(needle),
            "{err} does not mention {needle}"
        );
    }
}

/// Leader in front (arm back), two followers side by side behind it (arms front).
const TEAM: &str = r#"
name = "team"
duration_s = 2.0
[[robots]]
id = 0
role = "leader"
arm_mount = "back"
[[robots]]
id = 1
role = "follower"
start = { x_m = -2.0, y_m = 0.5 }
[[robots]]
id = 2
role = "follower"
start = { x_m = -2.0, y_m = -0.5 }
[payload]
kind = "rigid_bar"
mass_kg = 10.5
"#;

fn error_of(text: &str) -> (String, String) {
    match Scenario::from_toml(text) {
        Err(ScenarioError::Invalid { field, value }) => (field, value),
        other => panic!("expected a field error, got {other:?}"),
    }
}

#[test]
fn a_team_of_three_shares_one_frame() {
    let s = Scenario::from_toml(TEAM).unwrap();
    assert_eq!(s.robots.len(), 3);
    let rope = TEAM.replace(
        "kind = \"rigid_bar\"\nmass_kg = 10.5",
        "kind = \"rope\"\nmass_kg = 3.0\nrope_length_m = 1.0",
    );
    assert!(Scenario::from_toml(&rope).is_ok());
    // Four robots: a fourth follower on the leader's left front, arm pointing back.
    let four = TEAM.replace(
        "[payload]",
        "[[robots]]\nid = 3\nrole = \"follower\"\narm_mount = \"back\"\nstart = { x_m = 0.0, y_m = 1.0 }\n[payload]",
    );
    assert!(Scenario::from_toml(&four).is_ok());
}

#[test]
fn impossible_team_layouts_name_their_field() {
    // Robot 2 faces sideways, away from the frame: its hook would pull backwards.
    let away = TEAM.replace(
        "x_m = -2.0, y_m = -0.5",
        "x_m = -2.0, y_m = -0.5, yaw_rad = -1.5708",
    );
    let (field, value) = error_of(&away);
    assert_eq!(field, "robots[2].arm_mount", "{value}");
    assert!(value.contains("points away"), "{value}");
    // A frame has no length.
    assert_eq!(
        error_of(&TEAM.replace("mass_kg = 10.5", "mass_kg = 10.5\nlength_m = 1.0")).0,
        "payload.length_m"
    );
    // Hooks on top of each other: two followers facing each other across the frame.
    let close = TEAM
        .replace(
            "x_m = -2.0, y_m = 0.5",
            "x_m = -1.5, y_m = 0.56, yaw_rad = -1.5708",
        )
        .replace(
            "x_m = -2.0, y_m = -0.5",
            "x_m = -1.5, y_m = -0.56, yaw_rad = 1.5708",
        );
    let (field, value) = error_of(&close);
    assert_eq!(field, "robots[2].start", "{value}");
    // A hook far from the others.
    let far = TEAM.replace(
        "x_m = -2.0, y_m = -0.5",
        "x_m = -2.0, y_m = -7.0, yaw_rad = 1.5708",
    );
    assert_eq!(error_of(&far).0, "robots[2].start");
    // The human holds one end: one robot only.
    let human = TEAM
        .replace("role = \"leader\"", "role = \"follower\"")
        .replace("[payload]", "[leader]\nkind = \"human\"\n[payload]");
    assert_eq!(error_of(&human).0, "robots");
}

#[test]
fn robot_overrides_keep_other_defaults() {
    let s = Scenario::from_toml(&format!("{BASE}[robot]\nfoot_friction = 1.1\n")).unwrap();
    assert_eq!(s.robot.foot_friction, 1.1);
    assert_eq!(s.robot.thigh_length_m, 0.25);
}

#[test]
fn sensors_default_to_the_noise_model_and_bad_values_name_their_field() {
    let s = Scenario::from_toml(BASE).unwrap();
    assert_eq!(s.sensors, SensorSpec::default());
    assert_eq!(s.sensors.model, SensorModel::Noisy);
    let exact = Scenario::from_toml(&format!("{BASE}[sensors]\nmodel = \"exact\"\n")).unwrap();
    assert_eq!(exact.sensors, SensorSpec::exact());
    let one =
        Scenario::from_toml(&format!("{BASE}[sensors.imu]\ngyro_noise_rad_s = 0.01\n")).unwrap();
    assert_eq!(one.sensors.imu.gyro_noise_rad_s, 0.01);
    assert_eq!(
        one.sensors.imu.accel_bias_m_s2,
        ImuNoise::default().accel_bias_m_s2
    );
    assert_eq!(
        field_of(&format!("{BASE}[sensors.encoders]\nleg_q_rad = -1e-4\n")),
        "sensors.encoders.leg_q_rad"
    );
    assert_eq!(
        field_of(&format!("{BASE}[sensors.feet]\nforce_n = 1000.0\n")),
        "sensors.feet.force_n"
    );
    assert!(Scenario::from_toml(&format!("{BASE}[sensors.imu]\ngyro_noise = 0.1\n")).is_err());
}

#[test]
fn the_human_hand_height_is_checked_and_only_for_the_human() {
    const HR: &str = r#"
name = "hr"
duration_s = 2.0
[[robots]]
id = 0
role = "follower"
[payload]
kind = "rigid_bar"
mass_kg = 7.0
[leader]
kind = "human"
"#;
    let s = Scenario::from_toml(&format!("{HR}hand_height_m = 0.8\n")).unwrap();
    assert_eq!(s.leader.hand_height_m, Some(0.8));
    assert_eq!(Scenario::from_toml(HR).unwrap().leader.hand_height_m, None);
    for bad in ["3.0", "0.0", "nan"] {
        let (field, value) = error_of(&format!("{HR}hand_height_m = {bad}\n"));
        assert_eq!(field, "leader.hand_height_m", "{value}");
    }
    let robot = format!("{BASE}[leader]\nhand_height_m = 0.8\n");
    assert_eq!(field_of(&robot), "leader.hand_height_m");
}
