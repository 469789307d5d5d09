//! Gamepad teleop through Linux's joystick interface (`/dev/input/js*`, the kernel's
//! `linux/joystick.h`): every event is 8 bytes (time in ms, value, type, number). It needs no
//! library and no udev; any pad the kernel knows (Xbox, PlayStation, Logitech…) shows up there.
//!
//! The mapping, for the common layout (Xbox numbering): the left stick's vertical axis (1,
//! pushed forward = negative) is the forward speed, its horizontal axis (0) the sideways speed,
//! the right stick's horizontal axis (3) the heading rate. The **dead-man button** (4, the left
//! shoulder button) must be held: while it is up, or when the pad is gone, the command is zero.
//! Each axis has a dead band around the centre; full deflection is the teleop limit.

use crate::teleop::{MAX_VX_M_S, MAX_VY_M_S, MAX_YAW_RATE_RAD_S};

/// An event's type: a button.
pub const JS_EVENT_BUTTON: u8 = 0x01;
/// An event's type: an axis.
pub const JS_EVENT_AXIS: u8 = 0x02;
/// Or-ed into the type of the synthetic events that report the initial state.
pub const JS_EVENT_INIT: u8 = 0x80;

/// The forward-speed axis (left stick, vertical; forward is negative).
pub const AXIS_FORWARD: u8 = 1;
/// The sideways axis (left stick, horizontal; left is negative).
pub const AXIS_SIDEWAYS: u8 = 0;
/// The heading-rate axis (right stick, horizontal; left is negative).
pub const AXIS_TURN: u8 = 3;
/// The dead-man button (left shoulder).
pub const BUTTON_DEADMAN: u8 = 4;
/// Deflections below this share of full scale count as centred.
pub const DEAD_BAND: f64 = 0.1;

/// One joystick event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JsEvent {
    /// Milliseconds, the driver's clock.
    pub time_ms: u32,
    /// Axis position (−32767…32767) or button state (0 / 1).
    pub value: i16,
    /// [`JS_EVENT_BUTTON`] or [`JS_EVENT_AXIS`], maybe with [`JS_EVENT_INIT`].
    pub kind: u8,
    /// The axis or button number.
    pub number: u8,
}

impl JsEvent {
    /// Decodes the kernel's `struct js_event` (native byte order).
    pub fn from_bytes(b: [u8; 8]) -> Self {
        Self {
            time_ms: u32::from_ne_bytes([b[0], b[1], b[2], b[3]]),
            value: i16::from_ne_bytes([b[4], b[5]]),
            kind: b[6],
            number: b[7],
        }
    }

    /// Encodes it as the kernel does (for tests and simulated pads).
    pub fn to_bytes(self) -> [u8; 8] {
        let t = self.time_ms.to_ne_bytes();
        let v = self.value.to_ne_bytes();
        [t[0], t[1], t[2], t[3], v[0], v[1], self.kind, self.number]
    }
}

/// The pad's state as far as teleop reads it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Pad {
    forward: f64,
    sideways: f64,
    turn: f64,
    deadman: bool,
}

/// A deflection −1…1 with the dead band applied.
fn deflection(value: i16) -> f64 {
    let x = (f64::from(value) / 32767.0).clamp(-1.0, 1.0);
    if x.abs() < DEAD_BAND {
        0.0
    } else {
        x
    }
}

impl Pad {
    /// Takes one event; returns whether the command may have changed.
    pub fn apply(&mut self, e: JsEvent) -> bool {
        match (e.kind & !JS_EVENT_INIT, e.number) {
            (JS_EVENT_AXIS, AXIS_FORWARD) => self.forward = -deflection(e.value),
            (JS_EVENT_AXIS, AXIS_SIDEWAYS) => self.sideways = -deflection(e.value),
            (JS_EVENT_AXIS, AXIS_TURN) => self.turn = -deflection(e.value),
            (JS_EVENT_BUTTON, BUTTON_DEADMAN) => self.deadman = e.value != 0,
            _ => return false,
        }
        true
    }

    /// The velocity command (vx, vy, yaw rate): zero unless the dead-man button is held.
    pub fn command(&self) -> [f64; 3] {
        if !self.deadman {
            return [0.0; 3];
        }
        [
            self.forward * MAX_VX_M_S,
            self.sideways * MAX_VY_M_S,
            self.turn * MAX_YAW_RATE_RAD_S,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(kind: u8, number: u8, value: i16) -> JsEvent {
        JsEvent {
            time_ms: 7,
            value,
            kind,
            number,
        }
    }

    #[test]
    fn events_round_trip_through_the_kernel_s_layout() {
        let e = ev(JS_EVENT_AXIS | JS_EVENT_INIT, 3, -1234);
        assert_eq!(JsEvent::from_bytes(e.to_bytes()), e);
    }

    #[test]
    fn sticks_drive_only_while_the_dead_man_button_is_held() {
        let mut p = Pad::default();
        assert!(p.apply(ev(JS_EVENT_AXIS, AXIS_FORWARD, -16384)));
        assert!(p.apply(ev(JS_EVENT_AXIS, AXIS_TURN, 32767)));
        assert_eq!(p.command(), [0.0; 3], "dead-man up");
        p.apply(ev(JS_EVENT_BUTTON, BUTTON_DEADMAN, 1));
        let c = p.command();
        assert!((c[0] - 0.5 * MAX_VX_M_S).abs() < 1e-4, "{c:?}");
        assert_eq!(c[1], 0.0);
        assert!(
            (c[2] + MAX_YAW_RATE_RAD_S).abs() < 1e-9,
            "right is a negative rate"
        );
        // Within the dead band: centred.
        p.apply(ev(JS_EVENT_AXIS, AXIS_FORWARD, -3000));
        assert_eq!(p.command()[0], 0.0);
        // Released: zero, whatever the sticks say.
        p.apply(ev(JS_EVENT_BUTTON, BUTTON_DEADMAN, 0));
        assert_eq!(p.command(), [0.0; 3]);
        // Other buttons and axes change nothing; the initial-state events count.
        assert!(!p.apply(ev(JS_EVENT_BUTTON, 0, 1)));
        assert!(p.apply(ev(JS_EVENT_BUTTON | JS_EVENT_INIT, BUTTON_DEADMAN, 1)));
        assert_eq!(p.command()[2], -MAX_YAW_RATE_RAD_S);
    }
}
