//! The paper's intruder: a Lissajous curve travelled at constant speed, its parameter
//! integrated by RK4 with step doubling (paper-notes 3).
//!
//! Step doubling compares one RK4 step with two of half the length. A simulation steps the
//! intruder by the same `dt` tick after tick, so the two halves can be the ticks themselves:
//! [`Lissajous::advance`] integrates two ticks at once, checks them against one step of `2 dt`,
//! and keeps the second tick for the next call. That is 11 evaluations of `θ̇` per two ticks
//! instead of 11 per tick. Where the pair fails the check, or the step changes between calls,
//! each tick is integrated on its own with step doubling, subdivided as deep as it needs.

use barrier::Vec2;

use super::{finite, finite_point, positive_speed, MotionError};

/// Position error (m) accepted for one RK4 step of the lissajous parameter.
const STEP_TOLERANCE: f64 = 1e-12;
/// Deepest subdivision of one step (a step of `dt / 2^20` is far below any control period).
const MAX_SUBDIVISION: u32 = 20;
/// Relative floor on `|dx/dθ|`, against the curve's largest possible derivative.
const DERIVATIVE_FLOOR: f64 = 1e-9;
/// Largest angle whose `sin` and `cos` are taken from their Taylor series through `x^5` and
/// `x^6` ([`small_sin_cos`]): the remainders, at most `x^7/5040 = 2e-18` and
/// `x^8/40320 = 3e-21`, are far below the rounding (2^-53 = 1.1e-16) of the phases they turn.
/// One step of the paper's intruder at dt = 1e-4 turns its phases by at most 1.2e-3.
const SERIES_LIMIT: f64 = 1e-2;
/// Steps of the lissajous curve between exact computations of its phases; see
/// `tests::turned_phases_stay_as_close_to_the_truth_as_libms`.
const EXACT_EVERY: u32 = 64;

/// `x = c + (a_x cos(f_x θ), a_y sin(f_y θ))` at constant speed.
///
/// Every evaluation of the curve, its tangent or the rate `θ̇` needs `sin` and `cos` of
/// `f_x θ` and `f_y θ`: one RK4 step with step doubling evaluates them at eleven parameters,
/// all within one step's travel of each other. So the curve keeps an [`Anchor`], the phases of
/// both axes at the current `θ`, and reaches every nearby parameter by angle addition with
/// the Taylor series of the small increment ([`Phase::turned`], [`TangentSeries`]); the end of
/// the step becomes the next anchor. Rounding makes turned phases drift from the exact ones by
/// a few ulp per step, so they are recomputed exactly from `θ` every [`EXACT_EVERY`] steps.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Lissajous {
    amplitude: [f64; 2],
    frequency: [f64; 2],
    center: Vec2,
    speed: f64,
    /// The floor on `|dx/dθ|`.
    floor: f64,
    /// The current parameter `θ` and its phases.
    at: Anchor,
    /// Steps since the phases were last computed exactly.
    since_exact: u32,
    /// The anchor one tick of `dt` after [`Lissajous::at`], when the last step integrated two
    /// ticks at once: `(dt, anchor)`.
    pending: Option<(f64, Anchor)>,
}

/// A parameter `θ` of the curve with the phases `f_x θ`, `f_y θ` of its axes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Anchor {
    theta: f64,
    x: Phase,
    y: Phase,
}

/// `sin` and `cos` of one angle.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Phase {
    sin: f64,
    cos: f64,
}

impl Phase {
    fn of(angle: f64) -> Self {
        Self { sin: angle.sin(), cos: angle.cos() }
    }

    /// The phase of the angle plus `x`, by angle addition:
    /// `sin(a + x) = sin a cos x + cos a sin x`, `cos(a + x) = cos a cos x - sin a sin x`.
    fn turned(self, x: f64) -> Self {
        let (sin_x, cos_x) = small_sin_cos(x);
        Self { sin: self.sin * cos_x + self.cos * sin_x, cos: self.cos * cos_x - self.sin * sin_x }
    }
}

/// `(sin x, cos x)` of a small angle, by the Taylor series through `x^5` and `x^6` when
/// `|x| <= SERIES_LIMIT` (libm beyond, for a coarse step or a fast parameter).
fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() > SERIES_LIMIT {
        return (x.sin(), x.cos());
    }
    let x2 = x * x;
    // Grouped so that the terms are computed side by side rather than one after the other,
    // and the leading term added last (one rounding at its scale).
    let sin = x + (x * x2) * (-1.0 / 6.0 + x2 * (1.0 / 120.0));
    let cos = 1.0 + (-0.5 * x2 + (x2 * x2) * (1.0 / 24.0 - x2 * (1.0 / 720.0)));
    (sin, cos)
}

/// The tangent `dx/dθ` near an anchor, as polynomials in each axis' angle increment `x`:
/// `p cos x + q sin x`, with the Taylor series of `Phase::turned` multiplied out,
/// `p + q x - p x^2/2 - q x^3/6 + p x^4/24 + q x^5/120 - p x^6/720`. The RK4 stages evaluate
/// only the tangent, eight times a step, so they get it in one polynomial per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TangentSeries {
    x: [f64; 7],
    y: [f64; 7],
}

impl TangentSeries {
    fn new(curve: &Lissajous, at: &Anchor) -> Self {
        let [a_x, a_y] = curve.amplitude;
        let [f_x, f_y] = curve.frequency;
        let series = |p: f64, q: f64| {
            [p, q, -0.5 * p, (-1.0 / 6.0) * q, (1.0 / 24.0) * p, (1.0 / 120.0) * q, (-1.0 / 720.0) * p]
        };
        // -a_x f_x sin(u + x) = (-a_x f_x sin u) cos x + (-a_x f_x cos u) sin x, and
        // a_y f_y cos(u + x) = (a_y f_y cos u) cos x + (-a_y f_y sin u) sin x.
        let (g_x, g_y) = (-a_x * f_x, a_y * f_y);
        Self { x: series(g_x * at.x.sin, g_x * at.x.cos), y: series(g_y * at.y.cos, -g_y * at.y.sin) }
    }

    /// `dx/dθ` with the axes' angles turned by `x` and `y`, where the series hold
    /// (`|x|, |y| <= SERIES_LIMIT`).
    fn at(&self, x: f64, y: f64) -> Vec2 {
        Vec2::new(polynomial(&self.x, x), polynomial(&self.y, y))
    }
}

/// `c[0] + c[1] x + ... + c[6] x^6`, grouped (Estrin's scheme) so that its parts are computed
/// side by side.
fn polynomial(c: &[f64; 7], x: f64) -> f64 {
    let (x2, x4) = (x * x, (x * x) * (x * x));
    (c[0] + c[1] * x) + (c[2] + c[3] * x) * x2 + ((c[4] + c[5] * x) + c[6] * x2) * x4
}

impl Lissajous {
    pub(super) fn new(
        amplitude: [f64; 2],
        frequency: [f64; 2],
        center: Vec2,
        theta0: f64,
        speed: f64,
    ) -> Result<Self, MotionError> {
        for value in amplitude {
            finite("amplitude", value)?;
        }
        for value in frequency {
            finite("frequency", value)?;
        }
        finite_point("center", &center)?;
        finite("theta0", theta0)?;
        let speed = positive_speed(speed)?;
        let scale = (amplitude[0] * frequency[0]).abs() + (amplitude[1] * frequency[1]).abs();
        if scale == 0.0 {
            return Err(MotionError::DegenerateCurve);
        }
        let at = exact_anchor(frequency, theta0);
        let floor = DERIVATIVE_FLOOR * scale;
        Ok(Self { amplitude, frequency, center, speed, floor, at, since_exact: 0, pending: None })
    }

    /// The anchor at `theta`, near `at`. (`theta - at.theta` is exact when the two are within
    /// a factor of two, as consecutive parameters are.)
    fn moved(&self, at: &Anchor, theta: f64) -> Anchor {
        let [f_x, f_y] = self.frequency;
        let delta = theta - at.theta;
        Anchor { theta, x: at.x.turned(f_x * delta), y: at.y.turned(f_y * delta) }
    }

    /// `c + (a_x cos(f_x θ), a_y sin(f_y θ))`.
    fn point(&self, at: &Anchor) -> Vec2 {
        let [a_x, a_y] = self.amplitude;
        self.center + Vec2::new(a_x * at.x.cos, a_y * at.y.sin)
    }

    /// `dx/dθ = (-a_x f_x sin(f_x θ), a_y f_y cos(f_y θ))`.
    fn tangent(&self, at: &Anchor) -> Vec2 {
        let [a_x, a_y] = self.amplitude;
        let [f_x, f_y] = self.frequency;
        Vec2::new(-a_x * f_x * at.x.sin, a_y * f_y * at.y.cos)
    }

    /// `θ̇ = speed / |dx/dθ|` (paper-notes 3), with `|dx/dθ|` kept above the floor.
    fn theta_rate(&self, at: &Anchor) -> f64 {
        self.rate_along(&self.tangent(at))
    }

    /// `θ̇` for the tangent `dx/dθ`, computed as `(speed / |t|^2) |t|` so that the division
    /// and the square root, the slowest steps of an RK4 stage, run side by side.
    fn rate_along(&self, tangent: &Vec2) -> f64 {
        let floor = self.floor * self.floor;
        let squared = tangent.norm_squared();
        // Not `f64::max`: its NaN handling costs instructions here, and the norm is finite.
        let squared = if squared > floor { squared } else { floor };
        self.speed / squared * squared.sqrt()
    }

    pub(super) fn position(&self) -> Vec2 {
        self.point(&self.at)
    }

    pub(super) fn velocity(&self) -> Vec2 {
        self.tangent(&self.at) * self.theta_rate(&self.at)
    }

    /// Classical RK4 steps of `θ̇ = speed / |dx/dθ|` from `at`, one over each of `hs`, given
    /// the rate `k1` at `at`; returns the new `θ`s. The steps' stages are interleaved: each
    /// step is a chain of dependent evaluations, and independent chains side by side keep the
    /// processor busy while each waits.
    fn rk4<const N: usize>(&self, at: &Anchor, k1: f64, hs: [f64; N]) -> [f64; N] {
        let [f_x, f_y] = self.frequency;
        let fastest = f_x.abs().max(f_y.abs());
        let series = TangentSeries::new(self, at);
        // θ̇ at `at.theta + h k`, where the angles have turned by `f h k`.
        let rate = |h: f64, k: f64| {
            if (fastest * h * k).abs() <= SERIES_LIMIT {
                self.rate_along(&series.at(f_x * h * k, f_y * h * k))
            } else {
                self.theta_rate(&self.moved(at, at.theta + h * k))
            }
        };
        // Loops over the steps rather than `array::map` and `array::from_fn`, whose closures are
        // not always inlined: a call per stage, in the chain each stage waits on.
        let (mut k2, mut k3, mut k4) = ([0.0; N], [0.0; N], [0.0; N]);
        for i in 0..N {
            k2[i] = rate(hs[i] / 2.0, k1);
        }
        for i in 0..N {
            k3[i] = rate(hs[i] / 2.0, k2[i]);
        }
        for i in 0..N {
            k4[i] = rate(hs[i], k3[i]);
        }
        let mut thetas = [0.0; N];
        for i in 0..N {
            thetas[i] = at.theta + hs[i] / 6.0 * (k1 + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        thetas
    }

    /// RK4 over `h` with step doubling: one full step against two half steps; when their
    /// positions differ by more than the tolerance, each half is refined in turn.
    fn step(&self, at: Anchor, h: f64, depth: u32) -> Anchor {
        let [full, middle] = self.rk4(&at, self.theta_rate(&at), [h, h / 2.0]);
        let (full, middle) = (self.moved(&at, full), self.moved(&at, middle));
        let [halves] = self.rk4(&middle, self.theta_rate(&middle), [h / 2.0]);
        let halves = self.moved(&middle, halves);
        if depth >= MAX_SUBDIVISION || (self.point(&full) - self.point(&halves)).norm() <= STEP_TOLERANCE {
            return halves;
        }
        let middle = self.step(at, h / 2.0, depth + 1);
        self.step(middle, h / 2.0, depth + 1)
    }

    /// Two steps of `h` from `at` with their step-doubling check against one step of `2 h`:
    /// the anchors after the first and the second, each refined on its own when the pair
    /// fails the check.
    fn pair(&self, at: Anchor, h: f64) -> (Anchor, Anchor) {
        let [double, single] = self.rk4(&at, self.theta_rate(&at), [2.0 * h, h]);
        let (double, first) = (self.moved(&at, double), self.moved(&at, single));
        let [second] = self.rk4(&first, self.theta_rate(&first), [h]);
        let second = self.moved(&first, second);
        if (self.point(&double) - self.point(&second)).norm() <= STEP_TOLERANCE {
            return (first, second);
        }
        let first = self.step(at, h, 0);
        (first, self.step(first, h, 0))
    }

    pub(super) fn advance(&mut self, dt: f64) {
        let next = match self.pending.take() {
            Some((h, next)) if h == dt => next,
            _ => {
                let (first, second) = self.pair(self.at, dt);
                self.pending = Some((dt, second));
                first
            }
        };
        self.since_exact += 1;
        self.at = if self.since_exact >= EXACT_EVERY {
            self.since_exact = 0;
            exact_anchor(self.frequency, next.theta)
        } else {
            next
        };
    }
}

/// The anchor at `theta`, its phases computed by libm.
fn exact_anchor([f_x, f_y]: [f64; 2], theta: f64) -> Anchor {
    Anchor { theta, x: Phase::of(f_x * theta), y: Phase::of(f_y * theta) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's intruder (paper-notes 3).
    fn paper() -> Lissajous {
        Lissajous::new([5.0, 5.0], [5.0, 6.0], Vec2::new(0.0, 2.7713), 0.23, 10.0).unwrap()
    }

    /// Arc length of the curve between two parameters, by composite Simpson on `|dx/dθ|`.
    fn arc_length(curve: &Lissajous, from: f64, to: f64) -> f64 {
        let n = 200_000;
        let h = (to - from) / n as f64;
        let f = |k: usize| curve.tangent(&exact_anchor(curve.frequency, from + h * k as f64)).norm();
        let inner: f64 = (1..n).map(|k| if k % 2 == 1 { 4.0 * f(k) } else { 2.0 * f(k) }).sum();
        h / 3.0 * (f(0) + inner + f(n))
    }

    #[test]
    fn lissajous_moves_at_exactly_its_speed() {
        let mut curve = paper();
        let start = curve.at.theta;
        let (dt, steps) = (1e-3, 2_000);
        for _ in 0..steps {
            curve.advance(dt);
        }
        let travelled = arc_length(&curve, start, curve.at.theta);
        let expected = 10.0 * dt * steps as f64;
        assert!((travelled - expected).abs() < 1e-9, "travelled {travelled}, expected {expected}");
        assert!((curve.velocity().norm() - 10.0).abs() < 1e-12);
    }

    #[test]
    fn lissajous_starts_where_the_formula_says() {
        let p = paper().position();
        assert!((p.x - 5.0 * (5.0 * 0.23f64).cos()).abs() < 1e-15);
        assert!((p.y - (5.0 * (6.0 * 0.23f64).sin() + 2.7713)).abs() < 1e-15);
    }

    /// Global error of fixed-step RK4 (no subdivision) at `T`, against a fine reference.
    fn rk4_error(steps: usize) -> f64 {
        let curve = paper();
        let horizon = 0.5;
        let integrate = |n: usize| {
            let h = horizon / n as f64;
            let end = (0..n)
                .fold(curve.at, |at, _| curve.moved(&at, curve.rk4(&at, curve.theta_rate(&at), [h])[0]));
            end.theta
        };
        (integrate(steps) - integrate(20_000)).abs()
    }

    #[test]
    fn rk4_on_theta_is_fourth_order() {
        for steps in [50, 100] {
            let ratio = rk4_error(steps) / rk4_error(2 * steps);
            assert!((12.0..20.0).contains(&ratio), "halving the step divides the error by {ratio}");
        }
    }

    /// Ticks integrated two at a time land where ticks integrated one by one, each with its
    /// own step doubling, do: both are within the step tolerance of the truth.
    #[test]
    fn paired_ticks_agree_with_ticks_taken_one_at_a_time() {
        let (mut paired, mut single) = (paper(), paper());
        for tick in 0..20_000 {
            paired.advance(1e-4);
            single.at = single.step(single.at, 1e-4, 0);
            let gap = (paired.position() - single.position()).norm();
            assert!(gap < 1e-10, "tick {tick}: {gap:e} apart");
        }
    }

    /// A step of another length is integrated afresh, not answered from the pair.
    #[test]
    fn a_changed_step_is_not_taken_from_the_pair() {
        let mut curve = paper();
        curve.advance(1e-4);
        let mut fresh = curve.clone();
        fresh.pending = None;
        curve.advance(3e-4);
        fresh.advance(3e-4);
        assert_eq!(curve.position(), fresh.position());
    }

    /// A curve with turning points: `a_x = 0` makes the intruder run back and forth on a
    /// vertical line, reversing where `cos(f_y θ) = 0`, i.e. where `|dx/dθ| = 0`.
    #[test]
    fn turning_points_are_passed_at_the_right_speed() {
        let mut curve = Lissajous::new([0.0, 2.0], [1.0, 1.0], Vec2::zeros(), 0.0, 1.0).unwrap();
        // From y = 0 up to the turning point y = 2 and back down to y = 0 is 4 m: 4 s.
        let dt = 1e-3;
        let mut top: f64 = 0.0;
        for _ in 0..4_000 {
            curve.advance(dt);
            top = top.max(curve.position().y);
            assert!(curve.position().x.abs() < 1e-15 && curve.at.theta.is_finite());
        }
        assert!((top - 2.0).abs() < 1e-6, "the intruder reaches the top, {top}");
        // The square-root singularity of θ(t) at the turn costs a few µm of phase (2.3e-6 m).
        assert!(curve.position().y.abs() < 1e-5, "and is back at the origin, {:?}", curve.position());
    }

    /// The series of `small_sin_cos` agree with libm to the last bit or two wherever they
    /// are used, and libm takes over beyond.
    #[test]
    fn small_angles_have_libms_sin_and_cos() {
        for k in -1000..=1000 {
            let x = SERIES_LIMIT * k as f64 / 1000.0;
            let (sin, cos) = small_sin_cos(x);
            assert!((sin - x.sin()).abs() <= 2.0 * f64::EPSILON * x.abs(), "sin {x}: {sin} vs {}", x.sin());
            assert!((cos - x.cos()).abs() <= f64::EPSILON, "cos {x}: {cos} vs {}", x.cos());
        }
        let x = 2.0 * SERIES_LIMIT;
        assert_eq!(small_sin_cos(x), (x.sin(), x.cos()));
    }

    /// `sin` and `cos` of `f θ`, the product taken exactly: `f θ = p + e` with `p` the
    /// rounded product and `e` its rounding error, `sin(p + e) = sin p + e cos p` to 1e-30.
    fn true_phase(f: f64, theta: f64) -> Phase {
        let p = f * theta;
        let e = f.mul_add(theta, -p);
        Phase { sin: p.sin() + e * p.cos(), cos: p.cos() - e * p.sin() }
    }

    fn error(phase: Phase, truth: Phase) -> f64 {
        (phase.sin - truth.sin).abs().max((phase.cos - truth.cos).abs())
    }

    /// Why [`EXACT_EVERY`] is 64. Libm's `sin(f θ)` is off the true phase by the rounding of
    /// the product `f θ` (up to half an ulp of 24, 1.8e-15, for the paper's `f_y θ`). Phases
    /// turned step after step drift further by rounding, like a random walk: on the paper's
    /// run at dt = 1e-4, recomputed every step they are off by at most 1.8e-15, every 64 steps
    /// 3.1e-15, every 256 steps 5.0e-15. Every 64 steps keeps them within twice libm's own
    /// error, at the cost of four libm calls per 64 steps.
    #[test]
    fn turned_phases_stay_as_close_to_the_truth_as_libms() {
        let mut curve = paper();
        let (mut turned, mut libm) = (0.0f64, 0.0f64);
        for _ in 0..100_000 {
            curve.advance(1e-4);
            let (at, exact) = (curve.at, exact_anchor(curve.frequency, curve.at.theta));
            for (phase, direct, f) in
                [(at.x, exact.x, curve.frequency[0]), (at.y, exact.y, curve.frequency[1])]
            {
                let truth = true_phase(f, at.theta);
                turned = turned.max(error(phase, truth));
                libm = libm.max(error(direct, truth));
            }
        }
        assert!(turned <= 2.0 * libm, "turned phases are off by {turned:e}, libm's by {libm:e}");
    }
}
