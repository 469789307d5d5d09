//! The progress display of a run: a bar of the sim-server's ticks and its state.

use pacc_protocol::messages::clock::{Clock, RunState};

/// The bar (hidden in quiet runs, e.g. side by side in a sweep).
pub struct Progress {
    bar: indicatif::ProgressBar,
}

impl Progress {
    /// A bar of `total` ticks.
    pub fn new(total: u64, quiet: bool) -> Self {
        let bar = if quiet {
            indicatif::ProgressBar::hidden()
        } else {
            indicatif::ProgressBar::new(total)
        };
        bar.set_length(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} ticks  {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Self { bar }
    }

    /// Shows the clock's tick and state.
    pub fn clock(&self, c: &Clock) {
        self.bar.set_position(c.tick);
        self.bar.set_message(clock_message(c));
    }

    /// Runs `f` (which logs) with the bar out of the way.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.bar.suspend(f)
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// The text beside the bar: simulated time and run state.
pub fn clock_message(c: &Clock) -> String {
    let state = match c.state {
        RunState::Waiting => "waiting for agents",
        RunState::Running => "running",
        RunState::Finished => "finished",
    };
    format!("t = {:.2} s  {state}", c.sim_time_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pacc_protocol::scenario::StepMode;

    #[test]
    fn the_message_shows_simulated_time_and_state() {
        let mut c = Clock {
            tick: 1234,
            sim_time_s: 2.468,
            control_dt_s: 0.002,
            step_mode: StepMode::Lockstep,
            state: RunState::Waiting,
            total_ticks: 5000,
        };
        assert_eq!(clock_message(&c), "t = 2.47 s  waiting for agents");
        c.state = RunState::Finished;
        assert_eq!(clock_message(&c), "t = 2.47 s  finished");
        let p = Progress::new(5000, true);
        p.clock(&c);
        assert_eq!(p.bar.position(), 1234);
    }
}
