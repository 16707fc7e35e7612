use super::*;
use crate::testing::{bottom_plan, square, v};
use planner::MotionSpec;

fn straight(from: Vec2, to: Vec2, speed: f64) -> IntruderMotion {
    IntruderMotion::new(&MotionSpec::Waypoints { points: vec![from, to], speed, repeat: false })
        .expect("a valid straight motion")
}

/// Runs the law for `steps` ticks.
fn run_law(sim: &mut Simulation, steps: usize) {
    for _ in 0..steps {
        let u = sim.law_controls();
        sim.advance(&u).expect("the law's controls are valid");
    }
}

#[test]
fn controls_are_held_over_the_step_along_the_side() {
    let intruder = straight(v(2.0, -5.0), v(2.0, -6.0), 1.0);
    let mut sim = Simulation::new(&square(), &bottom_plan(1.0), intruder, 0.1).unwrap();
    for _ in 0..10 {
        sim.advance(&[2.0]).unwrap();
    }
    let obs = sim.observe();
    assert_eq!(obs.tick, 10);
    assert!((obs.time - 1.0).abs() < 1e-15);
    assert!((obs.defenders[0].position - v(3.0, 0.0)).norm() < 1e-12, "{:?}", obs.defenders[0].position);
    let stats = sim.final_statistics();
    assert!((stats.defenders[0].max_u_ratio - 2.0 / 8.5).abs() < 1e-15);
    assert!((stats.max_intruder_speed - 1.0).abs() < 1e-12);
    assert_eq!(stats.steps, 10);
}

#[test]
fn observations_carry_the_laws_barriers() {
    let intruder = straight(v(3.5, -3.0), v(3.5, 2.0), 10.0);
    let plan = bottom_plan(2.0);
    let sim = Simulation::new(&square(), &plan, intruder, 1e-3).unwrap();
    let obs = sim.observe();
    let expected = plan.assignments[0].law.barriers(&v(2.0, 0.0), &v(3.5, -3.0));
    assert_eq!(obs.defenders[0].barriers, expected);
    assert_eq!(sim.law_controls(), vec![plan.assignments[0].law.control(&expected)]);
}

#[test]
fn the_law_intercepts_a_crossing_it_can_reach() {
    // The intruder crosses at (3.5, 0) at t = 0.3; the defender starts at the midpoint, in C.
    let intruder = straight(v(3.5, -3.0), v(3.5, 2.0), 10.0);
    let mut sim = Simulation::new(&square(), &bottom_plan(2.0), intruder, 1e-4).unwrap();
    run_law(&mut sim, 5_000);
    let stats = sim.final_statistics();
    assert!(stats.initially_safe);
    assert_eq!((stats.crossings, stats.intercepted, stats.missed()), (1, 1, 0));
    assert_eq!(stats.defenders[0].interceptions, 1);
    assert!(stats.defenders[0].min_h >= 0.0, "{:?}", stats.defenders[0]);
    assert!(stats.defenders[0].max_u_ratio <= 1.0);
    let c = sim.crossings()[0];
    assert!((c.time - 0.3).abs() < 1e-9 && (c.point - v(3.5, 0.0)).norm() < 1e-9, "{c:?}");
}

#[test]
fn a_defender_placed_too_far_misses() {
    // Crossing at (3.9, 0) at t = 0.3; from x = 0.5 at full speed the guard's right edge only
    // reaches 3.9 after (3.4 - 0.5) / 8.5 = 0.341 s.
    let intruder = straight(v(3.9, -3.0), v(3.9, 2.0), 10.0);
    let mut sim = Simulation::new(&square(), &bottom_plan(0.5), intruder, 1e-4).unwrap();
    run_law(&mut sim, 5_000);
    let stats = sim.final_statistics();
    assert!(!stats.initially_safe);
    assert_eq!((stats.crossings, stats.missed_unexpected, stats.missed_expected), (1, 1, 0));
    assert!(stats.defenders[0].min_h < 0.0);
    assert!(stats.defenders[0].max_u_ratio <= 1.0, "the offline law is saturated");
}

#[test]
fn a_crossing_of_an_unguarded_side_is_an_expected_miss() {
    let intruder = straight(v(5.0, 2.0), v(3.0, 2.0), 10.0);
    let mut sim = Simulation::new(&square(), &bottom_plan(2.0), intruder, 1e-3).unwrap();
    run_law(&mut sim, 300);
    let stats = sim.final_statistics();
    assert_eq!((stats.crossings, stats.missed_expected, stats.missed_unexpected), (1, 1, 0));
}

#[test]
fn refuses_bad_steps_and_bad_controls() {
    let intruder = || straight(v(2.0, -5.0), v(2.0, -6.0), 1.0);
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Simulation::new(&square(), &bottom_plan(1.0), intruder(), dt),
            Err(SimError::BadStep(_))
        ));
    }
    let mut sim = Simulation::new(&square(), &bottom_plan(1.0), intruder(), 0.1).unwrap();
    assert_eq!(sim.advance(&[]), Err(SimError::ControlCount { expected: 1, got: 0 }));
    assert!(matches!(sim.advance(&[f64::NAN]), Err(SimError::NonFiniteControl { .. })));
    assert_eq!(sim.tick(), 0, "a refused step changes nothing");
}

/// Two defenders on the square's bottom, one per layer, and two intruders: each defender's
/// barriers are against its own layer's intruder, each intruder's crossing is judged and
/// named, and a third intruder (beyond the two layers) is outnumbered.
#[test]
fn each_layer_follows_its_own_intruder() {
    let mut plan = crate::testing::plan(vec![
        crate::testing::assignment("a", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(2.0, 0.0)),
        crate::testing::assignment("b", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(2.0, 0.0)),
    ]);
    plan.assignments[1].layer = 1;
    plan.layers = 2;
    let intruders = vec![
        ("i1".to_string(), straight(v(1.0, -3.0), v(1.0, 2.0), 10.0)),
        ("i2".to_string(), straight(v(3.0, -6.0), v(3.0, 2.0), 10.0)),
        ("i3".to_string(), straight(v(2.0, 4.5), v(2.0, 3.0), 10.0)),
    ];
    let mut sim = Simulation::with_intruders(&square(), &plan, intruders, 1e-3).unwrap();
    let laws: Vec<_> = sim.defenders().iter().map(|d| d.law).collect();
    assert_eq!(sim.barriers()[0], laws[0].barriers(&v(2.0, 0.0), &v(1.0, -3.0)));
    assert_eq!(sim.barriers()[1], laws[1].barriers(&v(2.0, 0.0), &v(3.0, -6.0)));
    assert_eq!(sim.observe().others, [v(3.0, -6.0), v(2.0, 4.5)]);
    run_law(&mut sim, 1000);
    let crossings = sim.crossings();
    let by = |j: usize| crossings.iter().filter(|c| c.intruder == j).collect::<Vec<_>>();
    assert_eq!((by(0).len(), by(1).len(), by(2).len()), (1, 1, 1), "{crossings:?}");
    assert_eq!(by(0)[0].defender, Some(0), "a, following i1, is under it");
    assert_eq!(by(1)[0].defender, Some(1), "b, following i2, is under it");
    assert!(!by(0)[0].outnumbered && !by(1)[0].outnumbered);
    assert!(by(2)[0].outnumbered, "i3 has no layer of its own");
    assert_eq!(sim.final_statistics().intruders.len(), 3);
    assert!(matches!(
        Simulation::with_intruders(&square(), &plan, Vec::new(), 1e-3),
        Err(SimError::NoIntruder)
    ));
}

/// The intruder crosses the square's guarded bottom side at (3.5, 0) at t = 0.3.
fn one_crossing_run() -> Simulation {
    let points = vec![v(3.5, -3.0), v(3.5, 2.0)];
    let intruder =
        IntruderMotion::new(&MotionSpec::Waypoints { points, speed: 10.0, repeat: false }).unwrap();
    let mut sim = Simulation::new(&square(), &bottom_plan(2.0), intruder, 1e-3).unwrap();
    for _ in 0..500 {
        let u = sim.law_controls();
        sim.advance(&u).unwrap();
    }
    sim
}

#[test]
fn json_has_the_contracts_fields() {
    let report = one_crossing_run().report(0.5);
    let json = serde_json::to_value(&report).unwrap();
    for field in [
        "duration",
        "dt",
        "steps",
        "initially_safe",
        "crossings",
        "intercepted",
        "missed",
        "max_intruder_speed",
        "defenders",
    ] {
        assert!(json.get(field).is_some(), "missing {field}");
    }
    let d = &json["defenders"][0];
    for field in ["defender", "min_h", "max_u_ratio", "interceptions"] {
        assert!(d.get(field).is_some(), "missing defenders[].{field}");
    }
    assert_eq!(json["steps"], 500);
    assert_eq!(json["crossings"], 1);
    assert_eq!(json["crossing_events"][0]["defender"], "d1");
    assert_eq!(json["crossing_events"][0]["direction"], "in");
    let back: Report = serde_json::from_value(json).unwrap();
    assert_eq!(back, report);
}

#[test]
fn text_names_each_defender_and_crossing() {
    let text = one_crossing_run().report(0.5).to_string();
    assert!(text.contains("crossings:          1 (1 intercepted, 0 missed"), "{text}");
    assert!(text.lines().any(|l| l.starts_with("d1 ")), "{text}");
    assert!(text.lines().any(|l| l.contains("(3.5000, 0.0000)") && l.ends_with("d1")), "{text}");
}
