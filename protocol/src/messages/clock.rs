//! Sim-server → leader and recorder, on `pacc/<world>/clock`.

use crate::scenario::StepMode;
use serde::{Deserialize, Serialize};

/// The state of the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RunState {
    /// Waiting for the agents (and the leader) to come up.
    Waiting,
    /// Stepping.
    Running,
    /// The run is over: `tick` is the last one.
    Finished,
}

/// The sim-server's clock, published every control tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The control tick about to be stepped.
    pub tick: u64,
    /// Simulated time at `tick`.
    pub sim_time_s: f64,
    /// Control period.
    pub control_dt_s: f64,
    /// Lockstep or real-time.
    pub step_mode: StepMode,
    /// Run state.
    pub state: RunState,
    /// Total ticks of the run.
    pub total_ticks: u64,
}
