//! `pacc run --foxglove PORT` serves the run live on Foxglove's WebSocket: a client speaking
//! Foxglove's protocol gets the server's info, the channel advertisements (the 3D channels and
//! the typed telemetry), and, once subscribed, the messages while the run goes.
//!
//! Timing: the run is paced (`--paced`: lockstep never faster than the wall clock), so its 8
//! simulated seconds last at least 8 s and the 20 messages per channel (0.4 simulated seconds)
//! arrive before it ends on a fast idle machine; on a loaded one the client waits for them as
//! long as the run goes. The waits are hang guards only.

use foxglove::messages::FrameTransforms;
use foxglove::Decode;
mod common;

use futures_util::{SinkExt, StreamExt};
use pacc_tests::{bin, free_port, out_dir, workspace, Proc};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use tokio_tungstenite::tungstenite::Message;

/// Only against a hang: no wait here ends on a machine's speed.
const HANG: Duration = Duration::from_secs(600);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_foxglove_client_sees_the_run_live() {
    let out = out_dir("foxglove-live");
    let port = free_port();
    let args: Vec<String> = [
        "run",
        workspace()
            .join("deploy/scenarios/rr-rigid-flat.toml")
            .to_str()
            .unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration-s",
        "8",
        "--foxglove",
        &port.to_string(),
        "--paced",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut run = Proc::spawn("pacc", &bin("pacc"), &args, None, &out).expect("pacc run");

    let mut ws = common::connect(port, &mut run).await;

    let mut server_info = None;
    let mut channels = BTreeMap::<String, (u64, String)>::new();
    let mut subscribed = BTreeMap::<u32, String>::new();
    let mut messages = BTreeMap::<String, usize>::new();
    let mut trunk_seen = false;
    let deadline = Instant::now() + HANG;
    while Instant::now() < deadline {
        let msg = match tokio::time::timeout(Duration::from_secs(1), ws.next()).await {
            Ok(Some(Ok(msg))) => msg,
            Ok(Some(Err(_)) | None) => break,
            Err(_) if run.running() => continue,
            Err(_) => break,
        };
        match msg {
            Message::Text(t) => {
                let v: Value = serde_json::from_str(&t).expect("JSON from the server");
                match v["op"].as_str() {
                    Some("serverInfo") => server_info = Some(v),
                    Some("advertise") => {
                        for c in v["channels"].as_array().unwrap() {
                            let topic = c["topic"].as_str().unwrap().to_string();
                            let schema = c["schemaName"].as_str().unwrap_or("").to_string();
                            channels.insert(topic, (c["id"].as_u64().unwrap(), schema));
                        }
                        // Subscribe to the transforms and robot 0's telemetry once advertised.
                        for topic in ["/tf", "/robot/0/telemetry"] {
                            if let Some((id, _)) = channels.get(topic) {
                                if !subscribed.values().any(|t| t == topic) {
                                    let sub = subscribed.len() as u32 + 1;
                                    subscribed.insert(sub, topic.to_string());
                                    let m = json!({"op": "subscribe",
                                        "subscriptions": [{"id": sub, "channelId": id}]});
                                    ws.send(Message::Text(m.to_string().into())).await.unwrap();
                                }
                            }
                        }
                    }
                    _ => {}
                }
            }
            Message::Binary(b) if b.first() == Some(&1) => {
                // Message data: opcode, subscription id, log time, payload.
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let topic = subscribed[&sub].clone();
                if topic == "/tf" && !trunk_seen {
                    let tf = FrameTransforms::decode(&b[13..]).expect("FrameTransforms");
                    trunk_seen = tf.transforms.iter().any(|t| t.child_frame_id == "r0_trunk");
                }
                *messages.entry(topic).or_default() += 1;
                if messages.len() == 2 && messages.values().all(|n| *n >= 20) && trunk_seen {
                    break;
                }
            }
            _ => {}
        }
    }
    let info = server_info.expect("serverInfo");
    assert_eq!(info["name"], "pacc", "{info}");
    for (topic, schema) in [
        ("/tf", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
        ("/robot/0/markers", "foxglove.SceneUpdate"),
    ] {
        assert_eq!(
            channels.get(topic).map(|c| c.1.as_str()),
            Some(schema),
            "{channels:?}"
        );
    }
    assert!(channels["/robot/1/telemetry"].1.ends_with("Telemetry"));
    assert!(
        messages.values().all(|n| *n >= 20) && messages.len() == 2,
        "messages received live: {messages:?}"
    );
    assert!(trunk_seen, "robot 0's trunk among the live transforms");
    drop(ws);
    assert!(run.wait_exit(HANG), "the run did not end");
    assert_eq!(run.exit_code(), Some(0), "log {}", run.log.display());
}
