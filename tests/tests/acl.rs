//! Access control of the multi-host deployment, in process: a Zenoh router loaded from the
//! shipped `deploy/zenoh/acl-router.json5` (and `acl-router-tls.json5`), with only its
//! endpoints and credential/certificate paths overridden, and clients loaded from the shipped
//! client configs, all on 127.0.0.1. No sim, no agent binary: the sessions play the sim, the
//! agents and the leader with their real identities and the real keys (`Keys`).
//!
//! Checked: agent 1 may publish robot 1's command (delivered to the sim); agent 2 may not
//! (dropped by the router) but may publish robot 2's; agent 2 does not receive robot 1's
//! sensors although it subscribes to them; a token `alive/agent/3` declared by agent 2 is not
//! seen; the recorder's operator command (the Foxglove Teleop bridge) reaches the leader, an
//! agent's forgery of it does not; a wrong password opens no session.
//!
//! "Not delivered" is shown without sleeping: every denied message is followed, on the same
//! session and priority, by an allowed one, and Zenoh delivers one session's messages through
//! the router in order; once the allowed marker has arrived, the denied message would have
//! arrived before it.
//!
//! Timing: no run goes on; every wait ends on a delivery, and its bound only stops a hang.

use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::{RobotId, WorldName};
use pacc_tests::free_port;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// Every bounded wait of this file: each ends on a delivery, so this bounds only a hang (no
/// machine's speed reaches it).
const WAIT: Duration = pacc_tests::wait::HANG;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

fn shipped(name: &str) -> PathBuf {
    repo().join("deploy/zenoh").join(name)
}

fn tempdir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let dir = std::env::temp_dir().join(format!("pacc-acl-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Zenoh's own log on stderr when RUST_LOG is set (e.g. RUST_LOG=zenoh=debug), to see why a
/// link or a message was refused.
fn log() {
    if std::env::var_os("RUST_LOG").is_some() {
        let _ = tracing_subscriber::fmt()
            .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
            .with_test_writer()
            .try_init();
    }
}

fn load(path: &Path) -> zenoh::Config {
    zenoh::Config::from_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn set(config: &mut zenoh::Config, key: &str, value: &str) {
    config
        .insert_json5(key, value)
        .unwrap_or_else(|e| panic!("setting {key} = {value}: {e}"));
}

fn quoted(p: &Path) -> String {
    format!("{:?}", p.display().to_string())
}

fn open(config: zenoh::Config, who: &str) -> zenoh::Session {
    zenoh::open(config)
        .wait()
        .unwrap_or_else(|e| panic!("opening the session of {who}: {e}"))
}

fn world(tag: &str) -> Keys {
    Keys::new(WorldName::new(format!("acl-{tag}-{}", std::process::id())).expect("world name"))
}

/// What a subscriber received: (key, payload).
type Inbox = mpsc::Receiver<(String, String)>;

fn subscribe(session: &zenoh::Session, key: &str) -> (zenoh::pubsub::Subscriber<()>, Inbox) {
    let (mut subs, rx) = subscribe_all(session, &[key]);
    (subs.remove(0), rx)
}

/// Subscribes to each of `keys`, all into one inbox.
fn subscribe_all(
    session: &zenoh::Session,
    keys: &[&str],
) -> (Vec<zenoh::pubsub::Subscriber<()>>, Inbox) {
    let (tx, rx) = mpsc::channel();
    let subs = keys
        .iter()
        .map(|key| {
            let tx = tx.clone();
            session
                .declare_subscriber(*key)
                .callback(move |s| {
                    let payload = String::from_utf8_lossy(&s.payload().to_bytes()).into_owned();
                    let _ = tx.send((s.key_expr().as_str().to_string(), payload));
                })
                .wait()
                .unwrap_or_else(|e| panic!("subscribing to {key}: {e}"))
        })
        .collect();
    (subs, rx)
}

/// How a test publishes: through a declared publisher, as the sim's sensors and the agents'
/// commands do (the router tells the publisher about matching subscribers first), or with
/// `Session::put`, as an agent's end-of-run report does.
#[derive(Clone, Copy)]
enum Via {
    Publisher,
    SessionPut,
}

/// Puts `payload` on `key` from `session` every 50 ms until `inbox` shows it (true) or `WAIT`
/// passes (false). Everything else the inbox receives meanwhile is returned in `seen`.
fn put_until_seen(
    session: &zenoh::Session,
    via: Via,
    key: &str,
    payload: &str,
    inbox: &Inbox,
    seen: &mut Vec<(String, String)>,
) -> bool {
    let publisher = match via {
        Via::Publisher => Some(
            session
                .declare_publisher(key.to_string())
                .wait()
                .unwrap_or_else(|e| panic!("publisher on {key}: {e}")),
        ),
        Via::SessionPut => None,
    };
    let deadline = Instant::now() + WAIT;
    if let Some(p) = &publisher {
        // A publisher sends only once the router has told it about a matching subscriber; an
        // ACL that hides subscriber declarations from the publisher silences it for good.
        while !p.matching_status().wait().is_ok_and(|m| m.matching()) {
            assert!(
                Instant::now() < deadline,
                "the publisher on {key} never learnt of a matching subscriber within {WAIT:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    while Instant::now() < deadline {
        match &publisher {
            Some(p) => p.put(payload).wait(),
            None => session.put(key, payload).wait(),
        }
        .unwrap_or_else(|e| panic!("put on {key}: {e}"));
        let step = Instant::now() + Duration::from_millis(50);
        while let Some(left) = step.checked_duration_since(Instant::now()) {
            match inbox.recv_timeout(left) {
                Ok(got) => {
                    let hit = got.0 == key && got.1 == payload;
                    seen.push(got);
                    if hit {
                        return true;
                    }
                }
                Err(_) => break,
            }
        }
    }
    false
}

/// Sends `denied` then `allowed` (same session, same priority), three times, and waits for the
/// third `allowed` marker: returns everything the inbox got up to and including it. Panics when
/// the marker does not come within `WAIT`.
fn denied_then_marker(
    session: &zenoh::Session,
    denied: (&str, &str),
    allowed_key: &str,
    inbox: &Inbox,
) -> Vec<(String, String)> {
    let mut seen = Vec::new();
    // First, until the allowed route is known to work at all.
    let via = Via::Publisher;
    let first = put_until_seen(session, via, allowed_key, "warm-up", inbox, &mut seen);
    assert!(
        first,
        "the allowed put on {allowed_key} was never delivered: {seen:?}"
    );
    let publisher = |key: &str| {
        session
            .declare_publisher(key.to_string())
            .wait()
            .unwrap_or_else(|e| panic!("publisher on {key}: {e}"))
    };
    let (denied_pub, allowed_pub) = (publisher(denied.0), publisher(allowed_key));
    for round in 0..3 {
        denied_pub.put(denied.1).wait().expect("put");
        allowed_pub
            .put(format!("marker-{round}"))
            .wait()
            .expect("put");
    }
    let deadline = Instant::now() + WAIT;
    loop {
        let left = deadline
            .checked_duration_since(Instant::now())
            .unwrap_or_else(|| panic!("marker-2 on {allowed_key} not delivered: {seen:?}"));
        match inbox.recv_timeout(left) {
            Ok(got) => {
                let done = got.0 == allowed_key && got.1 == "marker-2";
                seen.push(got);
                if done {
                    return seen;
                }
            }
            Err(_) => panic!("marker-2 on {allowed_key} not delivered: {seen:?}"),
        }
    }
}

/// The checks shared by the usrpwd and the TLS variant; `client(identity)` opens a client
/// session authenticated as `identity`.
fn check_policy(keys: &Keys, client: &dyn Fn(&str) -> zenoh::Session) {
    let r1 = RobotId(1);
    let r2 = RobotId(2);
    let sim = client("sim");
    let agent1 = client("agent-1");
    let agent2 = client("agent-2");

    // The sim's own subscription shape: every robot's command.
    let (_cmds, commands) = subscribe(&sim, &keys.every_robot(RobotChannel::Command));

    // 1. agent 1 -> robot 1's command: delivered.
    let r1_cmd = keys.robot(r1, RobotChannel::Command);
    let mut seen = Vec::new();
    assert!(
        put_until_seen(
            &agent1,
            Via::Publisher,
            &r1_cmd,
            "from-agent-1",
            &commands,
            &mut seen
        ),
        "agent 1's command on {r1_cmd} did not reach the sim within {WAIT:?}: {seen:?}"
    );

    // 1b. agent 1's report (Session::put) reaches the recorder, which subscribes to every
    //     robot's reports.
    let recorder = client("recorder");
    let (_reports, reports) = subscribe(&recorder, &keys.every_robot(RobotChannel::Report));
    let r1_report = keys.robot(r1, RobotChannel::Report);
    let mut seen = Vec::new();
    assert!(
        put_until_seen(
            &agent1,
            Via::SessionPut,
            &r1_report,
            "report-1",
            &reports,
            &mut seen
        ),
        "agent 1's report on {r1_report} did not reach the recorder: {seen:?}"
    );

    // 1c. the sim's ground truth of robot 1 reaches the leader, which follows waypoints on the
    //      leader robot's true pose (the operator's eyes); the agents never get it.
    let leader = client("leader");
    let r1_truth = keys.ground_truth(r1);
    let (_poses, poses) = subscribe(&leader, &r1_truth);
    let mut seen = Vec::new();
    assert!(
        put_until_seen(&sim, Via::Publisher, &r1_truth, "pose-1", &poses, &mut seen),
        "robot 1's ground truth on {r1_truth} did not reach the leader: {seen:?}"
    );

    // 1d. the recorder (the launcher's Foxglove Teleop bridge) puts the operator's command,
    //     which reaches the leader (`pacc-leader --remote`); an agent's forgery of it is
    //     dropped (the recorder, reading everything, would have seen it before agent 1's
    //     report marker).
    let operator = keys.operator_cmd_vel();
    let (_ops, ops) = subscribe(&leader, &operator);
    let mut seen = Vec::new();
    assert!(
        put_until_seen(
            &recorder,
            Via::Publisher,
            &operator,
            "teleop-0.3",
            &ops,
            &mut seen
        ),
        "the recorder's operator command on {operator} did not reach the leader: {seen:?}"
    );
    let (subs, watched) = subscribe_all(&recorder, &[&operator, &r1_report]);
    let seen = denied_then_marker(
        &agent1,
        (&operator, "forged-by-agent-1"),
        &r1_report,
        &watched,
    );
    assert!(
        seen.iter().all(|(k, _)| k != &operator),
        "agent 1's put on the operator key was delivered: {seen:?}"
    );
    drop(subs);

    // 2. agent 2 -> robot 1's command: dropped; agent 2 -> robot 2's command: delivered.
    let r2_cmd = keys.robot(r2, RobotChannel::Command);
    let seen = denied_then_marker(&agent2, (&r1_cmd, "forged-by-agent-2"), &r2_cmd, &commands);
    assert!(
        seen.iter().all(|(_, p)| p != "forged-by-agent-2"),
        "agent 2's put on robot 1's command key was delivered: {seen:?}"
    );
    assert!(seen.iter().any(|(k, p)| k == &r2_cmd && p == "marker-0"));

    // 3. agent 2 subscribes to robot 1's and robot 2's sensors: only robot 2's arrive.
    let r1_sensors = keys.robot(r1, RobotChannel::Sensors);
    let r2_sensors = keys.robot(r2, RobotChannel::Sensors);
    let (subs, sensors) = subscribe_all(&agent2, &[&r1_sensors, &r2_sensors]);
    let seen = denied_then_marker(&sim, (&r1_sensors, "robot-1-frame"), &r2_sensors, &sensors);
    assert!(
        seen.iter().all(|(k, _)| k != &r1_sensors),
        "agent 2 received robot 1's sensors: {seen:?}"
    );
    drop(subs);

    // 3b. agent 2 subscribes to its own robot's ground truth and sensors: only the sensors
    //     arrive (an agent knows its robot through its sensor frame only).
    let r2_truth = keys.ground_truth(r2);
    let (subs, own) = subscribe_all(&agent2, &[&r2_truth, &r2_sensors]);
    let seen = denied_then_marker(&sim, (&r2_truth, "robot-2-truth"), &r2_sensors, &own);
    assert!(
        seen.iter().all(|(k, _)| k != &r2_truth),
        "agent 2 received its robot's ground truth: {seen:?}"
    );
    drop(subs);

    // 4. Liveliness: agent 2 cannot pretend to be agent 3; its own token is seen.
    let (tx, alive) = mpsc::channel();
    let _watch = sim
        .liveliness()
        .declare_subscriber(keys.every_alive_agent())
        // With the tokens already declared: the agents' sessions are not ordered with the sim's.
        .history(true)
        .callback(move |s| {
            if s.kind() == zenoh::sample::SampleKind::Put {
                let _ = tx.send(s.key_expr().as_str().to_string());
            }
        })
        .wait()
        .expect("liveliness subscriber");
    let _forged = agent2
        .liveliness()
        .declare_token(keys.alive_agent(RobotId(3)))
        .wait()
        .expect("token");
    let _own = agent2
        .liveliness()
        .declare_token(keys.alive_agent(r2))
        .wait()
        .expect("token");
    let own_key = keys.alive_agent(r2);
    let deadline = Instant::now() + WAIT;
    let mut tokens = Vec::new();
    while !tokens.contains(&own_key) {
        let left = deadline
            .checked_duration_since(Instant::now())
            .unwrap_or_else(|| panic!("agent 2's own token not seen: {tokens:?}"));
        match alive.recv_timeout(left) {
            Ok(k) => tokens.push(k),
            Err(_) => panic!("agent 2's own token not seen: {tokens:?}"),
        }
    }
    assert!(
        !tokens.contains(&keys.alive_agent(RobotId(3))),
        "agent 2's forged token alive/agent/3 was seen: {tokens:?}"
    );

    for s in [agent2, agent1, leader, recorder, sim] {
        let _ = s.close().wait();
    }
}

#[test]
fn acl_router_confines_each_agent_to_its_own_robot() {
    log();
    let dir = tempdir("usrpwd");
    let identities = ["sim", "leader", "recorder", "agent-1", "agent-2"];
    let dictionary = dir.join("credentials.txt");
    let lines: Vec<String> = identities
        .iter()
        .map(|u| format!("{u}:pw-{u}-{}", std::process::id()))
        .collect();
    std::fs::write(&dictionary, lines.join("\n") + "\n").expect("credentials file");

    let port = free_port();
    let mut router = load(&shipped("acl-router.json5"));
    set(
        &mut router,
        "listen/endpoints",
        &format!("[\"tcp/127.0.0.1:{port}\"]"),
    );
    set(
        &mut router,
        "transport/auth/usrpwd/dictionary_file",
        &quoted(&dictionary),
    );
    let router = open(router, "the router");

    let client_with = |user: &str, password: &str| {
        let mut c = load(&shipped("client-usrpwd.json5"));
        set(
            &mut c,
            "connect/endpoints",
            &format!("[\"tcp/127.0.0.1:{port}\"]"),
        );
        set(&mut c, "transport/auth/usrpwd/user", &format!("{user:?}"));
        set(
            &mut c,
            "transport/auth/usrpwd/password",
            &format!("{password:?}"),
        );
        c
    };
    let client = |user: &str| {
        let pw = format!("pw-{user}-{}", std::process::id());
        open(client_with(user, &pw), user)
    };
    check_policy(&world("usrpwd"), &client);

    // A wrong password opens no session (a client gives up when its router refuses it).
    let refused = zenoh::open(client_with("agent-1", "wrong")).wait();
    assert!(
        refused.is_err(),
        "a client with a wrong password opened a session"
    );

    let _ = router.close().wait();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn acl_router_over_mutual_tls_matches_certificate_names() {
    log();
    let dir = tempdir("tls");
    let certs = dir.join("certs");
    let script = repo().join("deploy/gen-certs.sh");
    let out = std::process::Command::new("bash")
        .arg(&script)
        .arg(&certs)
        .args([
            "router:localhost,127.0.0.1",
            "sim",
            "leader",
            "recorder",
            "agent-1",
            "agent-2",
        ])
        .output()
        .unwrap_or_else(|e| panic!("running {}: {e}", script.display()));
    assert!(
        out.status.success(),
        "{} failed (openssl missing? apt-get install openssl): {}",
        script.display(),
        String::from_utf8_lossy(&out.stderr)
    );

    let port = free_port();
    let mut router = load(&shipped("acl-router-tls.json5"));
    set(
        &mut router,
        "listen/endpoints",
        &format!("[\"tls/127.0.0.1:{port}\"]"),
    );
    let tls = "transport/link/tls";
    set(
        &mut router,
        &format!("{tls}/root_ca_certificate"),
        &quoted(&certs.join("ca.pem")),
    );
    set(
        &mut router,
        &format!("{tls}/listen_certificate"),
        &quoted(&certs.join("router.pem")),
    );
    set(
        &mut router,
        &format!("{tls}/listen_private_key"),
        &quoted(&certs.join("router-key.pem")),
    );
    let router = open(router, "the TLS router");

    let client = |identity: &str| {
        let mut c = load(&shipped("client-tls.json5"));
        // 127.0.0.1 is in the router certificate's subjectAltName: names are verified.
        set(
            &mut c,
            "connect/endpoints",
            &format!("[\"tls/127.0.0.1:{port}\"]"),
        );
        set(
            &mut c,
            &format!("{tls}/root_ca_certificate"),
            &quoted(&certs.join("ca.pem")),
        );
        set(
            &mut c,
            &format!("{tls}/connect_certificate"),
            &quoted(&certs.join(format!("{identity}.pem"))),
        );
        set(
            &mut c,
            &format!("{tls}/connect_private_key"),
            &quoted(&certs.join(format!("{identity}-key.pem"))),
        );
        open(c, identity)
    };
    check_policy(&world("tls"), &client);

    let _ = router.close().wait();
    let _ = std::fs::remove_dir_all(&dir);
}
