//! What the crate's tests build messages from, written once.

use crate::messages::{Grant, Tolerance};
use crate::IntruderId;

/// A valid grant of the paper's law (no timing budget, no acceleration limit) on side 1 from
/// `from` to `to`.
pub(crate) fn grant(from: [f64; 2], to: [f64; 2]) -> Grant {
    Grant {
        side: 1,
        from,
        to,
        intruder_speed: 10.0,
        epsilon: 0.001,
        gamma: 100.0,
        guard: 0.5,
        max_speed: 7.0,
        position: None,
        period: None,
        latency_budget: None,
        tolerance: Tolerance { age: 0.01, hold: 0.01 },
        layer: 0,
        intruder: IntruderId::first(),
        max_accel: None,
        cruise_speed: None,
        position_error: 0.0,
    }
}
