//! Every Zenoh config shipped in `deploy/zenoh/` parses with zenoh 1.10's own loader
//! (`zenoh::Config::from_file`) and holds the values its layout needs: mode, endpoints,
//! multicast scouting off, TLS files and mutual TLS for the TLS variants, the ACL's shape. A
//! file added to the folder without expectations here fails the test. The loopback and
//! multi-host peer layouts are also opened for real on 127.0.0.1 (endpoints overridden) and
//! must carry a sample between two peers that only know the listening one.
//!
//! Timing: the waits end on a delivered sample or on the peers' link; their bound
//! (`common::HANG`) only stops a hung test.

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use std::time::Duration;
use zenoh::Wait;

mod common;
use common::{free_port, sample_flows, HANG};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("zenoh")
}

fn load(name: &str) -> zenoh::Config {
    let path = dir().join(name);
    zenoh::Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The value at `key` (a `/` path), as JSON.
fn get(c: &zenoh::Config, key: &str) -> Value {
    let s = c
        .get_json(key)
        .unwrap_or_else(|e| panic!("reading {key}: {e}"));
    serde_json::from_str(&s).unwrap_or_else(|e| panic!("{key} = {s}: {e}"))
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .unwrap_or_else(|| panic!("not a list: {v}"))
        .iter()
        .map(|s| s.as_str().expect("a string").to_string())
        .collect()
}

/// What one shipped file must hold.
struct Expect {
    mode: &'static str,
    listen: &'static [&'static str],
    connect: &'static [&'static str],
    /// Certificate and key of the listening side, of the connecting side.
    tls_listen: Option<(&'static str, &'static str)>,
    tls_connect: Option<(&'static str, &'static str)>,
    acl: bool,
}

const CA: &str = "/etc/pacc/certs/ca.pem";
const SELF: (&str, &str) = ("/etc/pacc/certs/self.pem", "/etc/pacc/certs/self-key.pem");
const ROUTER: (&str, &str) = (
    "/etc/pacc/certs/router.pem",
    "/etc/pacc/certs/router-key.pem",
);
const SIM: (&str, &str) = ("/etc/pacc/certs/sim.pem", "/etc/pacc/certs/sim-key.pem");

fn expectations() -> BTreeMap<&'static str, Expect> {
    let e = |mode, listen, connect| Expect {
        mode,
        listen,
        connect,
        tls_listen: None,
        tls_connect: None,
        acl: false,
    };
    let mut m = BTreeMap::new();
    m.insert(
        "peer-loopback.json5",
        e("peer", &["tcp/127.0.0.1:0"], &["tcp/127.0.0.1:7447"]),
    );
    m.insert("router.json5", e("router", &["tcp/0.0.0.0:7447"], &[]));
    m.insert("client.json5", e("client", &[], &["tcp/host-a:7447"]));
    m.insert(
        "client-usrpwd.json5",
        e("client", &[], &["tcp/host-a:7447"]),
    );
    m.insert("multihost-sim.json5", e("peer", &["tcp/0.0.0.0:7447"], &[]));
    m.insert(
        "multihost-peer.json5",
        e("peer", &["tcp/0.0.0.0:0"], &["tcp/host-a:7447"]),
    );
    m.insert(
        "router-tls.json5",
        Expect {
            tls_listen: Some(ROUTER),
            ..e("router", &["tls/0.0.0.0:7447"], &[])
        },
    );
    m.insert(
        "client-tls.json5",
        Expect {
            tls_connect: Some(SELF),
            ..e("client", &[], &["tls/host-a:7447"])
        },
    );
    m.insert(
        "multihost-sim-tls.json5",
        Expect {
            tls_listen: Some(SIM),
            tls_connect: Some(SIM),
            ..e("peer", &["tls/0.0.0.0:7447"], &[])
        },
    );
    m.insert(
        "multihost-peer-tls.json5",
        Expect {
            tls_listen: Some(SELF),
            tls_connect: Some(SELF),
            ..e("peer", &["tls/0.0.0.0:0"], &["tls/host-a:7447"])
        },
    );
    m.insert(
        "acl-router.json5",
        Expect {
            acl: true,
            ..e("router", &["tcp/0.0.0.0:7447"], &[])
        },
    );
    m.insert(
        "acl-router-tls.json5",
        Expect {
            acl: true,
            tls_listen: Some(ROUTER),
            ..e("router", &["tls/0.0.0.0:7447"], &[])
        },
    );
    m
}

#[test]
fn every_shipped_config_parses_and_holds_its_values() {
    let expect = expectations();
    let mut files: Vec<String> = std::fs::read_dir(dir())
        .expect("deploy/zenoh/")
        .map(|e| {
            e.expect("dir entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    files.sort();
    let listed: Vec<&str> = expect.keys().copied().collect();
    assert_eq!(
        files, listed,
        "deploy/zenoh/ and the expectations of this test differ"
    );

    for (name, x) in &expect {
        let c = load(name);
        let ctx = |what: &str| format!("{name}: {what}");
        assert_eq!(get(&c, "mode"), Value::from(x.mode), "{}", ctx("mode"));
        assert_eq!(
            strings(&get(&c, "listen/endpoints")),
            x.listen,
            "{}",
            ctx("listen/endpoints")
        );
        assert_eq!(
            strings(&get(&c, "connect/endpoints")),
            x.connect,
            "{}",
            ctx("connect/endpoints")
        );
        // No shipped layout relies on multicast: it is off everywhere.
        assert_eq!(
            get(&c, "scouting/multicast/enabled"),
            Value::Bool(false),
            "{}",
            ctx("multicast scouting")
        );
        if x.mode == "peer" {
            assert_eq!(
                get(&c, "scouting/gossip/enabled"),
                Value::Bool(true),
                "{}",
                ctx("peers find each other by gossip")
            );
        }
        let tls = x.tls_listen.is_some() || x.tls_connect.is_some();
        let endpoints: Vec<&str> = x.listen.iter().chain(x.connect).copied().collect();
        for ep in &endpoints {
            let proto = if tls { "tls/" } else { "tcp/" };
            assert!(ep.starts_with(proto), "{}", ctx(&format!("endpoint {ep}")));
        }
        let t = "transport/link/tls";
        if tls {
            assert_eq!(
                strings(&get(&c, "transport/link/protocols")),
                ["tls"],
                "{}",
                ctx("TLS only")
            );
            assert_eq!(
                get(&c, &format!("{t}/root_ca_certificate")),
                Value::from(CA),
                "{}",
                ctx("CA")
            );
            assert_eq!(
                get(&c, &format!("{t}/enable_mtls")),
                Value::Bool(true),
                "{}",
                ctx("mutual TLS")
            );
        } else {
            assert_eq!(
                get(&c, &format!("{t}/root_ca_certificate")),
                Value::Null,
                "{}",
                ctx("no TLS files in a TCP config")
            );
        }
        let pair = |side: &str| {
            let cert = get(&c, &format!("{t}/{side}_certificate"));
            let key = get(&c, &format!("{t}/{side}_private_key"));
            match (cert, key) {
                (Value::Null, Value::Null) => None,
                (Value::String(a), Value::String(b)) => Some((a, b)),
                other => panic!("{}", ctx(&format!("{side} certificate/key: {other:?}"))),
            }
        };
        let owned = |p: Option<(&str, &str)>| p.map(|(a, b)| (a.to_string(), b.to_string()));
        assert_eq!(
            pair("listen"),
            owned(x.tls_listen),
            "{}",
            ctx("listen cert")
        );
        assert_eq!(
            pair("connect"),
            owned(x.tls_connect),
            "{}",
            ctx("connect cert")
        );
        if x.tls_connect.is_some() {
            assert_eq!(
                get(&c, &format!("{t}/verify_name_on_connect")),
                Value::Bool(true),
                "{}",
                ctx("server names are verified")
            );
        }
        assert_eq!(
            get(&c, "access_control/enabled"),
            Value::Bool(x.acl),
            "{}",
            ctx("access control")
        );
    }

    // Authentication of the usrpwd pair.
    let acl = load("acl-router.json5");
    assert_eq!(
        get(&acl, "transport/auth/usrpwd/dictionary_file"),
        Value::from("/etc/pacc/credentials.txt")
    );
    let client = load("client-usrpwd.json5");
    assert_eq!(
        get(&client, "transport/auth/usrpwd/user"),
        Value::from("agent-1")
    );
}

/// The rules of an ACL file by id, the subject property each subject uses, its policies.
struct Acl {
    rules: BTreeMap<String, Value>,
    subjects: BTreeMap<String, (String, Vec<String>)>,
    policies: Vec<(Vec<String>, Vec<String>)>,
}

fn acl(name: &str) -> Acl {
    let c = load(name);
    assert_eq!(
        get(&c, "access_control/default_permission"),
        Value::from("deny"),
        "{name}"
    );
    let rules = get(&c, "access_control/rules")
        .as_array()
        .expect("rules")
        .iter()
        .map(|r| (r["id"].as_str().expect("rule id").to_string(), r.clone()))
        .collect();
    let subjects = get(&c, "access_control/subjects")
        .as_array()
        .expect("subjects")
        .iter()
        .map(|s| {
            let id = s["id"].as_str().expect("subject id").to_string();
            let props: Vec<(&String, &Value)> = s
                .as_object()
                .expect("subject")
                .iter()
                .filter(|(k, v)| k.as_str() != "id" && !v.is_null())
                .collect();
            assert_eq!(props.len(), 1, "{name}: subject {id}: {props:?}");
            (id, (props[0].0.clone(), strings(props[0].1)))
        })
        .collect();
    let policies = get(&c, "access_control/policies")
        .as_array()
        .expect("policies")
        .iter()
        .map(|p| (strings(&p["rules"]), strings(&p["subjects"])))
        .collect();
    Acl {
        rules,
        subjects,
        policies,
    }
}

#[test]
fn acl_files_hold_one_policy_that_confines_each_agent_to_its_robot() {
    let usr = acl("acl-router.json5");
    let tls = acl("acl-router-tls.json5");
    assert_eq!(
        usr.rules, tls.rules,
        "acl-router.json5 and acl-router-tls.json5 must hold the same rules"
    );
    assert_eq!(usr.policies, tls.policies, "same policies in both files");
    for (a, prop) in [(&usr, "usernames"), (&tls, "cert_common_names")] {
        let ids: BTreeSet<&String> = a.subjects.keys().collect();
        for (id, (p, names)) in &a.subjects {
            assert_eq!(p, prop, "subject {id}");
            assert_eq!(names, std::slice::from_ref(id), "subject {id} names itself");
        }
        for (rules, subjects) in &a.policies {
            for r in rules {
                assert!(a.rules.contains_key(r), "policy names unknown rule {r}");
            }
            for s in subjects {
                assert!(ids.contains(s), "policy names unknown subject {s}");
            }
        }
    }

    // Agent N: allowed puts and subscriptions name robot N only; the one shared rule only lets
    // it see subscriber declarations (egress), never data.
    let mut agents = 0;
    for (rules, subjects) in &usr.policies {
        let [subject] = subjects.as_slice() else {
            panic!("one subject per policy: {subjects:?}")
        };
        let Some(n) = subject.strip_prefix("agent-") else {
            continue;
        };
        agents += 1;
        for r in rules {
            let rule = &usr.rules[r];
            assert_eq!(rule["permission"], "allow", "{r}");
            let keys = strings(&rule["key_exprs"]);
            let messages = strings(&rule["messages"]);
            let flows = strings(&rule["flows"]);
            if r == "see-subscribers" {
                assert_eq!(messages, ["declare_subscriber"]);
                assert_eq!(flows, ["egress"]);
                continue;
            }
            for k in &keys {
                let own = k.starts_with(&format!("pacc/*/robot/{n}/"))
                    || k == &format!("pacc/*/alive/agent/{n}");
                assert!(own, "agent-{n}'s rule {r} names {k}");
            }
            let writes = messages.iter().any(|m| m == "put" || m == "delete");
            if writes && flows.iter().any(|f| f == "ingress") {
                for k in &keys {
                    let ch = k.rsplit('/').next().unwrap_or_default();
                    assert!(
                        ["command", "telemetry", "report"].contains(&ch),
                        "agent-{n} may publish {k}"
                    );
                }
            }
        }
    }
    assert!(agents >= 3, "at least three agents (teams of three)");

    // The recorder watches; the one key it may write is the operator's command (the launcher's
    // Foxglove Teleop bridge), which the leader may subscribe to and receive.
    let operator = "pacc/*/operator/cmd_vel";
    let policy = |who: &str| -> Vec<&Value> {
        let (rules, _) = usr
            .policies
            .iter()
            .find(|(_, s)| s == &[who.to_string()])
            .unwrap_or_else(|| panic!("no policy of {who}"));
        rules.iter().map(|r| &usr.rules[r]).collect()
    };
    let allows = |rule: &Value, message: &str, flow: &str| {
        strings(&rule["messages"]).iter().any(|m| m == message)
            && strings(&rule["flows"]).iter().any(|f| f == flow)
    };
    let recorder_writes: Vec<String> = policy("recorder")
        .into_iter()
        .filter(|r| allows(r, "put", "ingress") || allows(r, "delete", "ingress"))
        .flat_map(|r| strings(&r["key_exprs"]))
        .collect();
    assert_eq!(recorder_writes, [operator], "what the recorder may write");
    for message in ["declare_subscriber", "put"] {
        let flow = if message == "put" {
            "egress"
        } else {
            "ingress"
        };
        assert!(
            policy("leader").iter().any(|r| allows(r, message, flow)
                && strings(&r["key_exprs"]).iter().any(|k| k == operator)),
            "the leader's {message} ({flow}) of {operator}"
        );
    }
}

fn set(c: &mut zenoh::Config, key: &str, value: &str) {
    c.insert_json5(key, value)
        .unwrap_or_else(|e| panic!("{key} = {value}: {e}"));
}

/// Opens `hub` and two peers of `member`, all on 127.0.0.1 (the hub on `port`), and checks
/// that a sample published by one peer reaches the other within 2 s: they must have found each
/// other through the hub's gossip. With `tls`, the certificates folder of gen-certs.sh: the
/// links are TLS, the hub is `sim` and the peers `agent-0` and `agent-1`.
fn mesh(hub: &str, member: &str, tls: Option<&Path>) {
    let scheme = if tls.is_some() { "tls" } else { "tcp" };
    let identity = |c: &mut zenoh::Config, who: &str| {
        let Some(dir) = tls else { return };
        let file = |name: String| format!("{:?}", dir.join(name).display().to_string());
        let t = "transport/link/tls";
        set(
            c,
            &format!("{t}/root_ca_certificate"),
            &file("ca.pem".into()),
        );
        for side in ["listen", "connect"] {
            set(
                c,
                &format!("{t}/{side}_certificate"),
                &file(format!("{who}.pem")),
            );
            set(
                c,
                &format!("{t}/{side}_private_key"),
                &file(format!("{who}-key.pem")),
            );
        }
    };
    let port = free_port();
    let mut h = load(hub);
    set(
        &mut h,
        "listen/endpoints",
        &format!("[\"{scheme}/127.0.0.1:{port}\"]"),
    );
    identity(&mut h, "sim");
    let hub = zenoh::open(h).wait().expect("hub");
    let open_member = |who: &str| {
        let mut c = load(member);
        set(
            &mut c,
            "connect/endpoints",
            &format!("[\"{scheme}/127.0.0.1:{port}\"]"),
        );
        set(
            &mut c,
            "listen/endpoints",
            &format!("[\"{scheme}/127.0.0.1:0\"]"),
        );
        identity(&mut c, who);
        zenoh::open(c).wait().expect("peer")
    };
    let a = open_member("agent-0");
    let b = open_member("agent-1");
    let key = format!("pacc/configs-test-{}-{port}/clock", std::process::id());
    assert!(
        sample_flows(&a, &b, &key),
        "{member}: a peer's sample did not reach the other peer"
    );
    // The two peers are linked directly (gossip), not only through the hub.
    let deadline = std::time::Instant::now() + HANG;
    while !a.info().peers_zid().wait().any(|z| z == b.zid()) {
        assert!(
            std::time::Instant::now() < deadline,
            "{member}: the two peers did not connect to each other"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    for s in [a, b, hub] {
        let _ = s.close().wait();
    }
}

#[test]
fn loopback_peers_mesh_through_a_hub() {
    // The hub of peer-loopback.json5 is whatever listens on 127.0.0.1:7447 (here a router).
    mesh("router.json5", "peer-loopback.json5", None);
}

#[test]
fn multihost_peers_mesh_through_the_sim_host() {
    mesh("multihost-sim.json5", "multihost-peer.json5", None);
}

#[test]
fn multihost_tls_peers_mesh_through_the_sim_host_over_mutual_tls() {
    let certs = std::env::temp_dir().join(format!("pacc-configs-tls-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&certs);
    let script = dir().join("../gen-certs.sh");
    let out = std::process::Command::new("bash")
        .arg(&script)
        .arg(&certs)
        .args([
            "sim:localhost,127.0.0.1",
            "agent-0:localhost,127.0.0.1",
            "agent-1:localhost,127.0.0.1",
        ])
        .output()
        .expect("running gen-certs.sh");
    assert!(
        out.status.success(),
        "gen-certs.sh (openssl missing? apt-get install openssl): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    mesh(
        "multihost-sim-tls.json5",
        "multihost-peer-tls.json5",
        Some(&certs),
    );
    let _ = std::fs::remove_dir_all(&certs);
}
