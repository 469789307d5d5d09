//! A remote operator drives the leader (`pacc-leader --remote`): each [`OperatorCommand`] on
//! `pacc/<world>/operator/cmd_vel` (Foxglove's Teleop panel, bridged by `pacc run
//! --foxglove-teleop`) becomes the teleop command, like a gamepad's.
//!
//! The panel publishes while a button is held, at its "publish rate" (1 Hz by default), and
//! may or may not send a zero on release. So the command is a **dead-man**: it falls to zero
//! when no command came for [`REMOTE_TIMEOUT`] (1.5 s of wall-clock time, half again the
//! panel's default period), whether the operator let go, the panel was closed or the network
//! went. The timing is in [`DeadMan`], pure (the time is passed in); the Zenoh bus polls it.

use crate::run::Event;
use pacc_protocol::decode;
use pacc_protocol::messages::leader::OperatorCommand;
use std::time::{Duration, Instant};

/// A remote command holds for this long after it arrived (wall clock). Longer than the 1 s
/// period of Foxglove's Teleop panel at its default publish rate; shorter than a robot
/// walking off.
pub const REMOTE_TIMEOUT: Duration = Duration::from_millis(1500);
/// How often the bus asks the dead-man whether the command ran out.
pub const WATCHDOG_EVERY: Duration = Duration::from_millis(100);

/// The event of an operator command sample on `key`: the command clamped to the teleop limits
/// if it decodes and is finite, else a bad message.
pub fn remote_event(key: &str, bytes: &[u8]) -> Event {
    match decode::<OperatorCommand>(bytes) {
        Ok(c) => match c.validate() {
            Ok(()) => Event::Remote(c.clamped().as_array()),
            Err(why) => Event::Bad(key.to_string(), why),
        },
        Err(e) => Event::Bad(key.to_string(), e.to_string()),
    }
}

/// The remote command's dead-man: a non-zero command holds for `timeout` after it arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeadMan {
    timeout: Duration,
    /// When the non-zero command in force arrived (None: the command is zero).
    held_since: Option<Instant>,
}

impl DeadMan {
    /// A dead-man with `timeout`, no command held.
    pub fn new(timeout: Duration) -> Self {
        Self {
            timeout,
            held_since: None,
        }
    }

    /// A command arrived at `now`: a non-zero one holds until `now + timeout`, a zero one
    /// leaves nothing to time out.
    pub fn on_command(&mut self, cmd: [f64; 3], now: Instant) {
        self.held_since = (cmd != [0.0; 3]).then_some(now);
    }

    /// Whether the command held ran out by `now`: true once, then nothing is held until the
    /// next non-zero command.
    pub fn expired(&mut self, now: Instant) -> bool {
        match self.held_since {
            Some(t) if now.saturating_duration_since(t) >= self.timeout => {
                self.held_since = None;
                true
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::Route;
    use crate::run::{Leader, TELEOP_WINDOW_TICKS};
    use pacc_protocol::encode;
    use pacc_protocol::keys::Keys;
    use pacc_protocol::messages::clock::{Clock, RunState};
    use pacc_protocol::messages::leader::{MAX_VX_M_S, MAX_YAW_RATE_RAD_S};
    use pacc_protocol::scenario::{Scenario, StepMode};
    use pacc_protocol::WorldName;

    const KEY: &str = "pacc/w/operator/cmd_vel";

    fn cmd(vx_m_s: f64, vy_m_s: f64, yaw_rate_rad_s: f64) -> Vec<u8> {
        encode(&OperatorCommand {
            vx_m_s,
            vy_m_s,
            yaw_rate_rad_s,
        })
    }

    #[test]
    fn commands_are_clamped_and_bad_ones_counted_not_used() {
        assert_eq!(
            remote_event(KEY, &cmd(0.3, 0.0, -0.1)),
            Event::Remote([0.3, 0.0, -0.1])
        );
        assert_eq!(
            remote_event(KEY, &cmd(5.0, 0.0, -5.0)),
            Event::Remote([MAX_VX_M_S, 0.0, -MAX_YAW_RATE_RAD_S])
        );
        assert_eq!(
            remote_event(KEY, &cmd(f64::NAN, 0.0, 0.0)),
            Event::Bad(KEY.into(), "non-finite velocity".into())
        );
        for garbage in [&b""[..], b"\x0c\x00abc", b"not an operator command at all"] {
            assert!(
                matches!(remote_event(KEY, garbage), Event::Bad(k, _) if k == KEY),
                "{garbage:?}"
            );
        }
    }

    #[test]
    fn a_command_holds_until_the_timeout_then_falls_once() {
        let t0 = Instant::now();
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        let mut d = DeadMan::new(REMOTE_TIMEOUT);
        assert!(!d.expired(at(10_000)), "nothing held, nothing to time out");
        d.on_command([0.3, 0.0, 0.0], at(0));
        assert!(!d.expired(at(1000)));
        // The panel's next message, 1 s later (its default rate): held again from there.
        d.on_command([0.3, 0.0, 0.0], at(1000));
        assert!(!d.expired(at(2400)));
        assert!(d.expired(at(2500)), "1.5 s after the last command");
        assert!(!d.expired(at(2600)), "falls once");
        // A zero (a stop on release) leaves nothing to time out.
        d.on_command([0.2, 0.0, 0.0], at(3000));
        d.on_command([0.0; 3], at(3100));
        assert!(!d.expired(at(9000)));
        // A clock that goes back does not expire anything.
        d.on_command([0.0, 0.0, 0.1], at(5000));
        assert!(!d.expired(at(4000)));
    }

    #[test]
    fn the_leader_drives_by_the_remote_command_and_stops_on_its_zero() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/scenarios/walk.toml");
        let s = Scenario::from_path(path).expect("walk.toml");
        let keys = Keys::new(WorldName::new("w".to_string()).unwrap());
        let route = Route::of(&s, &keys).unwrap();
        let mut leader = Leader::new(&s, &route, true);
        let clock = |tick| {
            Event::Clock(Clock {
                tick,
                sim_time_s: tick as f64 * 0.002,
                control_dt_s: 0.002,
                step_mode: StepMode::Lockstep,
                state: RunState::Running,
                total_ticks: 11_000,
            })
        };
        leader.on_event(clock(300));
        leader.on_event(remote_event(KEY, &cmd(0.3, 0.0, 0.0)));
        let w = leader.windows();
        assert_eq!(w.len(), 1, "teleop: one short window, not the script's");
        assert_eq!(
            (w[0].from_tick, w[0].until_tick, w[0].vx_m_s),
            (300, 300 + TELEOP_WINDOW_TICKS, 0.3)
        );
        // The dead-man's zero, as the bus sends it when the command ran out.
        let t0 = Instant::now();
        let mut d = DeadMan::new(REMOTE_TIMEOUT);
        d.on_command([0.3, 0.0, 0.0], t0);
        assert!(d.expired(t0 + REMOTE_TIMEOUT));
        leader.on_event(clock(1000));
        leader.on_event(Event::Remote([0.0; 3]));
        let w = leader.windows();
        assert_eq!((w[0].from_tick, w[0].vx_m_s), (1000, 0.0));
    }
}
