//! One function per equation (D1)-(D13) of docs/robust-control.md sections 13-18, on plain
//! numbers: a defender that cannot change its speed at once.
//!
//! The common thread (section 15): an acceleration limit `a` costs the law a budget of
//! `v_c / a` seconds at its cruise speed `v_c`, and the period counts twice, because within one
//! held command the actuator may be accelerating at full rate the wrong way. Like
//! [`crate::equations`], these functions do not validate; [`super::AccelGuardLaw`] does.

use crate::equations;
use crate::law::Barriers;
use crate::robust::bounds as robust;

use super::VelocityBounds;

/// The lowest cruise speed the planner picks, as a share of the top speed: below it a defender
/// is a post that barely moves, and `(11)/v_c` would lose its precision.
pub const MIN_CRUISE_SHARE: f64 = 1e-3;

/// The actuator of an acceleration-limited robot, (D1) of robust-control.md section 13: over
/// `dt`, its velocity along the line moves towards the `setpoint` at rate `max_accel` and
/// stays there once it arrives (a rate limiter, as robot drivers' velocity smoothers are).
/// Returns `(displacement, velocity at the end)`, both exact for that motion. With
/// `max_accel = INFINITY` it is the paper's (2): the setpoint at once.
#[inline]
pub fn actuate(velocity: f64, setpoint: f64, max_accel: f64, dt: f64) -> (f64, f64) {
    if max_accel == f64::INFINITY {
        // What the general case gives with no time to reach the setpoint, without its
        // arithmetic: every pose of every paper defender comes through here.
        return (setpoint * dt, setpoint);
    }
    let gap = setpoint - velocity;
    let reach = gap.abs() / max_accel;
    if reach >= dt {
        let change = gap.signum() * max_accel * dt;
        (velocity * dt + 0.5 * change * dt, velocity + change)
    } else {
        (0.5 * (velocity + setpoint) * reach + setpoint * (dt - reach), setpoint)
    }
}

/// The reversal lag towards `x_L`, (D2) of robust-control.md section 13:
/// `κ_L(v) = (v_c + v)^2 / (2 a v_c)`: how much later than (11) (at the cruise speed `v_c`)
/// the guard's left edge can reach `x_L` when the defender moves at `v` along `l̂`, for an
/// actuator (D1) of acceleration `a` whose velocity stays within `[-v_c, v_c]`. 0 at `v = -v_c`
/// (already at cruise speed towards `x_L`), `2 v_c / a` at `v = v_c` (a full reversal).
#[inline]
pub fn lag_left(velocity: f64, cruise: f64, max_accel: f64) -> f64 {
    let behind = cruise + velocity;
    behind * behind / (2.0 * max_accel * cruise)
}

/// The reversal lag towards `x_R`, (D2): `κ_R(v) = (v_c - v)^2 / (2 a v_c)`.
#[inline]
pub fn lag_right(velocity: f64, cruise: f64, max_accel: f64) -> f64 {
    let behind = cruise - velocity;
    behind * behind / (2.0 * max_accel * cruise)
}

/// The barriers of an acceleration-limited defender, (D3) of robust-control.md section 13:
/// `h_L^a = h_L - κ_L(v)`, `h_R^a = h_R - κ_R(v)`, from the paper's (59)/(60) at the cruise
/// speed `v_c`. The defender knows its velocity within `velocity`; each barrier takes the end
/// of it that is worst for that barrier (the lags rise with `v` towards the other end), so
/// the value is a lower bound whatever the velocity inside.
#[inline]
pub fn accel_barriers(
    cruise_barriers: Barriers,
    velocity: VelocityBounds,
    cruise: f64,
    max_accel: f64,
) -> Barriers {
    Barriers {
        h_l: cruise_barriers.h_l - lag_left(velocity.high, cruise, max_accel),
        h_r: cruise_barriers.h_r - lag_right(velocity.low, cruise, max_accel),
    }
}

/// The least sum of the barriers (D3), (D5) of robust-control.md section 14:
/// `m_a = (23) - 2 v_c / a`, with (23) at the cruise speed. The velocity terms add up to
/// `(v_c^2 + v^2) / (a v_c)`, at most `2 v_c / a` for `|v| <= v_c`.
pub fn accel_min_barrier_sum(
    length: f64,
    s: f64,
    cruise: f64,
    v_a: f64,
    epsilon: f64,
    max_accel: f64,
) -> f64 {
    equations::min_barrier_sum(length, s, cruise, v_a, epsilon) - 2.0 * cruise / max_accel
}

/// The acceleration-limited law, (D7) of robust-control.md section 14: the setpoint
/// `u = clamp(max{v_c(1 - γ h̃_R^a), 0} + min{0, -v_c(1 - γ h̃_L^a)}, -v_c, v_c)`, (67) at the
/// cruise speed on the tightened barriers (D3) minus `ρ`, handed to the actuator (D1).
#[inline]
pub fn accel_control(tightened: Barriers, cruise: f64, gamma: f64) -> f64 {
    equations::clamp_control(equations::control_law(tightened.h_l, tightened.h_r, cruise, gamma), cruise)
}

/// The smallest gain, (D8) of robust-control.md section 14: `γ >= 2 / (m_a - 2ρ)`, the analogue
/// of (41)/(63) and (R4). Meaningful (positive) only when `m_a > 2ρ`.
pub fn accel_gain_lower_bound(
    length: f64,
    s: f64,
    cruise: f64,
    v_a: f64,
    epsilon: f64,
    max_accel: f64,
    tightening: f64,
) -> f64 {
    2.0 / (accel_min_barrier_sum(length, s, cruise, v_a, epsilon, max_accel) - 2.0 * tightening)
}

/// The largest gain a control period allows, (D8): `γ <= 1 / (2 Δt)`, half of (R5): within one
/// held command the actuator may spend the whole period accelerating away from an end.
pub fn accel_gain_upper_bound(period: f64) -> f64 {
    1.0 / (2.0 * period)
}

/// The budget of the acceleration-limited law, (D9) of robust-control.md section 14:
/// `ρ + 2 Δt`, which must not exceed [`accel_tolerance`], `m_a / 2`.
pub fn accel_total_budget(tightening: f64, period: f64) -> f64 {
    tightening + 2.0 * period
}

/// What a stretch leaves for the budget (D9), (D9) of robust-control.md section 14:
/// `m_a / 2 = δ_max(ℓ; v_c) - v_c / a`: the paper's tolerance (R14) at the cruise speed, less
/// the acceleration's share `v_c / a`. Negative: not even the continuous law holds it.
pub fn accel_tolerance(length: f64, s: f64, cruise: f64, v_a: f64, epsilon: f64, max_accel: f64) -> f64 {
    accel_min_barrier_sum(length, s, cruise, v_a, epsilon, max_accel) / 2.0
}

/// A defender's capacity under an acceleration limit, and the cruise speed that reaches it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelCapacity {
    /// `ℓ*_a` (D10); `None`: no upper limit.
    pub length: Option<f64>,
    /// The cruise speed `v_c` that reaches it.
    pub cruise: f64,
}

/// The capacity of an acceleration-limited defender, (D10) of robust-control.md section 15:
/// `ℓ*_a = max over 0 < v_c <= v_D of ℓ*(v_c, s, δ + e / v_c + v_c / a)` (R11), where
/// `fixed = τ + e_A / v_A + 2 Δt` is the part of the budget that does not depend on the cruise
/// speed and `e` the pose error. The law needs `ℓ < ℓ*_a` and runs at the cruise speed that
/// reaches it.
///
/// The maximum is found on a grid of cruise speeds, refined by golden sections around the
/// best grid point; every candidate is an exact (R11), so the result is a true capacity of
/// the law at the cruise speed returned.
pub fn accel_capacity(
    v_d: f64,
    s: f64,
    max_accel: f64,
    v_a: f64,
    epsilon: f64,
    fixed: f64,
    pose_error: f64,
) -> AccelCapacity {
    let at = |cruise: f64| {
        let delta = fixed + pose_error / cruise + cruise / max_accel;
        robust::robust_capacity(cruise, s, v_a, epsilon, delta)
    };
    let rank = |c: Option<f64>| c.unwrap_or(f64::INFINITY);
    const GRID: u32 = 64;
    let lowest = v_d * MIN_CRUISE_SHARE;
    let speed = |k: u32| lowest + (v_d - lowest) * f64::from(k) / f64::from(GRID);
    let best_k =
        (0..=GRID).max_by(|&i, &j| rank(at(speed(i))).total_cmp(&rank(at(speed(j))))).unwrap_or(GRID);
    if rank(at(speed(best_k))).is_infinite() {
        return AccelCapacity { length: None, cruise: speed(best_k) };
    }
    let (mut lo, mut hi) = (speed(best_k.saturating_sub(1)), speed((best_k + 1).min(GRID)));
    const INVERSE_PHI: f64 = 0.618_033_988_749_894_9;
    for _ in 0..60 {
        let (a, b) = (hi - INVERSE_PHI * (hi - lo), lo + INVERSE_PHI * (hi - lo));
        if rank(at(a)) >= rank(at(b)) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let candidates = [speed(best_k), 0.5 * (lo + hi)];
    let cruise = candidates.into_iter().max_by(|a, b| rank(at(*a)).total_cmp(&rank(at(*b)))).unwrap_or(v_d);
    AccelCapacity { length: at(cruise).map(|l| l.max(0.0)), cruise }
}

/// The cruise speed that leaves a stretch the most budget, (D11) of robust-control.md
/// section 15: the `v_c` that maximises `δ_max(ℓ; v_c) - e/v_c - v_c/a`, whose derivative
/// `(ℓ/2 - s + e)/v_c^2 - 1/a` vanishes at `v_c = sqrt(a (ℓ/2 - s + e))`; clamped to
/// `[v_D MIN_CRUISE_SHARE, v_D]`.
pub fn cruise_speed_for(length: f64, s: f64, v_d: f64, max_accel: f64, pose_error: f64) -> f64 {
    let best = (max_accel * (0.5 * length - s + pose_error)).max(0.0).sqrt();
    best.clamp(v_d * MIN_CRUISE_SHARE, v_d)
}

/// The detection distance of the acceleration-limited law, (D12) of robust-control.md
/// section 16, for a defender that starts at rest anywhere on the stretch: (55) at the
/// cruise speed for the guard `s - v_c ρ - v_c^2 / (2a)` (at rest, each lag (D2) is
/// `v_c / (2a)`).
pub fn accel_detection_distance(
    length: f64,
    s: f64,
    cruise: f64,
    v_a: f64,
    epsilon: f64,
    max_accel: f64,
    tightening: f64,
) -> f64 {
    let guard = s - cruise * (tightening + cruise / (2.0 * max_accel));
    equations::detection_distance(length, guard, cruise, v_a, epsilon)
}

/// The longest stretch a defender can guarantee ALONE, whatever law it runs, (D13) of
/// robust-control.md section 17, for a guard `s`, an acceleration `a` (`INFINITY`: instant)
/// and a top speed `v_D`, against an intruder of speed `v_A`: `2 v_A T_1`, where `T_1` is the
/// first time the intruder's run `v_A T` outgrows the guard plus the farthest the defender gets
/// from rest, `s + d(T)` with `d(T) = a T^2 / 2` up to `T = v_D / a` and `v_D T - v_D^2 / (2a)`
/// after. `None` when the run never outgrows it (`v_D = v_A` with `2 a s >= v_A^2`).
///
/// An intruder waiting just outside the middle of a longer stretch dashes along it towards
/// the end the defender's state favours least and crosses there at `T_1`: whatever the
/// defender's position and velocity, the two ends' reaches sum to at most `2 (s + d(T))`
/// (the farthest reach is concave in the start velocity, so the sum is largest from rest).
/// Without a limit it is `2 v_A s / (v_A - v_D)`, (25) at `ε = 0`.
pub fn dash_limit(s: f64, max_accel: f64, v_d: f64, v_a: f64) -> Option<f64> {
    let full_speed_at = v_d / max_accel;
    let root = v_a * v_a - 2.0 * max_accel * s;
    if root > 0.0 {
        let ramping = 2.0 * s / (v_a + root.sqrt());
        if ramping <= full_speed_at {
            return Some(2.0 * v_a * ramping);
        }
    }
    if v_a > v_d {
        let cruising = (s - v_d * full_speed_at / 2.0) / (v_a - v_d);
        return Some(2.0 * v_a * cruising.max(full_speed_at));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const V_A: f64 = 10.0;
    const EPS: f64 = 0.001;

    #[test]
    fn the_actuator_ramps_then_holds_and_is_the_paper_without_a_limit() {
        // From rest to 2 m/s at 10 m/s^2 takes 0.2 s: over 0.1 s it ramps halfway.
        let (dx, v) = actuate(0.0, 2.0, 10.0, 0.1);
        assert!((v - 1.0).abs() < 1e-15 && (dx - 0.05).abs() < 1e-15, "{dx} {v}");
        // Over 0.3 s it arrives at 0.2 s (0.2 m) and holds 2 m/s for 0.1 s (0.2 m).
        let (dx, v) = actuate(0.0, 2.0, 10.0, 0.3);
        assert!((v - 2.0).abs() < 1e-15 && (dx - 0.4).abs() < 1e-12, "{dx} {v}");
        let (dx, v) = actuate(3.0, -1.5, f64::INFINITY, 0.01);
        assert_eq!((dx, v), (-1.5 * 0.01, -1.5));
    }

    #[test]
    fn the_lags_are_a_full_reversal_apart_and_vanish_at_cruise_speed_towards_the_end() {
        let (v_c, a) = (4.0, 20.0);
        assert_eq!(lag_left(-v_c, v_c, a), 0.0);
        assert_eq!(lag_right(v_c, v_c, a), 0.0);
        assert!((lag_left(v_c, v_c, a) - 2.0 * v_c / a).abs() < 1e-15);
        assert!((lag_left(0.0, v_c, a) - v_c / (2.0 * a)).abs() < 1e-15);
    }

    /// The reversal lag is the exact extra time of a minimum-time run: ramp to `v_c` at `a`,
    /// then cruise, for any distance at least the ramp's.
    #[test]
    fn the_lag_is_the_time_lost_ramping_up() {
        let (v_c, a) = (5.5, 15.0);
        for v in [-5.5, -2.0, 0.0, 3.0, 5.5] {
            let w = -v; // towards x_L
            let ramp_time = (v_c - w) / a;
            let ramp_distance = (v_c * v_c - w * w) / (2.0 * a);
            for distance in [ramp_distance, ramp_distance + 1.0, ramp_distance + 7.5] {
                let time = ramp_time + (distance - ramp_distance) / v_c;
                let lag = time - distance / v_c;
                assert!((lag - lag_left(v, v_c, a)).abs() < 1e-12, "v {v}: {lag} vs {}", lag_left(v, v_c, a));
            }
        }
    }

    #[test]
    fn without_a_limit_the_sum_is_the_papers() {
        let sum = accel_min_barrier_sum(6.0, 0.5, 8.5, V_A, EPS, f64::INFINITY);
        assert_eq!(sum, equations::min_barrier_sum(6.0, 0.5, 8.5, V_A, EPS));
    }

    #[test]
    fn the_capacity_is_the_best_robust_capacity_over_cruise_speeds() {
        for (v_d, s, a) in [(8.5, 0.5, 40.0), (5.5, 1.5, 15.0), (5.5, 1.0, 40.0), (7.0, 0.5, 1000.0)] {
            let got = accel_capacity(v_d, s, a, V_A, EPS, 0.0, 0.0);
            let length = got.length.expect("bounded");
            let mut best: f64 = 0.0;
            for k in 1..=20_000 {
                let v = v_d * f64::from(k) / 20_000.0;
                let c = robust::robust_capacity(v, s, V_A, EPS, v / a).expect("bounded");
                best = best.max(c);
            }
            assert!(length >= best - 1e-6 && length <= best + 1e-9, "{v_d} {s} {a}: {length} vs {best}");
            // At the capacity the tolerance (D9) left at the cruise speed is exactly the budget.
            let left = accel_tolerance(length, s, got.cruise, V_A, EPS, a);
            assert!(left.abs() < 1e-9, "(D9) vanishes at l*_a: {left}");
        }
    }

    #[test]
    fn the_law_never_claims_more_than_the_dash_allows_any_law() {
        for s in [0.3, 0.5, 1.0, 1.2] {
            for a in [5.0, 15.0, 40.0] {
                for v_d in [2.0, 5.5, 8.5] {
                    let law = accel_capacity(v_d, s, a, V_A, 0.0, 0.0, 0.0).length.expect("bounded");
                    let limit = dash_limit(s, a, v_d, V_A).expect("bounded below v_A");
                    assert!(law <= limit + 1e-9, "s {s} a {a} v_D {v_d}: {law} > {limit}");
                }
            }
        }
        // A static defender holds its span; a robot that cannot move holds nothing more.
        assert!((dash_limit(0.5, 1e-9, 8.5, V_A).expect("bounded") - 1.0).abs() < 1e-9);
        // Without a limit it is (25) at epsilon = 0, which (25) approaches as epsilon -> 0.
        let instant = dash_limit(0.5, f64::INFINITY, 8.5, V_A).expect("bounded");
        let paper = equations::capacity(8.5, 0.5, V_A, 0.0).expect("bounded");
        assert!((instant - paper).abs() < 1e-12, "{instant} {paper}");
        // Robot 7 at 40 m/s^2 cannot be outrun while ramping up, but once at full speed it can.
        let seven = dash_limit(1.5, 40.0, 5.5, V_A).expect("bounded");
        assert!((seven - 2.0 * V_A * (1.5 - 5.5 * 5.5 / 80.0) / 4.5).abs() < 1e-12, "{seven}");
        assert_eq!(dash_limit(1.5, 40.0, 10.0, V_A), None);
    }

    /// The dash of (D13), replayed: from rest at the middle, an intruder running along the
    /// line outruns the guard's edge exactly at the dash limit's half length.
    #[test]
    fn the_dash_escapes_the_guard_at_the_limit() {
        let (s, a) = (0.5, 40.0);
        let half = dash_limit(s, a, 8.5, V_A).expect("bounded") / 2.0;
        let escape = half / V_A;
        let edge = s + 0.5 * a * escape * escape;
        assert!(
            (edge - half).abs() < 1e-12,
            "the edge is at the intruder when it reaches the end: {edge} {half}"
        );
    }

    #[test]
    fn the_cruise_speed_for_a_stretch_maximises_its_budget() {
        let (l, s, v_d, a) = (1.0, 0.45, 8.5, 40.0);
        let v = cruise_speed_for(l, s, v_d, a, 0.0);
        let left = |v: f64| accel_tolerance(l, s, v, V_A, EPS, a);
        for k in 1..=1000 {
            let other = v_d * f64::from(k) / 1000.0;
            assert!(left(other) <= left(v) + 1e-12, "{other}: {} > {}", left(other), left(v));
        }
        assert_eq!(cruise_speed_for(10.0, 0.5, 5.5, 40.0, 0.0), 5.5, "clamped at the top speed");
    }

    #[test]
    fn the_detection_distance_certifies_a_start_at_rest() {
        let (l, s, v_c, a, rho) = (1.0, 0.5, 1.0, 40.0, 0.002);
        let d = accel_detection_distance(l, s, v_c, V_A, EPS, a, rho);
        // The worst start is at an end: from x_L the right barrier needs the intruder d from x_R.
        let t_a = ((d * d + EPS * EPS).sqrt() - EPS) / V_A;
        let h_r = t_a - (l - s) / v_c - lag_right(0.0, v_c, a) - rho;
        assert!(h_r.abs() < 1e-12, "{h_r}");
    }
}
