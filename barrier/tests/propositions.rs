//! The paper's propositions, checked numerically over random parameters and states.
//!
//! Each property names the proposition or equation it checks. Parameters are drawn inside the
//! paper's assumptions (`0 < v_D <= v_A`, `s > ε v_D / v_A`, `2s <= ℓ < ℓ*`).

use barrier::equations::{
    admissible_controls, capacity, capacity_condition, detection_distance_from, min_barrier_sum,
    smooth_arrival_time,
};
use barrier::{Barriers, DefenderParams, GuardLaw, IntruderLimits, Segment, Vec2};
use proptest::prelude::*;

/// A valid law on a segment of random position and direction, with the gain of (63).
#[derive(Debug, Clone)]
struct Case {
    law: GuardLaw,
}

fn arb_case() -> impl Strategy<Value = Case> {
    (
        1.0..20.0f64,   // v_A
        0.0..0.01f64,   // ε
        0.05..1.0f64,   // v_D / v_A
        0.05..2.0f64,   // s
        0.0..1.0f64,    // where ℓ lies in [2s, ℓ*)
        -10.0..10.0f64, // x_L.x
        -10.0..10.0f64, // x_L.y
        0.0..std::f64::consts::TAU,
    )
        .prop_filter_map("outside the paper's assumptions", |(v_a, eps, ratio, s, frac, x, y, angle)| {
            let limits = IntruderLimits::new(v_a, eps).ok()?;
            let defender = DefenderParams::new(ratio * v_a, s, &limits).ok()?;
            let cap = defender.capacity(&limits).unwrap_or(2.0 * s + 20.0);
            let length = 2.0 * s + frac * 0.999 * (cap - 2.0 * s);
            let left = Vec2::new(x, y);
            let right = left + Vec2::new(angle.cos(), angle.sin()) * length;
            let law = GuardLaw::new(Segment::new(left, right), defender, limits, None).ok()?;
            Some(Case { law })
        })
}

/// A point of the plane within `radius` of the segment's midpoint.
fn point_near(law: &GuardLaw, radius: f64, a: f64, b: f64) -> Vec2 {
    law.segment().midpoint() + Vec2::new(a, b) * radius
}

/// The defender at fraction `f` of its stretch.
fn defender_at(law: &GuardLaw, f: f64) -> Vec2 {
    law.segment().point_at(f * law.length())
}

fn tol(law: &GuardLaw) -> f64 {
    1e-9 * law.defender().v_d().max(1.0) * (1.0 + law.gamma())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Propositions 5 and 6: inside C, with γ from (63), the unclamped law (48)/(67) already
    /// lies in [-v_D, v_D] and satisfies (40).
    #[test]
    fn law_inside_c_is_bounded_and_satisfies_40(
        case in arb_case(), f in 0.0..1.0f64, a in -1.0..1.0f64, b in -1.0..1.0f64, r in 0.0..30.0f64,
    ) {
        let law = &case.law;
        let x_d = defender_at(law, f);
        let x_a = point_near(law, r, a, b);
        let h = law.barriers(&x_d, &x_a);
        prop_assume!(h.in_safe_set());
        let v_d = law.defender().v_d();
        let u = law.control_unclamped(&h);
        let (lower, upper) = admissible_controls(h.h_l, h.h_r, v_d, law.gamma());
        prop_assert!(u.abs() <= v_d + tol(law), "u = {u}, v_D = {v_d}, {h:?}");
        prop_assert!(lower <= u + tol(law) && u <= upper + tol(law), "{lower} <= {u} <= {upper}");
    }

    /// The clamp: whatever the state, the executed control is in [-v_D, v_D] (paper-notes 6).
    #[test]
    fn clamped_law_is_always_bounded(
        case in arb_case(), f in -1.0..2.0f64, a in -1.0..1.0f64, b in -1.0..1.0f64, r in 0.0..30.0f64,
    ) {
        let law = &case.law;
        let h = law.barriers(&defender_at(law, f), &point_near(law, r, a, b));
        let u = law.control(&h);
        prop_assert!(u.abs() <= law.defender().v_d());
    }

    /// Proposition 4: over intruder positions, h_L + h_R is smallest at the midpoint, where it
    /// equals (23) (whatever the defender's position).
    #[test]
    fn barrier_sum_is_smallest_at_the_midpoint(
        case in arb_case(), f in 0.0..1.0f64, a in -1.0..1.0f64, b in -1.0..1.0f64, r in 0.0..30.0f64,
    ) {
        let law = &case.law;
        let d = law.defender();
        let lim = law.limits();
        let x_d = defender_at(law, f);
        let sum = |h: Barriers| h.h_l + h.h_r;
        let at_mid = sum(law.barriers(&x_d, &law.segment().midpoint()));
        let formula = min_barrier_sum(law.length(), d.s(), d.v_d(), lim.v_a(), lim.epsilon());
        prop_assert!((at_mid - formula).abs() <= 1e-9 * (1.0 + formula.abs()), "{at_mid} vs (23) {formula}");
        let elsewhere = sum(law.barriers(&x_d, &point_near(law, r, a, b)));
        prop_assert!(elsewhere >= formula - 1e-12, "{elsewhere} < (23) {formula}");
        prop_assert!(formula > 0.0, "(23) must be positive for 2s <= l < l*");
    }

    /// (25): ℓ* is the root of (28), and the supremum of the lengths with (23) > 0.
    #[test]
    fn capacity_is_the_root_of_28_and_the_supremum(
        v_a in 1.0..20.0f64, eps in 0.0..0.01f64, ratio in 0.05..0.995f64, s in 0.05..2.0f64,
    ) {
        let v_d = ratio * v_a;
        prop_assume!(s > eps * v_d / v_a);
        let cap = capacity(v_d, s, v_a, eps).expect("v_D < v_A has a capacity");
        prop_assert!(cap > 2.0 * s, "l* = {cap} <= 2s");
        // (28) is a difference of two terms of size ~(ℓ/2)^2/v_A^2: compare relative to that.
        let scale = (cap / 2.0).powi(2) / (v_a * v_a);
        prop_assert!(capacity_condition(cap, s, v_d, v_a, eps).abs() <= 1e-9 * scale);
        let below = cap * (1.0 - 1e-6);
        let above = cap * (1.0 + 1e-6);
        prop_assert!(min_barrier_sum(below, s, v_d, v_a, eps) > 0.0);
        prop_assert!(min_barrier_sum(above, s, v_d, v_a, eps) < 0.0);
        prop_assert!(capacity_condition(below, s, v_d, v_a, eps) > 0.0);
        prop_assert!(capacity_condition(above, s, v_d, v_a, eps) < 0.0);
    }

    /// (53): an intruder detected exactly at the detection distance from x_L (in any direction)
    /// puts h_L at zero.
    #[test]
    fn h_l_is_zero_at_the_detection_distance(case in arb_case(), f in 0.0..1.0f64, angle in 0.0..std::f64::consts::TAU) {
        let law = &case.law;
        let d = law.defender();
        let lim = law.limits();
        let x_d = defender_at(law, f);
        let dist = f * law.length();
        prop_assume!(dist > d.s());
        let detect = detection_distance_from(dist, d.s(), d.v_d(), lim.v_a(), lim.epsilon());
        let x_a = law.segment().left + Vec2::new(angle.cos(), angle.sin()) * detect;
        let h = law.barriers(&x_d, &x_a);
        prop_assert!(h.h_l.abs() <= 1e-9 * (1.0 + detect / lim.v_a()), "h_L = {}", h.h_l);
        let (from_left, _) = law.detection_distances_at(&x_d);
        prop_assert!((from_left - detect).abs() <= 1e-9 * (1.0 + detect));
    }

    /// Proposition 3: both barriers non-negative and the intruder on the segment imply the
    /// intruder is within the guard, |(x_A - x_D)·l̂| <= s. The defender is drawn inside the
    /// interval of positions where both barriers are non-negative (solved from (21)-(22)), so
    /// that no case is rejected.
    #[test]
    fn safe_set_and_intruder_on_segment_imply_interception(case in arb_case(), f in 0.0..=1.0f64, g in 0.0..=1.0f64) {
        let law = &case.law;
        let (s, v_d) = (law.defender().s(), law.defender().v_d());
        let lim = law.limits();
        let seg = law.segment();
        let x_a = defender_at(law, g);
        let t_left = smooth_arrival_time(&x_a, &seg.left, lim.v_a(), lim.epsilon());
        let t_right = smooth_arrival_time(&x_a, &seg.right, lim.v_a(), lim.epsilon());
        // h_L >= 0 <=> along <= s + v_D T_A,L ; h_R >= 0 <=> along >= ℓ - s - v_D T_A,R.
        let hi = s + v_d * t_left;
        let lo = law.length() - s - v_d * t_right;
        prop_assert!(lo <= hi + 1e-12, "C is non-empty for every intruder position on the segment");
        let x_d = seg.point_at(lo + f * (hi - lo).max(0.0));
        let h = law.barriers(&x_d, &x_a);
        prop_assert!(h.min() >= -1e-12, "{h:?}");
        let offset = (x_a - x_d).dot(&seg.unit());
        prop_assert!(offset.abs() <= s + 1e-9, "offset {offset}, s {s}");
    }
}
