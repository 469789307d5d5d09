//! No orphans, and logs that survive: when `pacc run` dies, however it dies (SIGKILL included),
//! its sim-server, agents and leader stop within two seconds instead of running the rest of the
//! episode on their own, and what it recorded is readable up to its last second. Stopped with
//! Ctrl-C (SIGINT), it closes every file: the MCAP with its index and summary, the CSVs to the
//! run's last row, metrics.json saying why the run stopped.
//!
//! Timing: the signals go out once the run's own files have reached a simulated time (its CSV
//! rows, written once a simulated second), not after a wall-clock sleep: a loaded machine
//! reaches it later, a fast one sooner, and the 300 s run is never over by then. The children's
//! 2 s to stop after the launcher's death is the product's promise (PR_SET_PDEATHSIG), measured
//! on the wall clock; every other bound is a hang guard.

use pacc_tests::wait::{until_sim_time, HANG};
use pacc_tests::{bin, children, out_dir, pid_running, workspace, Proc};
use std::time::{Duration, Instant};

/// `pacc run stand.toml` for 300 s into `out`, once the episode runs: the launcher and its
/// four children.
fn start_a_long_stand(out: &std::path::Path) -> (Proc, Vec<u32>) {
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
    let run = Proc::spawn("pacc", &bin("pacc"), &args, None, out).expect("pacc run");
    // The sim-server, the agents and the leader: all up and the episode running.
    let deadline = Instant::now() + HANG;
    loop {
        let kids = children(run.pid());
        let running_log = std::fs::read_to_string(out.join("logs/sim.log")).unwrap_or_default();
        if kids.len() >= 4 && running_log.contains("running total_ticks") {
            return (run, kids);
        }
        assert!(Instant::now() < deadline, "the run did not start: {kids:?}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// The simulated time the sim-server says last in its log (where it stopped).
fn sim_end_s(out: &std::path::Path) -> f64 {
    let sim_log = std::fs::read_to_string(out.join("logs/sim.log")).unwrap();
    sim_log
        .lines()
        .rev()
        .find_map(|l| l.split("sim_time_s=").nth(1))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("the sim-server's last words: {sim_log}"))
}

/// The simulated time (second column) of a CSV's last row, after checking that every row has
/// the header's number of fields (no torn last line).
fn csv_end_s(path: &std::path::Path) -> f64 {
    let csv = std::fs::read_to_string(path).unwrap();
    let mut lines = csv.lines().filter(|l| !l.is_empty());
    let fields = lines.next().expect("a header").split(',').count();
    let mut last = f64::NAN;
    for (i, row) in lines.enumerate() {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), fields, "{}: row {i}: {row}", path.display());
        last = cells[1].parse().unwrap();
    }
    last
}

#[test]
fn a_launcher_stopped_with_sigint_closes_every_file() {
    let out = out_dir("sigint");
    let (mut run, kids) = start_a_long_stand(&out);
    until_sim_time(&mut run, &out, 6.0);
    // SAFETY: kill(2) on the launcher this test started.
    unsafe {
        libc::kill(run.pid() as i32, libc::SIGINT);
    }
    assert!(run.wait_exit(HANG), "pacc run did not stop");
    assert_eq!(run.exit_code(), Some(1), "{}", run.log_text());
    assert!(
        kids.iter().all(|p| !pid_running(*p)),
        "children left running"
    );
    let end_s = sim_end_s(&out);
    assert!(end_s > 5.0, "the run got to {end_s} s");

    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(metrics["completed"], false, "{metrics}");
    assert_eq!(metrics["stop_reason"], "interrupted", "{metrics}");
    // The MCAP file is whole: a summary that counts every message, read to the end of the run.
    let bytes = std::fs::read(out.join("run.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .expect("a readable summary")
        .expect("a summary");
    let mut last_s = 0.0f64;
    let mut n = 0u64;
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        last_s = last_s.max(m.expect("every message reads").log_time as f64 * 1e-9);
        n += 1;
    }
    assert_eq!(summary.stats.expect("statistics").message_count, n);
    assert!(last_s > end_s - 0.1, "run.mcap to {last_s} s of {end_s} s");
    assert!(!out.join("run.mcap.partial").exists());
    // Every CSV to the run's last rows, with no torn line.
    for name in ["robot-0-ground-truth.csv", "robot-0-telemetry.csv"] {
        let t = csv_end_s(&out.join(name));
        assert!(t > end_s - 0.1, "{name} to {t} s of {end_s} s");
    }
}

#[test]
fn a_launcher_killed_with_sigkill_leaves_no_process_running_and_its_files_readable() {
    let out = out_dir("orphans");
    let (mut run, kids) = start_a_long_stand(&out);
    // Long enough that unflushed files would miss seconds (an MCAP chunk holds several).
    until_sim_time(&mut run, &out, 8.0);
    assert!(
        kids.iter().all(|p| pid_running(*p)),
        "every child runs before the kill"
    );
    run.kill();
    let killed = Instant::now();
    while kids.iter().any(|p| pid_running(*p)) && killed.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let left: Vec<u32> = kids.iter().copied().filter(|p| pid_running(*p)).collect();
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
    let end_s = sim_end_s(&out);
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
    let t = csv_end_s(&out.join("robot-0-ground-truth.csv"));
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
