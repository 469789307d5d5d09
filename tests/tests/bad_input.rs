//! Bad input over the wire (issue 1/4: "a malformed message is counted and logged, never a
//! panic"). While the stand scenario runs in lockstep, `pacc inject` — an outside Zenoh session —
//! sends garbage, truncated, wrong-version, trailing-byte, oversized, NaN/inf, wrong-length and
//! wrong-robot messages on robot 0's command, sensors and cmd_vel keys and on the clock.
//! Proves: every one of them is counted against robot 0 (sim-server + agent counts in
//! metrics.json match what was sent exactly), robot 1 sees none, no process crashes or stalls,
//! and both robots keep standing with no missed tick.

use pacc_tests::{bin, log, out_dir, robots, workspace};
use serde_json::Value;
use std::process::Command;

#[test]
fn malformed_messages_are_counted_and_the_run_goes_on() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let world = format!("badinput-{}", std::process::id());
    let out = out_dir("bad-input");
    let scenario = workspace().join("deploy/scenarios/stand.toml");
    let run = Command::new(bin("pacc"))
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .args([
            "--duration-s",
            "20",
            "--port",
            &port.to_string(),
            "--world",
            &world,
        ])
        .spawn()
        .expect("pacc run");
    let inject = Command::new(bin("pacc"))
        .args([
            "inject", "--world", &world, "--robot", "0", "--rounds", "5", "--mode", "peer",
        ])
        .args([
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
            "--listen",
            "tcp/127.0.0.1:0",
            "--no-multicast",
        ])
        .output()
        .expect("pacc inject");
    let status = run.wait_with_output().expect("wait for pacc run");
    assert!(
        inject.status.success(),
        "inject failed: {}",
        String::from_utf8_lossy(&inject.stderr)
    );
    let sent: Value = serde_json::from_slice(&inject.stdout).expect("inject summary");
    assert_eq!(
        status.status.code(),
        Some(0),
        "run failed; sim log:\n{}",
        log(&out, "sim")
    );
    let metrics: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(metrics["completed"], true);

    let count = |channel: &str| {
        sent[format!("pacc/{world}/robot/0/{channel}")]
            .as_u64()
            .unwrap()
    };
    let (command, sensors, cmd_vel) = (count("command"), count("sensors"), count("cmd_vel"));
    assert!(command >= 45 && sensors >= 40 && cmd_vel >= 35, "{sent}");
    let rs = robots(&metrics).unwrap();
    let r0 = rs.iter().find(|r| r["id"] == 0).unwrap();
    let r1 = rs.iter().find(|r| r["id"] == 1).unwrap();
    assert_eq!(
        r0["bad_messages"].as_u64().unwrap(),
        command + sensors + cmd_vel,
        "robot 0 should have refused exactly what was sent: {sent}; agent log:\n{}",
        log(&out, "agent-0")
    );
    assert_eq!(r1["bad_messages"], 0);
    for r in [r0, r1] {
        assert_eq!(r["fell"], false);
        assert_eq!(r["missed_ticks"], 0, "{r}");
        let h = r["min_base_height_m"].as_f64().unwrap();
        assert!((0.32..=0.38).contains(&h), "{h}");
    }
    assert!(
        log(&out, "agent-0").contains("refused message"),
        "bad messages not logged"
    );
    assert!(
        log(&out, "leader").contains("refused message"),
        "bad clock messages not logged"
    );
}
