//! The systemd units in `deploy/systemd/` are well-formed INI with [Unit], [Service] and
//! [Install], start a real binary of this workspace with flags that binary has, restart on
//! failure, and take their paths from the shipped EnvironmentFile (`pacc.env`), which defines
//! every variable they use.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

type Ini = BTreeMap<String, Vec<(String, String)>>;

/// A minimal systemd-unit parser: sections, `Key=Value` lines, `#`/`;` comments. Refuses any
/// other line.
fn parse(path: &Path) -> Ini {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut ini = Ini::new();
    let mut section: Option<String> = None;
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        let at = || format!("{}:{}: {raw:?}", path.display(), n + 1);
        if line.is_empty() || line.starts_with('#') || line.starts_with(';') {
            continue;
        }
        assert!(!line.ends_with('\\'), "{}: no continuation lines", at());
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            assert!(!ini.contains_key(name), "{}: duplicate section", at());
            ini.insert(name.to_string(), Vec::new());
            section = Some(name.to_string());
            continue;
        }
        let (k, v) = line
            .split_once('=')
            .unwrap_or_else(|| panic!("{}: not Key=Value", at()));
        let k = k.trim();
        assert!(
            !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric()),
            "{}: bad key",
            at()
        );
        let s = section
            .clone()
            .unwrap_or_else(|| panic!("{}: outside a section", at()));
        ini.get_mut(&s)
            .unwrap()
            .push((k.to_string(), v.trim().to_string()));
    }
    ini
}

fn one<'a>(ini: &'a Ini, section: &str, key: &str, unit: &str) -> &'a str {
    let v: Vec<&String> = ini[section]
        .iter()
        .filter(|(k, _)| k == key)
        .map(|(_, v)| v)
        .collect();
    assert_eq!(v.len(), 1, "{unit}: [{section}] {key} once");
    v[0]
}

/// The long flags a binary accepts: its clap fields (`robot_id` -> `--robot-id`) in its
/// main.rs or a cli.rs beside it (router.rs for `pacc router`), plus the Zenoh flags every
/// binary flattens in.
fn flags_of(binary: &str) -> BTreeSet<String> {
    let root = repo();
    let mut sources = vec![root.join("runtime/src/net.rs")];
    let dir = match binary {
        "pacc" => {
            sources.push(root.join("deploy/src/router.rs"));
            None
        }
        "pacc-sim" => Some("sim-server/src"),
        "pacc-agent" => Some("agent/node/src"),
        "pacc-leader" => Some("leader/src"),
        other => panic!("{other} is not a binary of this workspace"),
    };
    if let Some(dir) = dir {
        sources.push(root.join(dir).join("main.rs"));
        sources.push(root.join(dir).join("cli.rs"));
    }
    let mut flags = BTreeSet::new();
    for src in sources.into_iter().filter(|s| s.exists()) {
        let text = std::fs::read_to_string(&src).unwrap();
        // A field right after an `#[arg(long ...)]` attribute is a long flag.
        let mut long = false;
        for line in text.lines() {
            let l = line.trim();
            if l.starts_with("#[arg(") {
                long = l.contains("long");
                continue;
            }
            if !long || l.starts_with("///") || l.starts_with("#[") {
                continue;
            }
            long = false;
            let field = l
                .strip_prefix("pub ")
                .unwrap_or(l)
                .split(':')
                .next()
                .unwrap();
            flags.insert(format!("--{}", field.trim().replace('_', "-")));
        }
    }
    flags
}

/// The [[bin]] names declared by the workspace's crates.
fn workspace_binaries() -> BTreeSet<String> {
    let mut bins = BTreeSet::new();
    for krate in ["deploy", "sim-server", "agent", "agent/node", "leader"] {
        let text = std::fs::read_to_string(repo().join(krate).join("Cargo.toml")).unwrap();
        let mut in_bin = false;
        for line in text.lines() {
            let l = line.trim();
            if l.starts_with('[') {
                in_bin = l == "[[bin]]";
            } else if in_bin {
                if let Some(v) = l.strip_prefix("name = ") {
                    bins.insert(v.trim_matches('"').to_string());
                }
            }
        }
    }
    bins
}

#[test]
fn units_are_well_formed_and_start_real_binaries() {
    let dir = repo().join("deploy/systemd");
    let env = std::fs::read_to_string(dir.join("pacc.env")).expect("deploy/systemd/pacc.env");
    let defined: BTreeSet<String> = env
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (k, _) = l
                .split_once('=')
                .unwrap_or_else(|| panic!("pacc.env: {l:?}"));
            k.to_string()
        })
        .collect();
    let bins = workspace_binaries();
    let expected = [
        ("pacc-router.service", "pacc"),
        ("pacc-sim.service", "pacc-sim"),
        ("pacc-agent@.service", "pacc-agent"),
        ("pacc-leader.service", "pacc-leader"),
    ];
    let mut units: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".service"))
        .collect();
    units.sort();
    let mut names: Vec<String> = expected.iter().map(|(u, _)| u.to_string()).collect();
    names.sort();
    assert_eq!(units, names);

    for (unit, binary) in expected {
        let ini = parse(&dir.join(unit));
        let sections: Vec<&String> = ini.keys().collect();
        assert_eq!(sections, ["Install", "Service", "Unit"], "{unit}");
        assert!(!one(&ini, "Unit", "Description", unit).is_empty());
        assert_eq!(
            one(&ini, "Service", "EnvironmentFile", unit),
            "/etc/pacc/pacc.env"
        );
        assert_eq!(one(&ini, "Service", "Restart", unit), "on-failure");
        assert_eq!(one(&ini, "Install", "WantedBy", unit), "multi-user.target");

        let exec = one(&ini, "Service", "ExecStart", unit);
        let words: Vec<&str> = exec.split_whitespace().collect();
        let program = Path::new(words[0]);
        assert!(
            program.is_absolute(),
            "{unit}: ExecStart needs an absolute path"
        );
        let name = program.file_name().unwrap().to_string_lossy();
        assert_eq!(name, binary, "{unit}");
        assert!(bins.contains(binary), "{binary} is not a [[bin]]: {bins:?}");
        let flags = flags_of(binary);
        for w in &words[1..] {
            if w.starts_with("--") {
                assert!(flags.contains(*w), "{unit}: {binary} has no flag {w}");
            }
            // Every variable comes from the EnvironmentFile.
            for var in w.split('$').skip(1) {
                let var = var.trim_start_matches('{');
                let var: String = var
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                assert!(defined.contains(&var), "{unit}: ${var} not in pacc.env");
            }
        }
        if binary == "pacc" {
            assert_eq!(words[1], "router", "{unit}: the router subcommand");
        }
        if unit == "pacc-agent@.service" {
            let at = words.iter().position(|w| *w == "--robot-id").unwrap();
            assert_eq!(words[at + 1], "%i", "the instance is the robot id");
        }
    }
}
