//! Waiting in the multi-process tests. A test waits on its run's own events (a log line, the
//! simulated time its files have reached, a message), never on a guess of how long a run takes
//! on this machine; [`HANG`] only stops a test that would otherwise hang.
//!
//! Where a test must act on the wall clock while a lockstep run goes on (a kill, a freeze, a
//! client that holds a button), the run is paced (`pacc run --paced`, `pacc-sim --paced`):
//! lockstep that never runs faster than the wall clock, so a run of D simulated seconds lasts
//! at least D seconds on a fast idle machine, and a loaded machine only slows it down.

use crate::Proc;
use std::path::Path;
use std::time::{Duration, Instant};

/// The bound of every wait that should end on an event: long enough that no machine's speed
/// reaches it, short enough that a hung test still ends.
pub const HANG: Duration = Duration::from_secs(600);

/// The simulated time (`sim_time_s`) of the last whole row of a CSV that `pacc run` writes (its
/// rows go out once a simulated second); None before the first row.
pub fn csv_sim_time(path: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let col = lines.next()?.split(',').position(|c| c == "sim_time_s")?;
    // A torn last line (no newline yet) is not a row.
    let whole = if text.ends_with('\n') { 0 } else { 1 };
    let rows: Vec<&str> = lines.collect();
    let last = rows.len().checked_sub(1 + whole)?;
    rows[last].split(',').nth(col)?.parse().ok()
}

/// Waits until the run writing into `out` has recorded `t_s` simulated seconds of robot 0's
/// ground truth, while `run` (its launcher) runs; panics with the launcher's log otherwise.
/// Returns the simulated time reached.
pub fn until_sim_time(run: &mut Proc, out: &Path, t_s: f64) -> f64 {
    let csv = out.join("robot-0-ground-truth.csv");
    let end = Instant::now() + HANG;
    loop {
        if let Some(t) = csv_sim_time(&csv).filter(|t| *t >= t_s) {
            return t;
        }
        assert!(
            run.running() && Instant::now() < end,
            "the run never reached {t_s} s simulated; launcher:\n{}",
            run.log_text()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_whole_row_gives_the_time() {
        let dir = std::env::temp_dir().join(format!("pacc-wait-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.csv");
        std::fs::write(&p, "tick,sim_time_s,x\n").unwrap();
        assert_eq!(csv_sim_time(&p), None);
        std::fs::write(&p, "tick,sim_time_s,x\n1,0.5,3\n2,1.0,4\n3,1.").unwrap();
        assert_eq!(csv_sim_time(&p), Some(1.0));
        std::fs::write(&p, "tick,sim_time_s,x\n1,0.5,3\n2,1.0,4\n3,1.5,5\n").unwrap();
        assert_eq!(csv_sim_time(&p), Some(1.5));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
