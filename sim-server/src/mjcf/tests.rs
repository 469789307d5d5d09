use super::*;

fn scenario(extra: &str) -> Scenario {
    Scenario::from_toml(&format!(
            "name = \"t\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\n[[robots]]\nid = 3\nrole = \"follower\"\narm_mount = \"back\"\nstart = {{ x_m = -1.2 }}\n{extra}"
        ))
        .unwrap()
}

#[test]
fn world_has_every_robot_with_arm_motors_and_sensors() {
    let xml = world_xml(&scenario(""), None).unwrap();
    for id in ["r0_", "r3_"] {
        assert_eq!(xml.matches(&format!("<motor name=\"{id}")).count(), 12);
        assert_eq!(xml.matches(&format!("<touch name=\"{id}")).count(), 4);
        assert!(xml.contains(&format!("name=\"{id}arm_joint3\"")));
        assert!(xml.contains(&format!("name=\"{id}hook\"")));
    }
    assert!(
        xml.contains("stiffness=\"8.47\""),
        "Table II stiffness missing"
    );
    assert!(
        xml.contains("ctrlrange=\"-44.4 44.4\""),
        "calf torque limit missing"
    );
}

#[test]
fn payloads_hook_to_the_carriers() {
    let bar = world_xml(
        &scenario("[payload]\nkind = \"rigid_bar\"\nmass_kg = 7.0\n"),
        None,
    )
    .unwrap();
    assert!(
        bar.contains(r#"<connect name="hook0" site1="r0_hook" site2="payload_end0"/>"#),
        "{bar}"
    );
    assert!(bar.contains(r#"site1="r3_hook" site2="payload_end1""#));
    assert!(bar.contains(r#"mass="7""#));
    let rope = world_xml(
        &scenario("[payload]\nkind = \"rope\"\nmass_kg = 2.0\nrope_length_m = 0.3\n"),
        None,
    )
    .unwrap();
    assert_eq!(rope.matches("<spatial").count(), 2);
    assert!(rope.contains(r#"range="0 0.3""#));
}

fn team(payload: &str) -> Scenario {
    Scenario::from_toml(&format!(
            "name = \"t\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\narm_mount = \"back\"\n[[robots]]\nid = 1\nrole = \"follower\"\nstart = {{ x_m = -2.0, y_m = 0.5 }}\n[[robots]]\nid = 2\nrole = \"follower\"\nstart = {{ x_m = -2.0, y_m = -0.5 }}\n[payload]\n{payload}\n"
        ))
        .unwrap()
}

#[test]
fn three_robots_share_one_frame_centred_on_the_hooks() {
    let s = team("kind = \"rigid_bar\"\nmass_kg = 10.5");
    assert_eq!(carriers(&s).unwrap().len(), 3);
    let xml = world_xml(&s, None).unwrap();
    for (i, id) in [0, 1, 2].iter().enumerate() {
        assert!(
            xml.contains(&format!(
                r#"<connect name="hook{i}" site1="r{id}_hook" site2="payload_end{i}"/>"#
            )),
            "{xml}"
        );
        assert!(xml.contains(&format!(r#"name="payload_spoke{i}""#)));
    }
    assert_eq!(xml.matches(r#"mass="3.5""#).count(), 3, "equal shares");
    assert_eq!(
        xml.matches("<body name=\"payload\"").count(),
        1,
        "one payload"
    );
    // The hub is the centroid of the three hooks: the spoke vectors sum to zero.
    let hooks: Vec<[f64; 3]> = s.robots.iter().map(|r| hook_world(&s, r)).collect();
    let hub = [0, 1, 2].map(|k| hooks.iter().map(|h| h[k]).sum::<f64>() / 3.0);
    assert!(xml.contains(&format!(r#"<body name="payload" pos="{}">"#, v3(hub))));
    // The settling world hangs the same share on each hook and has no payload body.
    let settle = settling_xml(&s).unwrap();
    assert_eq!(settle.matches(r#"mass="3.5""#).count(), 3);
    assert!(!settle.contains("payload_root"));
    // Ropes: one per robot.
    let rope = world_xml(
        &team("kind = \"rope\"\nmass_kg = 3.0\nrope_length_m = 1.0"),
        None,
    )
    .unwrap();
    assert_eq!(rope.matches("<spatial").count(), 3);
}

#[test]
fn terrain_is_built_and_rocks_are_seeded() {
    let a = world_xml(&scenario("[terrain]\nkind = \"circuit\"\n"), None);
    let a = a.unwrap();
    assert_eq!(a.matches("pallet").count(), 3);
    assert!(a.matches("<geom name=\"rock").count() > 20);
    let b = world_xml(&scenario("[terrain]\nkind = \"circuit\"\n"), None).unwrap();
    assert_eq!(a, b, "same seed, same rocks");
}
