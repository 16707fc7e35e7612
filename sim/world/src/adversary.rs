//! An intruder that tries: at full speed, always heading for the point of the perimeter where
//! the defenders are weakest right now.
//!
//! The weakness of a perimeter point `p` is its **deficit**: the time the defender covering
//! it needs to get its guard over it, `max(0, |a_p - a_D| - s) / v_D` along its stretch
//! (the least over the defenders covering `p`), minus the time the intruder needs to reach
//! it, `|x_A - p| / v_A`. A positive deficit is a crossing no defender can be in time for; on
//! a stretch no defender covers it is infinite. The deficit is the unsmoothed negative of
//! the paper's barrier (21)/(22) at that point, so the adversary goes for the least `h` of the
//! fleet: it is the intruder Proposition 3 is about.
//!
//! Where the maximum lies, so that a few candidates per stretch find it exactly: outside
//! the guard span the deficit's slope along the side is `1/v_D - cos(angle)/v_A >= 0` away
//! from the defender (as `v_D <= v_A`), so each stretch's largest deficit is at one of its
//! ends or, inside the guard span (defender time 0), at the span's point nearest the
//! intruder. The candidates are those, plus the guard's edges, each kept a micrometre inside
//! its stretch so that only that defender covers it (at a shared endpoint the oracle would
//! credit either neighbour); on an uncovered stretch, its point nearest the intruder.
//!
//! The adversary re-aims every `reaim_every` steps; between re-aims it heads for the point it
//! chose. Candidates within [`TIE`] of the best are a tie: the current target is kept if it is
//! among them (so that it does not dither), else one is drawn from a ChaCha8 generator seeded
//! from the motion's `seed`. When it reaches its target within a step it carries on
//! straight through it (the crossing is exactly there) and runs `depth` past the perimeter
//! before it re-aims and attacks again. Every step is a straight move of exactly
//! `speed · dt`.

use barrier::{Polygon, Segment, Vec2};
use rand::Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// How far inside its stretch (m) a candidate point is kept.
pub const INSET: f64 = 1e-6;
/// Deficits (s) this close are a tie.
pub const TIE: f64 = 1e-9;
/// Gaps between stretches (m) at most this long are no gap (the oracle's tolerance, twice).
const GAP: f64 = 2.0 * judge::oracle::TOLERANCE;

/// One defender's stretch, as the adversary sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldGuard {
    pub side: usize,
    pub stretch: Segment,
    /// The guard half-length `s`.
    pub s: f64,
    /// The defender's top speed `v_D`.
    pub v_d: f64,
}

/// The perimeter as the adversary sees it: every defender's stretch and the stretches no
/// defender covers.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    sides: Vec<Segment>,
    /// One per defender, in the simulation's order; a defender that holds no stretch (retired
    /// during a run: on no side) is kept for the indices but offers no candidate.
    guards: Vec<FieldGuard>,
    uncovered: Vec<Segment>,
}

/// What the adversary sees at one instant: the field and where each defender is (in the
/// field's guard order).
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    pub field: &'a Field,
    pub defenders: &'a [Vec2],
}

/// Which candidate point, stable from one step to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spot {
    /// Near the stretch's left or right end.
    Left(usize),
    Right(usize),
    /// At the left or right edge of the guard span.
    GuardLeft(usize),
    GuardRight(usize),
    /// The guard span's point nearest the intruder.
    UnderGuard(usize),
    /// The uncovered stretch's point nearest the intruder.
    Uncovered(usize),
}

/// One candidate point with its deficit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub spot: Spot,
    pub point: Vec2,
    /// Defender time minus intruder time, s (infinite on an uncovered stretch).
    pub deficit: f64,
    /// `|x_A - p| / v_A`, s.
    pub intruder_time: f64,
    /// A unit normal of the side `point` is on: the way through when the intruder stands on
    /// the point with no heading yet.
    pub normal: Vec2,
}

impl Field {
    /// The field of `polygon` guarded by `guards` (each on its side).
    pub fn new(polygon: &Polygon, guards: Vec<FieldGuard>) -> Self {
        let mut field = Self { sides: polygon.sides().collect(), guards: Vec::new(), uncovered: Vec::new() };
        field.set_guards(guards);
        field
    }

    /// New guards, when the assignments change during a run.
    pub fn set_guards(&mut self, guards: Vec<FieldGuard>) {
        self.uncovered = self.sides.iter().enumerate().flat_map(|(k, side)| gaps(side, k, &guards)).collect();
        self.guards = guards;
    }

    /// Whether `guard` holds a stretch of a side.
    fn holds(&self, guard: &FieldGuard) -> bool {
        guard.side < self.sides.len() && guard.stretch.length() > 0.0
    }

    pub fn guards(&self) -> &[FieldGuard] {
        &self.guards
    }

    /// The stretches no defender covers.
    pub fn uncovered(&self) -> &[Segment] {
        &self.uncovered
    }

    /// Every candidate point for an intruder at `x_a` moving at `v_a`, with the defenders at
    /// `defenders`.
    pub fn candidates(&self, x_a: &Vec2, v_a: f64, defenders: &[Vec2]) -> Vec<Candidate> {
        let mut all = Vec::with_capacity(5 * self.guards.len() + self.uncovered.len());
        for (i, (guard, x_d)) in self.guards.iter().zip(defenders).enumerate() {
            if self.holds(guard) {
                guard_candidates(i, guard, x_d, x_a, v_a, &mut all);
            }
        }
        for (j, stretch) in self.uncovered.iter().enumerate() {
            let point = nearest_inside(stretch, x_a, 0.0, stretch.length());
            let intruder_time = (point - x_a).norm() / v_a;
            let (spot, normal) = (Spot::Uncovered(j), normal(stretch));
            all.push(Candidate { spot, point, deficit: f64::INFINITY, intruder_time, normal });
        }
        all
    }
}

/// The parts of `side` (index `k`) that no guard's stretch covers, longer than [`GAP`].
fn gaps(side: &Segment, k: usize, guards: &[FieldGuard]) -> Vec<Segment> {
    let mut covered: Vec<(f64, f64)> = guards
        .iter()
        .filter(|g| g.side == k)
        .map(|g| {
            let (a, b) = (side.along(&g.stretch.left), side.along(&g.stretch.right));
            (a.min(b), a.max(b))
        })
        .collect();
    covered.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut open = Vec::new();
    let mut reached = 0.0f64;
    for (from, to) in covered.into_iter().chain([(side.length(), side.length())]) {
        if from - reached > GAP {
            open.push(Segment::new(side.point_at(reached), side.point_at(from)));
        }
        reached = reached.max(to);
    }
    open
}

/// A unit normal of `segment`.
fn normal(segment: &Segment) -> Vec2 {
    let u = segment.unit();
    Vec2::new(-u.y, u.x)
}

/// The point of `stretch` nearest `x`, with its arc kept within `[lo, hi]` and [`INSET`]
/// inside the stretch.
fn nearest_inside(stretch: &Segment, x: &Vec2, lo: f64, hi: f64) -> Vec2 {
    stretch.point_at(inset(stretch, stretch.along(x).clamp(lo, hi)))
}

/// `arc` kept [`INSET`] inside `stretch` (its middle when it is shorter than two insets).
fn inset(stretch: &Segment, arc: f64) -> f64 {
    let length = stretch.length();
    if length <= 2.0 * INSET {
        length / 2.0
    } else {
        arc.clamp(INSET, length - INSET)
    }
}

fn guard_candidates(i: usize, g: &FieldGuard, x_d: &Vec2, x_a: &Vec2, v_a: f64, out: &mut Vec<Candidate>) {
    let length = g.stretch.length();
    let at = g.stretch.along(x_d);
    let (span_lo, span_hi) = ((at - g.s).max(0.0), (at + g.s).min(length));
    let normal = normal(&g.stretch);
    let mut push = |spot: Spot, arc: f64| {
        let point = g.stretch.point_at(inset(&g.stretch, arc));
        let along = g.stretch.along(&point);
        let defender_time = ((along - at).abs() - g.s).max(0.0) / g.v_d;
        let intruder_time = (point - x_a).norm() / v_a;
        out.push(Candidate { spot, point, deficit: defender_time - intruder_time, intruder_time, normal });
    };
    push(Spot::Left(i), 0.0);
    push(Spot::Right(i), length);
    push(Spot::GuardLeft(i), span_lo);
    push(Spot::GuardRight(i), span_hi);
    if span_lo <= span_hi {
        push(Spot::UnderGuard(i), g.stretch.along(x_a).clamp(span_lo, span_hi));
    }
}

/// Whether `a` is a weaker point than `b`: a larger deficit; among infinite ones, nearer.
fn stronger_claim(a: &Candidate, b: &Candidate) -> bool {
    if a.deficit.is_infinite() && b.deficit.is_infinite() {
        a.intruder_time < b.intruder_time
    } else {
        a.deficit > b.deficit
    }
}

/// Whether `a` ties with the best candidate `best`.
fn ties(a: &Candidate, best: &Candidate) -> bool {
    if best.deficit.is_infinite() {
        a.deficit.is_infinite() && a.intruder_time - best.intruder_time <= TIE
    } else {
        best.deficit - a.deficit <= TIE
    }
}

/// The candidates tied for the weakest point (empty when there are none at all).
pub fn weakest(candidates: &[Candidate]) -> Vec<Candidate> {
    let Some(best) = candidates.iter().copied().reduce(|b, c| if stronger_claim(&c, &b) { c } else { b })
    else {
        return Vec::new();
    };
    candidates.iter().copied().filter(|c| ties(c, &best)).collect()
}

/// What the adversary is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Not aimed yet (or just through): it stands still until it sees the field.
    Unaimed,
    Approach {
        spot: Spot,
        point: Vec2,
        normal: Vec2,
    },
    /// Past its target, running `remaining` more metres along `direction`.
    Through {
        direction: Vec2,
        remaining: f64,
    },
}

/// Why an adversary's settings are not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AdversaryError {
    #[error("intruder.motion.{field} must be a positive finite number, got {value}")]
    NotPositive { field: &'static str, value: f64 },
    #[error("intruder.motion.start must be a finite point")]
    BadStart,
    #[error("intruder.motion.reaim_every must be at least 1")]
    NoReaim,
}

/// The adversarial intruder (scenario kind `adversarial`).
#[derive(Debug, Clone, PartialEq)]
pub struct Adversary {
    position: Vec2,
    speed: f64,
    depth: f64,
    reaim_every: u32,
    since_aim: u32,
    heading: Vec2,
    phase: Phase,
    rng: ChaCha8Rng,
}

impl Adversary {
    pub fn new(
        start: Vec2,
        speed: f64,
        seed: u64,
        reaim_every: u32,
        depth: f64,
    ) -> Result<Self, AdversaryError> {
        if !(start.x.is_finite() && start.y.is_finite()) {
            return Err(AdversaryError::BadStart);
        }
        for (field, value) in [("speed", speed), ("depth", depth)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(AdversaryError::NotPositive { field, value });
            }
        }
        if reaim_every == 0 {
            return Err(AdversaryError::NoReaim);
        }
        Ok(Self {
            position: start,
            speed,
            depth,
            reaim_every,
            since_aim: 0,
            heading: Vec2::zeros(),
            phase: Phase::Unaimed,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    pub fn position(&self) -> Vec2 {
        self.position
    }

    /// The velocity of the last step (zero before the first).
    pub fn velocity(&self) -> Vec2 {
        self.heading * self.speed
    }

    /// The point it is heading for, while approaching one.
    pub fn target(&self) -> Option<Vec2> {
        match self.phase {
            Phase::Approach { point, .. } => Some(point),
            _ => None,
        }
    }

    /// One step of `dt`. With a `view` it re-aims when due; without one (a caller that does
    /// not show it the defenders) it keeps going for its last target, and stands still if it
    /// has none.
    pub fn advance(&mut self, dt: f64, view: Option<&View>) {
        if let Some(view) = view {
            let due = match self.phase {
                Phase::Unaimed => true,
                Phase::Approach { .. } => self.since_aim >= self.reaim_every,
                Phase::Through { .. } => false,
            };
            if due {
                self.aim(view);
            }
        }
        self.since_aim = self.since_aim.saturating_add(1);
        self.travel(self.speed * dt);
    }

    fn aim(&mut self, view: &View) {
        self.since_aim = 0;
        let tied = weakest(&view.field.candidates(&self.position, self.speed, view.defenders));
        let current = match self.phase {
            Phase::Approach { spot, .. } => tied.iter().find(|c| c.spot == spot),
            _ => None,
        };
        let chosen = match (current, tied.len()) {
            (Some(c), _) => Some(*c),
            (None, 0) => None,
            (None, 1) => Some(tied[0]),
            (None, n) => Some(tied[self.rng.gen_range(0..n)]),
        };
        self.phase = chosen.map_or(Phase::Unaimed, |c| Phase::Approach {
            spot: c.spot,
            point: c.point,
            normal: c.normal,
        });
    }

    fn travel(&mut self, distance: f64) {
        match self.phase {
            Phase::Unaimed => self.heading = Vec2::zeros(),
            Phase::Approach { point, normal, .. } => {
                let to = point - self.position;
                let gap = to.norm();
                let direction = match (gap > 0.0, self.heading == Vec2::zeros()) {
                    (true, _) => to / gap,
                    (false, false) => self.heading,
                    (false, true) => normal,
                };
                if gap <= distance {
                    let beyond = distance - gap;
                    self.position = point + direction * beyond;
                    self.phase = Phase::Through { direction, remaining: self.depth - beyond };
                } else {
                    self.position += direction * distance;
                }
                self.heading = direction;
            }
            Phase::Through { direction, remaining } => {
                self.position += direction * distance;
                let remaining = remaining - distance;
                self.phase =
                    if remaining > 0.0 { Phase::Through { direction, remaining } } else { Phase::Unaimed };
            }
        }
    }
}

#[cfg(test)]
#[path = "adversary_tests.rs"]
mod tests;
