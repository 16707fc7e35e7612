//! Re-planning while the perimeter is guarded.
//!
//! A defender cannot leave the line of its side, so once the fleet is deployed a re-plan keeps
//! every defender on its side and in its order. When a defender is lost, the neighbours on its
//! side stretch towards each other over the gap it left, each at most to [`STRETCH_LIMIT`] of
//! the capacity the plan respects (with the plan's budget and the robot's acceleration,
//! `planner::plan::capacity`); what they cannot close stays uncovered. Defenders that hold nothing yet
//! (spares) are then placed by the planner on what is left, as in the first plan. Stretch
//! endpoints that do not move are kept bit for bit, so an unchanged stretch gives an unchanged
//! lease.
//!
//! A plan of several layers (docs/multi-intruder.md) is re-planned layer by layer in the same
//! way: a defender keeps its layer as well as its side, a lost defender's neighbours in its
//! layer stretch over its gap, and the spares go wherever a layer has a gap left.
//!
//! A neighbour whose loop is measured (`crate::fit`) stretches no further than a lease that
//! tolerates it: what it could reach by capacity but not by its loop is reported as
//! [`Replan::unfit`], for the coordinator to alarm as `unfit` rather than `unguarded`.

use barrier::{DefenderParams, IntruderLimits, Polygon, Segment, Tolerance, Vec2};

use barrier::robust::Budget;

use crate::coverage::spans_on;
use planner::plan::{plan_layers, Plan, PlanError, Request};
use planner::{DefenderSpec, Layering, Placement};

/// The largest share of its capacity `ℓ*` a neighbour stretches to over a lost defender's
/// stretch: the same 1% margin the planner keeps when a side cannot be covered.
pub const STRETCH_LIMIT: f64 = 0.99;

/// One member of the fleet, as the re-plan sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Holder {
    pub id: String,
    pub params: DefenderParams,
    /// Its robot's acceleration (`None`: instant).
    pub max_accel: Option<f64>,
    /// The side and stretch it holds now; `None` for a spare.
    pub stretch: Option<(usize, Segment)>,
    /// The layer of that stretch (0 for a spare).
    pub layer: usize,
    /// For a spare: where the scenario would place it, if it names it.
    pub placement: Option<Placement>,
    /// What its loop was measured to need of a lease (`None`: not measured).
    pub need: Option<Tolerance>,
}

impl Holder {
    /// The planner's view of it, with `placement`.
    fn spec(&self, placement: Option<Placement>) -> DefenderSpec {
        DefenderSpec { id: self.id.clone(), params: self.params, placement, max_accel: self.max_accel }
    }
}

/// A lost defender's stretch, which its neighbours in its layer may take over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Released {
    pub layer: usize,
    pub side: usize,
    pub segment: Segment,
}

/// A re-plan: the plan, and the parts of released stretches it leaves open because no lease
/// that fits its neighbours' loops reaches them (still released: they may take them over
/// later).
#[derive(Debug, Clone, PartialEq)]
pub struct Replan {
    pub plan: Plan,
    pub unfit: Vec<Released>,
}

/// A stretch along one side, as distances from the side's first vertex, with the exact
/// points of endpoints that do not move.
#[derive(Debug, Clone, Copy)]
struct Span {
    holder: usize,
    from: f64,
    to: f64,
    from_point: Option<Vec2>,
    to_point: Option<Vec2>,
    max_length: f64,
    /// How long its capacity alone would let it be (`max_length` is less when its loop bounds
    /// it).
    capacity_length: f64,
}

/// Re-plans `holders` on `polygon` in the layers of `layering`: every holder keeps its layer and its
/// side; next to a `released` stretch (a lost defender's) its neighbours in that layer stretch
/// over as much of it as they can; spares are placed by the planner on the rest. `intruders`
/// are the positions the detection condition is checked against.
pub fn replan(
    polygon: &Polygon,
    limits: &IntruderLimits,
    holders: &[Holder],
    released: &[Released],
    intruders: &[Vec2],
    control: Option<Budget>,
    layering: Layering,
) -> Result<Replan, PlanError> {
    let mut fleet: Vec<DefenderSpec> = Vec::with_capacity(holders.len());
    let mut unfit = Vec::new();
    for layer in 0..layering.count() {
        let in_layer: Vec<Holder> = holders.iter().filter(|h| h.layer == layer).cloned().collect();
        let freed: Vec<(usize, Segment)> =
            released.iter().filter(|r| r.layer == layer).map(|r| (r.side, r.segment)).collect();
        for side in 0..polygon.side_count() {
            let spans = stretched(polygon, (limits, control.as_ref()), &in_layer, &freed, side);
            let edge = polygon.side(side);
            for (from, to) in unfit_gaps(&spans, &spans_on(&edge, side, &freed), edge.length()) {
                unfit.push(Released {
                    layer,
                    side,
                    segment: Segment::new(edge.point_at(from), edge.point_at(to)),
                });
            }
            for span in spans {
                let edge = polygon.side(side);
                let left = span.from_point.unwrap_or_else(|| edge.point_at(span.from));
                let right = span.to_point.unwrap_or_else(|| edge.point_at(span.to));
                let h = &in_layer[span.holder];
                let placement = Placement { side, segment: Segment::new(left, right), position: None, layer };
                fleet.push(h.spec(Some(placement)));
            }
        }
    }
    let deployed = fleet.len();
    for spare in holders.iter().filter(|h| h.stretch.is_none()) {
        fleet.push(spare.spec(spare.placement));
    }
    let plan = |fleet: &[DefenderSpec]| {
        let layering = Layering { covers: layering.covers.max(1), ..layering };
        plan_layers(&Request { polygon, limits, fleet, intruders, control, layering })
    };
    let plan = plan(&fleet).or_else(|err| {
        // A scenario placement that the deployed defenders' stretches now overlap: place the
        // spares freely instead.
        tracing::debug!(error = %err, "spare placements refused; placing the spares freely");
        fleet[deployed..].iter_mut().for_each(|d| d.placement = None);
        plan(&fleet)
    })?;
    Ok(Replan { plan, unfit })
}

/// The parts of the gaps between `spans` (sorted, on a side of `length`) that overlap a
/// `freed` stretch and that a neighbour could reach by its capacity but not by its loop, as
/// `(from, to)` along the side. What lies beyond its capacity too stays merely unguarded.
fn unfit_gaps(spans: &[Span], freed: &[(f64, f64)], length: f64) -> Vec<(f64, f64)> {
    let tol = 1e-9 * length.max(1.0);
    let overlaps_freed =
        |a: f64, b: f64| b - a > tol && freed.iter().any(|&(x, y)| x < b - tol && y > a + tol);
    let mut unfit = Vec::new();
    let mut keep = |(a, b): (f64, f64), (gap_from, gap_to): (f64, f64)| {
        let (a, b) = (a.max(gap_from), b.min(gap_to));
        if overlaps_freed(a, b) {
            unfit.push((a, b));
        }
    };
    let mut before: Option<&Span> = None;
    for span in spans.iter().chain(std::iter::once(&Span::end_of_side(length))) {
        let gap = (before.map_or(0.0, |b| b.to), span.from);
        if gap.1 - gap.0 > tol {
            if let Some(left) = before {
                keep((left.from + left.max_length, left.from + left.capacity_length), gap);
            }
            keep((span.to - span.capacity_length, span.to - span.max_length), gap);
        }
        before = Some(span);
    }
    unfit
}

impl Span {
    /// A span of no length at `at` that reaches nothing: the end of a side.
    fn end_of_side(at: f64) -> Span {
        Span {
            holder: usize::MAX,
            from: at,
            to: at,
            from_point: None,
            to_point: None,
            max_length: 0.0,
            capacity_length: 0.0,
        }
    }
}

/// The stretches of the holders on `side` after closing the gaps as far as they can.
fn stretched(
    polygon: &Polygon,
    (limits, control): (&IntruderLimits, Option<&Budget>),
    holders: &[Holder],
    released: &[(usize, Segment)],
    side: usize,
) -> Vec<Span> {
    let edge = polygon.side(side);
    let length = edge.length();
    let freed = spans_on(&edge, side, released);
    let mut spans: Vec<Span> = holders
        .iter()
        .enumerate()
        .filter_map(|(holder, h)| {
            let (s, seg) = h.stretch?;
            (s == side).then(|| {
                let (a, b) = (edge.along(&seg.left), edge.along(&seg.right));
                let (from, to, fp, tp) =
                    if a <= b { (a, b, seg.left, seg.right) } else { (b, a, seg.right, seg.left) };
                let capacity = planner::plan::capacity(&h.spec(None), limits, control);
                let by_capacity = capacity.map_or(f64::INFINITY, |c| c * STRETCH_LIMIT);
                // No stretch is longer than its side: the loop is checked up to that.
                let reach = by_capacity.min(length);
                let by_loop = h.need.map_or(Some(reach), |need| {
                    planner::plan::longest_tolerating(&h.spec(None), limits, control, &need, reach)
                });
                let max_length = match by_loop {
                    Some(fits) if fits >= reach => by_capacity,
                    fits => fits.unwrap_or(0.0),
                };
                Span {
                    holder,
                    from,
                    to,
                    from_point: Some(fp),
                    to_point: Some(tp),
                    max_length: max_length.max(to - from),
                    capacity_length: by_capacity.max(to - from),
                }
            })
        })
        .collect();
    spans.sort_by(|x, y| x.from.total_cmp(&y.from));
    // Only a gap that overlaps a released stretch is taken over.
    let tol = 1e-9 * length.max(1.0);
    let gap = |a: f64, b: f64| b - a > tol && freed.iter().any(|&(x, y)| x < b - tol && y > a + tol);
    if let Some(first) = spans.first_mut() {
        if gap(0.0, first.from) {
            let reach = (first.to - first.max_length).max(0.0);
            move_from(first, reach, (reach == 0.0).then_some(edge.left));
        }
    }
    for k in 1..spans.len() {
        let (before, after) = spans.split_at_mut(k);
        let (left, right) = (&mut before[k - 1], &mut after[0]);
        if gap(left.to, right.from) {
            close_gap(left, right);
        }
    }
    if let Some(last) = spans.last_mut() {
        if gap(last.to, length) {
            let reach = (last.from + last.max_length).min(length);
            move_to(last, reach, (reach == length).then_some(edge.right));
        }
    }
    spans
}

/// Two neighbours stretch over the gap between them; where both can reach, they meet at the
/// point that gives them equal margins `1 - ℓ / ℓ*`.
fn close_gap(left: &mut Span, right: &mut Span) {
    let left_reach = left.from + left.max_length;
    let right_reach = right.to - right.max_length;
    if left_reach < right_reach {
        move_to(left, left_reach, None);
        move_from(right, right_reach, None);
        return;
    }
    let (lo, hi) = (right_reach.max(left.to), left_reach.min(right.from));
    let meet = if left.max_length.is_infinite() {
        lo
    } else if right.max_length.is_infinite() {
        hi
    } else {
        // (x - a_l) / c_l = (b_r - x) / c_r
        (left.from * right.max_length + right.to * left.max_length) / (left.max_length + right.max_length)
    };
    let meet = meet.clamp(lo, hi);
    move_to(left, meet, None);
    move_from(right, meet, None);
}

fn move_from(span: &mut Span, from: f64, exact: Option<Vec2>) {
    if from != span.from {
        span.from = from;
        span.from_point = exact;
    }
}

fn move_to(span: &mut Span, to: f64, exact: Option<Vec2>) {
    if to != span.to {
        span.to = to;
        span.to_point = exact;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    fn square() -> Polygon {
        Polygon::new(vec![v(0.0, 0.0), v(6.0, 0.0), v(6.0, 6.0), v(0.0, 6.0)]).unwrap()
    }

    fn limits() -> IntruderLimits {
        IntruderLimits::new(10.0, 0.001).unwrap()
    }

    /// A defender of capacity ~2.2198 (v_D = 5.5, s = 0.5).
    fn holder(id: &str, stretch: Option<(usize, f64, f64)>) -> Holder {
        let params = DefenderParams::new(5.5, 0.5, &limits()).unwrap();
        let stretch = stretch.map(|(side, a, b)| {
            let edge = square().side(side);
            (side, Segment::new(edge.point_at(a), edge.point_at(b)))
        });
        Holder { id: id.into(), params, max_accel: None, stretch, layer: 0, placement: None, need: None }
    }

    fn bottom(a: f64, b: f64) -> Released {
        Released { layer: 0, side: 0, segment: Segment::new(v(a, 0.0), v(b, 0.0)) }
    }

    fn stretch_of(plan: &Plan, id: &str) -> (usize, f64, f64) {
        let a = plan.assignments.iter().find(|a| a.defender == id).expect("assigned");
        let edge = square().side(a.side);
        (a.side, edge.along(&a.law.segment().left), edge.along(&a.law.segment().right))
    }

    #[test]
    fn nothing_lost_nothing_changes() {
        let holders = [
            holder("a", Some((0, 0.0, 2.0))),
            holder("b", Some((0, 2.0, 4.0))),
            holder("c", Some((0, 4.0, 6.0))),
        ];
        let plan = replan(&square(), &limits(), &holders, &[], &[], None, Layering::covers(1)).unwrap().plan;
        for (h, (a, b)) in holders.iter().zip([(0.0, 2.0), (2.0, 4.0), (4.0, 6.0)]) {
            let (side, from, to) = stretch_of(&plan, &h.id);
            assert_eq!((side, from, to), (0, a, b));
            let seg = h.stretch.unwrap().1;
            let got = plan.assignments.iter().find(|x| x.defender == h.id).unwrap().law.segment();
            assert_eq!((got.left, got.right), (seg.left, seg.right), "bit for bit");
        }
    }

    #[test]
    fn neighbours_close_a_gap_they_can_reach_with_equal_margins() {
        // a holds [0, 1.6] and c [2.2, 4.0]; the 0.6 m between them was a lost defender's. Each
        // can hold up to 0.99 l* = 2.1976 m: together they close it, meeting where their
        // lengths (equal capacities) are equal, at 2.0.
        let holders = [holder("a", Some((0, 0.0, 1.6))), holder("c", Some((0, 2.2, 4.0)))];
        let plan =
            replan(&square(), &limits(), &holders, &[bottom(1.6, 2.2)], &[], None, Layering::covers(1))
                .unwrap()
                .plan;
        let (_, _, a_to) = stretch_of(&plan, "a");
        let (_, c_from, _) = stretch_of(&plan, "c");
        assert!((a_to - c_from).abs() < 1e-12, "the gap is closed: {a_to} vs {c_from}");
        assert!(
            (a_to - 2.0).abs() < 1e-9,
            "equal lengths, equal capacities: they meet in the middle, {a_to}"
        );
    }

    #[test]
    fn what_the_neighbours_cannot_reach_stays_uncovered() {
        let holders = [holder("a", Some((0, 0.0, 2.0))), holder("c", Some((0, 4.0, 6.0)))];
        let plan =
            replan(&square(), &limits(), &holders, &[bottom(2.0, 4.0)], &[], None, Layering::covers(1))
                .unwrap()
                .plan;
        let reach = 2.219_8 * STRETCH_LIMIT;
        let (_, _, a_to) = stretch_of(&plan, "a");
        let (_, c_from, _) = stretch_of(&plan, "c");
        assert!((a_to - reach).abs() < 1e-3 && (c_from - (6.0 - reach)).abs() < 1e-3, "{a_to} {c_from}");
        let gap = plan.uncovered.iter().find(|s| s.side == 0).expect("the middle of side 0 is uncovered");
        assert!((gap.segment.length() - (c_from - a_to)).abs() < 1e-9);
    }

    #[test]
    fn a_gap_nobody_released_is_left_to_spares() {
        let holders = [holder("a", Some((0, 0.0, 2.0))), holder("c", Some((0, 4.0, 6.0)))];
        let plan = replan(&square(), &limits(), &holders, &[], &[], None, Layering::covers(1)).unwrap().plan;
        assert_eq!(stretch_of(&plan, "a"), (0, 0.0, 2.0));
        assert_eq!(stretch_of(&plan, "c"), (0, 4.0, 6.0));
    }

    /// Defenders with v_D = v_A, holding sides 1 to 3 whole.
    fn the_other_sides() -> Vec<Holder> {
        (1..4)
            .map(|side| {
                let params = DefenderParams::new(10.0, 0.5, &limits()).unwrap();
                let edge = square().side(side);
                Holder {
                    id: format!("n{side}"),
                    params,
                    max_accel: None,
                    stretch: Some((side, edge)),
                    layer: 0,
                    placement: None,
                    need: None,
                }
            })
            .collect()
    }

    #[test]
    fn a_spare_fills_an_uncovered_stretch() {
        let mut holders =
            vec![holder("a", Some((0, 0.0, 2.0))), holder("c", Some((0, 4.0, 6.0))), holder("spare", None)];
        holders.extend(the_other_sides());
        let plan = replan(&square(), &limits(), &holders, &[], &[], None, Layering::covers(1)).unwrap().plan;
        let (side, from, to) = stretch_of(&plan, "spare");
        assert_eq!(side, 0);
        assert!((from, to) == (2.0, 4.0), "the spare takes the gap of side 0: {from}..{to}");
        assert!(plan.uncovered.iter().all(|s| s.side != 0), "side 0 is covered again");
    }

    #[test]
    fn a_gap_in_one_layer_is_closed_by_its_own_layer_only() {
        // Layer 0: a, e, b hold [0, 2], [2, 4], [4, 6]; layer 1: c [0, 1.6], d [2.2, 4], g [4, 6],
        // with [1.6, 2.2] released there (a lost defender's). The other sides are held in both.
        let thirds = [("a", 0.0, 2.0), ("e", 2.0, 4.0), ("b", 4.0, 6.0)];
        let mut holders: Vec<Holder> = thirds.iter().map(|&(id, x, y)| holder(id, Some((0, x, y)))).collect();
        let gapped = [("c", 0.0, 1.6), ("d", 2.2, 4.0), ("g", 4.0, 6.0)];
        holders.extend(gapped.iter().map(|&(id, x, y)| Holder { layer: 1, ..holder(id, Some((0, x, y))) }));
        for layer in 0..2 {
            holders.extend(the_other_sides().into_iter().map(|h| Holder {
                id: format!("{}-{layer}", h.id),
                layer,
                ..h
            }));
        }
        let freed = Released { layer: 1, ..bottom(1.6, 2.2) };
        let plan =
            replan(&square(), &limits(), &holders, &[freed], &[], None, Layering::covers(2)).unwrap().plan;
        for (id, x, y) in thirds {
            assert_eq!(stretch_of(&plan, id), (0, x, y), "layer 0 as it was");
        }
        let (_, _, c_to) = stretch_of(&plan, "c");
        let (_, d_from, _) = stretch_of(&plan, "d");
        assert!(
            (c_to - 2.0).abs() < 1e-9 && (d_from - 2.0).abs() < 1e-9,
            "layer 1 closes its gap: {c_to} {d_from}"
        );
        let layer_of = |id: &str| plan.assignments.iter().find(|a| a.defender == id).map(|a| a.layer);
        assert_eq!([layer_of("a"), layer_of("c"), layer_of("n1-1")], [Some(0), Some(1), Some(1)]);
        assert!(plan.feasible && plan.layers == 2, "both layers are complete covers");
    }

    #[test]
    fn an_end_of_a_side_is_reached_from_the_nearest_defender() {
        let holders = [holder("b", Some((0, 2.0, 4.0))), holder("c", Some((0, 4.0, 6.0)))];
        let plan =
            replan(&square(), &limits(), &holders, &[bottom(0.0, 2.0)], &[], None, Layering::covers(1))
                .unwrap()
                .plan;
        let (_, from, _) = stretch_of(&plan, "b");
        assert!((from - (4.0 - 2.2198 * STRETCH_LIMIT)).abs() < 1e-3, "{from}");
    }

    #[test]
    fn a_neighbour_stretches_only_as_far_as_a_lease_its_loop_tolerates() {
        // As in what_the_neighbours_cannot_reach_stays_uncovered, but a's loop holds each
        // command 1 ms: the paper's law tolerates a hold of 1/γ(63), which falls below 1 ms
        // before 0.99 ℓ*, so a stops short and the gap it leaves is unfit.
        let lockstep = Tolerance { age: 0.0, hold: 1e-3 };
        let a = Holder { need: Some(lockstep), ..holder("a", Some((0, 0.0, 2.0))) };
        let holders = [a.clone(), holder("c", Some((0, 4.0, 6.0)))];
        let replanned =
            replan(&square(), &limits(), &holders, &[bottom(2.0, 4.0)], &[], None, Layering::covers(1))
                .unwrap();
        let (_, _, a_to) = stretch_of(&replanned.plan, "a");
        let fits = planner::plan::longest_tolerating(&a.spec(None), &limits(), None, &lockstep, 6.0).unwrap();
        assert!(a_to < 2.219_8 * STRETCH_LIMIT - 1e-3, "held back by its loop: {a_to}");
        assert!((a_to - fits).abs() < 1e-9, "as far as its loop allows: {a_to} vs {fits}");
        let granted = replanned.plan.assignments.iter().find(|x| x.defender == "a").unwrap();
        assert!(granted.tolerance().admits(lockstep.age, lockstep.hold), "its lease tolerates its loop");
        let [gap] = replanned.unfit[..] else { panic!("one unfit gap: {:?}", replanned.unfit) };
        let edge = square().side(0);
        assert!((edge.along(&gap.segment.left) - a_to).abs() < 1e-9, "from where a stops: {gap:?}");
    }

    #[test]
    fn a_neighbour_whose_loop_no_lease_tolerates_does_not_stretch() {
        let late = Tolerance { age: 1e-3, hold: 1e-3 };
        let holders = [Holder { need: Some(late), ..holder("a", Some((0, 0.0, 2.0))) }];
        let replanned =
            replan(&square(), &limits(), &holders, &[bottom(2.0, 4.0)], &[], None, Layering::covers(1))
                .unwrap();
        assert_eq!(stretch_of(&replanned.plan, "a"), (0, 0.0, 2.0), "it keeps what it held");
        assert_eq!(replanned.unfit.len(), 1, "the released stretch is unfit: {:?}", replanned.unfit);
    }

    #[test]
    fn a_gap_beyond_capacity_alone_is_not_unfit() {
        let holders = [holder("a", Some((0, 0.0, 2.0))), holder("c", Some((0, 4.0, 6.0)))];
        let replanned =
            replan(&square(), &limits(), &holders, &[bottom(2.0, 4.0)], &[], None, Layering::covers(1))
                .unwrap();
        assert!(replanned.unfit.is_empty(), "{:?}", replanned.unfit);
    }
}
