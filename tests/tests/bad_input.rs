//! Bad input over the wire (issues 1/4 and 4/4: "a malformed message is counted and logged, never
//! a panic"; "every key a process subscribes to gets garbage ..."). While the stand scenario runs
//! in lockstep, `pacc inject` — an outside Zenoh session — sends garbage, truncated,
//! wrong-version, trailing-byte, oversized, NaN/inf, wrong-length and wrong-robot messages on
//! every data key a process subscribes to: robot 0's command (sim-server), sensors and cmd_vel
//! (agent), the simulated human's cmd_vel (sim-server), the clock (leader, recorder), and the
//! recorder's keys (robot 0's telemetry and report, robot 0's ground truth, payload truth, sim
//! report; undecodable variants only).
//! Proves: every message on robot 0's keys is counted against robot 0 (sim-server + agent counts
//! in metrics.json match what was sent exactly), robot 1 sees none, every message on the human's
//! cmd_vel is counted as unattributed by the sim-server (exactly), no process crashes or stalls,
//! both robots keep standing with no missed tick, the agent, the sim-server and the leader log
//! the refused messages, and the recorder logs the refused reports.
//!
//! Timing: the run is paced (lockstep never faster than the wall clock), so its 20 simulated
//! seconds outlast the injection, which starts once the processes' liveliness tokens are seen
//! and takes well under a second; a loaded machine only slows both. The injector's wait for the
//! tokens is a hang guard.

use pacc_tests::{bin, log, out_dir, robots, workspace};
use serde_json::Value;
use std::process::{Command, Stdio};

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
            "--paced",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .expect("pacc run");
    let inject = Command::new(bin("pacc"))
        .args([
            "inject", "--world", &world, "--robot", "0", "--rounds", "5", "--mode", "peer",
            "--wait-s", "600",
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
    let launcher_log = String::from_utf8_lossy(&status.stderr).to_string();
    assert_eq!(
        status.status.code(),
        Some(0),
        "run failed; launcher log:\n{launcher_log}\nsim log:\n{}",
        log(&out, "sim")
    );
    // Every key a process subscribes to got traffic, 5 rounds of at least the 5 envelope
    // variants each.
    let key = |rest: &str| format!("pacc/{world}/{rest}");
    let keys = [
        "robot/0/command",
        "robot/0/sensors",
        "robot/0/cmd_vel",
        "human/cmd_vel",
        "clock",
        "robot/0/telemetry",
        "robot/0/report",
        "diag/robot/0/ground_truth",
        "diag/payload",
        "diag/report",
    ];
    for k in keys {
        let n = sent[key(k)].as_u64().unwrap_or(0);
        assert!(n >= 25, "{k}: {n} sent: {sent}");
    }
    assert_eq!(
        sent.as_object().unwrap().len(),
        keys.len(),
        "unexpected keys: {sent}"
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
    assert!(command >= 45 && sensors >= 40 && cmd_vel >= 40, "{sent}");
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
    let human = sent[key("human/cmd_vel")].as_u64().unwrap();
    assert!(human >= 40, "{sent}");
    assert_eq!(
        metrics["bad_messages_unattributed"].as_u64().unwrap(),
        human,
        "the sim-server should have refused exactly the human cmd_vel traffic: {sent}; sim \
         log:\n{}",
        log(&out, "sim")
    );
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
    let sim_log = log(&out, "sim");
    assert!(
        sim_log.contains("refused message") && sim_log.contains("human/cmd_vel"),
        "bad human cmd_vel messages not logged by the sim-server:\n{sim_log}"
    );
    // The recorder (in the launcher) logs refused reports, and counts and logs every other
    // message it could not decode (the first ten, then every thousandth).
    assert!(
        launcher_log.contains("bad agent report") && launcher_log.contains("bad sim report"),
        "bad reports not logged by the recorder:\n{launcher_log}"
    );
    // 25 undecodable messages on each of clock, telemetry, ground truth and payload truth.
    assert!(
        launcher_log.contains("refused message") && launcher_log.contains("refused=100"),
        "recorder's refused messages not counted or logged:\n{launcher_log}"
    );
}
