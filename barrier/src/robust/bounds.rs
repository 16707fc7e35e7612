//! One function per equation or condition of `docs/robust-control.md`, on plain numbers.
//!
//! Each generalises an equation of the paper, cited by number, to a timing budget; each
//! reduces to it exactly when the budget is zero. Like [`crate::equations`], these functions
//! do not validate: [`crate::robust::Budget`] and [`crate::robust::RobustGuardLaw`] do.
//!
//! The common thread (robust-control.md section 7): every robust quantity is the paper's
//! quantity for a guard shortened by `v_D δ`. A budget of `δ` seconds costs the defender the
//! distance it covers in `δ` at full speed.

use crate::equations;
use crate::law::Barriers;

/// The tightening `ρ = τ + e / v_D`, (R1) of robust-control.md section 2: the largest gap,
/// in seconds, between a barrier (21)/(22)/(59)/(60) evaluated on the sample and the pose
/// estimate, and its true value when the command takes effect. `τ` bounds the intruder
/// sample's age (the arrival time (4) is `1/v_A`-Lipschitz), `e` the own-position error (the
/// defender terms (11)/(12) are `1/v_D`-Lipschitz).
pub fn tightening(latency: f64, pose_error: f64, v_d: f64) -> f64 {
    latency + pose_error / v_d
}

/// The tightened barriers `h̃ = ĥ - ρ`, (R2) of robust-control.md section 2, from the
/// nominal barriers (59)/(60) evaluated on the sample and the pose estimate. `h̃ >= 0`
/// certifies that the true barriers are non-negative.
pub fn tightened_barriers(estimated: Barriers, tightening: f64) -> Barriers {
    Barriers { h_l: estimated.h_l - tightening, h_r: estimated.h_r - tightening }
}

/// The budget `δ = ρ + Δt`, (R6) of robust-control.md section 4: the tightening plus the
/// control period. The gain window (R4)-(R5) is non-empty exactly when `δ <= (23)/2`.
pub fn total_budget(tightening: f64, period: f64) -> f64 {
    tightening + period
}

/// The guard a budget leaves, `s - v_D δ`, (R7) of robust-control.md section 7: the
/// tightened barriers are the barriers (21)/(22) of a defender whose guard is shorter by the
/// distance `v_D δ` it covers in `δ`.
pub fn effective_guard(s: f64, v_d: f64, delta: f64) -> f64 {
    s - v_d * delta
}

/// The analogue of (23), (R8) of robust-control.md section 7: `min(h̃_L + h̃_R) = (23) - 2δ`,
/// computed as (23) for the effective guard (R7).
pub fn robust_min_barrier_sum(length: f64, s: f64, v_d: f64, v_a: f64, epsilon: f64, delta: f64) -> f64 {
    equations::min_barrier_sum(length, effective_guard(s, v_d, delta), v_d, v_a, epsilon)
}

/// The reduced guard `s' = s - ε v_D / v_A - v_D δ`, (R9) of robust-control.md section 7: the
/// quantity that replaces `s - ε v_D / v_A` in (28)-(30). (25)'s algebra, and with `v_D = v_A`
/// an unlimited capacity, need `s' > 0`.
pub fn robust_reduced_guard(s: f64, v_d: f64, v_a: f64, epsilon: f64, delta: f64) -> f64 {
    effective_guard(s, v_d, delta) - epsilon * v_d / v_a
}

/// The analogue of the capacity condition (28), (R10) of robust-control.md section 7:
/// `((ℓ/2)^2 + ε^2) / v_A^2 - (ℓ/2 - s')^2 / v_D^2`. For `ℓ/2 >= s'` it has the sign of
/// (R8); below `s'`, (R8) is positive whatever its sign. Its larger root is `ℓ*(v_D, s, δ)`.
pub fn robust_capacity_condition(length: f64, s: f64, v_d: f64, v_a: f64, epsilon: f64, delta: f64) -> f64 {
    equations::capacity_condition(length, effective_guard(s, v_d, delta), v_d, v_a, epsilon)
}

/// The robust capacity `ℓ*(v_D, s, δ)`, (R11)-(R12) of robust-control.md section 7: the
/// supremum of the lengths `ℓ > 0` with `(23) - 2δ > 0`, the analogue of (25)/(65) and of
/// (26)/(66).
///
/// `None` means no upper limit (only when `v_D = v_A` and `s' > 0`, as (26) with `s > ε`);
/// `Some(0.0)` means no positive length works (`s <= v_D δ`). For `s' >= 0` and `v_D < v_A`
/// this is (25) itself for the effective guard, so `δ = 0` reproduces (25) bit for bit; for
/// `s' < 0` the same root is computed in a form without cancellation, which also covers
/// `v_D = v_A`.
pub fn robust_capacity(v_d: f64, s: f64, v_a: f64, epsilon: f64, delta: f64) -> Option<f64> {
    let shortened = effective_guard(s, v_d, delta);
    let reduced = robust_reduced_guard(s, v_d, v_a, epsilon, delta);
    if v_d >= v_a && (reduced > 0.0 || (reduced == 0.0 && epsilon > 0.0)) {
        return None;
    }
    if reduced == 0.0 && epsilon == 0.0 {
        return Some(0.0);
    }
    if reduced >= 0.0 {
        return equations::capacity(v_d, shortened, v_a, epsilon);
    }
    // The larger root of (29) with s' < 0, as c / (smaller root) (robust-control.md (R12)).
    let q = v_d * (reduced * reduced * v_a * v_a + epsilon * epsilon * (v_a * v_a - v_d * v_d)).sqrt();
    let half = (reduced * reduced * v_a * v_a - epsilon * epsilon * v_d * v_d) / (reduced * v_a * v_a - q);
    Some((2.0 * half).max(0.0))
}

/// The largest budget any stretch of a guard `s` tolerates, (R13) of robust-control.md
/// section 7: `δ_max(2s) = (sqrt(s^2 + ε^2) - ε) / v_A`. The robust analogue of the paper's
/// `s > ε v_D / v_A`: the lengths `2s <= ℓ < ℓ*(v_D, s, δ)` of (64) exist exactly when
/// `δ` is below this.
pub fn span_tolerance(s: f64, v_d: f64, v_a: f64, epsilon: f64) -> f64 {
    budget_tolerance(2.0 * s, s, v_d, v_a, epsilon)
}

/// The inverse problem, (R14) of robust-control.md section 8: the largest budget
/// `δ = τ + e/v_D + Δt` a stretch of length `ℓ` tolerates, `δ_max(ℓ) = (23)/2`, which is
/// also `1 / γ` of (63). Negative when `ℓ >= ℓ*` (25): not even the continuous law holds it.
pub fn budget_tolerance(length: f64, s: f64, v_d: f64, v_a: f64, epsilon: f64) -> f64 {
    equations::min_barrier_sum(length, s, v_d, v_a, epsilon) / 2.0
}

/// The largest intruder-sample age a stretch tolerates with control period `Δt` and pose
/// error `e`, (R15) of robust-control.md section 8: `τ_max = δ_max(ℓ) - Δt - e / v_D`.
/// Negative means no latency at all is tolerated with that period.
pub fn max_latency(
    length: f64,
    s: f64,
    v_d: f64,
    v_a: f64,
    epsilon: f64,
    period: f64,
    pose_error: f64,
) -> f64 {
    budget_tolerance(length, s, v_d, v_a, epsilon) - period - pose_error / v_d
}

/// The smallest gain of the robust law, (R4) of robust-control.md section 4, the analogue of
/// (41)/(63): `γ >= 2 / ((23) - 2ρ)`, which is (63) for the effective guard `s - v_D ρ`.
/// Meaningful (positive) only when `(23) > 2ρ`.
pub fn robust_gain_lower_bound(
    length: f64,
    s: f64,
    v_d: f64,
    v_a: f64,
    epsilon: f64,
    tightening: f64,
) -> f64 {
    equations::gain_lower_bound(length, effective_guard(s, v_d, tightening), v_d, v_a, epsilon)
}

/// The largest gain a control period allows, (R5) of robust-control.md section 4:
/// `γ <= 1 / Δt`, so that one held command cannot overshoot (paper-notes 7).
pub fn gain_upper_bound(period: f64) -> f64 {
    1.0 / period
}

/// Whether a gain and a period satisfy (R5) of robust-control.md section 4: `γ Δt <= 1`.
pub fn period_admissible(gamma: f64, period: f64) -> bool {
    gamma * period <= 1.0
}

/// The largest period a gain allows, (R5) of robust-control.md section 4: `Δt <= 1 / γ`.
pub fn max_period(gamma: f64) -> f64 {
    1.0 / gamma
}

/// The largest period any admissible gain allows on a stretch with tightening `ρ`,
/// (R16) of robust-control.md section 8: `1 / γ_min` with `γ_min` from (R4), which equals
/// `δ_max(ℓ) - ρ`. Non-positive when the tightening alone exceeds the tolerance.
pub fn max_period_for(length: f64, s: f64, v_d: f64, v_a: f64, epsilon: f64, tightening: f64) -> f64 {
    max_period(robust_gain_lower_bound(length, s, v_d, v_a, epsilon, tightening))
}

/// The detection distance that puts any defender position of the stretch in the
/// tightened set, (R17) of robust-control.md section 8: (55) for the effective guard
/// `s - v_D ρ`. It applies to the SAMPLE: an intruder sampled at least this far from both
/// endpoints, with any pose estimate on the stretch, gives `h̃ >= 0`.
pub fn robust_detection_distance(
    length: f64,
    s: f64,
    v_d: f64,
    v_a: f64,
    epsilon: f64,
    tightening: f64,
) -> f64 {
    equations::detection_distance(length, effective_guard(s, v_d, tightening), v_d, v_a, epsilon)
}

#[cfg(test)]
mod tests {
    use super::*;

    const V_A: f64 = 10.0;
    const EPS: f64 = 0.001;

    /// The supremum of `ℓ >= 0` with (R8) > 0, by bisection on the decreasing (R8); `None`
    /// when (R8) stays positive up to `ℓ = 1e6`.
    fn capacity_by_bisection(v_d: f64, s: f64, v_a: f64, eps: f64, delta: f64) -> Option<f64> {
        let g = |l: f64| robust_min_barrier_sum(l, s, v_d, v_a, eps, delta);
        if g(0.0) <= 0.0 {
            return Some(0.0);
        }
        let mut hi = 1.0;
        while g(hi) > 0.0 {
            hi *= 2.0;
            if hi > 1e6 {
                return None;
            }
        }
        let mut lo = 0.0;
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if g(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn zero_budget_reproduces_25_and_63_exactly() {
        for (v_d, s) in [(8.5, 0.5), (7.0, 0.5), (5.5, 0.5), (5.5, 1.5), (5.5, 1.0), (9.99, 0.01)] {
            assert_eq!(robust_capacity(v_d, s, V_A, EPS, 0.0), equations::capacity(v_d, s, V_A, EPS));
            for length in [2.0 * s, 1.5, 2.0] {
                assert_eq!(
                    robust_gain_lower_bound(length, s, v_d, V_A, EPS, 0.0),
                    equations::gain_lower_bound(length, s, v_d, V_A, EPS)
                );
                assert_eq!(
                    robust_min_barrier_sum(length, s, v_d, V_A, EPS, 0.0),
                    equations::min_barrier_sum(length, s, v_d, V_A, EPS)
                );
            }
        }
        assert_eq!(robust_capacity(10.0, 0.5, V_A, EPS, 0.0), None, "(26): v_D = v_A, s > ε");
    }

    #[test]
    fn robust_sum_is_23_minus_twice_the_budget() {
        for (length, s, v_d, delta) in [(6.0, 0.5, 8.5, 0.003), (2.0, 0.5, 5.5, 0.02), (1.0, 0.3, 10.0, 0.1)]
        {
            let nominal = equations::min_barrier_sum(length, s, v_d, V_A, EPS);
            let robust = robust_min_barrier_sum(length, s, v_d, V_A, EPS, delta);
            assert!(close(robust, nominal - 2.0 * delta, 1e-13), "{robust} vs {nominal} - 2 {delta}");
        }
    }

    /// The closed form (R11)-(R12) is the supremum of the lengths with (R8) > 0, for budgets
    /// that keep s' positive, make it negative, and exhaust the guard; v_D < v_A and v_D = v_A.
    #[test]
    fn closed_form_capacity_matches_bisection() {
        for v_d in [1.0, 5.5, 8.5, 9.9, 10.0] {
            for s in [0.0008, 0.01, 0.5, 1.5] {
                for eps in [0.0, EPS, 0.05] {
                    for delta in [0.0, 1e-5, 1e-3, 0.01, 0.05, 0.3] {
                        let closed = robust_capacity(v_d, s, V_A, eps, delta);
                        let bisected = capacity_by_bisection(v_d, s, V_A, eps, delta);
                        let ok = match (closed, bisected) {
                            (Some(c), Some(b)) => close(c, b, 1e-9),
                            (None, None) => true,
                            _ => false,
                        };
                        assert!(ok, "v_D {v_d} s {s} eps {eps} delta {delta}: {closed:?} vs {bisected:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn capacity_is_the_larger_root_of_the_condition() {
        for (v_d, s, delta) in [(8.5, 0.5, 0.002), (5.5, 1.5, 0.01), (7.0, 0.5, 0.04)] {
            let cap = robust_capacity(v_d, s, V_A, EPS, delta).expect("v_D < v_A");
            assert!(cap / 2.0 >= robust_reduced_guard(s, v_d, V_A, EPS, delta), "root above s'");
            let scale = (cap / 2.0).powi(2) / (V_A * V_A);
            assert!(robust_capacity_condition(cap, s, v_d, V_A, EPS, delta).abs() <= 1e-12 * scale);
            assert!(robust_capacity_condition(cap * 0.999, s, v_d, V_A, EPS, delta) > 0.0);
            assert!(robust_capacity_condition(cap * 1.001, s, v_d, V_A, EPS, delta) < 0.0);
        }
    }

    #[test]
    fn equal_speeds_have_a_limit_only_once_the_reduced_guard_is_negative() {
        let s = 0.5;
        // s' = s - ε - v_A δ vanishes at δ = (s - ε) / v_A.
        let edge = (s - EPS) / V_A;
        assert_eq!(robust_capacity(V_A, s, V_A, EPS, edge * 0.99), None);
        let cap = robust_capacity(V_A, s, V_A, EPS, edge + 0.5 * EPS / V_A).expect("s' < 0");
        let reduced = -0.5 * EPS;
        assert!(close(cap, (EPS * EPS - reduced * reduced) / -reduced, 1e-9), "{cap}");
        assert_eq!(robust_capacity(V_A, s, V_A, EPS, edge + 2.0 * EPS / V_A), Some(0.0));
    }

    /// δ_max inverts the capacity: the stretch of length ℓ is exactly at capacity with the
    /// budget δ_max(ℓ). With v_D = v_A, (23) is nearly flat in ℓ (slope ~ ε²/ℓ²), so there the
    /// round trip is checked in the well-conditioned direction, on δ.
    #[test]
    fn budget_tolerance_inverts_the_capacity() {
        for (v_d, s) in [(8.5, 0.5), (7.0, 0.5), (5.5, 1.0), (10.0, 0.2)] {
            let top = robust_capacity(v_d, s, V_A, EPS, 0.0).unwrap_or(50.0);
            for frac in [0.0, 0.3, 0.7, 0.99] {
                let length = 2.0 * s + frac * (top - 2.0 * s);
                let delta = budget_tolerance(length, s, v_d, V_A, EPS);
                assert!(delta > 0.0);
                let back = robust_capacity(v_d, s, V_A, EPS, delta).expect("a finite capacity at δ_max");
                if v_d < V_A {
                    assert!(close(back, length, 1e-9), "v_D {v_d} s {s}: {back} vs {length}");
                } else {
                    let again = budget_tolerance(back, s, v_d, V_A, EPS);
                    assert!((again - delta).abs() <= 1e-15, "v_D = v_A, s {s}: {again} vs {delta}");
                }
            }
        }
    }

    #[test]
    fn budget_tolerance_is_the_inverse_of_the_nominal_gain() {
        let d = budget_tolerance(6.0, 0.5, 8.5, V_A, EPS);
        assert!(close(d, 1.0 / equations::gain_lower_bound(6.0, 0.5, 8.5, V_A, EPS), 1e-15));
    }

    #[test]
    fn span_tolerance_decides_whether_any_length_is_left() {
        for (v_d, s) in [(8.5, 0.5), (5.5, 0.01), (9.0, 0.0011)] {
            let edge = span_tolerance(s, v_d, V_A, EPS);
            assert!(close(edge, ((s * s + EPS * EPS).sqrt() - EPS) / V_A, 1e-14));
            assert!(robust_capacity(v_d, s, V_A, EPS, edge * 0.999).unwrap() > 2.0 * s);
            assert!(robust_capacity(v_d, s, V_A, EPS, edge * 1.001).unwrap() < 2.0 * s);
        }
    }

    #[test]
    fn period_limits_agree() {
        let (length, s, v_d, rho) = (6.0, 0.5, 8.5, 0.002);
        let gamma = robust_gain_lower_bound(length, s, v_d, V_A, EPS, rho);
        let dt = max_period_for(length, s, v_d, V_A, EPS, rho);
        assert!(close(dt, budget_tolerance(length, s, v_d, V_A, EPS) - rho, 1e-12));
        assert!(period_admissible(gamma, dt * (1.0 - 1e-12)));
        assert!(!period_admissible(gamma, dt * (1.0 + 1e-9)));
        assert!(close(gain_upper_bound(dt), gamma, 1e-12));
        let tau = max_latency(length, s, v_d, V_A, EPS, 0.001, 0.0);
        assert!(close(tau + 0.001, budget_tolerance(length, s, v_d, V_A, EPS), 1e-14));
    }

    #[test]
    fn tightened_barriers_are_the_barriers_of_the_effective_guard() {
        use crate::{DefenderParams, IntruderLimits, Vec2};
        let limits = IntruderLimits::new(V_A, EPS).unwrap();
        let (v_d, s, rho) = (8.5, 0.5, 0.01);
        let full = DefenderParams::new(v_d, s, &limits).unwrap();
        let short = DefenderParams::new(v_d, effective_guard(s, v_d, rho), &limits).unwrap();
        let (x_l, x_r, l_hat) = (Vec2::new(0.0, 0.0), Vec2::new(6.0, 0.0), Vec2::new(1.0, 0.0));
        let (x_a, x_d) = (Vec2::new(2.0, 3.0), Vec2::new(2.5, 0.0));
        let nominal = Barriers {
            h_l: equations::h_left(&x_a, &x_d, &x_l, &l_hat, &full, &limits),
            h_r: equations::h_right(&x_a, &x_d, &x_r, &l_hat, &full, &limits),
        };
        let robust = tightened_barriers(nominal, rho);
        assert!(close(robust.h_l, equations::h_left(&x_a, &x_d, &x_l, &l_hat, &short, &limits), 1e-14));
        assert!(close(robust.h_r, equations::h_right(&x_a, &x_d, &x_r, &l_hat, &short, &limits), 1e-14));
    }

    #[test]
    fn robust_detection_distance_puts_the_far_end_on_the_tightened_boundary() {
        let (length, s, v_d, rho) = (6.0, 0.5, 8.5, 0.004);
        let d = robust_detection_distance(length, s, v_d, V_A, EPS, rho);
        // Defender at x_R (ℓ from x_L), sample at distance d from x_L: h̃_L = 0.
        let t_l = ((d * d + EPS * EPS).sqrt() - EPS) / V_A;
        let h_tilde_l = t_l - (length - s) / v_d - rho;
        assert!(h_tilde_l.abs() < 1e-12, "{h_tilde_l}");
        assert!(d > equations::detection_distance(length, s, v_d, V_A, EPS));
    }
}
