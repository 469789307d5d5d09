//! The link with the sim-server as the loop sees it: the last frame answered, the sim-server's
//! liveliness, and from those whether a frame is a duplicate or starts a new episode.

use pacc_protocol::messages::sim_to_agent::SensorFrame;
use std::time::Instant;

/// The first frame a process sees counts as joining a running episode from this simulated time
/// on (earlier: an ordinary start, the first frames having been skipped or dropped).
pub const JOIN_AFTER_S: f64 = 0.5;

/// A frame this much simulated time after the one answered last means the episode went on
/// without this agent (its link was down, the sim-server put its robot in the safe mode): the
/// controller's state is stale, and the agent starts over from the robot's.
pub const GAP_S: f64 = 0.5;

/// What to do with a sensor frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admit {
    /// The sim-server sent this tick again: skip it.
    Duplicate,
    /// Answer it, restarting the agent first (why) or not.
    Answer(Option<&'static str>),
}

/// What happened to the link with the sim-server.
#[derive(Debug, Default)]
pub struct Link {
    /// The sim-server's token went away; the next frame starts a new episode.
    pub sim_lost: bool,
    /// After stale data: when frames started arriving again (the first ones out of a link that
    /// comes back are the backlog of the cut).
    pub back_at: Option<Instant>,
    /// The tick answered last.
    pub last_tick: Option<u64>,
    /// The simulated time of that tick.
    pub last_time_s: Option<f64>,
    /// When a frame was last admitted.
    pub last_frame_at: Option<Instant>,
}

impl Link {
    /// The sim-server's liveliness token appeared (`up`) or went away.
    pub fn on_sim_alive(&mut self, up: bool) {
        if up {
            tracing::info!("sim-server up");
        } else {
            tracing::warn!("sim-server gone: waiting for it to come back");
            self.sim_lost = true;
        }
    }

    /// Whether `frame` is a duplicate, or starts a new episode (`stale`: the robot was made safe
    /// for stale data).
    pub fn admit(&self, frame: &SensorFrame, stale: bool) -> Admit {
        Admit::Answer(match self.last_tick {
            // The sim-server sent this tick again (this agent came up while it waited).
            Some(t) if frame.tick == t && !self.sim_lost => return Admit::Duplicate,
            Some(t) if frame.tick < t => Some("the tick went backwards: new episode"),
            _ if self.sim_lost => Some("first frame from the sim-server after it came back"),
            _ if stale => Some("sensor data back after being stale"),
            Some(_)
                if self
                    .last_time_s
                    .is_some_and(|t| frame.sim_time_s - t > GAP_S) =>
            {
                Some("frames missed: the episode went on without this agent")
            }
            None if frame.sim_time_s >= JOIN_AFTER_S => Some("joined a running episode"),
            _ => None,
        })
    }

    /// `frame` is answered.
    pub fn answered(&mut self, frame: &SensorFrame) {
        self.last_tick = Some(frame.tick);
        self.last_time_s = Some(frame.sim_time_s);
    }

    /// The agent restarted: the link is fresh again.
    pub fn restarted(&mut self) {
        self.sim_lost = false;
        self.back_at = None;
    }
}
