//! Bare MuJoCo speed of the stand scenario's world (two robots with arms), no Zenoh, no agents:
//! zero torques except a fixed joint PD computed here, so the robots stand.
//! Prints steps/s (median of 5 runs); `BENCHMARKS.md` records it next to the closed loop.
use pacc_protocol::scenario::Scenario;
use pacc_sim::world::World;
use std::time::Instant;

fn main() {
    let path = std::env::args()
        .skip(1)
        .find(|a| a.ends_with(".toml"))
        .unwrap_or_else(|| {
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../deploy/scenarios/stand.toml"
            )
            .to_string()
        });
    let scenario = Scenario::from_path(&path).expect("scenario");
    let ticks = 2500u64;
    let mut rates = Vec::new();
    for _ in 0..5 {
        let mut world = World::new(&scenario).expect("world");
        let n = world.robot_ids().len();
        let home = scenario.robot.home_q_rad;
        let start = Instant::now();
        for tick in 0..ticks {
            for i in 0..n {
                let f = world.sensor_frame(i, tick);
                let tau: Vec<f64> = (0..12)
                    .map(|j| 80.0 * (home[j % 3] - f.leg_q_rad[j]) - 3.0 * f.leg_dq_rad_s[j])
                    .collect();
                world.set_torques(i, &tau);
            }
            world.step_tick();
        }
        rates.push(world.physics_steps() as f64 / start.elapsed().as_secs_f64());
    }
    rates.sort_by(f64::total_cmp);
    println!(
        "bare_mujoco world={} robots={} physics_dt={} steps_per_s_median={:.0} runs={:?}",
        scenario.name,
        scenario.robots.len(),
        scenario.physics_dt_s,
        rates[2],
        rates.iter().map(|r| r.round()).collect::<Vec<_>>()
    );
}
