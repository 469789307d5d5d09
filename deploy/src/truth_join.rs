//! Pairs each robot's telemetry with the simulator's ground truth of the same tick, for the
//! telemetry CSV that shows the agent's estimate next to the truth.
//!
//! The two arrive on different keys in no guaranteed order. A telemetry message waits until the
//! truth of its tick comes, or until it is clearly too old for that ([`HOLD_TICKS`] newer
//! traffic of the robot has arrived), and is then handed out without one. A truth that comes
//! first waits, in a bounded map, for its telemetry. Rows are handed out in tick order and none
//! is dropped: [`TruthJoin::drain`] hands out whatever is still held at the end of a run.

use pacc_protocol::messages::report::{GroundTruth, Telemetry};
use std::collections::BTreeMap;

/// How many ticks newer traffic (telemetry or truth) of the same robot must have arrived
/// before a telemetry message stops waiting for its truth.
pub const HOLD_TICKS: u64 = 200;
/// Most telemetry messages held at once: past it the oldest is handed out without waiting,
/// should the ticks stop advancing.
const MAX_HELD: usize = 1024;
/// Most truths held at once while waiting for their telemetry: past it the oldest is dropped
/// from the join (it stays in the ground-truth CSV).
const MAX_EARLY_TRUTHS: usize = 256;

/// A telemetry message with the truth of its tick, when that arrived in time.
pub type Joined = (Telemetry, Option<GroundTruth>);

/// One robot's join of telemetry and ground truth by tick.
#[derive(Debug, Default)]
pub struct TruthJoin {
    /// Telemetry waiting for its truth, by (tick, arrival number): two messages of one tick
    /// both stay.
    held: BTreeMap<(u64, u64), Telemetry>,
    /// Truths waiting for their telemetry, by tick.
    truths: BTreeMap<u64, GroundTruth>,
    /// Newest tick seen on either key.
    newest_tick: u64,
    arrivals: u64,
}

impl TruthJoin {
    /// Takes a telemetry message; returns the rows now ready to write, in tick order.
    pub fn telemetry(&mut self, t: Telemetry) -> Vec<Joined> {
        self.newest_tick = self.newest_tick.max(t.tick);
        self.arrivals += 1;
        self.held.insert((t.tick, self.arrivals), t);
        self.ready()
    }

    /// Takes a ground-truth message; returns the rows now ready to write, in tick order.
    pub fn truth(&mut self, g: GroundTruth) -> Vec<Joined> {
        self.newest_tick = self.newest_tick.max(g.tick);
        self.truths.insert(g.tick, g);
        self.ready()
    }

    /// Hands out every held row, with its truth if that came (the end of a run).
    pub fn drain(&mut self) -> Vec<Joined> {
        let held = std::mem::take(&mut self.held);
        let rows = held
            .into_iter()
            .map(|((tick, _), t)| (t, self.truths.remove(&tick)))
            .collect();
        self.truths.clear();
        rows
    }

    /// Telemetry messages still waiting.
    pub fn held(&self) -> usize {
        self.held.len()
    }

    /// Pops rows from the front while the front has its truth or waited long enough, then
    /// forgets truths too old to be joined.
    fn ready(&mut self) -> Vec<Joined> {
        let mut out = Vec::new();
        while let Some(&(tick, _)) = self.held.keys().next() {
            let too_old = tick.saturating_add(HOLD_TICKS) <= self.newest_tick;
            let crowded = self.held.len() > MAX_HELD;
            if !too_old && !crowded && !self.truths.contains_key(&tick) {
                break;
            }
            if let Some((_, t)) = self.held.pop_first() {
                out.push((t, self.truths.remove(&tick)));
            }
        }
        let newest = self.newest_tick;
        self.truths
            .retain(|tick, _| tick.saturating_add(HOLD_TICKS) > newest);
        while self.truths.len() > MAX_EARLY_TRUTHS {
            self.truths.pop_first();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pacc_protocol::RobotId;

    fn telemetry(tick: u64) -> Telemetry {
        let mut t: Telemetry = crate::recorder::tests::telemetry(tick);
        t.robot = RobotId(0);
        t
    }

    fn truth(tick: u64) -> GroundTruth {
        GroundTruth {
            robot: RobotId(0),
            tick,
            sim_time_s: tick as f64 * 0.002,
            base_pos_m: [tick as f64, 0.0, 0.3],
            base_rpy_rad: [0.0; 3],
            base_lin_vel_m_s: [0.5, 0.0, 0.0],
            hook_force_world_n: None,
        }
    }

    fn ticks(rows: &[Joined]) -> Vec<(u64, Option<u64>)> {
        rows.iter()
            .map(|(t, g)| (t.tick, g.map(|g| g.tick)))
            .collect()
    }

    #[test]
    fn a_telemetry_waits_for_its_truth_and_a_truth_for_its_telemetry() {
        let mut j = TruthJoin::default();
        assert!(j.telemetry(telemetry(10)).is_empty());
        assert_eq!(ticks(&j.truth(truth(10))), [(10, Some(10))]);
        assert!(j.truth(truth(20)).is_empty());
        assert_eq!(ticks(&j.telemetry(telemetry(20))), [(20, Some(20))]);
        assert_eq!(j.held(), 0);
        assert!(j.drain().is_empty());
    }

    #[test]
    fn a_telemetry_without_truth_goes_out_once_too_old_and_keeps_the_tick_order() {
        let mut j = TruthJoin::default();
        assert!(j.telemetry(telemetry(5)).is_empty());
        // The next one has its truth but waits behind the older row.
        assert!(j.truth(truth(10)).is_empty());
        assert!(j.telemetry(telemetry(10)).is_empty());
        assert!(j.truth(truth(200)).is_empty());
        assert_eq!(
            ticks(&j.truth(truth(205))),
            [(5, None), (10, Some(10))],
            "tick 5 is 200 ticks old"
        );
        assert_eq!(ticks(&j.drain()), []);
    }

    #[test]
    fn drain_hands_out_everything_held_in_tick_order() {
        let mut j = TruthJoin::default();
        j.telemetry(telemetry(30));
        j.telemetry(telemetry(20));
        j.truth(truth(30));
        assert_eq!(ticks(&j.drain()), [(20, None), (30, Some(30))]);
        assert_eq!(j.held(), 0);
    }

    #[test]
    fn early_truths_are_bounded() {
        let mut j = TruthJoin::default();
        for tick in 0..10_000 {
            j.truth(truth(tick));
        }
        assert!(j.truths.len() <= HOLD_TICKS as usize);
        // A truth too old to wait is forgotten: its late telemetry goes out without it.
        assert_eq!(ticks(&j.telemetry(telemetry(3))), [(3, None)]);
    }
}
