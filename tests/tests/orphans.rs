//! No orphans, and logs that survive: when `pacc run` dies, however it dies (SIGKILL included),
//! its sim-server, agents and leader stop within two seconds instead of running the rest of the
//! episode on their own, and what it recorded is readable up to its last second.

use pacc_tests::{bin, out_dir, workspace, Proc};
use std::time::{Duration, Instant};

/// The children of process `pid` (every thread's), from /proc.
fn children(pid: u32) -> Vec<u32> {
    let mut out = Vec::new();
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return out;
    };
    for t in tasks.flatten() {
        if let Ok(s) = std::fs::read_to_string(t.path().join("children")) {
            out.extend(s.split_whitespace().filter_map(|p| p.parse::<u32>().ok()));
        }
    }
    out
}

/// Whether `pid` still runs (an exited process not yet reaped counts as stopped).
fn running(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the command name in parentheses.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|state| state != "Z" && state != "X"),
        Err(_) => false,
    }
}

#[test]
fn a_launcher_killed_with_sigkill_leaves_no_process_running_and_its_files_readable() {
    let out = out_dir("orphans");
    let args: Vec<String> = [
        "run",
        workspace()
            .join("deploy/scenarios/stand.toml")
            .to_str()
            .unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration-s",
        "300",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut run = Proc::spawn("pacc", &bin("pacc"), &args, None, &out).expect("pacc run");
    // The sim-server, the agents and the leader: all up and the episode running.
    let deadline = Instant::now() + Duration::from_secs(60);
    let kids = loop {
        let kids = children(run.pid());
        let running_log = std::fs::read_to_string(out.join("logs/sim.log")).unwrap_or_default();
        if kids.len() >= 4 && running_log.contains("running total_ticks") {
            break kids;
        }
        assert!(Instant::now() < deadline, "the run did not start: {kids:?}");
        std::thread::sleep(Duration::from_millis(200));
    };
    // Long enough that unflushed files would miss seconds (an MCAP chunk holds several).
    std::thread::sleep(Duration::from_secs(8));
    assert!(
        kids.iter().all(|p| running(*p)),
        "every child runs before the kill"
    );
    run.kill();
    let killed = Instant::now();
    while kids.iter().any(|p| running(*p)) && killed.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let left: Vec<u32> = kids.iter().copied().filter(|p| running(*p)).collect();
    let took = killed.elapsed();
    // Leave nothing behind even when the assertion fails.
    for p in &left {
        // SAFETY: kill(2) on pids this test found as the launcher's children.
        unsafe {
            libc::kill(*p as i32, libc::SIGKILL);
        }
    }
    assert!(
        left.is_empty(),
        "still running 5 s after the launcher's SIGKILL: {left:?}"
    );
    assert!(
        took < Duration::from_secs(2),
        "the children took {took:?} to stop"
    );

    // How far the run got: the sim-server, stopped by the launcher's death, says so last.
    let sim_log = std::fs::read_to_string(out.join("logs/sim.log")).unwrap();
    let end_s: f64 = sim_log
        .lines()
        .rev()
        .find_map(|l| l.split("sim_time_s=").nth(1))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("the sim-server's last words: {sim_log}"));
    assert!(end_s > 5.0, "the run got to {end_s} s");
    // The MCAP file, never closed: its messages read in order up to its open last chunk, at
    // most the last second short of the run.
    let bytes = std::fs::read(out.join("run.mcap")).unwrap();
    let mut last_s = 0.0f64;
    let mut n = 0u64;
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let Ok(m) = m else { break };
        last_s = last_s.max(m.log_time as f64 * 1e-9);
        n += 1;
    }
    assert!(
        n > 100 && last_s > end_s - 1.5,
        "run.mcap: {n} messages, to {last_s} s of {end_s} s"
    );
    // The CSVs: whole rows up to at most the last second.
    let csv = std::fs::read_to_string(out.join("robot-0-ground-truth.csv")).unwrap();
    let last_row = csv.lines().rfind(|l| !l.is_empty()).unwrap();
    let t: f64 = last_row
        .split(',')
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap();
    assert!(t > end_s - 1.5, "ground truth to {t} s of {end_s} s");
    // `pacc recover` makes it a whole MCAP file: every message, an index, a summary.
    let rec = std::process::Command::new(bin("pacc"))
        .arg("recover")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        rec.status.success(),
        "{}",
        String::from_utf8_lossy(&rec.stderr)
    );
    let fixed = std::fs::read(out.join("run.mcap")).unwrap();
    let summary = mcap::Summary::read(&fixed).unwrap().expect("a summary");
    assert_eq!(summary.stats.expect("statistics").message_count, n);
    assert!(mcap::MessageStream::new(&fixed).unwrap().all(|m| m.is_ok()));
    assert!(out.join("run.mcap.partial").exists());
}
