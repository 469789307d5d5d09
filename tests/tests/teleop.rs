//! Key-press teleop, as an operator's terminal drives it (issue 7/7): `pacc-leader --teleop` with
//! a pseudo-terminal for its standard input. Keys act on press, without Enter and without echo;
//! after Ctrl-C (SIGINT) the leader exits 0 and the terminal's line mode and echo are back.
//!
//! Timing: no run goes on (the leader alone, with no sim-server); every wait is for a line in
//! the leader's log, bounded only against a hang. That the gamepad's stick does nothing while
//! the dead-man is up is shown by order, not by a pause: the leader reads the device's events
//! in order, so a command from the stick would be logged before the one the button gives.

use pacc_tests::wait::HANG;
use pacc_tests::{bin, out_dir, workspace};
use std::io::Write;
use std::os::fd::{FromRawFd, OwnedFd};
use std::time::Duration;

/// The terminal settings of `fd`.
fn lflag(fd: i32) -> libc::tcflag_t {
    // SAFETY: tcgetattr fills a plain struct for a descriptor this test owns.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        assert_eq!(libc::tcgetattr(fd, &mut t), 0, "tcgetattr");
        t.c_lflag
    }
}

/// Waits for `needle` in the log at `log`.
fn wait_for(log: &std::path::Path, needle: &str) {
    let end = std::time::Instant::now() + HANG;
    loop {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        if text.contains(needle) {
            return;
        }
        assert!(std::time::Instant::now() < end, "no {needle:?} in:\n{text}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `pacc-leader` on walk.toml with `input` (its teleop flags) and `stdin`, its output in
/// `<out>/leader.log`; the child and the log's path.
fn start_leader(
    out: &std::path::Path,
    input: &[&str],
    stdin: std::process::Stdio,
) -> (std::process::Child, std::path::PathBuf) {
    let log = out.join("leader.log");
    let file = std::fs::File::create(&log).unwrap();
    let scenario = workspace().join("deploy/scenarios/walk.toml");
    let world = format!(
        "teleop-{}-{}",
        std::process::id(),
        input[0].trim_start_matches('-')
    );
    let child = std::process::Command::new(bin("pacc-leader"))
        .args(input)
        .args(["--scenario", scenario.to_str().unwrap(), "--world", &world])
        .arg("--no-multicast")
        .stdin(stdin)
        .stdout(file.try_clone().unwrap())
        .stderr(file)
        .spawn()
        .expect("pacc-leader");
    (child, log)
}

/// SIGINT (Ctrl-C) to `child`, then its exit status.
fn interrupt(child: &mut std::process::Child) -> std::process::ExitStatus {
    // SAFETY: kill(2) on a child this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let end = std::time::Instant::now() + HANG;
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        assert!(std::time::Instant::now() < end, "the leader did not stop");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn teleop_keys_act_on_press_and_the_terminal_is_restored_after_ctrl_c() {
    let out = out_dir("teleop-pty");
    let (mut master, mut slave) = (0, 0);
    // SAFETY: openpty writes two new descriptors, owned below.
    let rc = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(rc, 0, "openpty");
    // SAFETY: both descriptors are fresh and owned here only.
    let (master, slave) = unsafe { (OwnedFd::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
    use std::os::fd::AsRawFd;
    let before = lflag(slave.as_raw_fd());
    assert!(before & libc::ICANON != 0 && before & libc::ECHO != 0);

    let (mut leader, log) = start_leader(
        &out,
        &["--teleop"],
        std::process::Stdio::from(slave.try_clone().unwrap()),
    );
    let text = || std::fs::read_to_string(&log).unwrap_or_default();
    let wait_for = |needle: &str| wait_for(&log, needle);
    wait_for("leader up");
    let mut keys = std::fs::File::from(master.try_clone().unwrap());
    // No Enter: each key must act by itself.
    keys.write_all(b"w").unwrap();
    wait_for("cmd=[0.05, 0.0, 0.0]");
    keys.write_all(b"wa").unwrap();
    wait_for("cmd=[0.1, 0.0, 0.1]");
    let now = lflag(slave.as_raw_fd());
    assert_eq!(
        now & (libc::ICANON | libc::ECHO),
        0,
        "key mode while running"
    );
    let status = interrupt(&mut leader);
    assert_eq!(status.code(), Some(0), "{}", text());
    assert_eq!(lflag(slave.as_raw_fd()), before, "terminal not restored");
    let last = text()
        .lines()
        .rfind(|l| l.contains("teleop"))
        .map(str::to_string)
        .unwrap_or_default();
    println!(
        "teleop under a pty: keys acted on press (last: {}), terminal restored after SIGINT",
        last.trim()
    );
}

#[test]
fn a_gamepad_drives_the_leader_only_while_its_dead_man_button_is_held() {
    use pacc_leader::gamepad::{
        JsEvent, AXIS_FORWARD, AXIS_TURN, BUTTON_DEADMAN, JS_EVENT_AXIS, JS_EVENT_BUTTON,
        JS_EVENT_INIT,
    };
    let out = out_dir("teleop-gamepad");
    // A named pipe plays the joystick device: the leader reads the kernel's 8-byte events.
    let fifo = out.join("js0");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo on a fresh path in the test's own folder.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
    let (mut leader, log) = start_leader(
        &out,
        &["--gamepad", fifo.to_str().unwrap()],
        std::process::Stdio::null(),
    );
    let text = || std::fs::read_to_string(&log).unwrap_or_default();
    let wait_for = |needle: &str| wait_for(&log, needle);
    let mut pad = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
    let mut send = |kind: u8, number: u8, value: i16| {
        let e = JsEvent {
            time_ms: 0,
            value,
            kind,
            number,
        };
        pad.write_all(&e.to_bytes()).unwrap();
    };
    // The driver's initial state, then the stick forward with the dead-man button up.
    send(JS_EVENT_BUTTON | JS_EVENT_INIT, BUTTON_DEADMAN, 0);
    send(JS_EVENT_AXIS | JS_EVENT_INIT, AXIS_FORWARD, 0);
    wait_for("leader up");
    send(JS_EVENT_AXIS, AXIS_FORWARD, -32767);
    send(JS_EVENT_AXIS, AXIS_TURN, 32767);
    send(JS_EVENT_BUTTON, BUTTON_DEADMAN, 1);
    wait_for("cmd=[0.5, 0.0, -0.6]");
    // The stick's events came first: had they commanded anything, it would be logged first.
    let first = text()
        .lines()
        .find(|l| l.contains("teleop (gamepad)"))
        .map(str::to_string)
        .unwrap_or_default();
    assert!(first.contains("cmd=[0.5, 0.0, -0.6]"), "{}", text());
    send(JS_EVENT_BUTTON, BUTTON_DEADMAN, 0);
    wait_for("cmd=[0.0, 0.0, 0.0]");
    drop(pad);
    wait_for("gamepad gone");
    let status = interrupt(&mut leader);
    assert_eq!(status.code(), Some(0), "{}", text());
    println!("gamepad: drove at [0.5, 0.0, -0.6] with the dead-man held, zero when released");
}
