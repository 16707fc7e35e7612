//! Hand-made cases for the oracle: each one a situation whose answer is known by geometry.

use super::*;

fn v(x: f64, y: f64) -> Vec2 {
    Vec2::new(x, y)
}

/// The 4 x 4 square, counter-clockwise: side 0 is the bottom, 1 the right, 2 the top, 3 the
/// left.
fn square() -> Polygon {
    Polygon::new(vec![v(0.0, 0.0), v(4.0, 0.0), v(4.0, 4.0), v(0.0, 4.0)]).unwrap()
}

fn guard(side: usize, from: Vec2, to: Vec2, s: f64) -> Guard {
    Guard { side, stretch: Segment::new(from, to), s }
}

/// One guard holding the whole bottom side with s = 0.5.
fn bottom_guard() -> Oracle {
    Oracle::new(&square(), vec![guard(0, v(0.0, 0.0), v(4.0, 0.0), 0.5)])
}

/// One step of 0.1 s from `t = 1` with the defenders standing still at `defenders`.
fn step(oracle: &mut Oracle, from: Vec2, to: Vec2, defenders: &[Vec2]) -> Vec<Crossing> {
    oracle.observe(1.0, 0.1, &from, &to, defenders, defenders)
}

#[test]
fn mid_side_crossing_inside_the_span_is_intercepted() {
    let mut oracle = bottom_guard();
    let crossings = step(&mut oracle, v(1.0, -1.0), v(1.0, 1.0), &[v(1.2, 0.0)]);
    assert_eq!(crossings.len(), 1);
    let c = crossings[0];
    assert_eq!((c.side, c.direction, c.defender, c.covered), (0, Direction::In, Some(0), true));
    assert!((c.time - 1.05).abs() < 1e-15 && (c.point - v(1.0, 0.0)).norm() < 1e-15, "{c:?}");
}

#[test]
fn the_span_edge_is_inside_and_just_beyond_is_outside() {
    let mut oracle = bottom_guard();
    let at_edge = step(&mut oracle, v(1.0, -1.0), v(1.0, 1.0), &[v(1.5, 0.0)]);
    assert_eq!(at_edge[0].defender, Some(0), "|x_c - x_D| = s exactly");
    let beyond = step(&mut oracle, v(1.0, 1.0), v(1.0, -1.0), &[v(1.5 + 1e-6, 0.0)]);
    assert_eq!(beyond.len(), 1);
    assert_eq!((beyond[0].direction, beyond[0].defender, beyond[0].covered), (Direction::Out, None, true));
}

#[test]
fn defenders_are_interpolated_to_the_crossing_instant() {
    let mut oracle = bottom_guard();
    // At both ends of the step the defender is 1 m away; at the crossing (mid-step) it is
    // right under the intruder.
    let crossings = oracle.observe(0.0, 0.1, &v(1.0, -1.0), &v(1.0, 1.0), &[v(0.0, 0.0)], &[v(2.0, 0.0)]);
    assert_eq!(crossings[0].defender, Some(0));
    // Crossing at a quarter of the step: the defender is at 0.5, 0.5 m away: still held.
    let crossings = oracle.observe(0.0, 0.1, &v(1.0, 1.0), &v(1.0, -3.0), &[v(0.0, 0.0)], &[v(2.0, 0.0)]);
    assert!((crossings[0].time - 0.025).abs() < 1e-15);
    assert_eq!(crossings[0].defender, Some(0));
}

#[test]
fn a_pass_through_a_convex_vertex_counts_once() {
    let mut oracle = bottom_guard();
    // Diagonally into the corner (0, 0): the bottom and the left lines are both crossed there.
    let crossings = step(&mut oracle, v(-1.0, -1.0), v(1.0, 1.0), &[v(0.4, 0.0)]);
    assert_eq!(crossings.len(), 1, "{crossings:?}");
    assert_eq!((crossings[0].direction, crossings[0].defender), (Direction::In, Some(0)));
}

#[test]
fn grazing_a_convex_vertex_from_outside_is_no_crossing() {
    let mut oracle = bottom_guard();
    assert!(step(&mut oracle, v(-1.0, 1.0), v(1.0, -1.0), &[v(0.4, 0.0)]).is_empty());
}

/// paper-notes 1: the Fig. 2 polygon; its vertex 4, (0, 3.464102), is reflex.
fn paper_polygon() -> Polygon {
    Polygon::new(vec![v(-6.0, 5.196152), v(-3.0, 0.0), v(3.0, 0.0), v(6.0, 5.196152), v(0.0, 3.464102)])
        .unwrap()
}

#[test]
fn at_a_reflex_vertex_crossing_counts_once_and_passing_inside_not_at_all() {
    let reflex = v(0.0, 3.464102);
    let mut oracle = Oracle::new(&paper_polygon(), vec![]);
    let out = oracle.observe(0.0, 0.1, &(reflex - v(0.0, 0.5)), &(reflex + v(0.0, 0.5)), &[], &[]);
    assert_eq!(out.len(), 1, "{out:?}");
    assert_eq!((out[0].direction, out[0].covered, out[0].defender), (Direction::Out, false, None));
    // Horizontally through the reflex vertex: inside on both sides of it.
    let mut oracle = Oracle::new(&paper_polygon(), vec![]);
    let inside = oracle.observe(0.0, 0.1, &(reflex - v(1.0, 0.0)), &(reflex + v(1.0, 0.0)), &[], &[]);
    assert!(inside.is_empty(), "{inside:?}");
}

#[test]
fn touching_a_side_without_crossing_does_not_count() {
    let mut oracle = bottom_guard();
    let far = [v(3.0, 0.0)];
    assert!(step(&mut oracle, v(1.0, -1.0), v(1.0, 0.0), &far).is_empty(), "arrives on the side");
    assert!(step(&mut oracle, v(1.0, 0.0), v(2.0, -1.0), &far).is_empty(), "and goes back out");
}

#[test]
fn arriving_on_a_side_then_leaving_inward_is_one_crossing_where_it_left() {
    let mut oracle = bottom_guard();
    let far = [v(3.0, 0.0)];
    assert!(step(&mut oracle, v(1.0, -1.0), v(1.0, 0.0), &far).is_empty());
    assert!(step(&mut oracle, v(1.0, 0.0), v(1.5, 0.0), &far).is_empty(), "slides along the side");
    let crossings = step(&mut oracle, v(1.5, 0.0), v(1.5, 1.0), &far);
    assert_eq!(crossings.len(), 1);
    let c = crossings[0];
    assert_eq!((c.direction, c.defender), (Direction::In, None));
    assert!((c.time - 1.0).abs() < 1e-15 && c.point == v(1.5, 0.0), "{c:?}");
}

#[test]
fn crossing_a_line_beyond_the_side_is_not_a_crossing() {
    let mut oracle = bottom_guard();
    assert!(step(&mut oracle, v(5.0, -1.0), v(5.0, 1.0), &[v(3.0, 0.0)]).is_empty());
}

#[test]
fn one_step_through_a_corner_region_gives_two_crossings_in_time_order() {
    let mut oracle = Oracle::new(&square(), vec![]);
    let crossings = step(&mut oracle, v(3.0, -0.5), v(4.5, 0.6), &[]);
    let summary: Vec<_> = crossings.iter().map(|c| (c.side, c.direction)).collect();
    assert_eq!(summary, [(0, Direction::In), (1, Direction::Out)]);
    assert!(crossings[0].time < crossings[1].time);
}

/// The bottom side split at x = 2 between guard 0 (on [0, 2]) and guard 1 (on [2, 4]).
fn split_bottom() -> Oracle {
    let s = 0.5;
    Oracle::new(&square(), vec![guard(0, v(0.0, 0.0), v(2.0, 0.0), s), guard(0, v(2.0, 0.0), v(4.0, 0.0), s)])
}

#[test]
fn a_stretch_boundary_is_covered_by_either_neighbour() {
    let through_boundary = |left: f64, right: f64| {
        let mut oracle = split_bottom();
        step(&mut oracle, v(2.0, -1.0), v(2.0, 1.0), &[v(left, 0.0), v(right, 0.0)])[0].defender
    };
    assert_eq!(through_boundary(1.5, 3.5), Some(0), "the left neighbour's span reaches x = 2");
    assert_eq!(through_boundary(0.5, 2.5), Some(1), "the right neighbour's span reaches x = 2");
    assert_eq!(through_boundary(0.5, 3.5), None);
}

#[test]
fn only_the_guard_assigned_to_the_stretch_can_intercept() {
    // Guard 0's span [1.3, 2.3] reaches over x = 2.2, but x = 2.2 is guard 1's stretch.
    let mut oracle = split_bottom();
    let c = step(&mut oracle, v(2.2, -1.0), v(2.2, 1.0), &[v(1.8, 0.0), v(3.5, 0.0)])[0];
    assert_eq!((c.defender, c.covered), (None, true));
}

#[test]
fn a_side_without_guards_is_uncovered() {
    let mut oracle = bottom_guard();
    let c = step(&mut oracle, v(5.0, 2.0), v(3.0, 2.0), &[v(1.0, 0.0)])[0];
    assert_eq!((c.side, c.direction, c.covered, c.defender), (1, Direction::In, false, None));
}

#[test]
fn a_clockwise_ring_has_the_same_directions() {
    let clockwise = Polygon::new(vec![v(0.0, 0.0), v(0.0, 4.0), v(4.0, 4.0), v(4.0, 0.0)]).unwrap();
    let mut oracle = Oracle::new(&clockwise, vec![]);
    let c = step(&mut oracle, v(1.0, -1.0), v(1.0, 1.0), &[])[0];
    assert_eq!((c.side, c.direction), (3, Direction::In));
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    fn point() -> impl Strategy<Value = Vec2> {
        (-8.0..8.0f64, -3.0..8.0f64).prop_map(|(x, y)| v(x, y))
    }

    proptest! {
        /// Along any path, the crossings alternate in and out, starting with the way out of
        /// where the path starts and ending where it ends, as the even-odd rule of
        /// `Polygon::contains` (an independent test) says.
        #[test]
        fn crossings_alternate_and_agree_with_containment(path in prop::collection::vec(point(), 2..40)) {
            let polygon = paper_polygon();
            let mut oracle = Oracle::new(&polygon, vec![]);
            let mut inside = polygon.contains(&path[0]);
            for (k, step) in path.windows(2).enumerate() {
                for c in oracle.observe(k as f64, 1.0, &step[0], &step[1], &[], &[]) {
                    let expected = if inside { Direction::Out } else { Direction::In };
                    prop_assert_eq!(c.direction, expected, "step {} at {:?}", k, c.point);
                    prop_assert!(c.time >= k as f64 && c.time <= k as f64 + 1.0);
                    inside = !inside;
                }
                prop_assert_eq!(inside, polygon.contains(&step[1]), "after step {}", k);
            }
        }
    }
}

/// Steps far from every line are not measured against each line (the clearance), so a path of
/// small steps that wanders in and out across a side must still be judged at every crossing,
/// and one that comes within a hair of a line and turns back at none.
#[test]
fn a_path_of_small_steps_is_judged_at_every_crossing_and_only_there() {
    let mut oracle = bottom_guard();
    let dt = 1e-3;
    // y(t) = 0.3 sin(2 pi t) from inside: five periods of 1 s cross the bottom side ten times.
    let path = |k: usize| v(2.0, 0.3 + 0.6 * (2.0 * std::f64::consts::PI * (k as f64 * dt)).sin());
    let mut times = Vec::new();
    for k in 0..5_000 {
        for c in oracle.observe(k as f64 * dt, dt, &path(k), &path(k + 1), &[v(2.0, 0.0)], &[v(2.0, 0.0)]) {
            times.push(c.time);
        }
    }
    assert_eq!(times.len(), 10, "{times:?}");
    // y = 0 where sin(2 pi t) = -1/2: t = 7/12 and 11/12 of each period.
    for (i, t) in times.iter().enumerate() {
        let expected = (i / 2) as f64 + if i % 2 == 0 { 7.0 / 12.0 } else { 11.0 / 12.0 };
        assert!((t - expected).abs() < 1e-6, "crossing {i} at {t}, expected {expected}");
    }
    // Down to 1e-10 above the side and back up, in steps of 1 mm: no crossing.
    let mut oracle = bottom_guard();
    let depth = |k: usize| v(1.0, 1e-10 + 1e-3 * (k as f64 - 1_000.0).abs());
    for k in 0..2_000 {
        assert!(step(&mut oracle, depth(k), depth(k + 1), &[v(1.0, 0.0)]).is_empty(), "step {k}");
    }
}
