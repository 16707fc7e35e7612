//! A coordinated attack: two intruders that go for the two ends of one stretch at once.
//!
//! One defender guards a stretch of length `ℓ` with a guard span of half-length `s`: it cannot
//! be over two points more than `2s` apart at the same instant. Against one intruder that does not
//! matter (the paper's law keeps it within reach of wherever that intruder can cross), but two
//! intruders that arrive at the two ends together defeat any single defender: this is the
//! attack layers are for (docs/multi-intruder.md).
//!
//! Each intruder of the pair is its own motion, and the two agree without talking: each knows
//! its own start, its partner's and which end it takes. On the first step it sees the field
//! (the stretches the defenders hold) and both compute the same plan: the stretch with the
//! largest `ℓ - 4s` (the first of equals), and on it the two points `s` in from its ends
//! (`ℓ/4` in on a stretch of `ℓ <= 4s`). They are `ℓ - 2s` apart, more than one guard span
//! covers when `ℓ > 4s`, and away from the corners, so that the crossing there is on that
//! stretch alone; then the instant `T` at which the slower of the two, at full speed, reaches
//! its point. Each then goes straight for its
//! end at the speed that brings it there at `T` (at most its speed), runs `depth` on past the
//! perimeter, and stops. Without a view (a caller that shows it no field) it stands still.

use barrier::Vec2;
use planner::PincerEnd;

use crate::adversary::{FieldGuard, View};

/// Why a pincer cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PincerError {
    #[error("intruder.motion: a pincer's start and partner must be finite points")]
    BadPoint,
    #[error("intruder.motion.{field} must be positive, got {value}")]
    NotPositive { field: &'static str, value: f64 },
}

/// One intruder of a pincer pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Pincer {
    position: Vec2,
    partner: Vec2,
    end: PincerEnd,
    speed: f64,
    depth: f64,
    phase: Phase,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Before its first view of the field.
    Unplanned,
    /// Heading `direction` at `speed`, `remaining` metres still to go (its end, then `depth`).
    Running { direction: Vec2, speed: f64, remaining: f64 },
    /// Through and stopped, or no stretch to attack.
    Done,
}

/// The pair's plan: the two ends of the stretch attacked, left then right.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ends {
    pub left: Vec2,
    pub right: Vec2,
}

/// The stretch a pincer attacks among `guards`, the largest `ℓ - 4s` (the first of equals),
/// and its two points `min(s, ℓ/4)` in from its ends. `None` when no guard holds a stretch.
pub fn attacked(guards: &[FieldGuard]) -> Option<Ends> {
    let margin = |g: &FieldGuard| g.stretch.length() - 4.0 * g.s;
    let best =
        guards.iter().filter(|g| g.stretch.length() > 0.0).fold(
            None::<&FieldGuard>,
            |best, g| match best {
                Some(b) if margin(b) >= margin(g) => Some(b),
                _ => Some(g),
            },
        )?;
    let seg = best.stretch;
    let inset = best.s.min(seg.length() / 4.0);
    let along = (seg.right - seg.left) / seg.length();
    Some(Ends { left: seg.left + along * inset, right: seg.right - along * inset })
}

impl Pincer {
    pub fn new(
        start: Vec2,
        partner: Vec2,
        end: PincerEnd,
        speed: f64,
        depth: f64,
    ) -> Result<Self, PincerError> {
        if ![start.x, start.y, partner.x, partner.y].iter().all(|v| v.is_finite()) {
            return Err(PincerError::BadPoint);
        }
        for (field, value) in [("speed", speed), ("depth", depth)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(PincerError::NotPositive { field, value });
            }
        }
        Ok(Self { position: start, partner, end, speed, depth, phase: Phase::Unplanned })
    }

    pub fn position(&self) -> Vec2 {
        self.position
    }

    /// The velocity of the current leg (zero before the first view and once through).
    pub fn velocity(&self) -> Vec2 {
        match self.phase {
            Phase::Running { direction, speed, .. } => direction * speed,
            Phase::Unplanned | Phase::Done => Vec2::zeros(),
        }
    }

    /// One step of `dt`; the first with a view plans the attack.
    pub fn advance(&mut self, dt: f64, view: Option<&View>) {
        if let (Phase::Unplanned, Some(view)) = (self.phase, view) {
            self.phase = self.plan(view);
        }
        if let Phase::Running { direction, speed, remaining } = self.phase {
            let step = (speed * dt).min(remaining);
            self.position += direction * step;
            let remaining = remaining - step;
            self.phase =
                if remaining > 0.0 { Phase::Running { direction, speed, remaining } } else { Phase::Done };
        }
    }

    /// The leg to this intruder's end, timed with the partner's (both compute the same `T`).
    fn plan(&self, view: &View) -> Phase {
        let Some(ends) = attacked(view.field.guards()) else { return Phase::Done };
        let (mine, theirs) = match self.end {
            PincerEnd::Left => (ends.left, ends.right),
            PincerEnd::Right => (ends.right, ends.left),
        };
        let (to_mine, to_theirs) = ((mine - self.position).norm(), (theirs - self.partner).norm());
        let arrival = to_mine.max(to_theirs) / self.speed;
        if to_mine == 0.0 || arrival == 0.0 {
            return Phase::Done;
        }
        let direction = (mine - self.position) / to_mine;
        Phase::Running { direction, speed: to_mine / arrival, remaining: to_mine + self.depth }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use barrier::Segment;

    fn guard(from: f64, to: f64, s: f64) -> FieldGuard {
        FieldGuard { side: 0, stretch: Segment::new(Vec2::new(from, 0.0), Vec2::new(to, 0.0)), s, v_d: 5.0 }
    }

    #[test]
    fn the_stretch_attacked_is_the_one_a_guard_covers_least() {
        let guards = [guard(0.0, 2.0, 0.5), guard(2.0, 6.0, 0.5), guard(6.0, 10.0, 1.0)];
        let ends = attacked(&guards).expect("a stretch");
        assert!((ends.left - Vec2::new(2.5, 0.0)).norm() < 1e-12, "s in from the ends: {ends:?}");
        assert!((ends.right - Vec2::new(5.5, 0.0)).norm() < 1e-12, "{ends:?}");
        let short = attacked(&[guard(0.0, 1.0, 0.5)]).expect("a stretch");
        assert_eq!((short.left.x, short.right.x), (0.25, 0.75), "a quarter in on a short stretch");
        assert_eq!(attacked(&[]), None);
    }

    /// Runs a pair on the field of `guards` until both are through; where and when each
    /// crossed the line `y = 0`.
    fn crossings(left_start: Vec2, right_start: Vec2, guards: Vec<FieldGuard>) -> [(f64, f64); 2] {
        let polygon = barrier::Polygon::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, -10.0),
            Vec2::new(0.0, -10.0),
        ])
        .expect("a square");
        let field = crate::adversary::Field::new(&polygon, guards);
        let view = View { field: &field, defenders: &[] };
        let mut pair = [
            Pincer::new(left_start, right_start, PincerEnd::Left, 10.0, 0.5).expect("valid"),
            Pincer::new(right_start, left_start, PincerEnd::Right, 10.0, 0.5).expect("valid"),
        ];
        let mut crossed = [(f64::NAN, f64::NAN); 2];
        let dt = 1e-4;
        for k in 0..20_000 {
            for (p, c) in pair.iter_mut().zip(crossed.iter_mut()) {
                let before = p.position();
                p.advance(dt, Some(&view));
                let after = p.position();
                if before.y > 0.0 && after.y <= 0.0 {
                    let f = before.y / (before.y - after.y);
                    *c = (before.x + f * (after.x - before.x), (k as f64 + f) * dt);
                }
            }
        }
        crossed
    }

    #[test]
    fn the_pair_reaches_the_two_ends_at_the_same_instant() {
        let guards = vec![guard(0.0, 3.0, 0.5), guard(3.0, 8.0, 0.5), guard(8.0, 10.0, 0.5)];
        // The left one starts much nearer its end: it slows down to arrive with the other.
        let [(x_l, t_l), (x_r, t_r)] = crossings(Vec2::new(3.0, 2.0), Vec2::new(9.0, 6.0), guards);
        assert!((x_l - 3.5).abs() < 1e-3 && (x_r - 7.5).abs() < 1e-3, "at its two points: {x_l} {x_r}");
        assert!((t_l - t_r).abs() < 2e-4, "together: {t_l} {t_r}");
        let slower = (Vec2::new(9.0, 6.0) - Vec2::new(7.5, 0.0)).norm() / 10.0;
        assert!((t_r - slower).abs() < 2e-4, "the slower one at full speed: {t_r} vs {slower}");
    }

    #[test]
    fn without_a_view_or_a_stretch_it_stands_still_and_bad_settings_are_refused() {
        let mut p =
            Pincer::new(Vec2::new(1.0, 1.0), Vec2::new(2.0, 1.0), PincerEnd::Left, 10.0, 0.5).unwrap();
        p.advance(0.1, None);
        assert_eq!((p.position(), p.velocity()), (Vec2::new(1.0, 1.0), Vec2::zeros()));
        let nan = Vec2::new(f64::NAN, 0.0);
        assert_eq!(Pincer::new(nan, Vec2::zeros(), PincerEnd::Left, 1.0, 1.0), Err(PincerError::BadPoint));
        assert_eq!(
            Pincer::new(Vec2::zeros(), Vec2::zeros(), PincerEnd::Right, 0.0, 1.0),
            Err(PincerError::NotPositive { field: "speed", value: 0.0 })
        );
    }
}
