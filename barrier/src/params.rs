//! Validated parameters of the intruder and of a defender, and the typed errors that say
//! why a combination cannot be used with the paper's guarantee.

use serde::{Deserialize, Serialize};

/// Why a set of parameters is outside the paper's assumptions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("{name} must be a finite number, got {value}")]
    NonFinite { name: &'static str, value: f64 },
    #[error("{name} must be positive, got {value}")]
    NonPositive { name: &'static str, value: f64 },
    #[error("epsilon must be non-negative, got {0}")]
    NegativeEpsilon(f64),
    #[error(
        "defender speed v_D = {v_d} exceeds the intruder speed v_A = {v_a} (the paper needs v_D <= v_A)"
    )]
    DefenderFaster { v_d: f64, v_a: f64 },
    #[error("guard s = {s} must exceed epsilon * v_D / v_A = {min}")]
    GuardTooSmall { s: f64, min: f64 },
    #[error("stretch length {length} is shorter than the defender's span 2s = {min} (64)")]
    StretchTooShort { length: f64, min: f64 },
    #[error("stretch length {length} is not below the capacity l* = {capacity} (64)")]
    OverCapacity { length: f64, capacity: f64 },
    #[error("gain gamma = {gamma} is below the bound (63) = {bound}")]
    GainTooSmall { gamma: f64, bound: f64 },
}

pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError::NonFinite { name, value })
    }
}

pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, ParamError> {
    if finite(name, value)? > 0.0 {
        Ok(value)
    } else {
        Err(ParamError::NonPositive { name, value })
    }
}

/// What is known of the intruder: its top speed `v_A` and the smoothing constant `ε` of (4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IntruderLimits {
    v_a: f64,
    epsilon: f64,
}

impl IntruderLimits {
    /// `v_A > 0` and `ε >= 0`, both finite. (The paper asks `ε > 0` for differentiability;
    /// `ε = 0` only loses it where the intruder stands on an endpoint, and is accepted so the
    /// un-smoothed figures can be computed.)
    pub fn new(v_a: f64, epsilon: f64) -> Result<Self, ParamError> {
        positive("intruder max_speed", v_a)?;
        if finite("epsilon", epsilon)? < 0.0 {
            return Err(ParamError::NegativeEpsilon(epsilon));
        }
        Ok(Self { v_a, epsilon })
    }

    /// The intruder's top speed `v_A`.
    #[inline]
    pub fn v_a(&self) -> f64 {
        self.v_a
    }

    /// The smoothing constant `ε` of (4).
    #[inline]
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }
}

/// A defender's top speed `v_D` and guard half-length `s`, checked against the intruder:
/// `0 < v_D <= v_A` and `s > ε v_D / v_A` (Proposition 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DefenderParams {
    v_d: f64,
    s: f64,
}

impl DefenderParams {
    pub fn new(v_d: f64, s: f64, limits: &IntruderLimits) -> Result<Self, ParamError> {
        positive("defender max_speed", v_d)?;
        positive("guard", s)?;
        if v_d > limits.v_a() {
            return Err(ParamError::DefenderFaster { v_d, v_a: limits.v_a() });
        }
        let min = limits.epsilon() * v_d / limits.v_a();
        if s <= min {
            return Err(ParamError::GuardTooSmall { s, min });
        }
        Ok(Self { v_d, s })
    }

    /// The defender's top speed `v_D`.
    #[inline]
    pub fn v_d(&self) -> f64 {
        self.v_d
    }

    /// The guard half-length `s`.
    #[inline]
    pub fn s(&self) -> f64 {
        self.s
    }

    /// The capacity `ℓ*(v_D, s)` of (25), or `None` when `v_D = v_A` (26): then any
    /// `ℓ >= 2s` can be held.
    pub fn capacity(&self, limits: &IntruderLimits) -> Option<f64> {
        crate::equations::capacity(self.v_d, self.s, limits.v_a(), limits.epsilon())
    }

    /// Checks (64)/(66): `2s <= ℓ < ℓ*`, the lengths this defender can hold.
    pub fn check_length(&self, length: f64, limits: &IntruderLimits) -> Result<(), ParamError> {
        positive("stretch length", length)?;
        let min = 2.0 * self.s;
        if length < min {
            return Err(ParamError::StretchTooShort { length, min });
        }
        match self.capacity(limits) {
            Some(capacity) if length >= capacity => Err(ParamError::OverCapacity { length, capacity }),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_each_bad_parameter() {
        assert!(matches!(IntruderLimits::new(f64::NAN, 0.001), Err(ParamError::NonFinite { .. })));
        assert!(matches!(IntruderLimits::new(0.0, 0.001), Err(ParamError::NonPositive { .. })));
        assert!(matches!(IntruderLimits::new(10.0, -1.0), Err(ParamError::NegativeEpsilon(_))));
        let lim = IntruderLimits::new(10.0, 0.001).unwrap();
        assert!(matches!(DefenderParams::new(11.0, 0.5, &lim), Err(ParamError::DefenderFaster { .. })));
        assert!(matches!(DefenderParams::new(-1.0, 0.5, &lim), Err(ParamError::NonPositive { .. })));
        assert!(matches!(DefenderParams::new(10.0, 0.001, &lim), Err(ParamError::GuardTooSmall { .. })));
        let d = DefenderParams::new(8.5, 0.5, &lim).unwrap();
        assert!(matches!(d.check_length(0.9, &lim), Err(ParamError::StretchTooShort { .. })));
        assert!(matches!(d.check_length(6.7, &lim), Err(ParamError::OverCapacity { .. })));
        assert!(d.check_length(6.0, &lim).is_ok());
    }

    #[test]
    fn equal_speeds_have_no_capacity_limit() {
        let lim = IntruderLimits::new(10.0, 0.001).unwrap();
        let d = DefenderParams::new(10.0, 0.5, &lim).unwrap();
        assert_eq!(d.capacity(&lim), None);
        assert!(d.check_length(1e6, &lim).is_ok());
    }
}
