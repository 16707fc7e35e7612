//! The intruder's motion models of the scenario file (`[intruder.motion]`), as deterministic
//! state machines: `position()`, `velocity()`, `advance(dt)`.
//!
//! The contract's kinds (lissajous, waypoints, still) move on their own. The two added kinds
//! are in their own modules: [`crate::adversary`] reacts to the defenders, so it is stepped
//! with [`IntruderMotion::advance_watching`], which shows it the field (the
//! [`crate::world::Simulation`] does that for every motion; the others ignore the view), and
//! [`crate::replay`] follows a logged track.
//!
//! The lissajous curve is traversed at constant speed (ERRATA 3): its parameter obeys
//! `θ̇ = speed / |dx/dθ|`, which has no closed form and is integrated with RK4. Where the
//! curve has a cusp or a turning point (`|dx/dθ| = 0`), `θ̇` is unbounded while the position
//! still moves at finite speed; a step-doubling error estimate on the *position* subdivides
//! the step there, and a floor on `|dx/dθ|` keeps every evaluation finite. Waypoints are
//! exact: piecewise-linear at constant speed along cumulative arc length.

use barrier::Vec2;
use coordinator::MotionSpec;

use crate::adversary::{Adversary, AdversaryError, View};
use crate::replay::{Replay, ReplayError};

/// Position error (m) accepted for one RK4 step of the lissajous parameter.
const STEP_TOLERANCE: f64 = 1e-12;
/// Deepest subdivision of one step (a step of `dt / 2^20` is far below any control period).
const MAX_SUBDIVISION: u32 = 20;
/// Relative floor on `|dx/dθ|`, against the curve's largest possible derivative.
const DERIVATIVE_FLOOR: f64 = 1e-9;

/// Why a motion specification cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("intruder.motion.{field} must be a finite number, got {value}")]
    NonFinite { field: &'static str, value: f64 },
    #[error("intruder.motion.speed must be positive, got {0}")]
    NonPositiveSpeed(f64),
    #[error("intruder.motion: the lissajous curve is a single point (amplitude times frequency is zero on both axes)")]
    DegenerateCurve,
    #[error("intruder.motion.points must hold at least one point")]
    NoWaypoints,
    #[error(transparent)]
    Adversary(#[from] AdversaryError),
    #[error(transparent)]
    Replay(#[from] ReplayError),
}

/// The intruder, moving along one of the contract's motion kinds.
#[derive(Debug, Clone, PartialEq)]
pub struct IntruderMotion {
    model: Model,
}

#[derive(Debug, Clone, PartialEq)]
enum Model {
    Lissajous(Lissajous),
    Waypoints(Waypoints),
    Still(Vec2),
    /// Boxed: its random generator makes it six times the size of the others.
    Adversarial(Box<Adversary>),
    Replay(Replay),
}

impl IntruderMotion {
    /// Builds the motion at its initial state (`t = 0`).
    pub fn new(spec: &MotionSpec) -> Result<Self, MotionError> {
        let model = match spec {
            MotionSpec::Lissajous { amplitude, frequency, center, theta0, speed } => {
                Model::Lissajous(Lissajous::new(*amplitude, *frequency, *center, *theta0, *speed)?)
            }
            MotionSpec::Waypoints { points, speed, repeat } => {
                Model::Waypoints(Waypoints::new(points, *speed, *repeat)?)
            }
            MotionSpec::Still { position } => {
                finite_point("position", position)?;
                Model::Still(*position)
            }
            MotionSpec::Adversarial { start, speed, seed, reaim_every, depth } => {
                Model::Adversarial(Box::new(Adversary::new(*start, *speed, *seed, *reaim_every, *depth)?))
            }
            MotionSpec::Replay { track, .. } => Model::Replay(Replay::new(track)?),
        };
        Ok(Self { model })
    }

    /// The intruder's current position `x_A`.
    pub fn position(&self) -> Vec2 {
        match &self.model {
            Model::Lissajous(l) => l.position(),
            Model::Waypoints(w) => w.position(),
            Model::Still(p) => *p,
            Model::Adversarial(a) => a.position(),
            Model::Replay(r) => r.position(),
        }
    }

    /// The intruder's current velocity `ẋ_A`.
    pub fn velocity(&self) -> Vec2 {
        match &self.model {
            Model::Lissajous(l) => l.velocity(),
            Model::Waypoints(w) => w.velocity(),
            Model::Still(_) => Vec2::zeros(),
            Model::Adversarial(a) => a.velocity(),
            Model::Replay(r) => r.velocity(),
        }
    }

    /// Moves the intruder forward by `dt` seconds. An adversary stepped this way sees no
    /// defenders: it keeps going for its last target, or stands still before it has one.
    pub fn advance(&mut self, dt: f64) {
        self.step(dt, None);
    }

    /// Moves the intruder forward by `dt` seconds, showing it the field and where the
    /// defenders are at the start of the step (only an adversary looks).
    pub fn advance_watching(&mut self, dt: f64, view: &View) {
        self.step(dt, Some(view));
    }

    fn step(&mut self, dt: f64, view: Option<&View>) {
        match &mut self.model {
            Model::Lissajous(l) => l.advance(dt),
            Model::Waypoints(w) => w.advance(dt),
            Model::Still(_) => {}
            Model::Adversarial(a) => a.advance(dt, view),
            Model::Replay(r) => r.advance(dt),
        }
    }
}

fn finite(field: &'static str, value: f64) -> Result<f64, MotionError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(MotionError::NonFinite { field, value })
    }
}

fn finite_point(field: &'static str, p: &Vec2) -> Result<(), MotionError> {
    finite(field, p.x)?;
    finite(field, p.y).map(|_| ())
}

fn positive_speed(speed: f64) -> Result<f64, MotionError> {
    if finite("speed", speed)? > 0.0 {
        Ok(speed)
    } else {
        Err(MotionError::NonPositiveSpeed(speed))
    }
}

/// `x = c + (a_x cos(f_x θ), a_y sin(f_y θ))` at constant speed.
#[derive(Debug, Clone, PartialEq)]
struct Lissajous {
    amplitude: [f64; 2],
    frequency: [f64; 2],
    center: Vec2,
    speed: f64,
    theta: f64,
    /// The floor on `|dx/dθ|`.
    floor: f64,
}

impl Lissajous {
    fn new(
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
        Ok(Self { amplitude, frequency, center, speed, theta: theta0, floor: DERIVATIVE_FLOOR * scale })
    }

    fn point(&self, theta: f64) -> Vec2 {
        let [a_x, a_y] = self.amplitude;
        let [f_x, f_y] = self.frequency;
        self.center + Vec2::new(a_x * (f_x * theta).cos(), a_y * (f_y * theta).sin())
    }

    /// `dx/dθ = (-a_x f_x sin(f_x θ), a_y f_y cos(f_y θ))`.
    fn tangent(&self, theta: f64) -> Vec2 {
        let [a_x, a_y] = self.amplitude;
        let [f_x, f_y] = self.frequency;
        Vec2::new(-a_x * f_x * (f_x * theta).sin(), a_y * f_y * (f_y * theta).cos())
    }

    /// `θ̇ = speed / |dx/dθ|` (ERRATA 3), with `|dx/dθ|` kept above the floor.
    fn theta_rate(&self, theta: f64) -> f64 {
        self.speed / self.tangent(theta).norm().max(self.floor)
    }

    fn position(&self) -> Vec2 {
        self.point(self.theta)
    }

    fn velocity(&self) -> Vec2 {
        self.tangent(self.theta) * self.theta_rate(self.theta)
    }

    /// One classical RK4 step of `θ̇ = speed / |dx/dθ|` from `theta` over `h`.
    fn rk4(&self, theta: f64, h: f64) -> f64 {
        let k1 = self.theta_rate(theta);
        let k2 = self.theta_rate(theta + h / 2.0 * k1);
        let k3 = self.theta_rate(theta + h / 2.0 * k2);
        let k4 = self.theta_rate(theta + h * k3);
        theta + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    }

    /// RK4 over `h` with step doubling: one full step against two half steps; when their
    /// positions differ by more than the tolerance, each half is refined in turn.
    fn step(&self, theta: f64, h: f64, depth: u32) -> f64 {
        let full = self.rk4(theta, h);
        let middle = self.rk4(theta, h / 2.0);
        let halves = self.rk4(middle, h / 2.0);
        if depth >= MAX_SUBDIVISION || (self.point(full) - self.point(halves)).norm() <= STEP_TOLERANCE {
            return halves;
        }
        let middle = self.step(theta, h / 2.0, depth + 1);
        self.step(middle, h / 2.0, depth + 1)
    }

    fn advance(&mut self, dt: f64) {
        self.theta = self.step(self.theta, dt, 0);
    }
}

/// Straight legs through the points at constant speed, optionally closed back to the first.
#[derive(Debug, Clone, PartialEq)]
struct Waypoints {
    /// The points, with consecutive repeats removed and, when repeating, the first point
    /// appended again to close the loop.
    points: Vec<Vec2>,
    /// `cumulative[k]`: arc length from `points[0]` to `points[k]`.
    cumulative: Vec<f64>,
    speed: f64,
    repeat: bool,
    /// Arc length travelled so far.
    travelled: f64,
}

impl Waypoints {
    fn new(points: &[Vec2], speed: f64, repeat: bool) -> Result<Self, MotionError> {
        let first = *points.first().ok_or(MotionError::NoWaypoints)?;
        let speed = positive_speed(speed)?;
        let mut path = vec![first];
        for p in points.iter().chain(repeat.then_some(&first)) {
            finite_point("points", p)?;
            if path.last() != Some(p) {
                path.push(*p);
            }
        }
        let mut cumulative = vec![0.0];
        for leg in path.windows(2) {
            let last = cumulative.last().copied().unwrap_or(0.0);
            cumulative.push(last + (leg[1] - leg[0]).norm());
        }
        Ok(Self { points: path, cumulative, speed, repeat, travelled: 0.0 })
    }

    fn total_length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// The arc length along the path of the current position: wrapped when repeating,
    /// clamped at the end otherwise.
    fn arc_position(&self) -> f64 {
        let total = self.total_length();
        if total == 0.0 {
            0.0
        } else if self.repeat {
            self.travelled.rem_euclid(total)
        } else {
            self.travelled.min(total)
        }
    }

    /// The leg `k` (from `points[k]` to `points[k + 1]`) holding arc length `arc`.
    fn leg_at(&self, arc: f64) -> Option<usize> {
        let legs = self.points.len().checked_sub(1).filter(|&n| n > 0)?;
        let after = self.cumulative.partition_point(|&c| c <= arc);
        Some(after.saturating_sub(1).min(legs - 1))
    }

    fn position(&self) -> Vec2 {
        let arc = self.arc_position();
        match self.leg_at(arc) {
            None => self.points[0],
            Some(k) => {
                let (a, b) = (self.points[k], self.points[k + 1]);
                let fraction = (arc - self.cumulative[k]) / (self.cumulative[k + 1] - self.cumulative[k]);
                a + (b - a) * fraction.clamp(0.0, 1.0)
            }
        }
    }

    fn velocity(&self) -> Vec2 {
        let finished = !self.repeat && self.travelled >= self.total_length();
        match self.leg_at(self.arc_position()) {
            Some(k) if !finished => (self.points[k + 1] - self.points[k]).normalize() * self.speed,
            _ => Vec2::zeros(),
        }
    }

    fn advance(&mut self, dt: f64) {
        self.travelled += self.speed * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's intruder (ERRATA 3).
    fn paper() -> Lissajous {
        Lissajous::new([5.0, 5.0], [5.0, 6.0], Vec2::new(0.0, 2.7713), 0.23, 10.0).unwrap()
    }

    /// Arc length of the curve between two parameters, by composite Simpson on `|dx/dθ|`.
    fn arc_length(curve: &Lissajous, from: f64, to: f64) -> f64 {
        let n = 200_000;
        let h = (to - from) / n as f64;
        let f = |k: usize| curve.tangent(from + h * k as f64).norm();
        let inner: f64 = (1..n).map(|k| if k % 2 == 1 { 4.0 * f(k) } else { 2.0 * f(k) }).sum();
        h / 3.0 * (f(0) + inner + f(n))
    }

    #[test]
    fn lissajous_moves_at_exactly_its_speed() {
        let mut curve = paper();
        let start = curve.theta;
        let (dt, steps) = (1e-3, 2_000);
        for _ in 0..steps {
            curve.advance(dt);
        }
        let travelled = arc_length(&curve, start, curve.theta);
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
            (0..n).fold(curve.theta, |theta, _| curve.rk4(theta, h))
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
            assert!(curve.position().x.abs() < 1e-15 && curve.theta.is_finite());
        }
        assert!((top - 2.0).abs() < 1e-6, "the intruder reaches the top, {top}");
        // The square-root singularity of θ(t) at the turn costs a few µm of phase (2.3e-6 m).
        assert!(curve.position().y.abs() < 1e-5, "and is back at the origin, {:?}", curve.position());
    }

    #[test]
    fn rejects_bad_lissajous() {
        let spec = |amplitude, speed| MotionSpec::Lissajous {
            amplitude,
            frequency: [1.0, 1.0],
            center: Vec2::zeros(),
            theta0: 0.0,
            speed,
        };
        assert_eq!(IntruderMotion::new(&spec([0.0, 0.0], 1.0)), Err(MotionError::DegenerateCurve));
        assert_eq!(IntruderMotion::new(&spec([1.0, 1.0], 0.0)), Err(MotionError::NonPositiveSpeed(0.0)));
        assert!(matches!(
            IntruderMotion::new(&spec([f64::NAN, 1.0], 1.0)),
            Err(MotionError::NonFinite { field: "amplitude", .. })
        ));
    }

    fn waypoints(points: &[[f64; 2]], speed: f64, repeat: bool) -> IntruderMotion {
        let points = points.iter().map(|p| Vec2::new(p[0], p[1])).collect();
        IntruderMotion::new(&MotionSpec::Waypoints { points, speed, repeat }).unwrap()
    }

    fn close(a: Vec2, b: [f64; 2]) -> bool {
        (a - Vec2::new(b[0], b[1])).norm() < 1e-12
    }

    #[test]
    fn waypoints_follow_the_legs_at_constant_speed() {
        // Legs of 3 and 4 m at 2 m/s: the corner at 1.5 s, the end at 3.5 s.
        let mut m = waypoints(&[[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]], 2.0, false);
        m.advance(1.0);
        assert!(close(m.position(), [2.0, 0.0]) && close(m.velocity(), [2.0, 0.0]));
        m.advance(0.5);
        assert!(close(m.position(), [3.0, 0.0]));
        m.advance(1.0);
        assert!(close(m.position(), [3.0, 2.0]) && close(m.velocity(), [0.0, 2.0]));
        m.advance(5.0);
        assert!(close(m.position(), [3.0, 4.0]), "stops at the last point");
        assert_eq!(m.velocity(), Vec2::zeros());
    }

    #[test]
    fn repeating_waypoints_close_the_loop() {
        // A 3-4-5 triangle, 12 m around, at 1 m/s.
        let mut m = waypoints(&[[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [3.0, 4.0]], 1.0, true);
        m.advance(9.5);
        // 9.5 m: 2.5 m down the closing leg from (3, 4) towards (0, 0).
        assert!(close(m.position(), [1.5, 2.0]), "{:?}", m.position());
        m.advance(12.0);
        assert!(close(m.position(), [1.5, 2.0]), "one lap later");
    }

    #[test]
    fn a_single_waypoint_or_still_stands() {
        let mut m = waypoints(&[[1.0, 2.0]], 3.0, true);
        m.advance(10.0);
        assert!(close(m.position(), [1.0, 2.0]) && m.velocity() == Vec2::zeros());
        let mut still = IntruderMotion::new(&MotionSpec::Still { position: Vec2::new(4.0, 5.0) }).unwrap();
        still.advance(1.0);
        assert!(close(still.position(), [4.0, 5.0]));
        assert_eq!(
            IntruderMotion::new(&MotionSpec::Waypoints { points: vec![], speed: 1.0, repeat: false }),
            Err(MotionError::NoWaypoints)
        );
    }
}
