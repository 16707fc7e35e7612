//! The checks behind every message's `validate()`: numbers a receiver must be able to trust.
//!
//! The codec is about bytes, but a frame of valid postcard can still carry a NaN position or
//! a negative speed. Receivers act on these numbers (an agent steers by them), so decoding
//! runs `validate()` and refuses such values with an [`InvalidMessage`] naming the field.

/// Why a message that decoded cleanly still cannot be trusted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvalidMessage {
    #[error("{field} must be a finite number, got {value}")]
    NotFinite { field: &'static str, value: f64 },
    #[error("{field} must be positive, got {value}")]
    NotPositive { field: &'static str, value: f64 },
    #[error("{field} must not be negative, got {value}")]
    Negative { field: &'static str, value: f64 },
    /// A field that only makes sense with another one came without it.
    #[error("{field} is given without {missing}")]
    Unpaired { field: &'static str, missing: &'static str },
    /// A name inside the message (a defender id) is not 1 to 64 characters of
    /// `[A-Za-z0-9_-]`. The decoder cannot say which value: postcard drops the text of such
    /// errors.
    #[error("a defender id in the message is not 1 to 64 characters of [A-Za-z0-9_-]")]
    BadName,
    /// A JSON command's world velocity is not its `u`: its length must be `|u|`.
    #[error("Command.velocity has length {speed}, but |u| is {}", u.abs())]
    VelocityNotU { speed: f64, u: f64 },
    /// A list of an agent's own alarms holds another reason, or one twice, or out of order.
    #[error("{field} must list an agent's own alarms (outside, stale_sample, stale_pose, not_following) once each, in that order")]
    NotAgentAlarms { field: &'static str },
    /// Two fields that contradict each other (a departure's reason and its grace, say).
    #[error("{field} {why}")]
    Inconsistent { field: &'static str, why: &'static str },
}

pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, InvalidMessage> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InvalidMessage::NotFinite { field, value })
    }
}

pub(crate) fn positive(field: &'static str, value: f64) -> Result<(), InvalidMessage> {
    if finite(field, value)? > 0.0 {
        Ok(())
    } else {
        Err(InvalidMessage::NotPositive { field, value })
    }
}

pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<(), InvalidMessage> {
    // `-0.0 < 0.0` is false, so a negative zero passes, as it should.
    if finite(field, value)? < 0.0 {
        Err(InvalidMessage::Negative { field, value })
    } else {
        Ok(())
    }
}

/// Two optional fields that come together or not at all: both values when both are given,
/// `None` when neither is, [`InvalidMessage::Unpaired`] naming the one given alone.
pub(crate) fn paired(
    (field, value): (&'static str, Option<f64>),
    (other, other_value): (&'static str, Option<f64>),
) -> Result<Option<(f64, f64)>, InvalidMessage> {
    match (value, other_value) {
        (Some(a), Some(b)) => Ok(Some((a, b))),
        (None, None) => Ok(None),
        (Some(_), None) => Err(InvalidMessage::Unpaired { field, missing: other }),
        (None, Some(_)) => Err(InvalidMessage::Unpaired { field: other, missing: field }),
    }
}

pub(crate) fn point(field: &'static str, p: &[f64; 2]) -> Result<(), InvalidMessage> {
    finite(field, p[0])?;
    finite(field, p[1])?;
    Ok(())
}

pub(crate) fn optional_point(field: &'static str, p: &Option<[f64; 2]>) -> Result<(), InvalidMessage> {
    p.as_ref().map_or(Ok(()), |p| point(field, p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_field_and_value() {
        assert_eq!(
            positive("Grant.max_speed", -1.0).map_err(|e| e.to_string()),
            Err("Grant.max_speed must be positive, got -1".to_owned())
        );
        assert_eq!(positive("x", 0.0), Err(InvalidMessage::NotPositive { field: "x", value: 0.0 }));
        assert!(matches!(positive("x", f64::NAN), Err(InvalidMessage::NotFinite { .. })));
        assert!(matches!(point("p", &[0.0, f64::INFINITY]), Err(InvalidMessage::NotFinite { .. })));
        assert!(non_negative("age", -0.0).is_ok());
        assert!(matches!(non_negative("age", -1e-300), Err(InvalidMessage::Negative { .. })));
        assert!(optional_point("p", &None).is_ok());
        assert!(positive("x", f64::MIN_POSITIVE).is_ok() && point("p", &[f64::MAX, f64::MIN]).is_ok());
    }
}
