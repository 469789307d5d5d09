//! Helpers for the multi-process integration tests in `tests/tests/`: find the release
//! binaries, run `pacc run` into a temporary folder, read `metrics.json`.

pub mod wait;

use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace")
        .to_path_buf()
}

/// The folder of the binaries built with the test's profile (`target/<profile>`), found from the
/// test executable's own path (`target/<profile>/deps/<test>`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test exe");
    exe.parent()
        .and_then(Path::parent)
        .expect("target/<profile>")
        .to_path_buf()
}

/// Path of a workspace binary; panics with the build command if it is missing.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    assert!(
        p.exists(),
        "{} missing: build the binaries first (cargo build --release --workspace --bins)",
        p.display()
    );
    p
}

/// A fresh output folder under `target/test-runs/<name>`.
pub fn out_dir(name: &str) -> PathBuf {
    let d = bin_dir().join("test-runs").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("out dir");
    d
}

/// Outcome of one `pacc run`.
pub struct RunOutcome {
    /// Exit status code of the launcher.
    pub code: Option<i32>,
    /// Its stderr.
    pub stderr: String,
    /// metrics.json, if written.
    pub metrics: Option<Value>,
    /// The output folder.
    pub out: PathBuf,
}

/// Runs `pacc run <scenario> --out <out> <extra…>` and reads the metrics.
pub fn pacc_run(scenario: &Path, out: &Path, extra: &[&str]) -> Result<RunOutcome> {
    let output = Command::new(bin("pacc"))
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .context("running pacc")?;
    let metrics = std::fs::read_to_string(out.join("metrics.json"))
        .ok()
        .map(|t| serde_json::from_str(&t))
        .transpose()?;
    Ok(RunOutcome {
        code: output.status.code(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
        metrics,
        out: out.to_path_buf(),
    })
}

/// Runs the shipped scenario `deploy/scenarios/<file>` into `out_dir(name)` with `extra` flags,
/// one run at a time per test binary (the runs would otherwise compete for the two cores), and
/// asserts that it exited 0 and completed. Returns the metrics and the output folder.
pub fn run_shipped(file: &str, name: &str, extra: &[&str]) -> (Value, PathBuf) {
    run_scenario(
        &workspace().join("deploy/scenarios").join(file),
        name,
        extra,
    )
}

/// [`run_shipped`] for a scenario file anywhere (e.g. a shipped one with a setting changed).
pub fn run_scenario(scenario: &Path, name: &str, extra: &[&str]) -> (Value, PathBuf) {
    static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let file = scenario.display();
    let out = out_dir(name);
    let r = pacc_run(scenario, &out, extra).expect("pacc run");
    assert_eq!(
        r.code,
        Some(0),
        "{file} failed: {}\nsim log:\n{}\nagent-0 log:\n{}",
        r.stderr,
        log(&out, "sim"),
        log(&out, "agent-0")
    );
    let m = r.metrics.expect("metrics");
    assert_eq!(m["completed"], true, "{m}");
    (m, out)
}

/// One robot's entry of a carrying run: it did not fall, kept its ZMP inside the support
/// polygon on ≥ 99 % of ticks, missed no tick and had no MPC failure.
pub fn assert_carried_cleanly(r: &Value) {
    let id = &r["id"];
    assert_eq!(r["fell"], false, "robot {id} fell: {r}");
    assert!(
        num(r, "zmp_inside_fraction") >= 0.99,
        "robot {id} ZMP inside {}",
        num(r, "zmp_inside_fraction")
    );
    assert_eq!(r["missed_ticks"], 0, "{r}");
    assert_eq!(r["mpc_failures"], 0, "{r}");
}

/// The number `key` of a metrics entry; panics naming the key when it is missing.
pub fn num(r: &Value, key: &str) -> f64 {
    r[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {r}"))
}

/// One row of a CSV written by `pacc run`, by column name.
pub type CsvRow = std::collections::HashMap<String, String>;

/// The rows of the CSV `name` in the run folder `out`.
pub fn read_csv(out: &Path, name: &str) -> Vec<CsvRow> {
    let text = std::fs::read_to_string(out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(String::from)
        .collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

/// The Zenoh keys robot `id`'s agent subscribes to, from the line it logs at start-up.
pub fn agent_subscriptions(out: &Path, id: u16) -> Vec<String> {
    let text = log(out, &format!("agent-{id}"));
    let line = text
        .lines()
        .find(|l| l.contains("subscriptions:"))
        .unwrap_or_else(|| panic!("no subscription line in agent-{id} log"));
    line.split("subscriptions:")
        .nth(1)
        .unwrap_or_default()
        .split_whitespace()
        .filter(|k| k.starts_with("pacc/"))
        .map(str::to_string)
        .collect()
}

/// The per-robot entries of a metrics document.
pub fn robots(metrics: &Value) -> Result<Vec<Value>> {
    match metrics.get("robots").and_then(Value::as_array) {
        Some(r) => Ok(r.clone()),
        None => bail!("metrics has no robots[]: {metrics}"),
    }
}

/// A log file of a run, for assertion messages.
pub fn log(out: &Path, name: &str) -> String {
    std::fs::read_to_string(out.join("logs").join(format!("{name}.log"))).unwrap_or_default()
}

/// A child process started by a test, with its stdout and stderr in a log file. Dropping it
/// kills it (SIGKILL) and reaps it, so a failing test leaves no process behind.
pub struct Proc {
    /// Name used in messages and for the log file.
    pub name: String,
    /// The log file (stdout and stderr).
    pub log: PathBuf,
    child: std::process::Child,
    status: Option<std::process::ExitStatus>,
}

impl Proc {
    /// Starts `program args…` with output to `<log_dir>/<name>.log`; inside network namespace
    /// `netns` when given (`ip netns exec` execs the program, so the pid is the program's).
    pub fn spawn(
        name: &str,
        program: &Path,
        args: &[String],
        netns: Option<&str>,
        log_dir: &Path,
    ) -> Result<Self> {
        std::fs::create_dir_all(log_dir)?;
        let log = log_dir.join(format!("{name}.log"));
        let file = std::fs::File::create(&log).with_context(|| format!("{}", log.display()))?;
        let mut cmd = match netns {
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(program);
                c
            }
            None => Command::new(program),
        };
        let child = cmd
            .args(args)
            .stdin(std::process::Stdio::null())
            .stdout(file.try_clone()?)
            .stderr(file)
            .spawn()
            .with_context(|| format!("starting {}", program.display()))?;
        Ok(Self {
            name: name.to_string(),
            log,
            child,
            status: None,
        })
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Whether it is still running.
    pub fn running(&mut self) -> bool {
        if self.status.is_none() {
            if let Ok(Some(s)) = self.child.try_wait() {
                self.status = Some(s);
            }
        }
        self.status.is_none()
    }

    /// Its exit code once it has exited (None: still running, or killed by a signal).
    pub fn exit_code(&mut self) -> Option<i32> {
        self.running();
        self.status.and_then(|s| s.code())
    }

    /// SIGKILL, then reap.
    pub fn kill(&mut self) {
        if self.running() {
            let _ = self.child.kill();
            if let Ok(s) = self.child.wait() {
                self.status = Some(s);
            }
        }
    }

    /// SIGTERM (a clean stop: the binaries flush their logs and exit).
    pub fn terminate(&mut self) {
        if self.running() {
            let _ = Command::new("kill")
                .args(["-TERM", &self.pid().to_string()])
                .status();
        }
    }

    /// Waits up to `timeout` for it to exit; returns whether it did.
    pub fn wait_exit(&mut self, timeout: std::time::Duration) -> bool {
        let end = std::time::Instant::now() + timeout;
        while self.running() {
            if std::time::Instant::now() > end {
                return false;
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        true
    }

    /// The log so far.
    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// The log's lines containing `needle`.
    pub fn log_lines(&self, needle: &str) -> Vec<String> {
        self.log_text()
            .lines()
            .filter(|l| l.contains(needle))
            .map(str::to_string)
            .collect()
    }

    /// Waits up to `timeout` for a log line containing `needle`; returns it.
    pub fn wait_for_log(&self, needle: &str, timeout: std::time::Duration) -> Option<String> {
        let end = std::time::Instant::now() + timeout;
        loop {
            if let Some(l) = self.log_lines(needle).into_iter().next() {
                return Some(l);
            }
            if std::time::Instant::now() > end {
                return None;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

/// The children of process `pid` (every thread's), from /proc.
pub fn children(pid: u32) -> Vec<u32> {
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
pub fn pid_running(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the command name in parentheses.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|state| state != "Z" && state != "X"),
        Err(_) => false,
    }
}

/// The value of a `key=value` field in a log line (tracing's format), as text.
pub fn field<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!(" {key}=");
    let start = line.find(&pat)? + pat.len();
    let rest = &line[start..];
    Some(rest.split_whitespace().next().unwrap_or(""))
}

/// A numeric `key=value` field of a log line.
pub fn field_f64(line: &str, key: &str) -> Option<f64> {
    field(line, key)?.trim_matches('"').parse().ok()
}

/// A free TCP port on loopback (bound then released).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

/// Writes the Zenoh configuration of the fault tests: explicit TCP endpoints only (multicast and
/// gossip scouting off), fast reconnection to the configured endpoints (100 ms, backing off to
/// 500 ms) so that a restarted sim-server is found again quickly, and Zenoh's default 10 s lease
/// (4 keep-alives per lease), which a 2 s link cut stays well inside.
pub fn write_zenoh_config(dir: &Path) -> PathBuf {
    let path = dir.join("zenoh.json5");
    std::fs::write(
        &path,
        r#"{
  scouting: { multicast: { enabled: false }, gossip: { enabled: false } },
  connect: { retry: { period_init_ms: 100, period_max_ms: 500, period_increase_factor: 2 } },
  transport: { link: { tx: { lease: 10000, keep_alive: 4 } } },
}
"#,
    )
    .expect("writing the zenoh config");
    path
}

/// Whether network namespaces can be made here (root and a working `ip netns`); the reason
/// when not.
pub fn netns_unavailable() -> Option<String> {
    let uid = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .and_then(|l| l.split_whitespace().nth(1).map(str::to_string))
        })
        .unwrap_or_default();
    if uid != "0" {
        return Some(format!("not root (uid {uid:?})"));
    }
    let probe = format!("pacc-probe-{}", std::process::id());
    let ok = Command::new("ip")
        .args(["netns", "add", &probe])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    let _ = Command::new("ip").args(["netns", "del", &probe]).output();
    (!ok).then(|| "`ip netns add` does not work here".to_string())
}

fn ip(args: &[&str]) -> Result<()> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .context("running ip")?;
    if !out.status.success() {
        bail!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(())
}

/// A small "multi-host" network made of network namespaces: one hub namespace (sim-server,
/// leader) and one namespace per agent, each agent joined to the hub by its own veth pair on
/// subnet `10.77.<i+1>.0/24` (hub side `.1`, agent side `.2`). Addresses exist only inside the
/// namespaces. Dropping it deletes the namespaces (and with them the veth pairs).
pub struct NetLab {
    /// The hub namespace.
    pub hub: String,
    /// One namespace per agent.
    pub agents: Vec<String>,
    /// The agent-side veth of each agent.
    pub agent_links: Vec<String>,
}

impl NetLab {
    /// Creates the namespaces and links; `tag` (a short word) keeps concurrent labs apart.
    pub fn new(tag: &str, n_agents: usize) -> Result<Self> {
        Self::clean_stale();
        let pid = std::process::id();
        let mut lab = Self {
            hub: format!("pacc-t-{pid}-{tag}-hub"),
            agents: Vec::new(),
            agent_links: Vec::new(),
        };
        ip(&["netns", "add", &lab.hub])?;
        ip(&["-n", &lab.hub, "link", "set", "lo", "up"])?;
        for i in 0..n_agents {
            let ns = format!("pacc-t-{pid}-{tag}-a{i}");
            ip(&["netns", "add", &ns])?;
            lab.agents.push(ns.clone());
            ip(&["-n", &ns, "link", "set", "lo", "up"])?;
            // Interface names: at most 15 characters, unique while being created.
            let short = format!("{}{}", &tag[..tag.len().min(2)], pid % 100_000);
            let (hub_if, agent_if) = (format!("h{short}x{i}"), format!("a{short}x{i}"));
            ip(&[
                "-n", &lab.hub, "link", "add", &hub_if, "type", "veth", "peer", "name", &agent_if,
                "netns", &ns,
            ])?;
            ip(&[
                "-n",
                &lab.hub,
                "addr",
                "add",
                &format!("10.77.{}.1/24", i + 1),
                "dev",
                &hub_if,
            ])?;
            ip(&["-n", &lab.hub, "link", "set", &hub_if, "up"])?;
            ip(&[
                "-n",
                &ns,
                "addr",
                "add",
                &format!("10.77.{}.2/24", i + 1),
                "dev",
                &agent_if,
            ])?;
            ip(&["-n", &ns, "link", "set", &agent_if, "up"])?;
            lab.agent_links.push(agent_if);
        }
        Ok(lab)
    }

    /// The hub's address as seen from agent `i`.
    pub fn hub_addr(&self, i: usize) -> String {
        format!("10.77.{}.1", i + 1)
    }

    /// Puts agent `i`'s link down (`up = false`) or up again.
    pub fn set_agent_link(&self, i: usize, up: bool) -> Result<()> {
        ip(&[
            "-n",
            &self.agents[i],
            "link",
            "set",
            &self.agent_links[i],
            if up { "up" } else { "down" },
        ])
    }

    /// Deletes namespaces left by earlier test processes that were killed before cleaning up.
    fn clean_stale() {
        let Ok(out) = Command::new("ip").args(["netns", "list"]).output() else {
            return;
        };
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let name = line.split_whitespace().next().unwrap_or("");
            let Some(rest) = name.strip_prefix("pacc-t-") else {
                continue;
            };
            let pid = rest.split('-').next().unwrap_or("");
            if !pid.is_empty() && !Path::new("/proc").join(pid).exists() {
                let _ = Command::new("ip").args(["netns", "del", name]).output();
            }
        }
    }
}

impl Drop for NetLab {
    fn drop(&mut self) {
        for ns in self.agents.iter().chain(std::iter::once(&self.hub)) {
            let _ = Command::new("ip").args(["netns", "del", ns]).output();
        }
    }
}
