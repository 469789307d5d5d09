//! Closed-loop lockstep speed: `pacc run` of the stand scenario (sim-server, two agents and the
//! leader as separate processes over Zenoh), 10 s of simulated time, 5 runs. Prints the median
//! physics steps per wall second; compare with `pacc-sim`'s `physics` bench (bare MuJoCo) for
//! the overhead. Needs the release binaries (`cargo build --release --workspace --bins`).
use pacc_tests::{out_dir, pacc_run, workspace};

fn main() {
    let scenario = workspace().join("deploy/scenarios/stand.toml");
    let mut rates = Vec::new();
    for i in 0..5 {
        let out = out_dir(&format!("bench-closed-loop-{i}"));
        let run = pacc_run(&scenario, &out, &["--duration-s", "10"]).expect("pacc run");
        let m = run.metrics.expect("metrics");
        assert_eq!(m["completed"], true, "{}", run.stderr);
        rates.push(m["steps_per_s"].as_f64().unwrap());
    }
    rates.sort_by(f64::total_cmp);
    println!(
        "closed_loop_lockstep world=stand robots=2 agents_as_processes=2 steps_per_s_median={:.0} ticks_per_s_median={:.0} runs={:?}",
        rates[2],
        rates[2] / 2.0,
        rates.iter().map(|r| r.round()).collect::<Vec<_>>()
    );
}
