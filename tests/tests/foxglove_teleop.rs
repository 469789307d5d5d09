//! Foxglove's Teleop panel drives the leader: `pacc run walk.toml --foxglove PORT
//! --foxglove-teleop` while a scripted WebSocket client does what the panel does (the Foxglove
//! app itself is not run here). It advertises a `/cmd_vel` channel of JSON
//! `geometry_msgs/Twist` and publishes `linear.x = 0.3` five times a second for a few seconds,
//! then stops, as when the operator lets go of the button.
//!
//! Timing: `--foxglove-teleop` paces the lockstep run to the wall clock (it never runs faster
//! than real time; a loaded machine slows it down), the button is held until the run's own
//! telemetry has shown the command for 2.5 simulated seconds, and the dead-man's 1.5 s of wall
//! clock are then at most 1.5 simulated seconds: the 16 s run cannot end before the test is
//! done, on a fast idle machine or a loaded one. Every other wait is a hang guard.
//!
//! Proved: the server offers `clientPublish` with JSON; the robot walks on the panel's command
//! instead of the scenario's script (its telemetry's command is 0.3 m/s, never the script's
//! 0.2); the leader's dead-man drops the command to zero after the last message, with no stop
//! message (its 1.5 s hold is unit-tested in `leader/src/remote.rs`), and the run ends with the
//! robot commanded to stand; a malformed Twist and a
//! message on a channel of another schema are counted by the bridge, not used.
//!
//! `cargo build --release --workspace --bins && cargo test --release -p pacc-tests --test
//! foxglove_teleop`

mod common;

use futures_util::{SinkExt, StreamExt};
use pacc_tests::{bin, free_port, log, num, out_dir, read_csv, robots, workspace, Proc};
use serde_json::{json, Value};
use std::time::{Duration, Instant};
use tokio_tungstenite::tungstenite::Message;

/// How long the client holds the panel's button, in simulated time: it publishes until robot
/// 0's live telemetry has shown the panel's command for this long.
const HOLD_SIM_S: f64 = 2.5;
/// The panel's publish rate here (its default is 1 Hz; faster is allowed).
const EVERY: Duration = Duration::from_millis(200);
/// Only against a hang: no wait here ends on a machine's speed.
const HANG: Duration = Duration::from_secs(600);

/// A client message frame: opcode 1, the client channel id (u32, little endian), the payload.
fn frame(channel: u32, payload: &[u8]) -> Message {
    let mut b = vec![0x01];
    b.extend_from_slice(&channel.to_le_bytes());
    b.extend_from_slice(payload);
    Message::Binary(b.into())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn foxglove_teleop_panel_drives_the_leader_with_a_dead_man() {
    let out = out_dir("foxglove-teleop");
    let port = free_port();
    let args: Vec<String> = [
        "run",
        workspace()
            .join("deploy/scenarios/walk.toml")
            .to_str()
            .unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration-s",
        "16",
        "--foxglove",
        &port.to_string(),
        "--foxglove-teleop",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut run = Proc::spawn("pacc", &bin("pacc"), &args, None, &out).expect("pacc run");

    let mut ws = common::connect(port, &mut run).await;

    // The server's info, then robot 0's telemetry channel: the run is stepping.
    let mut server_info = None;
    let mut stepping = false;
    let mut telemetry_channel = None;
    let deadline = Instant::now() + HANG;
    while !(stepping && server_info.is_some()) && Instant::now() < deadline && run.running() {
        let Ok(Some(Ok(Message::Text(t)))) =
            tokio::time::timeout(Duration::from_secs(5), ws.next()).await
        else {
            continue;
        };
        let v: Value = serde_json::from_str(&t).expect("JSON from the server");
        match v["op"].as_str() {
            Some("serverInfo") => server_info = Some(v),
            Some("advertise") => {
                for c in v["channels"].as_array().unwrap() {
                    if c["topic"] == "/robot/0/telemetry" {
                        telemetry_channel = c["id"].as_u64();
                        stepping = true;
                    }
                }
            }
            _ => {}
        }
    }
    let info = server_info.expect("serverInfo");
    let has = |field: &str, what: &str| {
        info[field]
            .as_array()
            .is_some_and(|a| a.iter().any(|c| c == what))
    };
    assert!(has("capabilities", "clientPublish"), "{info}");
    assert!(has("supportedEncodings", "json"), "{info}");
    assert!(
        stepping,
        "robot 0's telemetry never advertised; {}",
        run.log_text()
    );

    // Robot 0's telemetry, live: what it is commanded and when, in simulated time.
    let sub = json!({"op": "subscribe",
        "subscriptions": [{"id": 1, "channelId": telemetry_channel.unwrap()}]});
    ws.send(Message::Text(sub.to_string().into()))
        .await
        .unwrap();
    let advertise = json!({"op": "advertise", "channels": [
        {"id": 1, "topic": "/cmd_vel", "encoding": "json", "schemaName": "geometry_msgs/Twist"},
        {"id": 2, "topic": "/chatter", "encoding": "json", "schemaName": "std_msgs/String"},
    ]});
    ws.send(Message::Text(advertise.to_string().into()))
        .await
        .unwrap();
    // Not a Twist, and a Twist that is not JSON: counted, not used.
    ws.send(frame(2, br#"{"data":"hello"}"#)).await.unwrap();
    ws.send(frame(1, b"{not json")).await.unwrap();
    let twist = json!({"linear": {"x": 0.3, "y": 0.0, "z": 0.0},
                       "angular": {"x": 0.0, "y": 0.0, "z": 0.0}})
    .to_string();
    let start = Instant::now();
    let mut sent = 0;
    let mut last_sent = start;
    // The simulated times of the first and the latest telemetry commanding 0.3 m/s.
    let mut driven: Option<(f64, f64)> = None;
    while driven.is_none_or(|(a, b)| b - a < HOLD_SIM_S) {
        assert!(
            start.elapsed() < HANG && run.running(),
            "the panel's command never showed for {HOLD_SIM_S} s: {driven:?}\n{}",
            run.log_text()
        );
        ws.send(frame(1, twist.as_bytes())).await.unwrap();
        last_sent = Instant::now();
        sent += 1;
        let next = last_sent + EVERY;
        while let Some(left) = next.checked_duration_since(Instant::now()) {
            let Ok(Some(Ok(Message::Binary(b)))) = tokio::time::timeout(left, ws.next()).await
            else {
                continue;
            };
            if b.first() != Some(&1) {
                continue;
            }
            let t: Value = serde_json::from_slice(&b[13..]).expect("telemetry JSON");
            if (t["cmd_vel"][0].as_f64().unwrap_or(0.0) - 0.3).abs() < 1e-9 {
                let now = t["sim_time_s"].as_f64().unwrap();
                driven = Some(driven.map_or((now, now), |(a, _)| (a, now)));
            }
        }
    }
    // Let go: no stop message. The dead-man must stop the robot by itself.
    let timed_out = loop {
        if log(&out, "leader").contains("remote command timed out") {
            break last_sent.elapsed();
        }
        assert!(
            last_sent.elapsed() < HANG,
            "no dead-man timeout in the leader's log:\n{}",
            log(&out, "leader")
        );
        let _ = tokio::time::timeout(Duration::from_millis(20), ws.next()).await;
    };
    // How long it held is the dead-man's unit tests' (leader/src/remote.rs, on injected time);
    // here, on the wall clock, it is only reported.
    println!("{sent} Twists sent; the leader's dead-man fell {timed_out:?} after the last");
    // Keep the connection open (no unadvertise, no close) until the run ends: only the
    // silence stopped the robot.
    let end = Instant::now() + HANG;
    while run.running() && Instant::now() < end {
        let _ = tokio::time::timeout(Duration::from_millis(200), ws.next()).await;
    }
    drop(ws);
    assert!(
        run.wait_exit(Duration::from_secs(10)),
        "the run did not end"
    );
    assert_eq!(run.exit_code(), Some(0), "{}", run.log_text());

    // The robot walked on the panel's command, never on the script's, and stood for the rest
    // of the run once the dead-man fell (telemetry comes every 10 ticks, 50 Hz).
    let rows = read_csv(&out, "robot-0-telemetry.csv");
    let at = |r: &pacc_tests::CsvRow, c: &str| r[c].parse::<f64>().unwrap_or(f64::NAN);
    let cmd: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (at(r, "sim_time_s"), at(r, "cmd_vx_m_s")))
        .collect();
    let is_panel = |v: f64| (v - 0.3).abs() < 1e-9;
    assert!(
        cmd.iter().all(|(_, v)| *v == 0.0 || is_panel(*v)),
        "a command other than the panel's 0.3 or the dead-man's 0 (the script's 0.2?)"
    );
    let driven: Vec<f64> = cmd
        .iter()
        .filter(|(_, v)| is_panel(*v))
        .map(|(t, _)| *t)
        .collect();
    let (first, last) = (driven[0], driven[driven.len() - 1]);
    let end = cmd[cmd.len() - 1].0;
    println!(
        "commanded 0.3 m/s from {first:.2} s to {last:.2} s (simulated), zero after it to {end:.2} s"
    );
    assert!(driven.len() >= 100, "{} rows at 0.3 m/s", driven.len());
    assert!(
        end - last >= 1.0,
        "the command went back to zero only {:.2} s before the end",
        end - last
    );
    let metrics: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let r0 = &robots(&metrics).unwrap()[0];
    let walked = num(r0, "distance_m");
    println!("robot 0 walked {walked:.2} m");
    assert!(walked > 0.3, "walked {walked} m; {r0}");
    assert_eq!(r0["fell"], false, "{r0}");

    // The bridge's count: every Twist sent went on; the two bad messages did not.
    let launcher = run.log_text();
    let line = launcher
        .lines()
        .find(|l| l.contains("Foxglove teleop bridge stopped"))
        .unwrap_or_else(|| panic!("no bridge summary in:\n{launcher}"));
    for (field, want) in [
        ("forwarded", sent.to_string()),
        ("malformed", "1".into()),
        ("other_channels", "1".into()),
    ] {
        assert!(
            line.contains(&format!("{field}={want}")),
            "{field} not {want}: {line}"
        );
    }
}
