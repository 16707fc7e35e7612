use barrier::{DefenderParams, Polygon, Segment, Vec2};

use super::*;
use crate::{Placement, Scenario};
use model::Allocation;

const PAPER: &str = include_str!("../../../scenarios/paper.toml");
const PAPER_AUTO: &str = include_str!("../../../scenarios/paper-auto.toml");

fn paper() -> Scenario {
    Scenario::parse(PAPER, "paper.toml").unwrap()
}

pub(super) fn limits() -> IntruderLimits {
    IntruderLimits::new(10.0, 0.001).unwrap()
}

pub(super) fn square(side: f64) -> Polygon {
    Polygon::new(vec![Vec2::new(0.0, 0.0), Vec2::new(side, 0.0), Vec2::new(side, side), Vec2::new(0.0, side)])
        .unwrap()
}

pub(super) fn defender(id: &str, v_d: f64, s: f64) -> DefenderSpec {
    DefenderSpec::new(id, DefenderParams::new(v_d, s, &limits()).unwrap())
}

fn placed(id: &str, v_d: f64, s: f64, side: usize, left: Vec2, right: Vec2) -> DefenderSpec {
    let placement = Some(Placement { side, segment: Segment::new(left, right), position: None, layer: 0 });
    DefenderSpec { placement, ..defender(id, v_d, s) }
}

fn message(err: PlanError) -> String {
    let PlanError::Invalid(message) = err;
    message
}

/// Every side is partitioned, in order, by assignments and uncovered stretches that meet
/// end to end; each defender appears once; every uncovered stretch's shortfall is its length.
pub(super) fn check_cover(plan: &Plan, polygon: &Polygon) {
    let mut seen = std::collections::HashSet::new();
    for a in &plan.assignments {
        assert!(seen.insert(a.defender.clone()), "{} assigned twice", a.defender);
        let d = a.law.defender();
        assert!(a.law.length() >= 2.0 * d.s(), "{}: {} < 2s", a.defender, a.law.length());
        assert!(a.capacity.is_none_or(|c| a.law.length() < c), "{}: over capacity", a.defender);
        assert!(!plan.unused.contains(&a.defender));
    }
    let mut per_side: Vec<Vec<(f64, f64)>> = vec![Vec::new(); polygon.side_count()];
    let segments = plan.assignments.iter().map(|a| (a.side, a.law.segment()));
    for (side, s) in segments.chain(plan.uncovered.iter().map(|s| (s.side, &s.segment))) {
        let edge = polygon.side(side);
        per_side[side].push((edge.along(&s.left), edge.along(&s.right)));
    }
    for (side, mut pieces) in per_side.into_iter().enumerate() {
        let edge = polygon.side(side);
        pieces.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut reached = 0.0;
        for (from, to) in pieces {
            assert!(
                (from - reached).abs() < 1e-9,
                "side {side}: piece starts at {from}, previous ended at {reached}"
            );
            assert!(to > from, "side {side}: empty piece");
            reached = to;
        }
        assert!(
            (reached - edge.length()).abs() < 1e-9,
            "side {side} covered up to {reached} of {}",
            edge.length()
        );
    }
    for s in &plan.uncovered {
        assert!((s.shortfall - s.segment.length()).abs() < 1e-9);
    }
    assert_eq!(plan.feasible, plan.uncovered.is_empty() && plan.assignments.iter().all(|a| a.initially_safe));
}

#[test]
fn the_paper_placement_is_accepted_and_initially_safe() {
    let scenario = paper();
    let plan = plan(&scenario).unwrap();
    check_cover(&plan, &scenario.polygon);
    assert!(plan.feasible, "{}", table::render(&plan, None));
    assert_eq!(plan.assignments.len(), 9);
    assert!(plan.assignments.iter().all(|a| a.explicit && a.initially_safe));
    assert!(plan.search.is_none(), "the paper's placements leave nothing to place");
    let capacity = |id: &str| plan.assignments.iter().find(|a| a.defender == id).unwrap().capacity.unwrap();
    for (id, expected) in [("d1", 6.6553), ("d2", 3.3287), ("d4", 2.2198), ("d7", 6.6642), ("d8", 4.4420)] {
        assert!((capacity(id) - expected).abs() < 5e-5, "{id}: {}", capacity(id));
    }
    // The given positions are kept.
    let d8 = plan.assignments.iter().find(|a| a.defender == "d8").unwrap();
    assert!((d8.position - Vec2::new(2.0176, 4.0465)).norm() < 1e-3);
}

#[test]
fn the_paper_fleet_is_placed_automatically_and_optimally() {
    let scenario = Scenario::parse(PAPER_AUTO, "paper-auto.toml").unwrap();
    let plan = plan(&scenario).unwrap();
    check_cover(&plan, &scenario.polygon);
    assert!(plan.feasible, "{}", table::render(&plan, None));
    let search = plan.search.as_ref().unwrap();
    assert!(matches!(search.method, Method::Exact { .. }), "{search:?}");
    // The paper's own assignment has smallest margin 1 - 6.245/(4.4420 + 2.2198) = 0.0626:
    // the optimum cannot be worse.
    let paper_margin = 1.0 - 6.245 / (4.4420 + 2.2198);
    assert!(search.margin.unwrap() >= paper_margin - 1e-4, "{search:?}");
    assert_eq!(search.bound, search.margin);
    assert!(plan.assignments.iter().all(|a| a.margin() >= search.margin.unwrap() - 1e-6));
}

#[test]
fn over_capacity_is_refused_naming_the_defender_its_length_and_capacity() {
    let polygon = square(8.0);
    let fleet = [placed("d1", 8.5, 0.5, 0, Vec2::new(0.0, 0.0), Vec2::new(6.8, 0.0))];
    let err = message(plan_fleet(&polygon, &limits(), &fleet, None).unwrap_err());
    assert!(err.contains("defender d1: stretch length 6.8 is not below its capacity l* = 6.6553"), "{err}");
}

#[test]
fn a_stretch_shorter_than_the_guard_span_is_refused() {
    let fleet = [placed("d1", 8.5, 0.5, 0, Vec2::new(0.0, 0.0), Vec2::new(0.8, 0.0))];
    let err = message(plan_fleet(&square(8.0), &limits(), &fleet, None).unwrap_err());
    assert!(err.contains("defender d1: stretch length 0.8 is shorter than its span 2s = 1"), "{err}");
}

#[test]
fn overlapping_placements_are_refused_naming_both() {
    let fleet = [
        placed("a", 8.5, 0.5, 0, Vec2::new(0.0, 0.0), Vec2::new(3.0, 0.0)),
        placed("b", 8.5, 0.5, 0, Vec2::new(2.5, 0.0), Vec2::new(5.0, 0.0)),
    ];
    let err = message(plan_fleet(&square(8.0), &limits(), &fleet, None).unwrap_err());
    assert!(err.contains("defenders a and b overlap on side 0"), "{err}");
}

#[test]
fn placements_off_their_side_are_refused() {
    let fleet = [placed("a", 8.5, 0.5, 1, Vec2::new(0.0, 0.0), Vec2::new(3.0, 0.0))];
    let err = message(plan_fleet(&square(8.0), &limits(), &fleet, None).unwrap_err());
    assert!(err.contains("defender a: placement segment is not on side 1"), "{err}");
    let fleet = [placed("a", 8.5, 0.5, 7, Vec2::new(0.0, 0.0), Vec2::new(3.0, 0.0))];
    let err = message(plan_fleet(&square(8.0), &limits(), &fleet, None).unwrap_err());
    assert!(err.contains("placement side 7 does not exist"), "{err}");
}

#[test]
fn gaps_between_placements_are_filled() {
    // Side 0 of a 4-square: [0, 1.5] and [2.5, 4] fixed; the gap [1.5, 2.5] and sides 1-3
    // are left to three fast defenders (v_D = v_A holds any length).
    let mut fleet = vec![
        placed("a", 8.5, 0.5, 0, Vec2::new(0.0, 0.0), Vec2::new(1.5, 0.0)),
        placed("b", 8.5, 0.5, 0, Vec2::new(4.0, 0.0), Vec2::new(2.5, 0.0)),
        defender("gap", 7.0, 0.3),
    ];
    fleet.extend((1..4).map(|k| defender(&format!("f{k}"), 10.0, 0.5)));
    let polygon = square(4.0);
    let plan = plan_fleet(&polygon, &limits(), &fleet, None).unwrap();
    check_cover(&plan, &polygon);
    assert!(plan.feasible, "{}", table::render(&plan, None));
    let gap = plan.assignments.iter().find(|a| a.defender == "gap").unwrap();
    assert_eq!(
        (gap.side, gap.law.segment().left, gap.law.segment().right),
        (0, Vec2::new(1.5, 0.0), Vec2::new(2.5, 0.0))
    );
    // The unbounded defenders have margin 1, and positions default to midpoints.
    let f1 = plan.assignments.iter().find(|a| a.side == 1).unwrap();
    assert_eq!(f1.margin(), 1.0);
    assert_eq!(f1.position, f1.law.segment().midpoint());
}

#[test]
fn a_gap_nobody_can_fill_is_uncovered() {
    // Only side 0 of a 4-square is guarded, by hand; nobody is left for the other sides.
    let fleet = [placed("a", 9.0, 0.5, 0, Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0))];
    let polygon = square(4.0);
    let plan = plan_fleet(&polygon, &limits(), &fleet, None).unwrap();
    check_cover(&plan, &polygon);
    assert!(!plan.feasible);
    let sides: Vec<usize> = plan.uncovered.iter().map(|s| s.side).collect();
    assert_eq!(sides, vec![1, 2, 3]);
    assert!(plan.uncovered.iter().all(|s| (s.shortfall - 4.0).abs() < 1e-12));
    assert_eq!(plan.search.unwrap().candidates, 0);
}

#[test]
fn a_fleet_with_a_repeated_id_is_refused() {
    let fleet = [defender("a", 9.0, 0.5), defender("a", 8.0, 0.5)];
    let err = message(plan_fleet(&square(4.0), &limits(), &fleet, None).unwrap_err());
    assert_eq!(err, "defender id a appears twice in the fleet");
}

#[test]
fn an_infeasible_fleet_reports_what_is_missing() {
    // Two defenders of capacity 3.3287 for a 4-square (perimeter 16).
    let polygon = square(4.0);
    let fleet = [defender("a", 7.0, 0.5), defender("b", 7.0, 0.5)];
    let plan = plan_fleet(&polygon, &limits(), &fleet, None).unwrap();
    check_cover(&plan, &polygon);
    assert!(!plan.feasible);
    assert!(!plan.uncovered.is_empty());
    // Each holds 99% of its capacity; the rest of its side is the shortfall.
    for a in &plan.assignments {
        assert!((a.law.length() - 0.99 * a.capacity.unwrap()).abs() < 1e-6);
    }
    let total_short: f64 = plan.uncovered.iter().map(|s| s.shortfall).sum();
    assert!((total_short - (16.0 - 2.0 * 0.99 * 3.3287)).abs() < 1e-3, "{total_short}");
    let search = plan.search.unwrap();
    assert_eq!(search.margin, None);
    // Exhaustive: no allocation covers every side.
    assert!(matches!(search.method, Method::Exact { .. }));
    assert_eq!(search.bound, Some(0.0));
    let text = table::render(&plan_fleet(&polygon, &limits(), &fleet, None).unwrap(), Some("square"));
    assert!(text.contains("needs 4 more capacity: one more defender with l* > 4 and 2s <= 4"), "{text}");
    assert!(
        text.lines().last().unwrap().starts_with("verdict: INFEASIBLE: 4 stretch(es) uncovered"),
        "{text}"
    );
}

#[test]
fn a_given_position_too_far_from_the_intruder_makes_the_plan_infeasible() {
    // One fast defender per side of a 4-square; the one on side 0 is told to start at
    // (3.9, 0) while the intruder starts next to (0, 0): it cannot get there in time.
    let polygon = square(4.0);
    let mut fleet: Vec<DefenderSpec> = (1..4).map(|k| defender(&format!("f{k}"), 9.0, 0.5)).collect();
    let mut far_end = placed("f0", 9.0, 0.5, 0, Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0));
    fleet.push(far_end.clone());
    let intruder = Some(Vec2::new(0.0, -0.01));
    // Left to the planner, the position is the best one, and safe.
    let chosen = plan_fleet(&polygon, &limits(), &fleet, intruder).unwrap();
    assert!(chosen.feasible, "{}", table::render(&chosen, None));
    far_end.placement.as_mut().unwrap().position = Some(Vec2::new(3.9, 0.0));
    fleet[3] = far_end;
    let given = plan_fleet(&polygon, &limits(), &fleet, intruder).unwrap();
    assert!(!given.feasible);
    assert!(given.uncovered.is_empty());
    let unsafe_ids: Vec<&str> =
        given.assignments.iter().filter(|a| !a.initially_safe).map(|a| a.defender.as_str()).collect();
    assert_eq!(unsafe_ids, vec!["f0"]);
    let text = table::render(&given, None);
    assert!(text.contains("verdict: INFEASIBLE: not initially safe: f0"), "{text}");
}

/// Why (64) must refuse `ℓ >= ℓ*`: with the intruder at the stretch's midpoint (on
/// it), a defender with `ℓ > ℓ*` has no position at which both barriers are non-negative,
/// while one with `ℓ < ℓ*` does.
#[test]
fn over_capacity_leaves_an_intruder_position_that_no_defender_position_answers() {
    let limits = limits();
    let params = DefenderParams::new(8.5, 0.5, &limits).unwrap();
    let capacity = params.capacity(&limits).unwrap();
    let best_min_barrier = |length: f64| {
        let segment = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(length, 0.0));
        let intruder = segment.midpoint();
        let l_hat = segment.unit();
        // Scan defender positions densely along the whole line around the stretch.
        (0..=200_000)
            .map(|k| Vec2::new(-length + 3.0 * length * k as f64 / 200_000.0, 0.0))
            .map(|x_d| {
                let h_l =
                    barrier::equations::h_left(&intruder, &x_d, &segment.left, &l_hat, &params, &limits);
                let h_r =
                    barrier::equations::h_right(&intruder, &x_d, &segment.right, &l_hat, &params, &limits);
                h_l.min(h_r)
            })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    assert!(best_min_barrier(1.02 * capacity) < 0.0);
    assert!(best_min_barrier(capacity + 0.01) < 0.0);
    assert!(best_min_barrier(0.98 * capacity) > 0.0);
}

#[test]
fn defenders_that_fit_nowhere_are_unused() {
    // A guard span of 2s = 5 does not fit the 4-long sides.
    let polygon = square(4.0);
    let mut fleet: Vec<DefenderSpec> = (0..4).map(|k| defender(&format!("f{k}"), 10.0, 0.5)).collect();
    fleet.push(defender("wide", 9.0, 2.5));
    let plan = plan_fleet(&polygon, &limits(), &fleet, None).unwrap();
    assert_eq!(plan.unused, vec!["wide".to_string()]);
}

#[test]
fn the_json_report_has_the_contract_fields() {
    let plan = plan(&paper()).unwrap();
    let json = serde_json::to_value(json::PlanReport::from(&plan)).unwrap();
    for key in ["feasible", "intruder", "assignments", "uncovered", "unused"] {
        assert!(json.get(key).is_some(), "{key} missing");
    }
    let first = &json["assignments"][0];
    for key in
        ["defender", "side", "from", "to", "length", "capacity", "gamma", "detection_distance", "position"]
    {
        assert!(first.get(key).is_some(), "{key} missing");
    }
    assert_eq!(json["intruder"]["max_speed"], 10.0);
    let back: json::PlanReport = serde_json::from_value(json).unwrap();
    assert_eq!(back, json::PlanReport::from(&plan));
    // An unbounded capacity is null.
    let fleet: Vec<DefenderSpec> = (0..4).map(|k| defender(&format!("f{k}"), 10.0, 0.5)).collect();
    let plan = plan_fleet(&square(4.0), &limits(), &fleet, None).unwrap();
    let json = serde_json::to_value(json::PlanReport::from(&plan)).unwrap();
    assert!(json["assignments"][0]["capacity"].is_null());
}

#[test]
fn numbers_are_printed_short() {
    assert_eq!(fmt_num(6.8), "6.8");
    assert_eq!(fmt_num(6.655312), "6.6553");
    assert_eq!(fmt_num(-0.00001), "-1.00e-5");
    assert_eq!(fmt_num(-0.00000), "0");
    assert_eq!(fmt_num(3.0), "3");
}

/// A large instance: slow without optimisation, so it runs in release (as CI does).
#[test]
#[cfg_attr(debug_assertions, ignore = "slow without optimisation; run with --release (as CI does)")]
fn ten_thousand_sides_and_fifty_thousand_defenders_get_a_valid_cover() {
    let instance = synthetic::instance(2024, 10_000, 50_000, 1.5).unwrap();
    let plan = plan_fleet(&instance.polygon, &instance.limits, &instance.fleet, None).unwrap();
    check_cover(&plan, &instance.polygon);
    assert!(plan.feasible, "{} stretches uncovered", plan.uncovered.len());
    let search = plan.search.as_ref().unwrap();
    assert_eq!(search.method, Method::Heuristic { exact_gave_up: false });
    let (margin, bound) = (search.margin.unwrap(), search.bound.unwrap());
    assert!(0.0 < margin && margin <= bound, "{search:?}");
    assert_eq!(plan.assignments.len() + plan.unused.len(), 50_000);
}

/// Every allocation of `problem`, by brute force: the largest smallest margin.
fn brute_force_optimum(problem: &Problem) -> f64 {
    let (k, n) = (problem.lengths.len(), problem.candidates.len());
    let mut best = f64::NEG_INFINITY;
    for code in 0..(k + 1).pow(n as u32) {
        let mut loads = vec![model::Load::default(); k];
        let mut c = code;
        let mut fits = true;
        for i in 0..n {
            let choice = c % (k + 1);
            c /= k + 1;
            if choice < k {
                fits &= loads[choice].fits(problem.lengths[choice], &problem.candidates[i]);
                loads[choice].add(i, &problem.candidates[i]);
            }
        }
        if fits {
            let allocation = Allocation { loads, pool: Vec::new() };
            best = best.max(allocation.min_margin(problem));
        }
    }
    best
}

mod properties {
    use proptest::prelude::*;

    use super::*;

    fn star_polygon(points: &[(f64, f64)]) -> Option<Polygon> {
        let n = points.len() as f64;
        let vertices = points
            .iter()
            .enumerate()
            .map(|(k, &(jitter, radius))| {
                let angle = std::f64::consts::TAU * (k as f64 + jitter) / n;
                Vec2::new(angle.cos(), angle.sin()) * radius
            })
            .collect();
        Polygon::new(vertices).ok()
    }

    fn fleet_strategy(max: usize) -> impl Strategy<Value = Vec<(f64, f64, bool)>> {
        prop::collection::vec((3.0..9.99f64, 0.05..1.0f64, prop::bool::weighted(0.1)), 0..max)
    }

    fn fleet(specs: &[(f64, f64, bool)]) -> Vec<DefenderSpec> {
        specs
            .iter()
            .enumerate()
            .map(|(k, &(v_d, s, unbounded))| {
                defender(&format!("r{k}"), if unbounded { 10.0 } else { v_d }, s)
            })
            .collect()
    }

    fn candidates_strategy(max: usize) -> impl Strategy<Value = Vec<Candidate>> {
        prop::collection::vec((0.5..6.0f64, 0.05..0.9f64, prop::bool::weighted(0.1)), 1..max).prop_map(|v| {
            v.into_iter()
                .map(|(capacity, share, unbounded)| Candidate {
                    capacity: if unbounded { f64::INFINITY } else { capacity },
                    min_length: share * capacity.min(2.0),
                })
                .collect()
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Whatever the polygon and fleet, the plan partitions every side into adjacent
        /// stretches within (64) and uncovered stretches, each defender at most once.
        #[test]
        fn every_plan_is_a_valid_cover(
            points in prop::collection::vec((0.1..0.9f64, 2.0..8.0f64), 3..8),
            specs in fleet_strategy(30),
            intruder in (-20.0..20.0f64, -20.0..20.0f64),
        ) {
            let Some(polygon) = star_polygon(&points) else { return Ok(()) };
            let fleet = fleet(&specs);
            let plan = plan_fleet(&polygon, &limits(), &fleet, Some(Vec2::new(intruder.0, intruder.1))).unwrap();
            check_cover(&plan, &polygon);
            prop_assert_eq!(plan.assignments.len() + plan.unused.len(), fleet.len());
            if let Some(search) = &plan.search {
                prop_assert_eq!(search.margin.is_some(), plan.uncovered.is_empty());
                if let (Some(m), Some(b)) = (search.margin, search.bound) {
                    prop_assert!(m <= b + 1e-12, "margin {} above bound {}", m, b);
                }
            }
        }

        /// The exact search reaches at least the heuristic's margin, both stay below the
        /// bound, and the exact search finds the brute-force optimum.
        #[test]
        fn exact_beats_heuristic_and_matches_brute_force(
            lengths in prop::collection::vec(0.5..6.0f64, 1..4),
            candidates in candidates_strategy(7),
        ) {
            let problem = Problem { lengths: &lengths, candidates: &candidates };
            let heuristic_margin = heuristic::solve(&problem, heuristic::upper_bound(&problem)).min_margin(&problem);
            let outcome = exact::search(&problem, 0.0, NODE_BUDGET);
            prop_assert!(outcome.complete);
            let exact_margin = outcome.better.as_ref().map_or(f64::NEG_INFINITY, |a| a.min_margin(&problem));
            let optimum = brute_force_optimum(&problem);
            if optimum > 0.0 {
                prop_assert!((exact_margin - optimum).abs() < 1e-9, "exact {} brute force {}", exact_margin, optimum);
            } else {
                prop_assert!(outcome.better.is_none());
            }
            if heuristic_margin > 0.0 {
                prop_assert!(exact_margin >= heuristic_margin - 1e-12);
            }
            let bound = heuristic::upper_bound(&problem);
            prop_assert!(optimum <= bound + 1e-12, "optimum {} above bound {}", optimum, bound);
        }
    }
}
