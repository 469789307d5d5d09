//! What Foxglove's Teleop panel publishes, read as the operator's command: a
//! `geometry_msgs/Twist` (ROS 1's name) or `geometry_msgs/msg/Twist` (ROS 2's) in JSON,
//! `{"linear":{"x":..,"y":..,"z":..},"angular":{"x":..,"y":..,"z":..}}`. `linear.x` is the
//! forward speed, `linear.y` the sideways speed, `angular.z` the heading rate (ROS's REP 103:
//! x forward, y left, z up, as the robot's horizontal frame); the other three are ignored. A
//! field left out is zero (the panel fills only the axes it drives). Pure: no I/O.

use pacc_protocol::messages::leader::OperatorCommand;
use serde_json::Value;

/// The schema names of a Twist channel.
pub const TWIST_SCHEMAS: [&str; 2] = ["geometry_msgs/Twist", "geometry_msgs/msg/Twist"];
/// The one message encoding read.
pub const TWIST_ENCODING: &str = "json";

/// Whether a client channel of `schema_name` and `encoding` carries Twists this module reads.
pub fn is_twist_channel(schema_name: &str, encoding: &str) -> bool {
    TWIST_SCHEMAS.contains(&schema_name) && encoding == TWIST_ENCODING
}

/// Why a payload is not a usable Twist.
#[derive(Debug, Clone, PartialEq)]
pub enum TwistError {
    /// Not JSON at all.
    Json(String),
    /// JSON, but not an object (or `linear` / `angular` not objects).
    Shape(&'static str),
    /// A field read is not a number.
    NotANumber(&'static str),
    /// A field read is not finite (JSON has no NaN; a huge exponent can still overflow).
    NonFinite(&'static str),
}

impl std::fmt::Display for TwistError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TwistError::Json(e) => write!(f, "not JSON: {e}"),
            TwistError::Shape(what) => write!(f, "{what} is not an object"),
            TwistError::NotANumber(field) => write!(f, "{field} is not a number"),
            TwistError::NonFinite(field) => write!(f, "{field} is not finite"),
        }
    }
}

impl std::error::Error for TwistError {}

/// `obj[part][axis]` as a number, zero when absent (or null).
fn component(
    obj: &serde_json::Map<String, Value>,
    part: &'static str,
    axis: &str,
    name: &'static str,
) -> Result<f64, TwistError> {
    let inner = match obj.get(part) {
        None | Some(Value::Null) => return Ok(0.0),
        Some(Value::Object(m)) => m,
        Some(_) => return Err(TwistError::Shape(part)),
    };
    match inner.get(axis) {
        None | Some(Value::Null) => Ok(0.0),
        Some(v) => {
            let x = v.as_f64().ok_or(TwistError::NotANumber(name))?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(TwistError::NonFinite(name))
            }
        }
    }
}

/// The operator's command of one JSON Twist, clamped to the teleop limits.
pub fn parse_twist(payload: &[u8]) -> Result<OperatorCommand, TwistError> {
    let v: Value = serde_json::from_slice(payload).map_err(|e| TwistError::Json(e.to_string()))?;
    let obj = v.as_object().ok_or(TwistError::Shape("the message"))?;
    let cmd = OperatorCommand {
        vx_m_s: component(obj, "linear", "x", "linear.x")?,
        vy_m_s: component(obj, "linear", "y", "linear.y")?,
        yaw_rate_rad_s: component(obj, "angular", "z", "angular.z")?,
    };
    Ok(cmd.clamped())
}

#[cfg(test)]
mod tests {
    use super::*;
    use pacc_protocol::messages::leader::{MAX_VX_M_S, MAX_VY_M_S, MAX_YAW_RATE_RAD_S};

    fn parse(s: &str) -> Result<[f64; 3], TwistError> {
        parse_twist(s.as_bytes()).map(|c| c.as_array())
    }

    #[test]
    fn a_teleop_panel_twist_is_forward_sideways_and_heading_rate() {
        let full = r#"{"linear":{"x":0.3,"y":-0.1,"z":9.0},"angular":{"x":9.0,"y":9.0,"z":0.25}}"#;
        assert_eq!(parse(full), Ok([0.3, -0.1, 0.25]));
        assert_eq!(
            parse(r#"{"linear":{"x":-0.2,"y":0,"z":0}}"#),
            Ok([-0.2, 0.0, 0.0])
        );
    }

    #[test]
    fn missing_fields_are_zero() {
        assert_eq!(parse("{}"), Ok([0.0; 3]));
        assert_eq!(parse(r#"{"angular":{"z":-0.4}}"#), Ok([0.0, 0.0, -0.4]));
        assert_eq!(
            parse(r#"{"linear":{"y":0.1},"angular":null}"#),
            Ok([0.0, 0.1, 0.0])
        );
    }

    #[test]
    fn garbage_is_refused_with_its_reason() {
        assert!(matches!(parse("not json"), Err(TwistError::Json(_))));
        assert!(matches!(parse(""), Err(TwistError::Json(_))));
        assert!(matches!(
            parse_twist(&[0xff, 0x00]),
            Err(TwistError::Json(_))
        ));
        assert_eq!(parse("[1, 2]"), Err(TwistError::Shape("the message")));
        assert_eq!(parse(r#"{"linear":3}"#), Err(TwistError::Shape("linear")));
        assert_eq!(
            parse(r#"{"linear":{"x":"fast"}}"#),
            Err(TwistError::NotANumber("linear.x"))
        );
        assert_eq!(
            parse(r#"{"angular":{"z":true}}"#),
            Err(TwistError::NotANumber("angular.z"))
        );
    }

    #[test]
    fn nan_and_overflow_are_refused() {
        // JSON has no NaN or infinity literal; a number too big for f64 must not get through.
        assert!(matches!(
            parse(r#"{"linear":{"x":NaN}}"#),
            Err(TwistError::Json(_))
        ));
        assert!(parse(r#"{"linear":{"x":Infinity}}"#).is_err());
        assert!(parse(r#"{"linear":{"x":1e999}}"#).is_err());
    }

    #[test]
    fn commands_are_clamped_to_the_teleop_limits() {
        assert_eq!(
            parse(r#"{"linear":{"x":5,"y":-5},"angular":{"z":-5}}"#),
            Ok([MAX_VX_M_S, -MAX_VY_M_S, -MAX_YAW_RATE_RAD_S])
        );
    }

    #[test]
    fn only_json_twist_channels_are_read() {
        assert!(is_twist_channel("geometry_msgs/Twist", "json"));
        assert!(is_twist_channel("geometry_msgs/msg/Twist", "json"));
        assert!(!is_twist_channel("geometry_msgs/msg/Twist", "cdr"));
        assert!(!is_twist_channel("geometry_msgs/TwistStamped", "json"));
        assert!(!is_twist_channel("", "json"));
    }
}
