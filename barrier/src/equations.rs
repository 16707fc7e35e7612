//! One function per numbered equation of the paper, on plain numbers and points.
//!
//! These functions do not validate: [`crate::params`] and [`crate::law::GuardLaw`] do, once,
//! before any of them is called in a loop. Equation numbers are the paper's; where the
//! single-defender form (Sec. III) and the multi-defender form (Sec. IV) coincide, both
//! numbers are cited.

use crate::{DefenderParams, IntruderLimits, Vec2};

/// Smooth arrival time of the intruder at `x_p`, eq. (4):
/// `T_A,P = (sqrt(|x_A - x_P|^2 + ε^2) - ε) / v_A`, a lower bound of the true time (3)
/// (Proposition 1).
#[inline]
pub fn smooth_arrival_time(x_a: &Vec2, x_p: &Vec2, v_a: f64, epsilon: f64) -> f64 {
    (((x_a - x_p).norm_squared() + epsilon * epsilon).sqrt() - epsilon) / v_a
}

/// Time for the left edge of the guard to reach `x_L`, eq. (11):
/// `T_D,L = ((x_D - s l̂) - x_L)·l̂ / v_D`.
#[inline]
pub fn defender_time_left(x_d: &Vec2, x_l: &Vec2, l_hat: &Vec2, s: f64, v_d: f64) -> f64 {
    ((x_d - l_hat * s) - x_l).dot(l_hat) / v_d
}

/// Time for the right edge of the guard to reach `x_R`, eq. (12):
/// `T_D,R = (x_R - (x_D + s l̂))·l̂ / v_D`.
#[inline]
pub fn defender_time_right(x_d: &Vec2, x_r: &Vec2, l_hat: &Vec2, s: f64, v_d: f64) -> f64 {
    (x_r - (x_d + l_hat * s)).dot(l_hat) / v_d
}

/// The left barrier, eqs. (21) and (59): `h_L = T_A,L - T_D,L`, with (4) and (11).
#[inline]
pub fn h_left(
    x_a: &Vec2,
    x_d: &Vec2,
    x_l: &Vec2,
    l_hat: &Vec2,
    defender: &DefenderParams,
    limits: &IntruderLimits,
) -> f64 {
    h_left_from_arrival(
        smooth_arrival_time(x_a, x_l, limits.v_a(), limits.epsilon()),
        x_d,
        x_l,
        l_hat,
        defender,
    )
}

/// [`h_left`] given the intruder's arrival time `T_A,L` (4) at `x_L`, for a caller that shares
/// one arrival time between the stretches that end at `x_L`.
#[inline]
pub fn h_left_from_arrival(
    t_a_l: f64,
    x_d: &Vec2,
    x_l: &Vec2,
    l_hat: &Vec2,
    defender: &DefenderParams,
) -> f64 {
    t_a_l - defender_time_left(x_d, x_l, l_hat, defender.s(), defender.v_d())
}

/// The right barrier, eqs. (22) and (60) (with the fraction bar of (60) as in paper-notes 8):
/// `h_R = T_A,R - T_D,R`, with (4) and (12).
#[inline]
pub fn h_right(
    x_a: &Vec2,
    x_d: &Vec2,
    x_r: &Vec2,
    l_hat: &Vec2,
    defender: &DefenderParams,
    limits: &IntruderLimits,
) -> f64 {
    h_right_from_arrival(
        smooth_arrival_time(x_a, x_r, limits.v_a(), limits.epsilon()),
        x_d,
        x_r,
        l_hat,
        defender,
    )
}

/// [`h_right`] given the intruder's arrival time `T_A,R` (4) at `x_R`.
#[inline]
pub fn h_right_from_arrival(
    t_a_r: f64,
    x_d: &Vec2,
    x_r: &Vec2,
    l_hat: &Vec2,
    defender: &DefenderParams,
) -> f64 {
    t_a_r - defender_time_right(x_d, x_r, l_hat, defender.s(), defender.v_d())
}

/// The minimum over intruder positions of `h_L + h_R` on a stretch of length `ℓ`,
/// eq. (23), reached with the intruder at the midpoint (Proposition 4):
/// `2 ((sqrt((ℓ/2)^2 + ε^2) - ε) / v_A - (ℓ/2 - s) / v_D)`.
pub fn min_barrier_sum(length: f64, s: f64, v_d: f64, v_a: f64, epsilon: f64) -> f64 {
    let half = length / 2.0;
    2.0 * (((half * half + epsilon * epsilon).sqrt() - epsilon) / v_a - (half - s) / v_d)
}

/// The left-hand side of the capacity condition (28):
/// `((ℓ/2)^2 + ε^2) / v_A^2 - ((ℓ/2) - (s - ε v_D / v_A))^2 / v_D^2`.
/// For `ℓ >= 2s` the sum (23) is positive exactly where this is positive; `ℓ*` is its root.
pub fn capacity_condition(length: f64, s: f64, v_d: f64, v_a: f64, epsilon: f64) -> f64 {
    let half = length / 2.0;
    let reduced = s - epsilon * v_d / v_a;
    (half * half + epsilon * epsilon) / (v_a * v_a) - (half - reduced).powi(2) / (v_d * v_d)
}

/// The capacity `ℓ*(v_D, s)`, eqs. (25), (30) and (65): the largest stretch a defender can
/// hold, or `None` when `v_D = v_A`, where (26)/(66) only ask `ℓ >= 2s`.
pub fn capacity(v_d: f64, s: f64, v_a: f64, epsilon: f64) -> Option<f64> {
    if v_d >= v_a {
        return None;
    }
    let reduced = s - epsilon * v_d / v_a;
    let denom = v_a * v_a - v_d * v_d;
    let first = 2.0 * reduced * (v_a * v_a / denom);
    let root = (2.0 * reduced * (v_a * v_d / denom)).powi(2) + (2.0 * epsilon).powi(2) * (v_d * v_d / denom);
    Some(first + root.sqrt())
}

/// The smallest admissible gain, eqs. (41) and (63): `γ >= 2 / min(h_L + h_R)`, with the
/// minimum from (23). Positive exactly when `2s <= ℓ < ℓ*` (Proposition 4).
pub fn gain_lower_bound(length: f64, s: f64, v_d: f64, v_a: f64, epsilon: f64) -> f64 {
    2.0 / min_barrier_sum(length, s, v_d, v_a, epsilon)
}

/// The interval of controls that keeps both barriers zeroing, eqs. (40) and (62):
/// `v_D (1 - γ h_R) <= u <= -v_D (1 - γ h_L)`. Returns `(lower, upper)`.
#[inline]
pub fn admissible_controls(h_l: f64, h_r: f64, v_d: f64, gamma: f64) -> (f64, f64) {
    (v_d * (1.0 - gamma * h_r), -v_d * (1.0 - gamma * h_l))
}

/// The closed-form control law, eqs. (48) and (67), as published:
/// `u = max{v_D (1 - γ h_R), 0} + min{0, -v_D (1 - γ h_L)}`.
/// Inside `C` it lies in `[-v_D, v_D]` (Propositions 5 and 6); outside it is unbounded, see
/// [`clamp_control`].
#[inline]
pub fn control_law(h_l: f64, h_r: f64, v_d: f64, gamma: f64) -> f64 {
    let (lower, upper) = admissible_controls(h_l, h_r, v_d, gamma);
    lower.max(0.0) + upper.min(0.0)
}

/// Actuator saturation of the law (paper-notes 6): outside `C` (discrete time, delay, a late
/// placement) (48) can exceed `v_D`; a real robot saturates at `[-v_D, v_D]`.
#[inline]
pub fn clamp_control(u: f64, v_d: f64) -> f64 {
    u.clamp(-v_d, v_d)
}

/// The minimum detection distance from one endpoint, eqs. (53) and (54):
/// `d >= sqrt((v_A / v_D (dist - s) + ε)^2 - ε^2)`, where `dist` is the distance from the
/// defender's initial position to that endpoint. A defender whose guard already reaches the
/// endpoint (`dist <= s`) needs no detection distance from it.
pub fn detection_distance_from(dist: f64, s: f64, v_d: f64, v_a: f64, epsilon: f64) -> f64 {
    if dist <= s {
        return 0.0;
    }
    let t = v_a / v_d * (dist - s) + epsilon;
    (t * t - epsilon * epsilon).sqrt()
}

/// The detection distance that suffices for any initial position on the stretch, eq. (55):
/// `d_LR = sqrt((v_A / v_D (ℓ - s) + ε)^2 - ε^2)`, which is (53) with `dist = ℓ`.
pub fn detection_distance(length: f64, s: f64, v_d: f64, v_a: f64, epsilon: f64) -> f64 {
    detection_distance_from(length, s, v_d, v_a, epsilon)
}

#[cfg(test)]
mod tests {
    use super::*;

    const V_A: f64 = 10.0;
    const EPS: f64 = 0.001;

    /// Table I of the paper, with ε = 0.001 (paper-notes 4).
    #[test]
    fn reproduces_table_one() {
        let table = [
            (8.5, 0.5, 6.6553),
            (7.0, 0.5, 3.3287),
            (5.5, 0.5, 2.2198),
            (5.5, 1.5, 6.6642),
            (5.5, 1.0, 4.4420),
        ];
        for (v_d, s, expected) in table {
            let got = capacity(v_d, s, V_A, EPS).unwrap();
            assert!((got - expected).abs() < 5e-5, "l*({v_d}, {s}) = {got}, Table I says {expected}");
        }
    }

    /// paper-notes 4: with ε = 0 the capacities are the un-smoothed ones.
    #[test]
    fn capacity_without_smoothing() {
        let table = [(8.5, 0.5, 6.6667), (7.0, 0.5, 3.3333), (5.5, 0.5, 2.2222), (5.5, 1.0, 4.4444)];
        for (v_d, s, expected) in table {
            let got = capacity(v_d, s, V_A, 0.0).unwrap();
            assert!((got - expected).abs() < 5e-5, "{got} vs {expected}");
        }
    }

    /// paper-notes 5: the gain bound (63) for Table I ranges from about 58 (robot 7) to 173 (robot 1).
    #[test]
    fn gain_bounds_of_table_one() {
        let robot1 = gain_lower_bound(6.0, 0.5, 8.5, V_A, EPS);
        let robot7 = gain_lower_bound(6.245, 1.5, 5.5, V_A, EPS);
        assert!((robot1 - 173.0).abs() < 1.0, "{robot1}");
        assert!((robot7 - 58.0).abs() < 1.0, "{robot7}");
    }

    #[test]
    fn law_is_zero_deep_inside_and_saturates_outside() {
        // Both barriers large: (48) gives 0 (the middle case of (49)).
        assert_eq!(control_law(1.0, 1.0, 5.0, 100.0), 0.0);
        // h_R < 0: the law pushes right at more than v_D; the clamp stops it at v_D.
        let u = control_law(1.0, -0.1, 5.0, 100.0);
        assert!(u > 5.0);
        assert_eq!(clamp_control(u, 5.0), 5.0);
    }

    #[test]
    fn detection_distance_is_zero_when_the_guard_reaches_the_endpoint() {
        assert_eq!(detection_distance_from(0.3, 0.5, 5.0, V_A, EPS), 0.0);
        let d = detection_distance(6.0, 0.5, 8.5, V_A, EPS);
        assert!((d - 10.0 / 8.5 * 5.5).abs() < 1e-2);
    }
}
