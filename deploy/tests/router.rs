//! `pacc router` as a real process: started from the shipped `deploy/zenoh/router.json5` with
//! `--listen` on a loopback port, it carries a sample between two clients built from the
//! shipped `client.json5`, logs its Zenoh id and listeners, and exits 0 on SIGINT.
//!
//! Timing: every wait ends on an event (a log line, a delivered sample, the exit); its bound
//! (`common::HANG`) only stops a hung test.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::Wait;

mod common;
use common::{free_port, sample_flows, HANG};

#[test]
fn pacc_router_routes_between_clients_and_stops_on_sigint() {
    let zenoh_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("zenoh");
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_pacc"))
        .arg("router")
        .arg("--zenoh-config")
        .arg(zenoh_dir.join("router.json5"))
        .args(["--listen", &endpoint])
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starting pacc router");

    // Its log, line by line, on a channel (bounded waits below).
    let (tx, lines) = mpsc::channel::<String>();
    let stderr = child.stderr.take().expect("stderr");
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut log = Vec::new();
    let deadline = Instant::now() + HANG;
    let up = loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left) {
            Ok(l) if l.contains("pacc router up") => break l,
            Ok(l) => log.push(l),
            Err(_) => {
                let _ = child.kill();
                panic!("pacc router did not come up: {log:?}");
            }
        }
    };
    assert!(up.contains("zid="), "{up}");
    assert!(up.contains(&endpoint), "listeners logged: {up}");

    let client = || {
        let mut c = zenoh::Config::from_file(zenoh_dir.join("client.json5")).expect("client.json5");
        c.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]"))
            .expect("endpoint");
        zenoh::open(c).wait().expect("client session")
    };
    let (a, b) = (client(), client());
    let key = format!("pacc/router-test-{port}/clock");
    assert!(sample_flows(&a, &b, &key), "no sample through pacc router");
    for s in [a, b] {
        let _ = s.close().wait();
    }

    // SAFETY: kill(2) on the pid of a child we spawned and have not reaped.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
    let deadline = Instant::now() + HANG;
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("pacc router still running after SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "pacc router exited with {status}");
}

#[test]
fn pacc_router_refuses_a_missing_config_with_exit_2() {
    let out = Command::new(env!("CARGO_BIN_EXE_pacc"))
        .args(["router", "--zenoh-config", "/nonexistent/router.json5"])
        .output()
        .expect("running pacc router");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/router.json5"), "{err}");
}
