//! The interception oracle: the judge of the simulation, independent of the control law.
//!
//! The law's guarantee (Proposition 7) is that a defender whose barriers stay non-negative is
//! under the intruder when the intruder crosses its stretch. The oracle checks exactly
//! that, from positions alone: for each step of the intruder it finds every perimeter
//! crossing by intersecting the step with each side's line, interpolates every defender
//! linearly to the crossing instant, and asks whether the guard span of a defender assigned
//! to the crossed stretch contains the crossing point.
//!
//! What counts as a crossing:
//! - the path changes side of a side's line strictly (a point on the line belongs to neither
//!   side: touching and going back is no crossing), at a point within the side's extent;
//! - hits at one point and instant on adjacent sides (a pass through a vertex) are one
//!   event, whose direction is the net of the per-line directions: passing a convex vertex
//!   from outside to outside, or a reflex vertex from inside to inside, nets to nothing.
//!
//! The side of the line the intruder was last strictly on is remembered across steps, so a
//! step that ends exactly on a side followed by one that leaves to the other side is one
//! crossing, at the point where the path left the line. (A path that slides along a side
//! and leaves it elsewhere is credited where it leaves.)

use barrier::geometry::cross;
use barrier::{Polygon, Raised, Segment, Vec2};

/// Absolute tolerance (m) of every "contains" test: side extent, stretch, guard span, and
/// the merging of hits at a vertex.
pub const TOLERANCE: f64 = 1e-9;
/// Distance (m) within which the intruder is taken to stand on a side's line.
const ON_LINE: f64 = 1e-12;
/// Clearance (m) held back from a measured distance, for rounding (far above the error of a
/// distance or of a sum of step lengths, about 1e-15 of a coordinate).
const CLEARANCE_MARGIN: f64 = 1e-9;

/// One defender's guard as the oracle sees it: the stretch of a side it is assigned to and
/// its guard half-length `s`. Its index in the oracle's list is the defender's index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guard {
    pub side: usize,
    pub stretch: Segment,
    pub s: f64,
}

impl Guard {
    /// The guard of a defender that holds no stretch any more (its agent was lost or its
    /// lease revoked): it is on no side, so it neither covers nor intercepts anything.
    pub fn unassigned(s: f64, at: Vec2) -> Self {
        Self { side: usize::MAX, stretch: Segment::new(at, at), s }
    }
}

/// Which way the intruder passed through the perimeter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    In,
    Out,
}

/// Distance (m) within which a point lies on a stretch (an alarmed one, a layer's), and two
/// stretch ends are one vertex: far above the rounding of the geometry, far below any length
/// a plan deals in.
pub const ON_STRETCH: f64 = 1e-6;

/// Where a guard stands over a step, as far as its guarantee goes: late (what it executes is
/// outside its lease's tolerance, [`crate::late`]), and the monitors its agent raised.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Standing {
    pub late: bool,
    pub raised: Raised,
}

impl Standing {
    /// Whether its guarantee is in force: neither late nor alarmed by its own monitors.
    pub fn guaranteed(self) -> bool {
        !self.late && self.raised.is_empty()
    }
}

/// One perimeter crossing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// The crossing instant, interpolated within the step.
    pub time: f64,
    pub point: Vec2,
    /// The crossed side (at a vertex: the side of the intercepting guard, else the first).
    pub side: usize,
    pub direction: Direction,
    /// Whether some defender is assigned to a stretch containing the point.
    pub covered: bool,
    /// Whether every defender assigned there was late at that instant (its guarantee not in
    /// force: [`crate::late`]); false where none is assigned.
    pub late: bool,
    /// The monitors raised by the defenders assigned there at that instant (their own watch over
    /// their guarantee: `barrier::monitors`).
    pub raised: Raised,
    /// Whether every defender assigned there was without its guarantee at that instant, late
    /// or with a monitor raised: a miss is expected. False where none is assigned.
    pub unguaranteed: bool,
    /// The index of the defender that intercepted it, if any.
    pub defender: Option<usize>,
    /// The intruder that crossed, by index in the run's intruders (0, the first, for an
    /// oracle's own verdicts: the simulation sets it).
    pub intruder: usize,
    /// Whether that intruder had no layer of its own (more intruders than layers,
    /// docs/multi-intruder.md): nothing was guaranteed against it, and a miss is expected.
    pub outnumbered: bool,
}

/// A side's line, with the sign of the signed distance on the polygon's interior side.
#[derive(Debug, Clone, Copy)]
struct SideLine {
    segment: Segment,
    length: f64,
    unit: Vec2,
    interior: i8,
}

impl SideLine {
    /// The distance of `p` from the line, positive on the left of `left -> right`.
    fn signed_distance(&self, p: &Vec2) -> f64 {
        self.unit.perp(&(p - self.segment.left))
    }
}

/// A crossing of one side's line within the side, before merging at vertices.
#[derive(Debug, Clone, Copy)]
struct Hit {
    side: usize,
    fraction: f64,
    point: Vec2,
    direction: Direction,
}

/// The oracle for one polygon and one set of guards.
#[derive(Debug, Clone)]
pub struct Oracle {
    sides: Vec<SideLine>,
    guards: Vec<Guard>,
    /// Per side: the side of its line the intruder was last strictly on (+1, -1; 0 unknown).
    last_side: Vec<i8>,
    /// The end of the last step observed and its signed distance to each side's line: the
    /// start of the next step, in a run.
    last_end: Option<(Vec2, Vec<f64>)>,
    /// Where the intruder was when the oracle last measured its distances to every line, and
    /// how far it may go from there, along the steps that followed, without coming within
    /// [`ON_LINE`] of any line (see [`Oracle::line_hits`]).
    clear: Option<Clearance>,
}

/// A stretch of the intruder's path that can cross no side's line: from `end`, the end of the
/// last step observed, the path can go `left` metres more before it might come within
/// [`ON_LINE`] of a line. (By the triangle inequality, a point within `r` of a point at distance
/// `d` from a line is at least `d - r` from it.)
#[derive(Debug, Clone, Copy)]
struct Clearance {
    end: Vec2,
    left: f64,
}

impl Oracle {
    pub fn new(polygon: &Polygon, guards: Vec<Guard>) -> Self {
        let interior = orientation(polygon);
        let sides = polygon
            .sides()
            .map(|segment| SideLine { segment, length: segment.length(), unit: segment.unit(), interior })
            .collect::<Vec<_>>();
        Self { last_side: vec![0; sides.len()], sides, guards, last_end: None, clear: None }
    }

    pub fn guards(&self) -> &[Guard] {
        &self.guards
    }

    /// Replaces the guards when assignments change during a run (a defender joins, leaves or
    /// switches stretch), keeping what the oracle remembers of the intruder's side of each line.
    pub fn set_guards(&mut self, guards: Vec<Guard>) {
        self.guards = guards;
    }

    /// The crossings of the intruder's step `x_a0 -> x_a1` over `[t0, t0 + dt]`, in time
    /// order. `defenders_at_t0[i]` and `defenders_at_t1[i]` are guard `i`'s positions at
    /// the ends of the step.
    pub fn observe(
        &mut self,
        t0: f64,
        dt: f64,
        x_a0: &Vec2,
        x_a1: &Vec2,
        defenders_at_t0: &[Vec2],
        defenders_at_t1: &[Vec2],
    ) -> Vec<Crossing> {
        self.observe_with(t0, dt, (x_a0, x_a1), (defenders_at_t0, defenders_at_t1), &[])
    }

    /// [`Oracle::observe`], where `standing[i]` says whether guard `i` is late over the step
    /// and which monitors it has raised (missing entries: neither): a crossing whose every
    /// assigned guard is late, or without its guarantee, is marked so.
    pub fn observe_with(
        &mut self,
        t0: f64,
        dt: f64,
        (x_a0, x_a1): (&Vec2, &Vec2),
        (defenders_at_t0, defenders_at_t1): (&[Vec2], &[Vec2]),
        standing: &[Standing],
    ) -> Vec<Crossing> {
        let mut hits = self.line_hits(x_a0, x_a1);
        if hits.is_empty() {
            return Vec::new();
        }
        hits.sort_by(|a, b| a.fraction.total_cmp(&b.fraction));
        merge_at_vertices(&hits)
            .into_iter()
            .filter_map(|group| {
                let direction = net_direction(&group)?;
                let (fraction, point) = (group[0].fraction, group[0].point);
                let at = |i: usize| defenders_at_t0[i] + (defenders_at_t1[i] - defenders_at_t0[i]) * fraction;
                let assigned = self.assigned_guards(&group, &point);
                let defender = assigned.iter().copied().find(|&i| self.guard_holds(i, &point, &at(i)));
                let side = defender.map_or(group[0].side, |i| self.guards[i].side);
                let of = |i: &usize| standing.get(*i).copied().unwrap_or_default();
                let raised = assigned.iter().fold(Raised::default(), |all, i| all.union(of(i).raised));
                let every =
                    |test: fn(Standing) -> bool| !assigned.is_empty() && assigned.iter().all(|i| test(of(i)));
                Some(Crossing {
                    time: t0 + fraction * dt,
                    point,
                    side,
                    direction,
                    covered: !assigned.is_empty(),
                    late: every(|s| s.late),
                    raised,
                    unguaranteed: every(|s| !s.guaranteed()),
                    defender,
                    intruder: 0,
                    outnumbered: false,
                })
            })
            .collect()
    }

    /// Every strict change of side of a side's line during the step, within the side.
    ///
    /// Most steps are far from every line: a step that continues the last one and fits in
    /// what is left of the path's clearance crosses nothing and changes no remembered side, so
    /// it is not measured against each line.
    fn line_hits(&mut self, x_a0: &Vec2, x_a1: &Vec2) -> Vec<Hit> {
        if let Some(clear) = self.clear.take() {
            let travel = (x_a1 - x_a0).norm();
            if clear.end == *x_a0 && travel < clear.left {
                self.clear = Some(Clearance { end: *x_a1, left: clear.left - travel });
                return Vec::new();
            }
        }
        let mut hits = Vec::new();
        // The distances of the step's end replace those of the last step's end; those are the
        // distances of this step's start when it starts there.
        let (last_end, mut distances) = self.last_end.take().unwrap_or_default();
        let continues = last_end == *x_a0 && distances.len() == self.sides.len();
        distances.resize(self.sides.len(), 0.0);
        for (k, (line, distance)) in self.sides.iter().zip(&mut distances).enumerate() {
            let d0 = if continues { *distance } else { line.signed_distance(x_a0) };
            let d1 = line.signed_distance(x_a1);
            *distance = d1;
            let (s0, s1) = (strict_sign(d0), strict_sign(d1));
            let last = if self.last_side[k] == 0 { s0 } else { self.last_side[k] };
            if s1 == 0 {
                self.last_side[k] = last;
                continue;
            }
            self.last_side[k] = s1;
            if last == 0 || s1 == last {
                continue;
            }
            let fraction = if s0 == 0 { 0.0 } else { d0 / (d0 - d1) };
            let point = x_a0 + (x_a1 - x_a0) * fraction;
            let along = (point - line.segment.left).dot(&line.unit);
            if (-TOLERANCE..=line.length + TOLERANCE).contains(&along) {
                let direction = if s1 == line.interior { Direction::In } else { Direction::Out };
                hits.push(Hit { side: k, fraction, point, direction });
            }
        }
        let nearest = distances.iter().fold(f64::INFINITY, |m, d| m.min(d.abs()));
        // The margin covers the rounding of the distances and of the travelled lengths.
        self.clear = Some(Clearance { end: *x_a1, left: nearest - ON_LINE - CLEARANCE_MARGIN });
        self.last_end = Some((*x_a1, distances));
        hits
    }

    /// The guards of the hit sides whose stretch contains the point.
    fn assigned_guards(&self, group: &[Hit], point: &Vec2) -> Vec<usize> {
        (0..self.guards.len())
            .filter(|&i| {
                let guard = &self.guards[i];
                let along = guard.stretch.along(point);
                group.iter().any(|h| h.side == guard.side)
                    && (-TOLERANCE..=guard.stretch.length() + TOLERANCE).contains(&along)
            })
            .collect()
    }

    /// Whether guard `i`, at `x_d`, spans the point: `|(x_c - x_D)·l̂| <= s`.
    fn guard_holds(&self, i: usize, point: &Vec2, x_d: &Vec2) -> bool {
        let guard = &self.guards[i];
        (point - x_d).dot(&guard.stretch.unit()).abs() <= guard.s + TOLERANCE
    }
}

/// +1 for a counter-clockwise ring (interior on the left of each side), -1 otherwise.
fn orientation(polygon: &Polygon) -> i8 {
    let origin = polygon.vertices()[0];
    let twice_area: f64 = polygon.sides().map(|s| cross(&origin, &s.left, &s.right)).sum();
    if twice_area > 0.0 {
        1
    } else {
        -1
    }
}

fn strict_sign(distance: f64) -> i8 {
    if distance > ON_LINE {
        1
    } else if distance < -ON_LINE {
        -1
    } else {
        0
    }
}

/// Groups time-ordered hits that are one event: the same point (a vertex) of one step.
fn merge_at_vertices(hits: &[Hit]) -> Vec<Vec<Hit>> {
    let mut groups: Vec<Vec<Hit>> = Vec::new();
    for hit in hits {
        match groups.last_mut() {
            Some(group) if (group[0].point - hit.point).norm() <= TOLERANCE => group.push(*hit),
            _ => groups.push(vec![*hit]),
        }
    }
    groups
}

/// The net direction of a group of hits, `None` when they cancel (a touch of a vertex).
fn net_direction(group: &[Hit]) -> Option<Direction> {
    let net: i32 = group.iter().map(|h| if h.direction == Direction::In { 1 } else { -1 }).sum();
    match net.signum() {
        1 => Some(Direction::In),
        -1 => Some(Direction::Out),
        _ => None,
    }
}

#[cfg(test)]
#[path = "oracle_tests.rs"]
mod tests;
