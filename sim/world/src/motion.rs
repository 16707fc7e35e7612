//! The intruder's motion models of the scenario file (`[intruder.motion]`), as deterministic
//! state machines: `position()`, `velocity()`, `advance(dt)`.
//!
//! The contract's kinds (lissajous, waypoints, still) move on their own. The added kinds are
//! in their own modules: [`crate::adversary`] reacts to the defenders and [`crate::pincer`]
//! plans its attack on the field, so they are stepped with
//! [`IntruderMotion::advance_watching`], which shows them the field (the
//! [`crate::simulation::Simulation`] does that for every motion; the others ignore the view), and
//! [`crate::replay`] follows a logged track.
//!
//! The lissajous curve is traversed at constant speed (paper-notes 3): its parameter obeys
//! `θ̇ = speed / |dx/dθ|`, which has no closed form and is integrated with RK4. Where the
//! curve has a cusp or a turning point (`|dx/dθ| = 0`), `θ̇` is unbounded while the position
//! still moves at finite speed; a step-doubling error estimate on the *position* subdivides
//! the step there, and a floor on `|dx/dθ|` keeps every evaluation finite. Waypoints are
//! exact: piecewise-linear at constant speed along cumulative arc length.

use barrier::Vec2;
use planner::MotionSpec;

use crate::adversary::{Adversary, AdversaryError, View};
use crate::pincer::{Pincer, PincerError};
use crate::replay::{Replay, ReplayError};

mod lissajous;

use lissajous::Lissajous;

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
    #[error(transparent)]
    Pincer(#[from] PincerError),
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
    Pincer(Pincer),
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
            MotionSpec::Pincer { start, partner, end, speed, depth } => {
                Model::Pincer(Pincer::new(*start, *partner, *end, *speed, *depth)?)
            }
        };
        Ok(Self { model })
    }

    /// The intruder's current position `x_A`.
    #[inline]
    pub fn position(&self) -> Vec2 {
        match &self.model {
            Model::Lissajous(l) => l.position(),
            Model::Waypoints(w) => w.position(),
            Model::Still(p) => *p,
            Model::Adversarial(a) => a.position(),
            Model::Replay(r) => r.position(),
            Model::Pincer(p) => p.position(),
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
            Model::Pincer(p) => p.velocity(),
        }
    }

    /// Whether the motion reacts to the defenders (an adversary, a pincer): one that does not
    /// can be stepped ahead of them, on its own.
    pub fn watches_defenders(&self) -> bool {
        matches!(self.model, Model::Adversarial(_) | Model::Pincer(_))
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
            Model::Pincer(p) => p.advance(dt, view),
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
