//! The recommended multi-host deployment, end to end (issue 6/6): the network-namespace layout of
//! `multihost.rs`, but with `pacc router` as the only hub, loaded from the shipped
//! `deploy/zenoh/acl-router-tls.json5`, and every process (sim-server, leader, each agent) its
//! client over mutual TLS with its own certificate (`deploy/gen-certs.sh`) and the shipped
//! `client-tls.json5`. Only the certificate paths change; the endpoints come from the flags.
//!
//! Proves:
//! - the paper's rigid-bar experiment on flat ground (`rr-rigid-flat`) completes as in the plain
//!   multi-host test: no fall, no missed tick, every tick answered by the robot's own agent;
//! - a rogue process on robot 0's host holding robot 1's certificate (`pacc acl-probe`) cannot
//!   forge robot 0's liveliness (the sim-server keeps waiting for robot 0's agent), cannot read
//!   robot 0's sensors (no frame, while its own robot's frames arrive) and cannot command robot 0
//!   (no bad message at robot 0's sim slot or agent, while the same bytes on robot 1's command
//!   key, which its certificate may use, are counted at robot 1's slot); the router logs each
//!   refusal by identity, action and key;
//! - the router killed and restarted mid-run (two robots walking side by side, `walk-pair`
//!   lengthened to 30 s): every client reconnects by itself, each robot sits down while its agent
//!   is unreachable, stands up and walks on, and the run completes.
//!
//! Timing: the sim-server is paced (lockstep never faster than the wall clock), so the probe's
//! 3 s window and the router's kill 4 s into the walk fall inside the 30 s runs on a fast idle
//! machine; a loaded one only slows the runs. The 3 s in which the sim-server must not start on
//! the forged token can only make the check weaker on a slow machine, never fail it. Every
//! other wait is for a log line or an exit, bounded only against a hang.
//!
//! Needs root and `ip netns` (CI runs as root); skipped with a message otherwise.

use pacc_tests::wait::HANG;
use pacc_tests::{bin, netns_unavailable, out_dir, workspace, NetLab, Proc};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

static SERIAL: Mutex<()> = Mutex::new(());

/// A secure deployment over the lab: certificates, one config per identity, the processes.
struct Secure {
    lab: NetLab,
    out: PathBuf,
    certs: PathBuf,
    scenario: PathBuf,
    world: String,
}

impl Secure {
    /// The lab of the test `tag`, running `scenario(out)`.
    fn new(tag: &str, scenario: impl FnOnce(&Path) -> PathBuf) -> Self {
        let out = out_dir(&format!("multihost-secure-{tag}"));
        let lab = NetLab::new(tag, 2).expect("network namespaces");
        let certs = out.join("certs");
        let script = workspace().join("deploy/gen-certs.sh");
        let made = std::process::Command::new("bash")
            .arg(&script)
            .arg(&certs)
            .args([
                "router:10.77.1.1,10.77.2.1,127.0.0.1",
                "sim",
                "leader",
                "agent-0",
                "agent-1",
            ])
            .output()
            .expect("running gen-certs.sh");
        assert!(
            made.status.success(),
            "gen-certs.sh (openssl missing? apt-get install openssl): {}",
            String::from_utf8_lossy(&made.stderr)
        );
        Self {
            lab,
            certs,
            scenario: scenario(&out),
            world: format!("secure-{tag}-{}", std::process::id()),
            out,
        }
    }

    /// A shipped config with the certificate folder moved here and `self` made `identity`.
    fn config(&self, shipped: &str, identity: &str) -> PathBuf {
        let text =
            std::fs::read_to_string(workspace().join("deploy/zenoh").join(shipped)).expect(shipped);
        let dir = format!("{}/", self.certs.display());
        let text = text
            .replace("/etc/pacc/certs/self", &format!("{dir}{identity}"))
            .replace("/etc/pacc/certs/", &dir);
        assert!(!text.contains("/etc/pacc"), "{shipped}: a path left");
        let path = self.out.join(format!("{identity}.json5"));
        std::fs::write(&path, text).expect("writing a config");
        path
    }

    fn logs(&self) -> PathBuf {
        self.out.join("logs")
    }

    /// `pacc router` in the hub namespace, with the shipped ACL, up and listening.
    fn router(&self, name: &str) -> Proc {
        let cfg = self.config("acl-router-tls.json5", "router");
        let args = vec!["router".to_string(), "--zenoh-config".into(), path(&cfg)];
        let p = Proc::spawn(name, &bin("pacc"), &args, Some(&self.lab.hub), &self.logs())
            .expect("router");
        assert!(
            p.wait_for_log("pacc router up", HANG).is_some(),
            "router:\n{}",
            p.log_text()
        );
        p
    }

    /// A client process as `identity`, in `netns`, connecting to the router at `hub`.
    fn client(
        &self,
        name: &str,
        program: &str,
        identity: &str,
        netns: &str,
        hub: &str,
        extra: &[&str],
    ) -> Proc {
        let cfg = self.config("client-tls.json5", identity);
        // `extra` first: it may start with a subcommand.
        let mut args: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        args.extend([
            "--zenoh-config".into(),
            path(&cfg),
            "--connect".into(),
            format!("tls/{hub}:7447"),
        ]);
        Proc::spawn(name, &bin(program), &args, Some(netns), &self.logs()).expect(name)
    }

    fn common(&self) -> Vec<String> {
        vec![
            "--scenario".into(),
            path(&self.scenario),
            "--world".into(),
            self.world.clone(),
        ]
    }

    /// The sim-server, paced (lockstep never faster than the wall clock): the tests act on the
    /// wall clock while it runs.
    fn sim(&self) -> Proc {
        let mut a = self.common();
        a.extend(["--report".into(), path(&self.out.join("sim-report.json"))]);
        a.push("--paced".into());
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        self.client("sim", "pacc-sim", "sim", &self.lab.hub, "127.0.0.1", &a)
    }

    fn leader(&self) -> Proc {
        let a = self.common();
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        self.client(
            "leader",
            "pacc-leader",
            "leader",
            &self.lab.hub,
            "127.0.0.1",
            &a,
        )
    }

    fn agent(&self, i: usize) -> Proc {
        let mut a = self.common();
        a.extend(["--robot-id".into(), i.to_string()]);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let hub = self.lab.hub_addr(i);
        self.client(
            &format!("agent-{i}"),
            "pacc-agent",
            &format!("agent-{i}"),
            &self.lab.agents[i],
            &hub,
            &a,
        )
    }

    fn report(&self) -> Value {
        serde_json::from_str(
            &std::fs::read_to_string(self.out.join("sim-report.json")).expect("the sim's report"),
        )
        .expect("json")
    }
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

/// Waits for the sim-server, then the agents and the leader, to finish cleanly.
fn finish(sim: &mut Proc, agents: &mut [Proc], leader: &mut Proc) {
    assert!(
        sim.wait_exit(HANG),
        "the run did not finish; sim:\n{}",
        sim.log_text()
    );
    assert_eq!(sim.exit_code(), Some(0), "sim:\n{}", sim.log_text());
    for a in agents.iter_mut() {
        assert!(a.wait_exit(HANG), "{} did not stop", a.name);
        assert_eq!(a.exit_code(), Some(0), "{}:\n{}", a.name, a.log_text());
    }
    assert!(leader.wait_exit(HANG), "leader did not stop");
    assert_eq!(leader.exit_code(), Some(0), "{}", leader.log_text());
}

/// The `key=value` number of an agent's "agent stopping" line.
fn agent_stop(a: &Proc, key: &str) -> f64 {
    let line = a
        .log_lines("agent stopping")
        .into_iter()
        .next()
        .unwrap_or_else(|| panic!("{}: no stop line:\n{}", a.name, a.log_text()));
    pacc_tests::field_f64(&line, key).unwrap_or_else(|| panic!("{key} in {line}"))
}

#[test]
fn rr_rigid_flat_completes_under_the_router_acl_and_mtls_and_a_rogue_with_robot_1_s_certificate_is_refused(
) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(why) = netns_unavailable() {
        eprintln!("SKIPPED multihost_secure: network namespaces unavailable: {why}");
        return;
    }
    let s = Secure::new("sec", |_| {
        workspace().join("deploy/scenarios/rr-rigid-flat.toml")
    });
    let mut router = s.router("router");
    let mut sim = s.sim();
    let mut leader = s.leader();
    let agent1 = s.agent(1);
    // The rogue, on robot 0's host, with robot 1's identity.
    let rogue_args: Vec<String> = [
        "acl-probe",
        "--world",
        &s.world,
        "--robot",
        "0",
        "--as-robot",
        "1",
        "--window-s",
        "3",
    ]
    .iter()
    .map(|a| a.to_string())
    .collect();
    let mut rogue = {
        let a: Vec<&str> = rogue_args.iter().map(String::as_str).collect();
        s.client(
            "rogue",
            "pacc",
            "agent-1",
            &s.lab.agents[0],
            &s.lab.hub_addr(0),
            &a,
        )
    };
    assert!(
        rogue.wait_for_log("forged token declared", HANG).is_some(),
        "rogue:\n{}",
        rogue.log_text()
    );
    // With robot 0's token forged, the sim-server would start now; it keeps waiting for robot
    // 0's own agent.
    std::thread::sleep(Duration::from_secs(3));
    assert!(
        sim.log_lines("running total_ticks").is_empty()
            && !sim
                .log_lines("agent up")
                .iter()
                .any(|l| l.contains("robot=0")),
        "the sim-server took the forged token:\n{}",
        sim.log_text()
    );
    let agent0 = s.agent(0);
    assert!(
        rogue.wait_exit(HANG),
        "rogue did not finish:\n{}",
        rogue.log_text()
    );
    let verdict: Value = rogue
        .log_text()
        .lines()
        .find(|l| l.starts_with('{'))
        .and_then(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| panic!("rogue printed no verdict:\n{}", rogue.log_text()));
    assert_eq!(rogue.exit_code(), Some(0), "{verdict}");
    assert_eq!(verdict["target_frames"], 0, "{verdict}");
    assert!(
        verdict["control_frames"].as_u64().unwrap() > 100,
        "{verdict}"
    );
    let sent = |key: &str| -> u64 {
        verdict["sent"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e[0].as_str().unwrap().ends_with(key))
            .and_then(|e| e[1].as_u64())
            .unwrap_or_else(|| panic!("{key} in {verdict}"))
    };
    let control_sent = sent("robot/1/command");
    assert!(
        sent("robot/0/command") > 50 && control_sent > 50,
        "{verdict}"
    );

    let mut agents = vec![agent0, agent1];
    finish(&mut sim, &mut agents, &mut leader);
    let r = s.report();
    assert_eq!(r["completed"], true, "{r}");
    assert_eq!(r["ticks"], 15000, "{r}");
    let robots = r["robots"].as_array().unwrap();
    for rb in robots {
        assert!(rb["fall"].is_null(), "{rb}");
        assert_eq!(rb["missed_ticks"], 0, "{rb}");
        assert!(rb["distance_m"].as_f64().unwrap() > 1.5, "{rb}");
    }
    // Robot 0 got none of the rogue's bytes; robot 1's slot counted every one sent on its key
    // (so the puts were not lost on the way, they were refused).
    assert_eq!(robots[0]["bad_messages"], 0, "{}", robots[0]);
    assert_eq!(
        robots[1]["bad_messages"].as_u64(),
        Some(control_sent),
        "{}",
        robots[1]
    );
    assert_eq!(agent_stop(&agents[0], "bad"), 0.0);
    for a in &agents {
        assert_eq!(agent_stop(a, "answered"), 15000.0, "{}", a.name);
    }

    // The refusals in the router's log, by identity, action and key.
    router.terminate();
    assert!(router.wait_exit(HANG));
    let refused = router.log_lines("access control refused");
    let has = |action: &str, key: &str| {
        refused
            .iter()
            .any(|l| l.contains("identity=agent-1") && l.contains(action) && l.contains(key))
    };
    let w = &s.world;
    assert!(
        has("Put", &format!("pacc/{w}/robot/0/command")),
        "{refused:#?}"
    );
    assert!(
        has("Put", &format!("pacc/{w}/robot/0/cmd_vel")),
        "{refused:#?}"
    );
    assert!(
        has("Subscriber", &format!("pacc/{w}/robot/0/sensors")),
        "{refused:#?}"
    );
    assert!(
        has("Liveliness Token", &format!("pacc/{w}/alive/agent/0")),
        "{refused:#?}"
    );
    let stop = router.log_lines("pacc router stopping");
    println!(
        "secure multihost: completed, distances {:.2} / {:.2} m; rogue: {verdict}; router: {} kinds \
         of refusal, {}",
        robots[0]["distance_m"].as_f64().unwrap(),
        robots[1]["distance_m"].as_f64().unwrap(),
        refused.len(),
        stop.first().map_or("", |l| l.trim())
    );
}

#[test]
fn a_router_killed_and_restarted_mid_run_is_rejoined_and_the_run_completes() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(why) = netns_unavailable() {
        eprintln!("SKIPPED multihost_secure: network namespaces unavailable: {why}");
        return;
    }
    // Walking on for long enough after the restart to see it.
    let s = Secure::new("rst", |out| {
        let text = std::fs::read_to_string(workspace().join("deploy/scenarios/walk-pair.toml"))
            .expect("walk-pair.toml");
        let edits = [
            ("duration_s = 12.0", "duration_s = 30.0"),
            ("duration_s = 10.0", "duration_s = 28.0"),
        ];
        let mut text = text;
        for (from, to) in edits {
            assert!(text.contains(from), "walk-pair.toml no longer holds {from}");
            text = text.replacen(from, to, 1);
        }
        let path = out.join("walk-pair-30s.toml");
        std::fs::write(&path, text).expect("writing the scenario");
        path
    });
    let mut router = s.router("router");
    let mut sim = s.sim();
    let mut leader = s.leader();
    let mut agents = vec![s.agent(0), s.agent(1)];
    assert!(
        sim.wait_for_log("running total_ticks", HANG).is_some(),
        "{}",
        sim.log_text()
    );
    std::thread::sleep(Duration::from_secs(4));
    router.kill();
    std::thread::sleep(Duration::from_secs(2));
    let _router2 = s.router("router-2");
    finish(&mut sim, &mut agents, &mut leader);
    let r = s.report();
    assert_eq!(r["completed"], true, "{r}");
    for (rb, a) in r["robots"].as_array().unwrap().iter().zip(&agents) {
        // Sat down while cut off, then stood up and walked on: about 0.8 m before the cut, 2 m
        // more after it.
        assert!(rb["safe_stops"].as_u64().unwrap() >= 1, "{rb}");
        assert!(rb["fall"].is_null(), "{rb}");
        assert!(rb["distance_m"].as_f64().unwrap() > 2.5, "{rb}");
        assert!(
            !a.log_lines("re-initialising from the current state")
                .is_empty(),
            "{}:\n{}",
            a.name,
            a.log_text()
        );
        assert!(
            !a.log_lines("stood up: walking again").is_empty(),
            "{}:\n{}",
            a.name,
            a.log_text()
        );
    }
    println!(
        "router restart: completed; robots {}",
        r["robots"]
            .as_array()
            .unwrap()
            .iter()
            .map(|rb| format!(
                "{}: {} safe stop(s), {} safe ticks, distance {:.2} m",
                rb["robot"], rb["safe_stops"], rb["damped_ticks"], rb["distance_m"]
            ))
            .collect::<Vec<_>>()
            .join("; ")
    );
}
