//! Fault tolerance of the distributed stack (issue 4/4), with the real binaries started one by
//! one (`pacc-sim`, `pacc-leader`, `pacc-agent`), each with its own Zenoh session on explicit TCP
//! endpoints (multicast and gossip scouting off; see `pacc_tests::write_zenoh_config`).
//!
//! Proves:
//! - **agent killed mid-walk** (lockstep): the sim-server sees the agent's liveliness token go,
//!   puts the robot in its safe mode (it sits down under damping) within 0.1 s of simulated time
//!   (≤ 50 ticks at 500 Hz) without waiting out
//!   the lockstep timeout; a restarted agent for the same robot rejoins, is commanded again from
//!   the tick it came up, stands the robot up from wherever it is and walks on; the run
//!   completes and the leader keeps running throughout;
//! - **link cut for 2 s** (real time, network namespaces): the cut-off agent notices stale sensor
//!   data and makes its robot safe, the sim-server sits the robot down for stale commands (no
//!   fall: it does not roll over), and once the link is back the robot stands up and walks on;
//! - **agent frozen for 1.5 s** (real time, `pacc run`, SIGSTOP): the same, counted in
//!   `metrics.json` (safe stops, stale sensor events, re-initialisations);
//! - **sim-server restarted**: the agent and leader processes (same pids) notice the sim-server
//!   go and come back, and run the new episode to completion.
//!
//! The tests are serialized (one lock) so that they do not compete for the two cores.
//!
//! Timing, on a fast idle machine and a loaded one alike: the lockstep runs whose processes the
//! test kills on the wall clock are paced (`pacc-sim --paced`, never faster than real time), so
//! a kill "2.5 s into the run" comes before the run's end whatever the machine's speed, and a
//! slow machine only makes it come earlier in simulated time; the link cut and the frozen agent
//! run in real time. The sim-server detects a lost agent within 0.1 s of *simulated* time, read
//! from its log. Every other wait is for a log line or an exit, bounded only against a hang.

use pacc_tests::wait::HANG;
use pacc_tests::{
    bin, field, field_f64, free_port, netns_unavailable, out_dir, workspace, write_zenoh_config,
    NetLab, Proc,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

static SERIAL: Mutex<()> = Mutex::new(());

/// A copy of a shipped scenario with text edits (each must apply), written into `out`.
fn scenario_variant(out: &Path, base: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text =
        std::fs::read_to_string(workspace().join("deploy/scenarios").join(base)).expect(base);
    for (from, to) in edits {
        assert!(text.contains(from), "{base} no longer contains {from:?}");
        text = text.replacen(from, to, 1);
    }
    let path = out.join(base);
    std::fs::write(&path, text).expect("writing the scenario");
    path
}

/// Where the processes of a test run and how they reach each other.
struct Net {
    /// Sim-server's listen endpoint.
    sim_listen: String,
    /// Leader's listen endpoint and where it finds the sim-server.
    leader_listen: String,
    leader_connect: String,
    /// Agent `i`'s endpoints to connect to (sim-server and leader) and namespace.
    agent_connect: Vec<Vec<String>>,
    hub_ns: Option<String>,
    agent_ns: Vec<Option<String>>,
}

impl Net {
    /// Everything on loopback, on free ports.
    fn loopback(n_agents: usize) -> Self {
        let (ps, pl) = (free_port(), free_port());
        Self {
            sim_listen: format!("tcp/127.0.0.1:{ps}"),
            leader_listen: format!("tcp/127.0.0.1:{pl}"),
            leader_connect: format!("tcp/127.0.0.1:{ps}"),
            agent_connect: vec![
                vec![format!("tcp/127.0.0.1:{ps}"), format!("tcp/127.0.0.1:{pl}")];
                n_agents
            ],
            hub_ns: None,
            agent_ns: vec![None; n_agents],
        }
    }

    /// Sim-server and leader in the lab's hub namespace, each agent in its own.
    fn lab(lab: &NetLab) -> Self {
        Self {
            sim_listen: "tcp/0.0.0.0:7447".into(),
            leader_listen: "tcp/0.0.0.0:7448".into(),
            leader_connect: "tcp/127.0.0.1:7447".into(),
            agent_connect: (0..lab.agents.len())
                .map(|i| {
                    vec![
                        format!("tcp/{}:7447", lab.hub_addr(i)),
                        format!("tcp/{}:7448", lab.hub_addr(i)),
                    ]
                })
                .collect(),
            hub_ns: Some(lab.hub.clone()),
            agent_ns: lab.agents.iter().cloned().map(Some).collect(),
        }
    }
}

/// One run's processes and files.
struct Rig {
    out: PathBuf,
    scenario: PathBuf,
    world: String,
    zenoh: PathBuf,
    net: Net,
}

impl Rig {
    fn new(out: PathBuf, scenario: PathBuf, net: Net) -> Self {
        let zenoh = write_zenoh_config(&out);
        let world = format!(
            "{}-{}",
            out.file_name().and_then(|n| n.to_str()).unwrap_or("fault"),
            std::process::id()
        );
        Self {
            out,
            scenario,
            world,
            zenoh,
            net,
        }
    }

    fn common(&self) -> Vec<String> {
        vec![
            "--scenario".into(),
            self.scenario.display().to_string(),
            "--world".into(),
            self.world.clone(),
            "--zenoh-config".into(),
            self.zenoh.display().to_string(),
            "--mode".into(),
            "peer".into(),
            "--no-multicast".into(),
        ]
    }

    /// The sim-server; `paced`: lockstep never faster than the wall clock.
    fn sim(&self, name: &str, duration_s: f64, paced: bool) -> Proc {
        let mut a = self.common();
        a.extend([
            "--duration-s".into(),
            duration_s.to_string(),
            "--report".into(),
            self.report_path(name).display().to_string(),
            "--listen".into(),
            self.net.sim_listen.clone(),
        ]);
        if paced {
            a.push("--paced".into());
        }
        let logs = self.out.join("logs");
        Proc::spawn(
            name,
            &bin("pacc-sim"),
            &a,
            self.net.hub_ns.as_deref(),
            &logs,
        )
        .expect("sim")
    }

    fn leader(&self) -> Proc {
        let mut a = self.common();
        a.extend([
            "--listen".into(),
            self.net.leader_listen.clone(),
            "--connect".into(),
            self.net.leader_connect.clone(),
        ]);
        let logs = self.out.join("logs");
        Proc::spawn(
            "leader",
            &bin("pacc-leader"),
            &a,
            self.net.hub_ns.as_deref(),
            &logs,
        )
        .expect("leader")
    }

    fn agent(&self, i: usize, id: u16, name: &str) -> Proc {
        let mut a = self.common();
        a.extend(["--robot-id".into(), id.to_string()]);
        a.extend(["--listen".into(), "tcp/127.0.0.1:0".into()]);
        for c in &self.net.agent_connect[i] {
            a.extend(["--connect".into(), c.clone()]);
        }
        let logs = self.out.join("logs");
        Proc::spawn(
            name,
            &bin("pacc-agent"),
            &a,
            self.net.agent_ns[i].as_deref(),
            &logs,
        )
        .expect("agent")
    }

    fn report_path(&self, sim_name: &str) -> PathBuf {
        self.out.join(format!("{sim_name}-report.json"))
    }

    fn report(&self, sim_name: &str) -> Value {
        let text = std::fs::read_to_string(self.report_path(sim_name))
            .unwrap_or_else(|e| panic!("no report of {sim_name}: {e}"));
        serde_json::from_str(&text).expect("report JSON")
    }
}

fn num(line: &str, key: &str) -> f64 {
    field_f64(line, key).unwrap_or_else(|| panic!("no numeric {key}= in {line}"))
}

/// The first line of `p`'s log holding `needle`, once it is there.
fn wait_line(p: &Proc, needle: &str) -> String {
    p.wait_for_log(needle, HANG)
        .unwrap_or_else(|| panic!("{}: no {needle:?}; log:\n{}", p.name, p.log_text()))
}

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

#[test]
fn killed_agent_is_damped_within_0_1_s_and_a_restarted_agent_rejoins() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let out = out_dir("fault-agent-kill");
    // walk.toml, long enough that the sim (which runs on at real time while the agent is gone)
    // is still running when the new agent is up.
    let scenario = scenario_variant(
        &out,
        "walk.toml",
        &[
            ("duration_s = 22.0", "duration_s = 30.0"),
            ("duration_s = 20.0", "duration_s = 28.0"),
        ],
    );
    let rig = Rig::new(out.clone(), scenario, Net::loopback(1));
    let mut sim = rig.sim("sim", 30.0, true);
    std::thread::sleep(Duration::from_millis(300));
    let mut leader = rig.leader();
    let mut agent = rig.agent(0, 0, "agent-0");
    wait_line(&sim, "running");
    // Walking: the leader commands 0.2 m/s from t = 1 s; paced, 2.5 s of wall clock are at
    // most 2.5 s of the 30 s run.
    std::thread::sleep(Duration::from_millis(2500));
    assert!(agent.running(), "agent died early:\n{}", agent.log_text());
    let old_pid = agent.pid();
    agent.kill();

    let damped = wait_line(&sim, "robot in the safe mode after its agent was lost");
    // Restart right away: the sim does not wait for a dead agent; it runs on at real time.
    let mut agent2 = rig.agent(0, 0, "agent-0-restarted");
    assert_ne!(agent2.pid(), old_pid);
    let lost = wait_line(&sim, "agent liveliness lost");
    let lost_tick = num(&lost, "tick");
    let damped_tick = num(&damped, "damped_tick");
    let latency_ticks = num(&damped, "latency_ticks");
    let latency_s = num(&damped, "latency_s");
    let tick_wait_ms = num(&damped, "tick_wait_ms");
    assert_eq!(num(&damped, "lost_tick"), lost_tick);
    assert_eq!(latency_ticks, damped_tick - lost_tick);
    // control_dt_s = 0.002 (walk.toml's default): 0.1 s = 50 ticks.
    assert!(
        latency_ticks <= 50.0 && latency_s <= 0.1,
        "damped {latency_ticks} ticks ({latency_s} s) after the agent was lost"
    );
    println!(
        "agent killed: lost at tick {lost_tick}, damped at tick {damped_tick} \
         ({latency_ticks} ticks, {latency_s} s), tick wait {tick_wait_ms:.1} ms"
    );

    let rejoined = wait_line(&sim, "agent rejoined");
    let again = wait_line(&sim, "robot commanded again after its agent rejoined");
    let rejoin_tick = num(&rejoined, "tick");
    let again_tick = num(&again, "tick");
    assert!(
        again_tick - rejoin_tick <= 2.0,
        "rejoined at {rejoin_tick}, commanded again only at {again_tick}"
    );
    assert!(sim.wait_exit(HANG), "sim did not finish");
    assert_eq!(sim.exit_code(), Some(0), "sim:\n{}", sim.log_text());
    assert!(agent2.wait_exit(HANG));
    assert_eq!(agent2.exit_code(), Some(0), "{}", agent2.log_text());
    assert!(leader.wait_exit(HANG));
    assert_eq!(
        leader.exit_code(),
        Some(0),
        "the leader ran through: {}",
        leader.log_text()
    );

    let report = rig.report("sim");
    assert_eq!(report["completed"], true, "{report}");
    assert_eq!(report["ticks"], 15000);
    let r = &report["robots"][0];
    let missed = f(r, "missed_ticks");
    // Ticks without a command: from the loss to the rejoin (the sim ran on without the agent).
    assert!(
        missed >= rejoin_tick - lost_tick && missed <= rejoin_tick - lost_tick + 1.0,
        "missed ticks {missed}, lost {lost_tick}, rejoined {rejoin_tick}: {r}"
    );
    // No tick waited out the lockstep timeout: the wait of the tick the agent died in ended on
    // the liveliness loss, and the rejoin needed none either.
    let finished = wait_line(&sim, "finished");
    assert_eq!(
        num(&finished, "lockstep_timeouts"),
        0.0,
        "lockstep waits that timed out: {finished}"
    );
    assert!(f(r, "damped_ticks") >= missed, "{r}");
    let stop = agent2.log_lines("agent stopping");
    let answered = num(stop.first().expect("agent stop line"), "answered");
    assert!(
        answered >= 15000.0 - rejoin_tick,
        "the restarted agent answered {answered} ticks, not every tick from its rejoin on"
    );
    assert!(
        !agent2
            .log_lines("re-initialising from the current state: joined a running episode")
            .is_empty(),
        "{}",
        agent2.log_text()
    );
    let walking = agent2.log_lines("stood up: walking again");
    let walking = walking.first().expect("the restarted agent walked again");
    // After the rejoin the robot stands (rising first if it lay down) and walks on: it ends up
    // standing, well forward of where it was killed.
    let final_z = r["final_qpos"][2].as_f64().unwrap();
    assert!(final_z > 0.28, "robot not standing at the end: {r}");
    assert!(f(r, "distance_m") > 2.5, "robot did not walk on: {r}");
    println!(
        "rejoined at tick {rejoin_tick} ({} ticks damped, robot fell: {}, min height {:.3} m); \
         {walking}; final height {final_z:.3} m, distance {:.2} m",
        rejoin_tick - lost_tick,
        !r["fall"].is_null(),
        f(r, "min_base_height_m"),
        f(r, "distance_m")
    );
}

#[test]
fn sim_server_restart_agents_and_leader_keep_their_processes_and_run_the_new_episode() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let out = out_dir("fault-sim-restart");
    let scenario = scenario_variant(&out, "walk.toml", &[]);
    let rig = Rig::new(out.clone(), scenario, Net::loopback(1));
    let mut sim = rig.sim("sim-1", 30.0, true);
    std::thread::sleep(Duration::from_millis(300));
    let mut leader = rig.leader();
    let mut agent = rig.agent(0, 0, "agent-0");
    let (agent_pid, leader_pid) = (agent.pid(), leader.pid());
    wait_line(&sim, "running");
    std::thread::sleep(Duration::from_millis(1500));
    sim.kill();
    wait_line(&agent, "sim-server gone");
    std::thread::sleep(Duration::from_millis(500));
    assert!(agent.running(), "agent exited:\n{}", agent.log_text());
    assert!(leader.running(), "leader exited:\n{}", leader.log_text());

    // The same scenario and world, on the same endpoint: a new episode of 6 s.
    let mut sim2 = rig.sim("sim-2", 6.0, false);
    assert!(sim2.wait_exit(HANG), "second sim hung");
    assert_eq!(sim2.exit_code(), Some(0), "{}", sim2.log_text());
    let report = rig.report("sim-2");
    assert_eq!(report["completed"], true, "{report}");
    assert_eq!(report["ticks"], 3000);
    let r = &report["robots"][0];
    assert_eq!(r["missed_ticks"], 0, "{r}");
    assert!(r["fall"].is_null(), "{r}");
    // 0.2 m/s from t = 1 s: ≈ 1 m in the 6 s episode.
    assert!(f(r, "distance_m") > 0.6, "did not walk in episode 2: {r}");
    // Same processes: they were never restarted, and they stop cleanly on the new sim's
    // shutdown.
    assert_eq!((agent.pid(), leader.pid()), (agent_pid, leader_pid));
    assert!(agent.wait_exit(HANG));
    assert_eq!(agent.exit_code(), Some(0), "{}", agent.log_text());
    assert!(leader.wait_exit(HANG));
    assert_eq!(leader.exit_code(), Some(0), "{}", leader.log_text());
    let reinit = agent.log_lines("re-initialising from the current state");
    assert_eq!(reinit.len(), 1, "{}", agent.log_text());
    assert_eq!(field(&reinit[0], "tick"), Some("0"), "{}", reinit[0]);
    assert!(!leader.log_lines("new episode").is_empty());
    println!(
        "sim restarted: agent {agent_pid} and leader {leader_pid} ran episode 2 ({} ticks, \
         {:.2} m): {}",
        report["ticks"],
        f(r, "distance_m"),
        reinit[0]
    );
}

#[test]
fn link_cut_for_2_s_in_real_time_robot_made_safe_then_walks_again() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(why) = netns_unavailable() {
        eprintln!("SKIPPED link_cut_for_2_s…: network namespaces unavailable: {why}");
        return;
    }
    let out = out_dir("fault-link-cut");
    let scenario = scenario_variant(
        &out,
        "walk.toml",
        &[("step_mode = \"lockstep\"", "step_mode = \"real_time\"")],
    );
    let lab = NetLab::new("cut", 1).expect("network namespaces");
    let rig = Rig::new(out.clone(), scenario, Net::lab(&lab));
    let duration = 18.0;
    let mut sim = rig.sim("sim", duration, false);
    std::thread::sleep(Duration::from_millis(300));
    let mut leader = rig.leader();
    let mut agent = rig.agent(0, 0, "agent-0");
    wait_line(&sim, "running");
    std::thread::sleep(Duration::from_secs(5));
    lab.set_agent_link(0, false).expect("link down");
    let cut_at = std::time::Instant::now();
    std::thread::sleep(Duration::from_secs(2));
    lab.set_agent_link(0, true).expect("link up");
    println!("link cut for {:.2} s", cut_at.elapsed().as_secs_f64());
    assert!(sim.wait_exit(HANG), "sim did not finish");
    assert_eq!(sim.exit_code(), Some(0), "{}", sim.log_text());
    assert!(agent.wait_exit(HANG), "agent did not stop");
    assert_eq!(agent.exit_code(), Some(0), "{}", agent.log_text());
    assert!(leader.wait_exit(HANG));

    // The agent noticed and made the robot safe.
    let safe = agent.log_lines("sensor data stale: robot made safe");
    assert!(!safe.is_empty(), "agent:\n{}", agent.log_text());
    let back = agent.log_lines("re-initialising from the current state: sensor data back");
    assert!(!back.is_empty(), "agent:\n{}", agent.log_text());
    let stop = agent.log_lines("agent stopping");
    let events = num(&stop[0], "stale_sensor_events");
    assert!(events >= 1.0);
    // The sim damped the robot for stale commands over the cut (≥ 1.5 s of 2 ms ticks)...
    let fresh = sim.log_lines("commands fresh again");
    let longest = fresh
        .iter()
        .max_by(|a, b| num(a, "stale_ticks").total_cmp(&num(b, "stale_ticks")))
        .unwrap_or_else(|| panic!("no stale period in the sim log:\n{}", sim.log_text()));
    let stale_ticks = num(longest, "stale_ticks");
    assert!(stale_ticks >= 750.0, "stale for only {stale_ticks} ticks");
    let report = rig.report("sim");
    assert_eq!(report["completed"], true, "{report}");
    let r = &report["robots"][0];
    assert!(f(r, "damped_ticks") >= stale_ticks, "{r}");
    assert!(f(r, "safe_stops") >= 1.0, "{r}");
    // It sat down on its feet: not rolled or pitched over, not low once it stood up again.
    assert!(r["fall"].is_null(), "{r}");
    // ...and when the link was back the robot walked forward again, from where it was then.
    let x_back = num(longest, "x_m");
    let x_end = r["final_qpos"][0].as_f64().unwrap();
    assert!(
        x_end - x_back > 0.3,
        "robot did not walk on after the cut: x {x_back} → {x_end}"
    );
    println!(
        "link cut: agent made the robot safe ({}), sim damped {stale_ticks} ticks; \
         walked {:.2} m after the link came back ({})",
        safe[0].trim(),
        x_end - x_back,
        agent
            .log_lines("stood up: walking again")
            .first()
            .map_or("", |s| s.as_str())
    );
}

/// The pid of the child of `launcher` whose command line holds `name`.
fn child_named(launcher: u32, name: &str) -> Option<u32> {
    pacc_tests::children(launcher).into_iter().find(|p| {
        std::fs::read(format!("/proc/{p}/cmdline"))
            .is_ok_and(|c| String::from_utf8_lossy(&c).contains(name))
    })
}

#[test]
fn a_frozen_agent_is_counted_in_metrics_and_its_robot_sits_down_then_walks_on() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let out = out_dir("fault-frozen-agent");
    let scenario = scenario_variant(
        &out,
        "walk.toml",
        &[("step_mode = \"lockstep\"", "step_mode = \"real_time\"")],
    );
    let args: Vec<String> = [
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration-s",
        "16",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut run = Proc::spawn("pacc", &bin("pacc"), &args, None, &out).expect("pacc run");
    let sim_log = out.join("logs/sim.log");
    let deadline = std::time::Instant::now() + HANG;
    while !std::fs::read_to_string(&sim_log)
        .unwrap_or_default()
        .contains("running total_ticks")
    {
        assert!(
            std::time::Instant::now() < deadline,
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_secs(5));
    // The agent stops for 1.5 s of wall time (as an overloaded or paused process would).
    let agent = child_named(run.pid(), "pacc-agent").expect("the agent process");
    // SAFETY: kill(2) on the agent this test's launcher started.
    unsafe { libc::kill(agent as i32, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(1500));
    unsafe { libc::kill(agent as i32, libc::SIGCONT) };
    assert!(run.wait_exit(HANG), "pacc run did not finish");
    assert_eq!(run.exit_code(), Some(0), "{}", run.log_text());

    let metrics: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let r = &metrics["robots"][0];
    // The sim-server sat the robot down for stale commands; the agent, back, found its sensor
    // data stale, made the robot safe and started over from where it was.
    assert!(f(r, "safe_stops") >= 1.0, "{r}");
    assert!(f(r, "damped_ticks") >= 500.0, "{r}");
    assert!(f(r, "stale_sensor_events") >= 1.0, "{r}");
    assert!(f(r, "reinits") >= 1.0, "{r}");
    assert_eq!(r["fell"], false, "{r}");
    // It sat down level, on its feet, and walked on.
    let fresh = std::fs::read_to_string(&sim_log).unwrap();
    let back = fresh
        .lines()
        .find(|l| l.contains("commands fresh again"))
        .unwrap_or_else(|| panic!("no stale period in the sim log:\n{fresh}"));
    let x_back = num(back, "x_m");
    let x_end = r["final_qpos"][0].as_f64().unwrap();
    assert!(
        x_end - x_back > 0.3,
        "the robot did not walk on: x {x_back} → {x_end}"
    );
    println!(
        "frozen agent: {} safe stop(s), {} damped ticks, {} stale event(s); walked {:.2} m after",
        r["safe_stops"],
        r["damped_ticks"],
        r["stale_sensor_events"],
        x_end - x_back
    );
}
