//! The leader's velocity windows, looked up by control tick.
//!
//! A window `[from_tick, until_tick)` says what the command is for those ticks. In lockstep every
//! window the scripted leader sends agrees with every other, so "the most recently received window
//! covering tick k" gives the same answer whatever the delivery order: the run is deterministic.

use pacc_protocol::messages::leader::VelocityWindow;
use std::collections::VecDeque;

/// Windows older than this many ticks behind the current one are forgotten.
pub const KEEP_TICKS: u64 = 2000;
/// At most this many windows are kept.
pub const MAX_WINDOWS: usize = 4096;

/// Received velocity windows.
#[derive(Debug, Default, Clone)]
pub struct WindowStore {
    windows: VecDeque<VelocityWindow>,
}

impl WindowStore {
    /// Adds a (validated) window.
    pub fn insert(&mut self, w: VelocityWindow) {
        self.windows.push_back(w);
        if self.windows.len() > MAX_WINDOWS {
            self.windows.pop_front();
        }
    }

    /// The command for `tick`: the latest received window covering it.
    pub fn lookup(&self, tick: u64) -> Option<[f64; 3]> {
        self.windows
            .iter()
            .rev()
            .find(|w| w.covers(tick))
            .map(|w| [w.vx_m_s, w.vy_m_s, w.yaw_rate_rad_s])
    }

    /// Forgets windows that ended long before `tick`.
    pub fn prune(&mut self, tick: u64) {
        let horizon = tick.saturating_sub(KEEP_TICKS);
        self.windows.retain(|w| w.until_tick > horizon);
    }

    /// Number of windows held.
    pub fn len(&self) -> usize {
        self.windows.len()
    }

    /// Whether no window is held.
    pub fn is_empty(&self) -> bool {
        self.windows.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(from: u64, until: u64, vx: f64) -> VelocityWindow {
        VelocityWindow {
            from_tick: from,
            until_tick: until,
            vx_m_s: vx,
            vy_m_s: 0.0,
            yaw_rate_rad_s: 0.0,
        }
    }

    #[test]
    fn latest_covering_window_wins_and_gaps_are_none() {
        let mut s = WindowStore::default();
        s.insert(w(0, 100, 0.1));
        s.insert(w(50, 150, 0.2));
        assert_eq!(s.lookup(10), Some([0.1, 0.0, 0.0]));
        assert_eq!(s.lookup(60), Some([0.2, 0.0, 0.0]));
        assert_eq!(s.lookup(150), None);
        s.prune(100 + KEEP_TICKS);
        assert_eq!(s.len(), 1);
        s.prune(150 + KEEP_TICKS);
        assert!(s.is_empty());
    }
}
