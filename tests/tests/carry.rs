//! Collaborative carrying on flat ground (issue 3/4), closed loop in MuJoCo with every agent a
//! separate process over Zenoh, lockstep.
//!
//! Proves, for the paper's three experiments on flat ground: nobody falls, each robot keeps its
//! ZMP inside the support polygon on ≥ 99 % of ticks, the payload stays off the ground (rope:
//! ≥ 5 cm above it), the follower keeps up using only its own arm; on the rigid bar the leader's
//! mean longitudinal force is negative and the follower's positive (Sec. IV-A), and the tip-force
//! estimate of eq. (6)–(8) matches the simulator's true hook force (error bounds below); and the
//! follower's agent subscribes to no key but its own robot's.

use pacc_tests::{
    agent_subscriptions, assert_carried_cleanly, num as f, read_csv, robots, run_shipped, CsvRow,
};
use serde_json::Value;
use std::path::Path;

fn run(scenario: &str, name: &str) -> (Value, std::path::PathBuf) {
    run_shipped(scenario, name, &[])
}

fn assert_carried(m: &Value, min_payload_height: f64) {
    for r in robots(m).unwrap() {
        assert_carried_cleanly(&r);
        assert!(f(&r, "min_base_height_m") > 0.25, "{r}");
        assert!(
            f(&r, "max_abs_roll_rad") < 0.3 && f(&r, "max_abs_pitch_rad") < 0.3,
            "{r}"
        );
    }
    let p = &m["payload"];
    assert_eq!(
        p["touched_ground"], false,
        "payload touched the ground: {p}"
    );
    assert!(
        f(p, "min_height_m") >= min_payload_height,
        "payload down to {} m",
        f(p, "min_height_m")
    );
}

/// Estimated vs true hook force (world frame) at the ticks both were recorded, split into the
/// quasi-static start (t < 0.5 s, standing) and the rest (walking): (median, p95) errors in N.
fn force_errors(out: &Path, robot: u16) -> [(f64, f64); 2] {
    let read = |name: &str| read_csv(out, name);
    let tel = read(&format!("robot-{robot}-telemetry.csv"));
    let gt: std::collections::HashMap<String, CsvRow> =
        read(&format!("robot-{robot}-ground-truth.csv"))
            .into_iter()
            .map(|r| (r["tick"].clone(), r))
            .collect();
    let mut errs = [Vec::new(), Vec::new()];
    for t in &tel {
        let Some(g) = gt.get(&t["tick"]) else {
            continue;
        };
        if g["hook_fx_n"].is_empty() {
            continue;
        }
        let e: f64 = ["x", "y", "z"]
            .iter()
            .map(|a| {
                let d = t[&format!("arm_f{a}_n")].parse::<f64>().unwrap()
                    - g[&format!("hook_f{a}_n")].parse::<f64>().unwrap();
                d * d
            })
            .sum::<f64>()
            .sqrt();
        let walking = t["sim_time_s"].parse::<f64>().unwrap() >= 0.5;
        errs[usize::from(walking)].push(e);
    }
    errs.map(|mut v| {
        assert!(v.len() > 10, "too few matched samples");
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[(v.len() as f64 * 0.95) as usize])
    })
}

#[test]
fn rr_rigid_bar_on_flat_ground() {
    // As the main job runs it (deploy/main-job.sh), with its video.
    let (m, out) = run_shipped("rr-rigid-flat.toml", "carry-rr-rigid", &["--video"]);
    assert_carried(&m, 0.05);
    let rs = robots(&m).unwrap();
    let (leader, follower) = (&rs[0], &rs[1]);
    assert_eq!(leader["role"], "leader");
    assert!(
        f(leader, "fx_mean_n") < 0.0,
        "leader mean force {}",
        f(leader, "fx_mean_n")
    );
    assert!(
        f(follower, "fx_mean_n") > 0.0,
        "follower mean force {}",
        f(follower, "fx_mean_n")
    );
    // The leader walks 2.5 m; the follower keeps up through its arm alone.
    assert!(
        f(leader, "distance_m") > 2.0 && f(follower, "distance_m") > 2.0,
        "{leader}\n{follower}"
    );
    assert_follower_reads_only_its_own_keys(&out);
    assert_recordings(&out, &[0, 1]);
    assert_video(&out, f(&m, "sim_time_s"));
    for (id, r) in rs.iter().enumerate() {
        assert_plan_diagnostics(&out, id as u16, r);
    }
    for id in [0, 1] {
        let [(sm, sp), (wm, wp)] = force_errors(&out, id);
        assert!(
            sm < 1.0 && sp < 1.5,
            "robot {id} quasi-static estimate error median {sm} p95 {sp} N"
        );
        assert!(
            wm < 1.5 && wp < 3.0,
            "robot {id} walking estimate error median {wm} p95 {wp} N"
        );
    }
}

/// The rigid bar with the centred support model: carried as cleanly, with the paper's force
/// signs, and the leader walks its commanded 0.1 m/s for 25 s (2.5 m) within 5 %, measured on
/// the simulator's truth over the commanded window (3 s to 28 s; the trunk also settles a few
/// centimetres forward under the bar while it stands, before the window). With the legacy model
/// it walks faster (RESULTS.md).
#[test]
fn rr_rigid_bar_with_the_centred_support_model_keeps_the_commanded_speed() {
    let (m, out) = run("rr-rigid-flat-centred.toml", "carry-rr-rigid-centred");
    assert_carried(&m, 0.05);
    let rs = robots(&m).unwrap();
    let (leader, follower) = (&rs[0], &rs[1]);
    assert!(f(leader, "fx_mean_n") < 0.0 && f(follower, "fx_mean_n") > 0.0);
    let truth = read_csv(&out, "robot-0-ground-truth.csv");
    let x_at = |t: f64| -> f64 {
        let row = truth
            .iter()
            .min_by(|a, b| {
                let d = |r: &CsvRow| (r["sim_time_s"].parse::<f64>().unwrap() - t).abs();
                d(a).total_cmp(&d(b))
            })
            .expect("ground truth rows");
        row["x_m"].parse().unwrap()
    };
    let d = x_at(28.0) - x_at(3.0);
    assert!((d - 2.5).abs() <= 0.125, "leader walked {d} m for 2.5 m");
    assert!(f(follower, "distance_m") > 2.0, "{follower}");
}

#[test]
fn rr_rope_on_flat_ground_keeps_the_payload_up() {
    let (m, _) = run("rr-rope-flat.toml", "carry-rr-rope");
    assert_carried(&m, 0.05);
    let rs = robots(&m).unwrap();
    assert!(
        f(&rs[1], "distance_m") > 2.0,
        "follower did not follow: {}",
        rs[1]
    );
}

#[test]
fn hr_rigid_bar_on_flat_ground() {
    let (m, out) = run("hr-rigid-flat.toml", "carry-hr-rigid");
    assert_carried(&m, 0.05);
    let r = &robots(&m).unwrap()[0];
    assert_eq!(r["role"], "follower");
    // The human walks 2.5 m; the robot follows through its arm alone, pulled (positive force).
    assert!(f(r, "distance_m") > 2.0, "{r}");
    assert!(f(r, "fx_mean_n") > 0.0, "{r}");
    let [(sm, _), (wm, wp)] = force_errors(&out, 0);
    assert!(
        sm < 1.0 && wm < 1.5 && wp < 3.0,
        "estimate errors {sm} {wm} {wp}"
    );
}

/// The follower's agent logs the complete list of keys it subscribes to: all must be its own.
/// The plan diagnostics of the telemetry on flat ground: no joint torque is clipped (on the
/// stairs they are, RESULTS.md), the commanded normal force carries the robot's weight plus the
/// hook's pull (Σf_z + f_ext,z = m g within 5 %; measured 0.4 % and 1.7 %), and the plan needs
/// ZMP slack on few ticks (measured 13 % of the walking ticks of either robot, slack ≤ 5.2 cm).
fn assert_plan_diagnostics(out: &Path, id: u16, metrics: &Value) {
    assert_eq!(f(metrics, "clipped_joint_ticks"), 0.0, "{metrics}");
    let weight = pacc_protocol::robot::RobotDescription::default().mass_kg() * 9.81;
    let tel = read_csv(out, &format!("robot-{id}-telemetry.csv"));
    let num = |r: &CsvRow, k: &str| r[k].parse::<f64>().unwrap_or_else(|e| panic!("{k}: {e}"));
    let walking: Vec<&CsvRow> = tel
        .iter()
        .filter(|r| num(r, "sim_time_s") >= 2.0 && !r["normal_force_n"].is_empty())
        .collect();
    assert!(walking.len() > 1000, "robot {id}: {} rows", walking.len());
    let n = walking.len() as f64;
    let carried = walking
        .iter()
        .map(|r| num(r, "normal_force_n") + num(r, "arm_fz_n"))
        .sum::<f64>()
        / n;
    assert!(
        (carried / weight - 1.0).abs() < 0.05,
        "robot {id}: the stance feet carry {carried} N besides the hook, weight {weight} N"
    );
    let clipped: f64 = walking.iter().map(|r| num(r, "clipped_joints")).sum();
    assert_eq!(clipped, 0.0, "robot {id}");
    let slack: Vec<f64> = walking
        .iter()
        .filter(|r| !r["mpc_zmp_slack_m"].is_empty())
        .map(|r| num(r, "mpc_zmp_slack_m"))
        .collect();
    assert!(
        slack.len() as f64 > 0.5 * n,
        "robot {id}: {} slack rows",
        slack.len()
    );
    let slacked = slack.iter().filter(|s| **s > 1e-3).count() as f64;
    assert!(
        slacked < 0.2 * slack.len() as f64,
        "robot {id}: ZMP slack on {slacked} of {} ticks",
        slack.len()
    );
}

fn assert_follower_reads_only_its_own_keys(out: &Path) {
    let keys = agent_subscriptions(out, 1);
    let line = keys.join(" ");
    // Its own sensors and velocity windows, plus the sim's liveliness (which carries no data of
    // any robot): nothing of the leader's.
    assert_eq!(keys.len(), 3, "{line}");
    for k in &keys {
        assert!(
            k.contains("/robot/1/") || k.ends_with("/alive/sim"),
            "follower subscribes to {k}, not one of its own keys"
        );
        assert!(!k.contains("/robot/0"), "follower reads the leader's {k}");
    }
    assert_eq!(
        keys.iter().filter(|k| k.contains("/robot/1/")).count(),
        2,
        "{line}"
    );
}

/// The Fig. 5 plot is a PNG, and so is the snapshot strip; the MCAP recording is Foxglove's.
fn assert_recordings(out: &Path, ids: &[u16]) {
    let png = std::fs::read(out.join("fig5.png")).expect("fig5.png");
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 20_000,
        "fig5.png is not a plot"
    );
    // The numbered strip of offscreen-rendered snapshots (Fig. 4): six 480 × 360 frames.
    let strip = std::fs::read(out.join("snapshots.png"))
        .expect("snapshots.png (offscreen rendering through EGL)");
    assert!(strip.starts_with(b"\x89PNG\r\n\x1a\n"));
    let width = u32::from_be_bytes([strip[16], strip[17], strip[18], strip[19]]);
    let height = u32::from_be_bytes([strip[20], strip[21], strip[22], strip[23]]);
    assert_eq!((width, height), (6 * 480, 360));
    assert_foxglove_recording(out, ids);
}

/// `run.mcap` as Foxglove reads it: the typed telemetry, ground truth and payload channels
/// (JSON with their JSON Schemas), every body's transforms at ≥ 30 Hz (the trunks' matching the
/// ground-truth CSV), the bodies' geoms and each robot's markers (Foxglove's protobuf schemas).
fn assert_foxglove_recording(out: &Path, ids: &[u16]) {
    use foxglove::messages::{FrameTransforms, SceneUpdate};
    use foxglove::Decode;
    let bytes = std::fs::read(out.join("run.mcap")).expect("run.mcap");
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    let mut schemas = std::collections::BTreeMap::<String, (String, String)>::new();
    let mut trunks = std::collections::BTreeMap::<u16, Vec<(f64, [f64; 3])>>::new();
    let mut geoms = 0;
    for m in mcap::MessageStream::new(&bytes).expect("mcap") {
        let m = m.expect("mcap message");
        let topic = m.channel.topic.clone();
        *counts.entry(topic.clone()).or_default() += 1;
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        schemas.insert(
            topic.clone(),
            (schema.name.clone(), m.channel.message_encoding.clone()),
        );
        let t = m.log_time as f64 * 1e-9;
        match schema.name.as_str() {
            "foxglove.FrameTransforms" => {
                let tf = FrameTransforms::decode(&m.data[..]).expect("FrameTransforms");
                for f in tf.transforms {
                    let id = f
                        .child_frame_id
                        .strip_prefix('r')
                        .and_then(|r| r.strip_suffix("_trunk"))
                        .and_then(|r| r.parse::<u16>().ok());
                    if let (Some(id), Some(p)) = (id, f.translation) {
                        trunks.entry(id).or_default().push((t, [p.x, p.y, p.z]));
                    }
                }
            }
            "foxglove.SceneUpdate" => {
                let u = SceneUpdate::decode(&m.data[..]).expect("SceneUpdate");
                if topic != "/scene" {
                    continue;
                }
                geoms = u
                    .entities
                    .iter()
                    .map(|e| e.cubes.len() + e.spheres.len() + e.cylinders.len())
                    .sum();
            }
            _ => {
                assert_eq!(m.channel.message_encoding, "json", "{topic}");
                let v: Value = serde_json::from_slice(&m.data).expect("JSON message");
                assert!(v.is_object(), "{topic}");
            }
        }
    }
    let duration = trunks
        .values()
        .next()
        .and_then(|v| v.last())
        .expect("transforms")
        .0;
    let at_least = |topic: &str, n: f64| {
        let got = counts.get(topic).copied().unwrap_or(0);
        assert!(
            got as f64 >= n,
            "{topic}: {got} messages, expected ≥ {n}: {counts:?}"
        );
    };
    at_least("/tf", 30.0 * duration);
    at_least("/scene", duration.floor());
    at_least("/payload", 30.0 * duration);
    assert_eq!(schemas["/tf"].0, "foxglove.FrameTransforms");
    assert_eq!(schemas["/scene"].0, "foxglove.SceneUpdate");
    // Trunks, legs, arms, the payload, the floor: a scene, not a stub.
    assert!(geoms > 40, "{geoms} geoms in the scene");
    for id in ids {
        for kind in ["telemetry", "ground_truth"] {
            at_least(&format!("/robot/{id}/{kind}"), 30.0 * duration);
        }
        at_least(&format!("/robot/{id}/markers"), 30.0 * duration);
        assert_eq!(
            schemas[&format!("/robot/{id}/markers")].0,
            "foxglove.SceneUpdate"
        );
        let (name, encoding) = &schemas[&format!("/robot/{id}/telemetry")];
        assert!(
            name.ends_with("Telemetry") && encoding == "json",
            "{name} {encoding}"
        );
        // The trunk's transform is the simulator's truth: it matches the ground-truth CSV.
        let csv = std::fs::read_to_string(out.join(format!("robot-{id}-ground-truth.csv")))
            .expect("ground truth CSV");
        let truth: Vec<(f64, [f64; 3])> = csv
            .lines()
            .skip(1)
            .map(|l| {
                let c: Vec<f64> = l.split(',').take(5).map(|x| x.parse().unwrap()).collect();
                (c[1], [c[2], c[3], c[4]])
            })
            .collect();
        let tf = &trunks[id];
        let mut matched = 0;
        for (t, p) in tf {
            if let Some((_, q)) = truth.iter().find(|(tt, _)| (tt - t).abs() < 1e-6) {
                let d = (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max);
                assert!(
                    d < 1e-4,
                    "robot {id} at {t} s: transform {p:?}, truth {q:?}"
                );
                matched += 1;
            }
        }
        assert!(
            matched as f64 > 0.9 * truth.len() as f64,
            "{matched} of {} matched",
            truth.len()
        );
    }
}

/// `run.mp4`: an H.264 track of the run at 30 frames a simulated second, real speed.
fn assert_video(out: &Path, duration_s: f64) {
    let path = out.join("run.mp4");
    let file = std::fs::File::open(&path).expect("run.mp4");
    let size = file.metadata().unwrap().len();
    let r = mp4::Mp4Reader::read_header(std::io::BufReader::new(file), size).expect("an MP4");
    let track = r.tracks().values().next().expect("a track");
    assert_eq!(track.media_type().unwrap(), mp4::MediaType::H264);
    assert_eq!((track.width(), track.height()), (640, 360));
    let frames = f64::from(track.sample_count());
    assert!(
        (frames - 30.0 * duration_s).abs() <= 2.0,
        "{frames} frames for {duration_s} s"
    );
    // At real speed: each frame a thirtieth of a second, the whole as long as the run.
    let played = r.duration().as_secs_f64();
    assert!(
        (played - frames / 30.0).abs() < 1e-3 && (played - duration_s).abs() < 0.1,
        "plays {played} s: {frames} frames of a {duration_s} s run"
    );
}
