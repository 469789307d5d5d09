//! Payload physics of the sim-server: the rigid bar hangs from both hooks and the hook-force
//! ground truth (what `diag` publishes) carries its weight with the right sign; the rope
//! payload hangs below the hooks without touching the ground; a frame or ropes shared by three
//! robots hang evenly from all three. Exact sensor readings: the physics is under test.

use pacc_protocol::scenario::Scenario;
use pacc_sim::world::World;

/// One control tick of every robot holding its home pose on a joint PD.
fn hold_stand(world: &mut World, scenario: &Scenario, tick: u64) {
    let home = scenario.robot.home_q_rad;
    for i in 0..scenario.robots.len() {
        let f = world.sensor_frame(i, tick);
        let tau: Vec<f64> = (0..12)
            .map(|j| {
                150.0 * (home[j % 3] - f.leg_q_rad[j]) - 4.0 * f.leg_dq_rad_s[j]
                    + if j % 3 == 2 { 12.0 } else { 0.0 }
            })
            .collect();
        world.set_torques(i, &tau);
    }
    world.step_tick();
}

fn stand_for(world: &mut World, scenario: &Scenario, seconds: f64) {
    let ticks = (seconds / scenario.control_dt_s) as u64;
    for tick in 0..ticks {
        hold_stand(world, scenario, tick);
    }
}

/// The mean period of a sampled oscillation `(t, value)`, timed from its up-crossings of the
/// mean, and the number of whole cycles it spans (at least three).
fn ring_period(xs: &[(f64, f64)]) -> (f64, usize) {
    let mean = xs.iter().map(|x| x.1).sum::<f64>() / xs.len() as f64;
    let ups: Vec<f64> = xs
        .windows(2)
        .filter(|p| p[0].1 < mean && p[1].1 >= mean)
        .map(|p| p[1].0)
        .collect();
    assert!(ups.len() >= 4, "no oscillation: {} up-crossings", ups.len());
    let cycles = ups.len() - 1;
    ((ups[cycles] - ups[0]) / cycles as f64, cycles)
}

/// The third link DE as a pendulum carrying half the 7 kg bar, stiffened by joint 3's spring:
/// ω² = g/DE + k₃/(m/2 · DE²).
fn sprung_pendulum_period(s: &Scenario) -> f64 {
    let de = s.arm.segment_m[3];
    let k3 = s.arm.stiffness_nm_per_rad[2];
    std::f64::consts::TAU / (9.81 / de + k3 / (3.5 * de * de)).sqrt()
}

fn pair(payload: &str) -> Scenario {
    Scenario::from_toml(&format!(
        "name = \"p\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\narm_mount = \"back\"\n[[robots]]\nid = 1\nrole = \"follower\"\nstart = {{ x_m = -1.6 }}\n[payload]\n{payload}\n[sensors]\nmodel = \"exact\"\n"
    ))
    .unwrap()
}

#[test]
fn rigid_bar_weight_shows_in_the_hook_forces() {
    let s = pair("kind = \"rigid_bar\"\nmass_kg = 7.0");
    let mut w = World::new(&s).unwrap();
    stand_for(&mut w, &s, 2.0);
    let f = w.hook_forces();
    assert_eq!(f.len(), 2);
    let fz: f64 = f.iter().map(|(_, f)| f[2]).sum();
    let fx: f64 = f.iter().map(|(_, f)| f[0]).sum();
    // The bar pulls each hook down with about half its weight.
    assert!((fz + 7.0 * 9.81).abs() < 3.0, "Σ fz = {fz}: {f:?}");
    // The bar still swings a little on the pendulum links (joint 3 is barely damped).
    assert!(fx.abs() < 8.0, "Σ fx = {fx}");
    for (_, fi) in &f {
        assert!((fi[2] + 3.5 * 9.81).abs() < 8.0, "{f:?}");
    }
    let p = w.payload_state().unwrap();
    assert!(!p.touching_ground && p.bottom_z_m > 0.1, "{p:?}");
}

#[test]
fn rope_payload_hangs_clear_of_the_ground() {
    let s = pair("kind = \"rope\"\nmass_kg = 2.0\nrope_length_m = 0.3");
    let mut w = World::new(&s).unwrap();
    stand_for(&mut w, &s, 2.0);
    let p = w.payload_state().unwrap();
    assert!(!p.touching_ground && p.bottom_z_m > 0.05, "{p:?}");
    // On flat ground the clearance is the height of the lowest point.
    assert!((p.clearance_m - p.bottom_z_m).abs() < 1e-9, "{p:?}");
}

/// Leader at the origin (arm back), followers at (x, ±y) (arms front).
fn team(x: f64, y: f64, payload: &str) -> Scenario {
    Scenario::from_toml(&format!(
        "name = \"team\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\narm_mount = \"back\"\n[[robots]]\nid = 1\nrole = \"follower\"\nstart = {{ x_m = {x}, y_m = {y} }}\n[[robots]]\nid = 2\nrole = \"follower\"\nstart = {{ x_m = {x}, y_m = -{y} }}\n[payload]\n{payload}\n[sensors]\nmodel = \"exact\"\n"
    ))
    .unwrap()
}

#[test]
fn three_hooks_share_the_frame_weight_equally() {
    let s = team(-2.04, 0.5, "kind = \"rigid_bar\"\nmass_kg = 10.5");
    let mut w = World::new(&s).unwrap();
    // The fitted frame starts at rest in its loaded equilibrium.
    let p0 = w.payload_state().unwrap();
    stand_for(&mut w, &s, 2.0);
    let f = w.hook_forces();
    assert_eq!(f.len(), 3);
    let fz: f64 = f.iter().map(|(_, f)| f[2]).sum();
    assert!((fz + 10.5 * 9.81).abs() < 3.0, "Σ fz = {fz}: {f:?}");
    for (c, fi) in &f {
        assert!(
            (fi[2] + 3.5 * 9.81).abs() < 6.0,
            "{c:?} carries {} N: {f:?}",
            -fi[2]
        );
    }
    let p = w.payload_state().unwrap();
    assert!(!p.touching_ground && p.bottom_z_m > 0.1, "{p:?}");
    // The hub stays the frame's centre, between the followers and behind the leader.
    assert!(
        p.pos_m[1].abs() < 0.02 && (p.pos_m[0] - p0.pos_m[0]).abs() < 0.05,
        "{p0:?} → {p:?}"
    );
}

#[test]
fn three_ropes_hold_the_payload_clear_of_the_ground() {
    let s = team(
        -1.6,
        0.4,
        "kind = \"rope\"\nmass_kg = 3.0\nrope_length_m = 0.3",
    );
    let mut w = World::new(&s).unwrap();
    stand_for(&mut w, &s, 2.0);
    let p = w.payload_state().unwrap();
    assert!(!p.touching_ground && p.bottom_z_m > 0.02, "{p:?}");
    assert_eq!(w.hook_forces().len(), 0, "ropes are tendons, not hooks");
}

/// The paper's pendulum check, on the physics alone: both robots stand (joint PD, no walking
/// controller), the bar gets a 0.2 m/s push along the carrying axis, and its free longitudinal
/// oscillation is timed from the up-crossings of Σ hook fx. Each third link DE then swings as a
/// pendulum carrying half the bar, stiffened by joint 3's spring k₃ (Table II):
/// ω² = g/DE + k₃/(m/2 · DE²), T ≈ 0.93 s, which the simulated arm must match within 5 %.
/// (The paper's 2π√(DE/g) = 1.056 s leaves the spring out; RESULTS.md compares the two.)
#[test]
fn rigid_bar_free_oscillation_is_the_sprung_pendulum_of_the_third_link() {
    let s = pair("kind = \"rigid_bar\"\nmass_kg = 7.0");
    let mut w = World::new(&s).unwrap();
    stand_for(&mut w, &s, 1.0);
    w.push_payload([0.2, 0.0, 0.0]);
    let mut xs = Vec::new();
    let ticks = (6.0 / s.control_dt_s) as u64;
    for tick in 0..ticks {
        hold_stand(&mut w, &s, tick);
        let fx: f64 = w.hook_forces().iter().map(|(_, f)| f[0]).sum();
        xs.push((tick as f64 * s.control_dt_s, fx));
    }
    let (period, cycles) = ring_period(&xs);
    let de = s.arm.segment_m[3];
    let predicted = sprung_pendulum_period(&s);
    println!(
        "free longitudinal period {period:.3} s over {cycles} cycles; sprung pendulum {predicted:.3} s; 2π√(DE/g) = {:.3} s",
        std::f64::consts::TAU * (de / 9.81).sqrt()
    );
    assert!(
        (period / predicted - 1.0).abs() < 0.05,
        "period {period:.3} s vs the sprung pendulum's {predicted:.3} s"
    );
}

/// The terrain height the payload clearance is measured from: the pallet stairs' 16 / 29 / 16 cm
/// tops over their 55 cm depths, the floor elsewhere.
#[test]
fn terrain_height_follows_the_pallet_stairs() {
    let s = Scenario::from_toml(
        "name = \"t\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\n[terrain]\nkind = \"stairs\"\nstart_x_m = 1.0\n",
    )
    .unwrap();
    let w = World::new(&s).unwrap();
    for (x, want) in [
        (0.9, 0.0),
        (1.2, 0.16),
        (1.8, 0.29),
        (2.4, 0.16),
        (2.7, 0.0),
    ] {
        let h = w.terrain_height(x, 0.0);
        assert!((h - want).abs() < 1e-9, "x = {x}: {h} m, want {want} m");
    }
    // Beside the pallets (1.2 m wide) it is the floor.
    assert_eq!(w.terrain_height(1.8, 0.7), 0.0);
}

/// The same pendulum under the carrying load. Walking, the follower only moves once joint 3's
/// link leans past its 10° dead zone, so the bar is carried under a steady tension H with both
/// third links leaning by θ₀ towards each other. Each link then resists a longitudinal bar
/// displacement x with k = (k₃ + W·DE·cos θ₀ + H·DE·sin θ₀) / (DE·cos θ₀)² (W = m g / 2: the
/// lean and the tension both stiffen it), and the bar rings at T = 2π √(m / 2k).
/// Here both trunks are held in place and the follower's is moved 0.35 m back once the bar
/// hangs, which gives about the walking pair's load (θ₀ ≈ 0.39 rad, H ≈ 25 N, RESULTS.md). The
/// period timed from Σ hook fx must match the formula for the measured θ₀, H and W within 5 %
/// and be clearly shorter than the untensioned one.
#[test]
fn a_tensioned_bar_rings_faster_as_the_lean_and_the_tension_stiffen_its_links() {
    use nalgebra::{Quaternion, UnitQuaternion};
    use pacc_agent::arm::ArmModel;
    let s = pair("kind = \"rigid_bar\"\nmass_kg = 7.0");
    let mut w = World::new(&s).unwrap();
    stand_for(&mut w, &s, 1.0);
    // Both trunks are held where they stand (the arm pivots fixed); the follower's is moved back.
    let start: Vec<Vec<f64>> = (0..2).map(|i| w.robot_qpos(i)).collect();
    let hold = |w: &mut World, i: usize, back: f64| {
        let q = &start[i];
        let legs: [f64; 12] = std::array::from_fn(|j| q[7 + j]);
        w.set_configuration(
            i,
            [q[0] - back, q[1], q[2]],
            [q[3], q[4], q[5], q[6]],
            &legs,
        );
    };
    let pull_ticks = (1.0 / s.control_dt_s) as u64;
    let pulled = |tick: u64| 0.35 * (tick + 1).min(pull_ticks) as f64 / pull_ticks as f64;
    for tick in 0..pull_ticks {
        hold(&mut w, 0, 0.0);
        hold(&mut w, 1, pulled(tick));
        hold_stand(&mut w, &s, tick);
    }
    let arms: Vec<ArmModel> = s
        .robots
        .iter()
        .map(|r| ArmModel::new(&s.arm, r.arm_mount))
        .collect();
    let (mut xs, mut theta, mut h, mut wz) = (Vec::new(), 0.0, 0.0, 0.0);
    let ticks = (6.0 / s.control_dt_s) as u64;
    for tick in 0..ticks {
        hold(&mut w, 0, 0.0);
        hold(&mut w, 1, pulled(pull_ticks));
        hold_stand(&mut w, &s, pull_ticks + tick);
        let f = w.hook_forces();
        xs.push((
            tick as f64 * s.control_dt_s,
            f.iter().map(|(_, f)| f[0]).sum::<f64>(),
        ));
        for (i, (_, fi)) in f.iter().enumerate() {
            h += fi[0].abs() / 2.0;
            wz += -fi[2] / 2.0;
            let q = w.robot_qpos(i);
            let rot = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6]))
                .to_rotation_matrix()
                .into_inner();
            let th = arms[i].guidance_angles([q[19], q[20], q[21]], &rot).0;
            theta += th / 2.0;
        }
    }
    let n = ticks as f64;
    let (theta, h, wz) = (theta / n, h / n, wz / n);
    let (period, cycles) = ring_period(&xs);
    let de = s.arm.segment_m[3];
    let k3 = s.arm.stiffness_nm_per_rad[2];
    let (sn, cs) = theta.sin_cos();
    let k = (k3 + wz * de * cs + h * de * sn) / (de * cs).powi(2);
    let predicted = std::f64::consts::TAU * (7.0 / (2.0 * k)).sqrt();
    let untensioned = sprung_pendulum_period(&s);
    println!(
        "tensioned: θ₀ {theta:.3} rad, H {h:.1} N, W {wz:.1} N; period {period:.3} s over {cycles} cycles; \
         predicted {predicted:.3} s; untensioned {untensioned:.3} s"
    );
    assert!(
        theta > 0.2 && h > 10.0,
        "the pull did not tension the bar: θ₀ {theta:.3}, H {h:.1}"
    );
    assert!(
        (period / predicted - 1.0).abs() < 0.05,
        "period {period:.3} s vs the tensioned links' {predicted:.3} s"
    );
    assert!(
        period < 0.95 * untensioned,
        "period {period:.3} s vs untensioned {untensioned:.3} s"
    );
}

/// Joint 3's asymmetric spring (paper Sec. II: one spring instead of the antagonistic pair, a
/// pre-torque "useful to control the payload height from the ground when the payload is carried
/// using ropes"), modelled as a spring reference q₃₀ > 0: at q₃ = 0 the spring turns the third
/// link back towards its own trunk with k₃ q₃₀. Standing 1.6 m apart, the pair's links then
/// resist the ropes' inward pull, the hooks stay further apart, the ropes are tauter and the
/// payload hangs higher.
#[test]
fn joint_three_pre_torque_lifts_the_rope_payload() {
    let rope = "kind = \"rope\"\nmass_kg = 2.0\nrope_length_m = 0.3";
    let hang = |extra: &str| {
        let s = pair(&format!("{rope}\n{extra}"));
        let mut w = World::new(&s).unwrap();
        stand_for(&mut w, &s, 3.0);
        let q3: Vec<f64> = (0..2).map(|i| w.sensor_frame(i, 0).arm_q_rad[2]).collect();
        (w.payload_state().unwrap(), q3)
    };
    let (free, q_free) = hang("");
    let (pre, q_pre) = hang("[arm]\nspring_ref_rad = [0.0, -0.5, 1.2]");
    println!(
        "payload bottom {:.3} m → {:.3} m; q3 {q_free:.3?} → {q_pre:.3?}",
        free.bottom_z_m, pre.bottom_z_m
    );
    assert!(
        !free.touching_ground && !pre.touching_ground,
        "{free:?} {pre:?}"
    );
    for i in 0..2 {
        assert!(q_pre[i] > q_free[i] + 0.1, "{q_free:?} → {q_pre:?}");
    }
    assert!(
        pre.bottom_z_m > free.bottom_z_m + 0.03,
        "{free:?} → {pre:?}"
    );
}

/// The simulated human walking over the stairs raises its hand with the pallets under it
/// (averaged over its stride), and holds it at its height above the floor again after them.
#[test]
fn the_human_raises_its_hand_over_the_stairs() {
    let s = Scenario::from_toml(
        "name = \"h\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"follower\"\n[payload]\nkind = \"rigid_bar\"\nmass_kg = 7.0\nlength_m = 1.0\n[terrain]\nkind = \"stairs\"\nstart_x_m = 2.5\n[leader]\nkind = \"human\"\nhand_height_m = 0.8\n[sensors]\nmodel = \"exact\"\n",
    )
    .unwrap();
    let mut w = World::new(&s).unwrap();
    let start = w.human_pose().unwrap();
    assert!((start[2] - 0.8).abs() < 1e-9, "{start:?}");
    // Walk the hand 0.02 m per tick along +x and note its height over the stairs (2.5-4.15 m).
    let mut seen = Vec::new();
    while w.human_pose().unwrap()[0] < 5.0 {
        w.move_human([10.0, 0.0, 0.0], 0.002);
        seen.push(w.human_pose().unwrap());
    }
    let at = |x: f64| seen.iter().find(|p| p[0] >= x).unwrap()[2];
    assert!((at(3.325) - (0.8 + 0.29)).abs() < 1e-9, "on the top pallet");
    assert!(
        (at(2.75) - (0.8 + 0.16)).abs() < 1e-9,
        "on the first pallet"
    );
    assert!((at(4.9) - 0.8).abs() < 1e-9, "past the stairs");
    // A ramp over the stride, not a jump: each 2 cm step raises it by a fraction of a pallet.
    let steepest = seen
        .windows(2)
        .map(|p| (p[1][2] - p[0][2]).abs())
        .fold(0.0, f64::max);
    assert!(steepest < 0.02, "{steepest} m in one tick");
}
