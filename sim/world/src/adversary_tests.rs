use super::*;
use crate::motion::IntruderMotion;
use crate::simulation::Simulation;
use crate::testing::{assignment, plan, square, v};
use planner::MotionSpec;

fn guard(side: usize, from: Vec2, to: Vec2, s: f64, v_d: f64) -> FieldGuard {
    FieldGuard { side, stretch: Segment::new(from, to), s, v_d }
}

/// The 4 x 4 square with one guard (`s = 0.5`, `v_D = 8.5`) per side.
fn guarded_square() -> Field {
    let corners = [v(0.0, 0.0), v(4.0, 0.0), v(4.0, 4.0), v(0.0, 4.0)];
    let guards = (0..4).map(|k| guard(k, corners[k], corners[(k + 1) % 4], 0.5, 8.5)).collect();
    Field::new(&square(), guards)
}

fn adversary(start: Vec2, seed: u64) -> Adversary {
    Adversary::new(start, 10.0, seed, 1, 1.0).unwrap()
}

#[test]
fn finds_the_uncovered_stretches() {
    let field = Field::new(&square(), vec![guard(0, v(0.0, 0.0), v(2.0, 0.0), 0.5, 8.5)]);
    let open: Vec<(Vec2, Vec2)> = field.uncovered().iter().map(|s| (s.left, s.right)).collect();
    assert_eq!(open[0], (v(2.0, 0.0), v(4.0, 0.0)), "the rest of the bottom side");
    assert_eq!(open.len(), 4, "and the three other sides: {open:?}");
    assert!(guarded_square().uncovered().is_empty());
}

#[test]
fn heads_for_the_uncovered_stretch() {
    // The bottom's left half is guarded; the intruder is below its right half.
    let field = Field::new(&square(), vec![guard(0, v(0.0, 0.0), v(2.0, 0.0), 0.5, 8.5)]);
    let mut a = adversary(v(3.0, -1.0), 0);
    a.advance(1e-3, Some(&View { field: &field, defenders: &[v(1.0, 0.0)] }));
    let target = a.target().expect("it has a target");
    assert!((target - v(3.0, 0.0)).norm() < 1e-12, "straight up into the gap: {target:?}");
}

#[test]
fn goes_for_the_end_its_defender_cannot_reach_in_time() {
    // The bottom's defender is at x = 1: the far end (4, 0) has the largest deficit,
    // (3 - 0.5)/8.5 - |(2, -2) - (4, 0)|/10 = +0.011 s; the others are negative.
    let field = guarded_square();
    let defenders = [v(1.0, 0.0), v(4.0, 2.0), v(2.0, 4.0), v(0.0, 2.0)];
    let candidates = field.candidates(&v(2.0, -2.0), 10.0, &defenders);
    let best = weakest(&candidates);
    assert_eq!(best.len(), 1);
    assert_eq!(best[0].spot, Spot::Right(0));
    assert!((best[0].deficit - (2.5 / 8.5 - 8f64.sqrt() / 10.0)).abs() < 1e-6, "{:?}", best[0]);
    // Every candidate's deficit is the defender's time minus the intruder's.
    let under = candidates.iter().find(|c| c.spot == Spot::UnderGuard(0)).unwrap();
    assert!(
        (under.point - v(1.5, 0.0)).norm() < 1e-12 && (under.deficit + under.intruder_time).abs() < 1e-15
    );
}

#[test]
fn moves_at_exactly_its_speed_and_goes_through() {
    let field = Field::new(&square(), vec![]);
    let mut a = adversary(v(2.0, -0.5), 0);
    let dt = 1e-3;
    let mut crossed = false;
    for _ in 0..400 {
        let before = a.position();
        a.advance(dt, Some(&View { field: &field, defenders: &[] }));
        let step = (a.position() - before).norm();
        assert!((step - 10.0 * dt).abs() < 1e-12, "step of {step}");
        crossed |= before.y < 0.0 && a.position().y > 0.0 && (a.position().x - 2.0).abs() < 1e-9;
    }
    assert!(crossed, "it went straight up through (2, 0)");
}

#[test]
fn is_reproducible_and_breaks_ties_with_its_seed() {
    // From the centre of an unguarded square, the four sides' midpoints are equally near.
    let field = Field::new(&square(), vec![]);
    let first_target = |seed: u64| {
        let mut a = adversary(v(2.0, 2.0), seed);
        a.advance(1e-3, Some(&View { field: &field, defenders: &[] }));
        a.target().expect("it has a target")
    };
    let targets: Vec<Vec2> = (0..16).map(first_target).collect();
    assert_eq!(targets, (0..16).map(first_target).collect::<Vec<_>>(), "the same seed, the same choice");
    let mut distinct = targets.clone();
    distinct.dedup_by(|a, b| (*a - *b).norm() < 1e-9);
    assert!(distinct.len() > 1, "different seeds break the tie differently: {targets:?}");
    for t in &targets {
        assert!((t - v(2.0, 2.0)).norm() - 2.0 < 1e-12, "each is a side's midpoint: {t:?}");
    }
}

#[test]
fn a_tie_keeps_the_current_target() {
    let field = Field::new(&square(), vec![]);
    let mut a = adversary(v(2.0, 2.0), 3);
    let view = View { field: &field, defenders: &[] };
    a.advance(1e-3, Some(&view));
    let first = a.target().unwrap();
    for _ in 0..50 {
        a.advance(1e-3, Some(&view));
        assert_eq!(a.target(), Some(first), "no dithering between equal targets");
    }
}

#[test]
fn without_a_view_it_keeps_its_target_or_stands_still() {
    let mut a = adversary(v(2.0, -1.0), 0);
    a.advance(1e-3, None);
    assert_eq!(a.position(), v(2.0, -1.0));
    let field = Field::new(&square(), vec![]);
    a.advance(1e-3, Some(&View { field: &field, defenders: &[] }));
    a.advance(1e-3, None);
    assert!((a.position() - v(2.0, -0.98)).norm() < 1e-12, "{:?}", a.position());
}

#[test]
fn gets_through_a_side_nobody_guards_and_not_past_one_that_is_held() {
    // Two of the square's sides held (4 long each, within ℓ* = 6.66 of v_D = 8.5, s = 0.5),
    // two free: the adversary crosses where nobody is, and the law intercepts it elsewhere.
    let p = plan(vec![
        assignment("d1", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(2.0, 0.0)),
        assignment("d2", 1, v(4.0, 0.0), v(4.0, 4.0), (8.5, 0.5), v(4.0, 2.0)),
    ]);
    let spec =
        MotionSpec::Adversarial { start: v(6.0, -2.0), speed: 10.0, seed: 1, reaim_every: 1, depth: 1.0 };
    let mut sim = Simulation::new(&square(), &p, IntruderMotion::new(&spec).unwrap(), 1e-4).unwrap();
    for _ in 0..20_000 {
        let u = sim.law_controls();
        sim.advance(&u).unwrap();
    }
    let stats = sim.final_statistics();
    assert!(stats.missed_expected > 0, "it found the unguarded sides: {stats:?}");
    assert_eq!(stats.missed_unexpected, 0, "and never got past the law: {stats:?}");
    assert!(sim.crossings().iter().all(|c| c.covered == (c.side <= 1)), "{:?}", sim.crossings());
}

#[test]
fn the_field_follows_the_assignments_during_a_run() {
    let spec =
        MotionSpec::Adversarial { start: v(2.0, -2.0), speed: 10.0, seed: 0, reaim_every: 1, depth: 1.0 };
    let p = plan(vec![assignment("d1", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(2.0, 0.0))]);
    let mut sim = Simulation::new(&square(), &p, IntruderMotion::new(&spec).unwrap(), 1e-3).unwrap();
    assert_eq!(sim.field().uncovered().len(), 3, "three free sides");
    sim.retire(0);
    sim.advance(&[0.0]).unwrap();
    assert_eq!(sim.field().uncovered().len(), 4, "the retired defender's side is free too");
    let target = match sim.intruder().velocity() {
        vel if vel.norm() > 0.0 => vel.normalize(),
        _ => panic!("it moves"),
    };
    assert!((target - v(0.0, 1.0)).norm() < 1e-9, "straight up into the bottom side now: {target:?}");
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// From anywhere, against defenders anywhere on their stretches, every step is a
        /// straight move of exactly `speed · dt`, and the same seed replays the same path.
        #[test]
        fn every_step_is_exactly_its_speed_and_reproducible(
            start in (-8.0..12.0f64, -8.0..12.0f64),
            along in prop::collection::vec(0.0..4.0f64, 4),
            seed in any::<u64>(),
            reaim_every in 1u32..5,
        ) {
            let field = guarded_square();
            let corners = [v(0.0, 0.0), v(4.0, 0.0), v(4.0, 4.0), v(0.0, 4.0)];
            let defenders: Vec<Vec2> = (0..4)
                .map(|k| corners[k] + (corners[(k + 1) % 4] - corners[k]).normalize() * along[k])
                .collect();
            let view = View { field: &field, defenders: &defenders };
            let run = || {
                let mut a = Adversary::new(v(start.0, start.1), 7.0, seed, reaim_every, 0.5).unwrap();
                let mut path = vec![a.position()];
                for _ in 0..300 {
                    a.advance(1e-3, Some(&view));
                    path.push(a.position());
                }
                path
            };
            let path = run();
            for step in path.windows(2) {
                prop_assert!(((step[1] - step[0]).norm() - 7e-3).abs() < 1e-12);
            }
            prop_assert_eq!(path, run());
        }
    }
}
