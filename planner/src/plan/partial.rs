//! The partial layer (`intruder.partial_layer`, docs/multi-intruder.md): the defenders the `k`
//! covers do not need, placed as one further layer that covers only part of the perimeter.
//!
//! The paper's guarantee is per stretch: a defender inside its `C_i` intercepts every
//! crossing of its own stretch by the intruder it follows, whatever the rest of the
//! perimeter holds. So a layer that covers only some stretches still guarantees one intruder
//! more on those stretches, and the runtime alarms the rest for that intruder as `unguarded`.
//!
//! Without a partial layer the planner spends every defender beyond the covers on their
//! margins ([`super::fill`]). With one, the covers keep the smallest margin their search reached
//! and nothing more: [`trim`] takes off each cover every defender it does not need for that
//! margin, and [`lay_out`] places those and the unused ones on the partial layer's gaps, each at
//! the same margin where its span allows. What the partial layer trades is the margin the
//! spares would have added to the covers.

use barrier::{Polygon, Segment};

use super::build::{Piece, BEST_EFFORT_FILL};
use super::explicit::Gap;
use super::heuristic;
use super::model::{Allocation, Candidate, Problem};

/// A stretch of the partial layer: the gap (index into the partial layer's gaps) it is on,
/// and the piece.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Placed {
    pub gap: usize,
    pub piece: Piece,
}

/// The margin the partial layer's stretches are planned at: the covers' smallest, or the
/// best-effort 1% when the covers have none (no gap to cover, or not covered).
pub(crate) fn floor(covers_margin: f64) -> f64 {
    if covers_margin.is_finite() && covers_margin > 0.0 {
        covers_margin
    } else {
        1.0 - BEST_EFFORT_FILL
    }
}

/// Takes off every load, largest capacity first, each member whose leaving keeps the load's
/// margin at `floor` or above, into the pool. The allocation's smallest margin stays at least
/// `floor`, so trimming at its own smallest margin never lowers it.
pub(crate) fn trim(problem: &Problem, allocation: &mut Allocation, floor: f64) {
    let Problem { lengths, candidates } = *problem;
    for index in heuristic::by_capacity(candidates) {
        let Some(j) = allocation.loads.iter().position(|l| l.members.contains(&index)) else { continue };
        let load = &allocation.loads[j];
        let keeps = load.members.len() > 1
            && load.margin_after(lengths[j], candidates, Some(index), None).is_some_and(|m| m >= floor);
        if keeps {
            allocation.loads[j].remove(index, &candidates[index]);
            allocation.pool.push(index);
        }
    }
}

/// Places the `pool` candidates, largest capacity first, on `gaps`: each on the gap with the
/// most length left, from where that gap's last piece ends, holding `(1 - floor) ℓ*` (at least
/// its span `2s`, at most what is left). A candidate whose span no gap has room for stays in
/// the pool. The gaps' remaining stretches are not covered by the partial layer.
pub(crate) fn lay_out(
    polygon: &Polygon,
    gaps: &[Gap],
    candidates: &[Candidate],
    pool: &mut Vec<usize>,
    floor: f64,
) -> Vec<Placed> {
    let mut reached: Vec<f64> = gaps.iter().map(|g| g.from).collect();
    let given = std::mem::take(pool);
    let order = heuristic::by_capacity(candidates).into_iter().filter(|i| given.contains(i));
    let mut placed = Vec::new();
    for index in order {
        let c = &candidates[index];
        let room = |j: usize| gaps[j].to - reached[j];
        // The first of the widest, so that a tie goes to the earlier side.
        let widest = (0..gaps.len()).rev().max_by(|&a, &b| room(a).total_cmp(&room(b)));
        let Some(j) = widest.filter(|&j| room(j) >= c.min_length) else {
            pool.push(index);
            continue;
        };
        let wanted =
            if c.capacity.is_infinite() { room(j) } else { ((1.0 - floor) * c.capacity).max(c.min_length) };
        let gap = &gaps[j];
        let edge = polygon.side(gap.side);
        let at = |along: f64| if along >= edge.length() { edge.right } else { edge.point_at(along) };
        let end = if wanted >= room(j) { gap.to } else { reached[j] + wanted };
        placed.push(Placed {
            gap: j,
            piece: Piece { candidate: index, segment: Segment::new(at(reached[j]), at(end)) },
        });
        reached[j] = end;
    }
    placed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::model::Load;
    use barrier::Vec2;

    fn cand(capacity: f64, min_length: f64) -> Candidate {
        Candidate { capacity, min_length }
    }

    #[test]
    fn trimming_keeps_the_floor_and_frees_the_rest() {
        let candidates = [cand(6.0, 0.1), cand(6.0, 0.1), cand(6.0, 0.1), cand(2.0, 0.1)];
        let lengths = [4.0, 4.0];
        let problem = Problem { lengths: &lengths, candidates: &candidates };
        let mut loads = vec![Load::default(), Load::default()];
        loads[0].add(0, &candidates[0]);
        loads[1].add(1, &candidates[1]);
        loads[1].add(2, &candidates[2]);
        loads[1].add(3, &candidates[3]);
        let mut allocation = Allocation { loads, pool: Vec::new() };
        let floor = allocation.min_margin(&problem);
        assert!((floor - 1.0 / 3.0).abs() < 1e-12, "gap 0: 1 - 4/6");
        trim(&problem, &mut allocation, floor);
        assert!(allocation.min_margin(&problem) >= floor);
        assert_eq!(allocation.loads[0].members, vec![0], "the weakest gap keeps its one defender");
        assert_eq!(allocation.loads[1].members.len(), 1, "6 of capacity already holds 4 at the floor");
        assert_eq!(allocation.pool.len(), 2);
    }

    #[test]
    fn the_pool_is_laid_at_the_floor_on_the_widest_gaps() {
        let square = Polygon::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(0.0, 10.0),
        ])
        .expect("a square");
        let gaps =
            [Gap { layer: 1, side: 0, from: 0.0, to: 10.0 }, Gap { layer: 1, side: 1, from: 0.0, to: 3.0 }];
        let candidates = [cand(4.0, 0.5), cand(8.0, 0.5), cand(1.0, 0.9)];
        let mut pool = vec![0, 1, 2];
        let placed = lay_out(&square, &gaps, &candidates, &mut pool, 0.25);
        let lengths: Vec<(usize, usize, f64)> =
            placed.iter().map(|p| (p.gap, p.piece.candidate, p.piece.segment.length())).collect();
        // 8 holds 6 on side 0 (4 left); 4 holds 3 there (1 left); 1 holds 0.9 (its span) on side 1.
        assert_eq!(lengths.len(), 3);
        assert_eq!((lengths[0].0, lengths[0].1), (0, 1));
        assert!((lengths[0].2 - 6.0).abs() < 1e-12);
        assert_eq!((lengths[1].0, lengths[1].1), (0, 0));
        assert!((lengths[1].2 - 3.0).abs() < 1e-12);
        assert_eq!((lengths[2].0, lengths[2].1), (1, 2));
        assert!((lengths[2].2 - 0.9).abs() < 1e-12);
        assert!(pool.is_empty());
        assert_eq!(placed[1].piece.segment.left, placed[0].piece.segment.right, "end to end");
    }

    #[test]
    fn a_span_no_gap_has_room_for_stays_in_the_pool() {
        let line = Polygon::new(vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)])
            .expect("a triangle");
        let gaps = [Gap { layer: 1, side: 0, from: 0.0, to: 0.5 }];
        let mut pool = vec![0];
        assert!(lay_out(&line, &gaps, &[cand(4.0, 0.6)], &mut pool, 0.1).is_empty());
        assert_eq!(pool, vec![0]);
    }
}
