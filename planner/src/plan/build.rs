//! From an allocation (which candidates on which gap) to stretches on the sides.
//!
//! A gap whose set can cover it gets the lengths of [`split`], laid end to end from the
//! gap's start; the member with the most slack goes last and ends exactly at the gap's end,
//! so the stretches are adjacent and add up to the gap. A gap whose set cannot cover it
//! (best effort) gets each member at [`BEST_EFFORT_FILL`] of its capacity (at least its
//! span), end to end from the start, and the rest of the gap is reported uncovered.

use barrier::{Polygon, Segment};

use super::explicit::Gap;
use super::model::{split, Candidate, Load};
use super::Uncovered;

/// The share of its capacity a defender holds on a gap that cannot be covered: 1% below
/// `ℓ*`, so that it keeps a small margin against rounding and late detection.
pub(crate) const BEST_EFFORT_FILL: f64 = 0.99;

/// One planned stretch: the candidate (index into the candidate list) and its segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Piece {
    pub candidate: usize,
    pub segment: Segment,
}

/// Lays out `load` on `gap`. Returns the pieces and, when the set cannot cover the gap,
/// the stretch left uncovered.
pub(crate) fn lay_out(
    polygon: &Polygon,
    gap: &Gap,
    load: &Load,
    candidates: &[Candidate],
) -> (Vec<Piece>, Option<Uncovered>) {
    let length = gap.length();
    let edge = polygon.side(gap.side);
    let at = |along: f64| if along >= edge.length() { edge.right } else { edge.point_at(along) };
    let mut members = load.members.clone();
    members.sort_unstable();
    if load.is_empty() || load.margin(length, candidates) <= 0.0 {
        let mut reached = gap.from;
        let mut pieces = Vec::new();
        for &member in &members {
            let c = &candidates[member];
            let held = c.min_length.max(BEST_EFFORT_FILL * c.capacity);
            let segment = Segment::new(at(reached), at(reached + held));
            pieces.push(Piece { candidate: member, segment });
            reached += held;
        }
        let rest = Segment::new(at(reached), at(gap.to));
        let shortfall = gap.to - reached;
        return (pieces, Some(Uncovered { layer: gap.layer, side: gap.side, segment: rest, shortfall }));
    }
    let lengths = split(length, &members.iter().map(|&m| candidates[m]).collect::<Vec<_>>());
    let last = most_slack(&members, &lengths, candidates);
    let order: Vec<usize> = (0..members.len()).filter(|&k| k != last).chain([last]).collect();
    let mut reached = gap.from;
    let mut pieces = Vec::with_capacity(order.len());
    for (step, &k) in order.iter().enumerate() {
        let end = if step + 1 == order.len() { gap.to } else { reached + lengths[k] };
        pieces.push(Piece { candidate: members[k], segment: Segment::new(at(reached), at(end)) });
        reached = end;
    }
    (pieces, None)
}

/// The position in `members` of the one furthest from both ends of its interval.
fn most_slack(members: &[usize], lengths: &[f64], candidates: &[Candidate]) -> usize {
    let slack = |k: usize| {
        let c = &candidates[members[k]];
        (lengths[k] - c.min_length).min(c.capacity - lengths[k])
    };
    (0..members.len()).max_by(|&a, &b| slack(a).total_cmp(&slack(b))).unwrap_or(0)
}
