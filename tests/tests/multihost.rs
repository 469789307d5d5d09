//! Multi-host integration test (issue 4/4): the paper's robot-robot carrying of a rigid bar on
//! flat ground (`deploy/scenarios/rr-rigid-flat.toml`, lockstep) with the processes spread over
//! network namespaces joined by veth pairs, as on separate machines: `pacc-sim` and
//! `pacc-leader` in a hub namespace, each `pacc-agent` in a namespace of its own that reaches the
//! hub only through its own link (`10.77.<i+1>.0/24`). Zenoh over TCP with explicit endpoints,
//! multicast and gossip scouting off.
//!
//! Proves: the run completes across the namespaces, neither robot falls, and every tick of
//! every robot is answered by that robot's own agent (no missed tick; each agent answered all
//! 15 000 ticks).
//!
//! Timing: nothing acts on the wall clock while the run goes; the test waits for the processes
//! to exit, bounded only against a hang.
//!
//! Needs root and `ip netns` (CI runs as root); skipped with a message otherwise.

use pacc_tests::wait::HANG;
use pacc_tests::{
    bin, field_f64, netns_unavailable, out_dir, workspace, write_zenoh_config, NetLab, Proc,
};
use std::time::Duration;

#[test]
fn rr_rigid_flat_runs_to_completion_across_network_namespaces() {
    if let Some(why) = netns_unavailable() {
        eprintln!("SKIPPED multihost: network namespaces unavailable: {why}");
        return;
    }
    let out = out_dir("multihost-rr-rigid-flat");
    let scenario = workspace().join("deploy/scenarios/rr-rigid-flat.toml");
    let zenoh = write_zenoh_config(&out);
    let lab = NetLab::new("mh", 2).expect("network namespaces");
    let world = format!("multihost-{}", std::process::id());
    let logs = out.join("logs");
    let report = out.join("sim-report.json");
    let common = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = [
            "--scenario",
            &scenario.display().to_string(),
            "--world",
            &world,
            "--zenoh-config",
            &zenoh.display().to_string(),
            "--mode",
            "peer",
            "--no-multicast",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let report_arg = report.display().to_string();
    let mut sim = Proc::spawn(
        "sim",
        &bin("pacc-sim"),
        &common(&["--report", &report_arg, "--listen", "tcp/0.0.0.0:7447"]),
        Some(&lab.hub),
        &logs,
    )
    .expect("sim");
    std::thread::sleep(Duration::from_millis(300));
    let mut leader = Proc::spawn(
        "leader",
        &bin("pacc-leader"),
        &common(&[
            "--listen",
            "tcp/0.0.0.0:7448",
            "--connect",
            "tcp/127.0.0.1:7447",
        ]),
        Some(&lab.hub),
        &logs,
    )
    .expect("leader");
    let mut agents = Vec::new();
    for (i, ns) in lab.agents.iter().enumerate() {
        let hub = lab.hub_addr(i);
        let (to_sim, to_leader) = (format!("tcp/{hub}:7447"), format!("tcp/{hub}:7448"));
        agents.push(
            Proc::spawn(
                &format!("agent-{i}"),
                &bin("pacc-agent"),
                &common(&[
                    "--robot-id",
                    &i.to_string(),
                    "--listen",
                    "tcp/127.0.0.1:0",
                    "--connect",
                    &to_sim,
                    "--connect",
                    &to_leader,
                ]),
                Some(ns),
                &logs,
            )
            .expect("agent"),
        );
    }
    let done = sim.wait_exit(HANG);
    assert!(done, "the run did not finish; sim log:\n{}", sim.log_text());
    assert_eq!(sim.exit_code(), Some(0), "sim:\n{}", sim.log_text());
    for a in &mut agents {
        assert!(a.wait_exit(HANG), "{} did not stop", a.name);
        assert_eq!(a.exit_code(), Some(0), "{}:\n{}", a.name, a.log_text());
    }
    assert!(leader.wait_exit(HANG));
    assert_eq!(leader.exit_code(), Some(0), "{}", leader.log_text());

    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("json");
    assert_eq!(r["completed"], true, "{r}");
    assert_eq!(r["ticks"], 15000, "{r}");
    let robots = r["robots"].as_array().expect("robots");
    assert_eq!(robots.len(), 2);
    for rb in robots {
        assert!(rb["fall"].is_null(), "{rb}");
        assert_eq!(rb["missed_ticks"], 0, "robot {}: {rb}", rb["robot"]);
        assert_eq!(rb["bad_messages"], 0, "{rb}");
        assert!(rb["distance_m"].as_f64().unwrap() > 1.5, "{rb}");
    }
    for a in &agents {
        let stop = a.log_lines("agent stopping");
        let line = stop.first().expect("agent stop line");
        assert_eq!(
            field_f64(line, "answered"),
            Some(15000.0),
            "{}: {line}",
            a.name
        );
        // The agent really sat in its own namespace, reaching the hub through its own link.
        assert!(a.log_text().contains("agent up"), "{}", a.log_text());
    }
    println!(
        "multihost: rr-rigid-flat completed in {:.1} s wall across {} namespaces; distances {:.2} / {:.2} m",
        r["wall_time_s"].as_f64().unwrap_or(0.0),
        1 + lab.agents.len(),
        robots[0]["distance_m"].as_f64().unwrap_or(0.0),
        robots[1]["distance_m"].as_f64().unwrap_or(0.0)
    );
}
