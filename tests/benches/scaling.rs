//! Closed-loop lockstep speed as the number of robots grows: generated stand scenarios with
//! N = 1, 2, 4, 8 robots (≥ 1.2 m apart; 4 and 8 on a ring facing its centre), no payload,
//! lockstep, 5 s simulated, each run 3 times with `pacc run` (sim-server, one agent per robot and
//! the leader as separate processes over Zenoh). Prints per N the medians over the runs of:
//! physics steps/s, ticks/s, real-time factor, wall µs per tick and per tick per robot, and the
//! sim-server's per-robot round trip (sensor frame out → that tick's command back: median over
//! robots of each robot's median, worst robot's p99). Needs the release binaries
//! (`cargo build --release --workspace --bins`).
use pacc_tests::{bin_dir, out_dir, pacc_run, robots};
use serde_json::Value;
use std::path::Path;

const SIZES: [usize; 4] = [1, 2, 4, 8];
const RUNS: usize = 3;
const DURATION_S: f64 = 5.0;
const SPACING_M: f64 = 1.2;

/// Start pose and arm mount of robot `i` of `n`: for 1–2 robots the layout of
/// `deploy/scenarios/stand.toml` (a column 1.2 m apart, the leader's arm on its back); for 3 or
/// more a ring facing its centre with front arms, neighbours at least `SPACING_M` apart
/// (scenario validation asks any team of 3+ for hooks ≥ 0.3 m apart pointing at the centre,
/// payload or not).
fn start(i: usize, n: usize) -> (f64, f64, f64, &'static str) {
    if n <= 2 {
        return (-SPACING_M * i as f64, 0.0, 0.0, ["back", "front"][i]);
    }
    let half = std::f64::consts::PI / n as f64;
    let r = (SPACING_M / (2.0 * half.sin())).max(SPACING_M) + 0.01;
    let a = 2.0 * half * i as f64;
    (r * a.cos(), r * a.sin(), a + std::f64::consts::PI, "front")
}

/// A stand scenario with `n` robots (see [`start`]); robot 0 leads with an all-zero script, as
/// in `deploy/scenarios/stand.toml`.
fn scenario_toml(n: usize) -> String {
    let mut t = format!(
        "name = \"scaling-{n}\"\n\
         description = \"{n} Aliengo-class robots with PACC arms standing at least {SPACING_M} m apart (scaling bench)\"\n\
         duration_s = {DURATION_S:.1}\n\
         step_mode = \"lockstep\"\n\
         physics_dt_s = 0.001\n\
         control_dt_s = 0.002\n\
         seed = 1\n"
    );
    for i in 0..n {
        let (x, y, yaw, mount) = start(i, n);
        let role = if i == 0 { "leader" } else { "follower" };
        t += &format!(
            "\n[[robots]]\nid = {i}\nrole = \"{role}\"\n\
             start = {{ x_m = {x:.4}, y_m = {y:.4}, yaw_rad = {yaw:.6} }}\narm_mount = \"{mount}\"\n"
        );
    }
    t += &format!(
        "\n[payload]\nkind = \"none\"\n\n[terrain]\nkind = \"flat\"\n\n\
         [leader]\nkind = \"robot\"\nrobot = 0\ninput = \"script\"\n\n\
         [[leader.segments]]\nduration_s = {DURATION_S:.1}\nvx_m_s = 0.0\n"
    );
    t
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// One run's numbers.
struct Run {
    steps_per_s: f64,
    rtf: f64,
    us_per_tick: f64,
    rt_median_us: f64,
    rt_p99_us: f64,
    missed: u64,
}

fn run_once(scenario: &Path, n: usize, i: usize) -> Run {
    let out = out_dir(&format!("bench-scaling-{n}-{i}"));
    let run = pacc_run(scenario, &out, &[]).expect("pacc run");
    let m = run
        .metrics
        .unwrap_or_else(|| panic!("no metrics.json: {}", run.stderr));
    assert_eq!(m["completed"], true, "N={n} run {i}: {}", run.stderr);
    let rs = robots(&m).expect("robots");
    assert_eq!(rs.len(), n);
    let ticks = f(&m, "physics_steps") / 2.0;
    Run {
        steps_per_s: f(&m, "steps_per_s"),
        rtf: f(&m, "real_time_factor"),
        us_per_tick: f(&m, "wall_time_s") * 1e6 / ticks,
        rt_median_us: median(rs.iter().map(|r| f(r, "round_trip_us_median")).collect()),
        rt_p99_us: rs
            .iter()
            .map(|r| f(r, "round_trip_us_p99"))
            .fold(0.0, f64::max),
        missed: rs.iter().map(|r| r["missed_ticks"].as_u64().unwrap()).sum(),
    }
}

fn main() {
    let dir = out_dir("bench-scaling-scenarios");
    println!("binaries: {}", bin_dir().display());
    let mut rows = Vec::new();
    for n in SIZES {
        let path = dir.join(format!("scaling-{n}.toml"));
        std::fs::write(&path, scenario_toml(n)).expect("writing the scenario");
        let runs: Vec<Run> = (0..RUNS).map(|i| run_once(&path, n, i)).collect();
        let med = |g: fn(&Run) -> f64| median(runs.iter().map(g).collect());
        let steps = med(|r| r.steps_per_s);
        let us_tick = med(|r| r.us_per_tick);
        let row = (
            n,
            steps,
            med(|r| r.rtf),
            us_tick,
            med(|r| r.rt_median_us),
            med(|r| r.rt_p99_us),
            runs.iter().map(|r| r.missed).sum::<u64>(),
        );
        println!(
            "scaling_lockstep robots={n} runs={RUNS} steps_per_s_median={steps:.0} ticks_per_s_median={:.0} real_time_factor={:.2} wall_us_per_tick={us_tick:.0} us_per_tick_per_robot={:.0} round_trip_us_median={:.0} round_trip_us_p99={:.0} missed_ticks_total={} steps_per_s_runs={:?}",
            steps / 2.0,
            row.2,
            us_tick / n as f64,
            row.4,
            row.5,
            row.6,
            runs.iter().map(|r| r.steps_per_s.round()).collect::<Vec<_>>(),
        );
        rows.push(row);
    }
    let base = rows[0].3;
    println!("\n| robots | physics steps/s | ticks/s | real-time factor | wall µs/tick | µs/tick/robot | per-robot cost vs N=1 | marginal µs/tick per added robot | round trip median µs | round trip p99 µs (worst robot) |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (n, steps, rtf, us_tick, rt_med, rt_p99, _) in &rows {
        let per_robot = us_tick / *n as f64;
        let marginal = if *n > 1 {
            format!("{:.0}", (us_tick - base) / (*n as f64 - 1.0))
        } else {
            "—".into()
        };
        println!(
            "| {n} | {steps:.0} | {:.0} | {rtf:.2} | {us_tick:.0} | {per_robot:.0} | {:.2} | {marginal} | {rt_med:.0} | {rt_p99:.0} |",
            steps / 2.0,
            per_robot / base,
        );
    }
}
