//! Key-press teleop, as an operator's terminal drives it (issue 7/7): `pacc-leader --teleop` with
//! a pseudo-terminal for its standard input. Keys act on press, without Enter and without echo;
//! after Ctrl-C (SIGINT) the leader exits 0 and the terminal's line mode and echo are back.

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

    let log = out.join("leader.log");
    let file = std::fs::File::create(&log).unwrap();
    let mut leader = std::process::Command::new(bin("pacc-leader"))
        .args([
            "--teleop",
            "--scenario",
            workspace()
                .join("deploy/scenarios/walk.toml")
                .to_str()
                .unwrap(),
            "--world",
            &format!("teleop-{}", std::process::id()),
            "--no-multicast",
        ])
        .stdin(std::process::Stdio::from(slave.try_clone().unwrap()))
        .stdout(file.try_clone().unwrap())
        .stderr(file)
        .spawn()
        .expect("pacc-leader");
    let text = || std::fs::read_to_string(&log).unwrap_or_default();
    let wait_for = |needle: &str| {
        let end = std::time::Instant::now() + Duration::from_secs(20);
        while !text().contains(needle) {
            assert!(
                std::time::Instant::now() < end,
                "no {needle:?} in:\n{}",
                text()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    };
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
    // SAFETY: kill(2) on the child this test started.
    unsafe { libc::kill(leader.id() as i32, libc::SIGINT) };
    let end = std::time::Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(s) = leader.try_wait().unwrap() {
            break s;
        }
        assert!(std::time::Instant::now() < end, "leader did not stop");
        std::thread::sleep(Duration::from_millis(20));
    };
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
