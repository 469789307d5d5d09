//! What a run starts, decided before anything starts: the binaries, each child's command line
//! and the Zenoh endpoints. Pure, so that it is checked without processes or a network.

use anyhow::{bail, Result};
use pacc_runtime::net::ZenohArgs;
use std::path::{Path, PathBuf};

/// The three process binaries of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Bins {
    /// `pacc-sim`.
    pub sim: PathBuf,
    /// `pacc-agent`.
    pub agent: PathBuf,
    /// `pacc-leader`.
    pub leader: PathBuf,
}

impl Bins {
    /// The binaries in `dir`; the error names the first one missing.
    pub fn find(dir: &Path) -> Result<Self> {
        Ok(Self {
            sim: find_bin(dir, "pacc-sim")?,
            agent: find_bin(dir, "pacc-agent")?,
            leader: find_bin(dir, "pacc-leader")?,
        })
    }
}

fn find_bin(dir: &Path, name: &str) -> Result<PathBuf> {
    let p = dir.join(name);
    if !p.exists() {
        bail!(
            "{} not found in {} (build the workspace first: cargo build --release --workspace)",
            name,
            dir.display()
        );
    }
    Ok(p)
}

/// One child process to start.
#[derive(Debug, Clone, PartialEq)]
pub struct ChildSpec {
    /// Name in logs and metrics: `sim`, `agent-<id>`, `leader`.
    pub name: String,
    /// The binary.
    pub bin: PathBuf,
    /// Its arguments.
    pub args: Vec<String>,
    /// Whether it reads this terminal (the teleoperated leader) instead of nothing.
    pub inherit_stdin: bool,
}

impl ChildSpec {
    /// Its log file, relative to the run's output folder.
    pub fn log(&self) -> String {
        format!("logs/{}.log", self.name)
    }
}

/// What every child's command line is built from.
#[derive(Debug, Clone)]
pub struct ChildPlan<'a> {
    /// The scenario file (absolute).
    pub scenario: &'a Path,
    /// The world name.
    pub world: &'a str,
    /// The robots' ids, in the scenario's order.
    pub robots: Vec<u16>,
    /// How the children join the Zenoh network.
    pub net: &'a ZenohArgs,
    /// Where the sim-server writes its snapshots (absolute).
    pub snapshots: &'a Path,
    /// Where the sim-server writes the states for a video (absolute).
    pub frames: &'a Path,
    /// The duration override, passed on to the sim-server.
    pub duration_s: Option<f64>,
    /// Whether the leader is driven from this terminal.
    pub teleop: bool,
    /// The gamepad that drives the leader, if one does.
    pub gamepad: Option<&'a Path>,
    /// Whether a remote operator drives the leader (`pacc-leader --remote`: Foxglove's Teleop
    /// panel through the launcher's bridge).
    pub remote: bool,
    /// Whether the sim-server paces a lockstep run to the wall clock (`pacc-sim --paced`).
    pub paced: bool,
}

impl ChildPlan<'_> {
    /// The children in start order: the sim-server first, one agent per robot, the leader.
    pub fn children(&self, bins: &Bins) -> Vec<ChildSpec> {
        let mut sim_extra = vec![
            "--snapshots".to_string(),
            self.snapshots.display().to_string(),
            "--frames".to_string(),
            self.frames.display().to_string(),
        ];
        if let Some(d) = self.duration_s {
            sim_extra.extend(["--duration-s".to_string(), d.to_string()]);
        }
        if self.paced {
            sim_extra.push("--paced".to_string());
        }
        let mut out = vec![self.child("sim", &bins.sim, &sim_extra, false)];
        for id in &self.robots {
            let extra = ["--robot-id".to_string(), id.to_string()];
            out.push(self.child(&format!("agent-{id}"), &bins.agent, &extra, false));
        }
        let mut leader_extra: Vec<String> = if self.teleop {
            vec!["--teleop".into()]
        } else {
            vec![]
        };
        if let Some(pad) = self.gamepad {
            leader_extra.extend(["--gamepad".into(), pad.display().to_string()]);
        }
        if self.remote {
            leader_extra.push("--remote".into());
        }
        out.push(self.child("leader", &bins.leader, &leader_extra, self.teleop));
        out
    }

    fn child(&self, name: &str, bin: &Path, extra: &[String], inherit_stdin: bool) -> ChildSpec {
        let mut args = vec![
            "--scenario".to_string(),
            self.scenario.display().to_string(),
            "--world".to_string(),
            self.world.to_string(),
        ];
        args.extend_from_slice(extra);
        args.extend(self.net.to_flags());
        ChildSpec {
            name: name.to_string(),
            bin: bin.to_path_buf(),
            args,
            inherit_stdin,
        }
    }
}

/// The launcher's own session on loopback: a peer listening on `port`, multicast off.
pub fn launcher_listens_on(port: u16) -> ZenohArgs {
    ZenohArgs {
        mode: Some("peer".into()),
        listen: vec![format!("tcp/127.0.0.1:{port}")],
        no_multicast: true,
        ..Default::default()
    }
}

/// A child's session on loopback: a peer connecting to the launcher's `port`, listening on a
/// port of its own and finding the other peers by gossip, multicast off.
pub fn child_connects_to(port: u16) -> ZenohArgs {
    ZenohArgs {
        mode: Some("peer".into()),
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        listen: vec!["tcp/127.0.0.1:0".into()],
        no_multicast: true,
        ..Default::default()
    }
}

/// A child's session from a configuration file shared by every process.
pub fn from_config_file(file: PathBuf) -> ZenohArgs {
    ZenohArgs {
        zenoh_config: Some(file),
        ..Default::default()
    }
}

/// A world name for a run of scenario `name`: the name's safe characters, then the process id,
/// the clock's nanoseconds and a counter, so that concurrent runs do not share keys.
pub fn default_world(name: &str) -> String {
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .take(36)
        .collect();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    // Runs side by side in one process (`pacc sweep --jobs`) get distinct names even if they
    // start within the same nanosecond.
    static RUNS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let run = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    format!("{clean}-{}-{nanos}-{run}", std::process::id())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bins() -> Bins {
        Bins {
            sim: "/b/pacc-sim".into(),
            agent: "/b/pacc-agent".into(),
            leader: "/b/pacc-leader".into(),
        }
    }

    fn plan<'a>(net: &'a ZenohArgs, teleop: bool, duration_s: Option<f64>) -> ChildPlan<'a> {
        ChildPlan {
            scenario: Path::new("/s/team.toml"),
            world: "team-1",
            robots: vec![0, 2],
            net,
            snapshots: Path::new("/o/snapshots.json"),
            frames: Path::new("/o/frames.json"),
            duration_s,
            teleop,
            gamepad: None,
            remote: false,
            paced: false,
        }
    }

    fn flag<'a>(args: &'a [String], name: &str) -> Option<&'a str> {
        let i = args.iter().position(|a| a == name)?;
        args.get(i + 1).map(String::as_str)
    }

    #[test]
    fn every_child_gets_the_scenario_world_and_network_and_its_own_flags() {
        let net = child_connects_to(7447);
        let kids = plan(&net, false, Some(3.5)).children(&bins());
        let names: Vec<&str> = kids.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["sim", "agent-0", "agent-2", "leader"]);
        for c in &kids {
            assert_eq!(flag(&c.args, "--scenario"), Some("/s/team.toml"), "{c:?}");
            assert_eq!(flag(&c.args, "--world"), Some("team-1"), "{c:?}");
            assert_eq!(flag(&c.args, "--connect"), Some("tcp/127.0.0.1:7447"));
            assert!(c.args.ends_with(&net.to_flags()), "{c:?}");
            assert!(!c.inherit_stdin);
            assert_eq!(c.log(), format!("logs/{}.log", c.name));
        }
        assert_eq!(kids[0].bin, bins().sim);
        assert_eq!(
            flag(&kids[0].args, "--snapshots"),
            Some("/o/snapshots.json")
        );
        assert_eq!(flag(&kids[0].args, "--frames"), Some("/o/frames.json"));
        assert_eq!(flag(&kids[0].args, "--duration-s"), Some("3.5"));
        assert_eq!(flag(&kids[2].args, "--robot-id"), Some("2"));
        assert_eq!(kids[2].bin, bins().agent);
        assert!(kids.iter().all(|c| !c.args.contains(&"--teleop".into())));
    }

    #[test]
    fn only_a_teleoperated_leader_reads_the_terminal() {
        let net = ZenohArgs::default();
        let kids = plan(&net, true, None).children(&bins());
        let leader = kids.last().unwrap();
        assert!(leader.inherit_stdin && leader.args.contains(&"--teleop".into()));
        assert!(kids[..kids.len() - 1].iter().all(|c| !c.inherit_stdin));
        assert_eq!(flag(&kids[0].args, "--duration-s"), None);
    }

    #[test]
    fn a_gamepad_goes_to_the_leader_only() {
        let net = ZenohArgs::default();
        let mut p = plan(&net, false, None);
        p.gamepad = Some(Path::new("/dev/input/js0"));
        let kids = p.children(&bins());
        let leader = kids.last().unwrap();
        assert_eq!(flag(&leader.args, "--gamepad"), Some("/dev/input/js0"));
        assert!(!leader.inherit_stdin);
        assert!(kids[..kids.len() - 1]
            .iter()
            .all(|c| flag(&c.args, "--gamepad").is_none()));
    }

    #[test]
    fn a_paced_run_paces_the_sim_server_only() {
        let net = ZenohArgs::default();
        let mut p = plan(&net, false, None);
        assert!(p
            .children(&bins())
            .iter()
            .all(|c| !c.args.contains(&"--paced".into())));
        p.paced = true;
        let kids = p.children(&bins());
        assert!(kids[0].args.contains(&"--paced".into()), "{:?}", kids[0]);
        assert!(kids[1..]
            .iter()
            .all(|c| !c.args.contains(&"--paced".into())));
    }

    #[test]
    fn a_remote_operator_goes_to_the_leader_only() {
        let net = ZenohArgs::default();
        let mut p = plan(&net, false, None);
        p.remote = true;
        let kids = p.children(&bins());
        let leader = kids.last().unwrap();
        assert!(leader.args.contains(&"--remote".into()), "{leader:?}");
        assert!(
            !leader.inherit_stdin,
            "the remote operator is not this terminal"
        );
        assert!(kids[..kids.len() - 1]
            .iter()
            .all(|c| !c.args.contains(&"--remote".into())));
        let kids = plan(&net, false, None).children(&bins());
        assert!(!kids.last().unwrap().args.contains(&"--remote".into()));
    }

    #[test]
    fn the_children_connect_to_the_port_the_launcher_listens_on() {
        let l = launcher_listens_on(7000);
        let c = child_connects_to(7000);
        assert_eq!(l.listen, c.connect);
        assert!(l.connect.is_empty() && l.no_multicast && c.no_multicast);
        assert_eq!(c.listen, ["tcp/127.0.0.1:0"]);
        let f = from_config_file("/z/peer.json5".into());
        assert_eq!(f.to_flags(), ["--zenoh-config", "/z/peer.json5"]);
    }

    #[test]
    fn a_missing_binary_is_named() {
        let dir = std::env::temp_dir().join(format!("pacc-bins-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("pacc-sim"), "").unwrap();
        let e = Bins::find(&dir).unwrap_err().to_string();
        assert!(e.starts_with("pacc-agent not found in"), "{e}");
        std::fs::write(dir.join("pacc-agent"), "").unwrap();
        std::fs::write(dir.join("pacc-leader"), "").unwrap();
        assert_eq!(Bins::find(&dir).unwrap().leader, dir.join("pacc-leader"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn world_names_are_safe_and_distinct() {
        let (a, b) = (
            default_world("rr rigid/flat"),
            default_world("rr rigid/flat"),
        );
        assert!(a.starts_with("rr_rigid_flat-"), "{a}");
        assert_ne!(a, b);
    }
}
