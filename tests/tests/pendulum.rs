//! The paper's pendulum check (Sec. IV-A) on the main job, `rr-rigid-flat`, closed loop in
//! MuJoCo with every agent a separate process over Zenoh, lockstep.
//!
//! Table II's joint-3 spring stiffens the third link, so the carried bar does not ring at the
//! paper's 2π√(DE/g) but at the period `metrics.json` predicts from the spring, DE, the bar's
//! mass and the run's own mean lean and load (`deploy/src/pendulum.rs`). Proves, for each robot:
//! the dominant period of its estimated longitudinal arm force is within 10 % of that
//! prediction, and more than 10 % away from the gait's half cycle (the crawl's own rhythm in
//! the force, which a period of about 1 s could otherwise be).

use pacc_tests::{num as f, robots, run_shipped};

#[test]
fn the_rigid_bar_rings_at_its_predicted_period_not_at_the_gaits() {
    let (m, _) = run_shipped("rr-rigid-flat.toml", "pendulum-rr-rigid-flat", &[]);
    let rs = robots(&m).unwrap();
    assert_eq!(rs.len(), 2, "{m}");
    for r in &rs {
        let id = &r["id"];
        let p = &r["pendulum"];
        assert!(p.is_object(), "robot {id} has no pendulum check: {r}");
        let measured = f(p, "measured_period_s");
        let predicted = f(p, "predicted_period_s");
        let half_cycle = f(p, "gait_half_cycle_s");
        println!(
            "robot {id}: measured {measured:.3} s, predicted {predicted:.3} s (lean {:.3} rad, \
             H {:.1} N, W {:.1} N), longest {:.3} s, paper {:.3} s, half gait cycle {half_cycle:.3} s",
            f(p, "lean_rad"),
            f(p, "tension_n"),
            f(p, "load_n"),
            f(p, "longest_period_s"),
            f(p, "paper_period_s"),
        );
        // The metric is the force analysis' own period, over the same window.
        assert_eq!(measured, f(r, "fx_period_s"), "{r}");
        // The bar was carried under load: the links lean towards each other and are pulled.
        assert!(
            f(p, "lean_rad") > 0.1 && f(p, "tension_n") > 5.0 && f(p, "load_n") > 20.0,
            "robot {id}: {p}"
        );
        assert!(
            (measured - predicted).abs() / predicted < 0.10,
            "robot {id}: measured {measured:.3} s vs predicted {predicted:.3} s"
        );
        assert!(
            (measured - half_cycle).abs() / half_cycle > 0.10,
            "robot {id}: measured {measured:.3} s is the gait's half cycle {half_cycle:.3} s"
        );
    }
}
