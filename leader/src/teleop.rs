//! Terminal teleoperation: each key acts as it is pressed (the terminal in key-at-a-time mode,
//! [`crate::terminal`]); keys that arrive together apply in order.
//!
//! `w` / `s`: forward speed up / down by 0.05 m/s; `a` / `d`: heading rate left / right by
//! 0.1 rad/s; `q` / `e`: lateral speed left / right by 0.05 m/s; space or `x`: stop.

/// Limits of the teleop command, shared with the remote operator's bridge (in `protocol`, so
/// that the launcher clamps a Foxglove Teleop panel's command to the same values).
pub use pacc_protocol::messages::leader::{MAX_VX_M_S, MAX_VY_M_S, MAX_YAW_RATE_RAD_S};

/// Applies keys to the command (vx, vy, yaw rate).
pub fn apply_keys(mut cmd: [f64; 3], keys: &str) -> [f64; 3] {
    for k in keys.chars() {
        match k {
            'w' => cmd[0] += 0.05,
            's' => cmd[0] -= 0.05,
            'q' => cmd[1] += 0.05,
            'e' => cmd[1] -= 0.05,
            'a' => cmd[2] += 0.1,
            'd' => cmd[2] -= 0.1,
            ' ' | 'x' => cmd = [0.0; 3],
            _ => {}
        }
    }
    [
        cmd[0].clamp(-MAX_VX_M_S, MAX_VX_M_S),
        cmd[1].clamp(-MAX_VY_M_S, MAX_VY_M_S),
        cmd[2].clamp(-MAX_YAW_RATE_RAD_S, MAX_YAW_RATE_RAD_S),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_accumulate_clamp_and_stop() {
        let c = apply_keys([0.0; 3], "wwa");
        assert!((c[0] - 0.1).abs() < 1e-12 && (c[2] - 0.1).abs() < 1e-12);
        assert_eq!(apply_keys(c, "x"), [0.0; 3]);
        assert_eq!(apply_keys([0.0; 3], &"w".repeat(50))[0], MAX_VX_M_S);
    }
}
