//! A recording judged again gives the simulator's report: the re-judge (`judge::rejudge`) fed
//! every step of an offline run, as a lockstep bridge publishes them, against the world's own
//! report of that run. (Here, not in `judge`, because it needs the world and its fixtures.)

use crate::motion::IntruderMotion;
use crate::simulation::Simulation;
use crate::testing::{paper_intruder, paper_plan, paper_polygon, square, v};
use barrier::{Segment, Vec2};
use judge::rejudge::{perimeter_of, DefenderAt, Judge, Observed, PerimeterError};

/// The simulator's paper run for `steps` steps of 1 ms, observed at every tick before each
/// step (as a lockstep bridge publishes it), with the least barrier over those states.
fn observed_paper_run(steps: u64) -> (Simulation, Vec<Observed>, Vec<f64>) {
    let plan = paper_plan();
    let intruder = IntruderMotion::new(&paper_intruder()).unwrap();
    let mut sim = Simulation::new(&paper_polygon(), &plan, intruder, 1e-3).unwrap();
    let mut observed = Vec::new();
    let mut min_h = vec![f64::INFINITY; plan.assignments.len()];
    for _ in 0..steps {
        let u = sim.law_controls();
        let defenders = sim
            .defenders()
            .iter()
            .zip(&u)
            .map(|(d, &u)| DefenderAt {
                id: d.id.clone(),
                position: d.position,
                u: Some(u),
                late: false,
                raised: Default::default(),
            })
            .collect();
        for (m, b) in min_h.iter_mut().zip(sim.barriers()) {
            *m = m.min(b.min());
        }
        observed.push(Observed {
            tick: sim.tick(),
            time: sim.time(),
            intruder: sim.intruder().position(),
            defenders,
        });
        sim.advance(&u).unwrap();
    }
    (sim, observed, min_h)
}

fn judge_of(observed: &[Observed]) -> Judge {
    let mut judge = Judge::new(paper_polygon(), 1e-3);
    for a in &paper_plan().assignments {
        judge.hold(&a.defender, a.side, a.law);
    }
    for step in observed {
        judge.observe(step.clone());
    }
    judge
}

#[test]
fn every_observed_step_gives_the_simulators_report_but_the_unobserved_last_step() {
    let steps = 2000;
    let (sim, observed, min_h) = observed_paper_run(steps);
    let expected = sim.report(2.0);
    let judged = judge_of(&observed).finish(2.0, Some(steps));
    let report = judged.report;
    assert_eq!((judged.unjudged_steps, judged.observed_steps), (1, steps));
    assert!(expected.crossings > 0, "the paper run crosses in its first 2 s");
    let last = expected.crossing_events.last().unwrap().time;
    assert!(last < 2.0 - 1e-3, "no crossing in the unobserved last step");
    assert_eq!(report.crossing_events, expected.crossing_events);
    assert_eq!(
        (report.steps, report.crossings, report.intercepted, report.missed, report.initially_safe),
        (expected.steps, expected.crossings, expected.intercepted, expected.missed, expected.initially_safe)
    );
    for ((r, e), m) in report.defenders.iter().zip(&expected.defenders).zip(&min_h) {
        assert_eq!(
            (&r.defender, r.max_u_ratio, r.interceptions),
            (&e.defender, e.max_u_ratio, e.interceptions)
        );
        assert_eq!(r.min_h, *m, "{}: the least barrier over the observed states", r.defender);
        assert!(r.min_h >= e.min_h);
    }
    assert!(report.max_intruder_speed <= expected.max_intruder_speed);
}

#[test]
fn repeated_and_older_steps_are_ignored() {
    let (_, observed, _) = observed_paper_run(50);
    let mut doubled = Vec::new();
    for step in &observed {
        doubled.push(step.clone());
        doubled.push(step.clone());
    }
    doubled.insert(10, observed[2].clone());
    let once = judge_of(&observed).finish(0.05, None);
    let twice = judge_of(&doubled).finish(0.05, None);
    assert_eq!(once, twice);
    assert_eq!(once.unjudged_steps, 1, "without the end, the run ends after the last observation");
}

#[test]
fn a_miss_on_an_alarmed_stretch_is_expected_and_elsewhere_not() {
    // The intruder goes straight up through the square's unguarded bottom side at t = 0.3 s.
    let step = |k: u64| Observed {
        tick: k,
        time: k as f64 * 0.01,
        intruder: v(3.5, -3.0 + k as f64 * 0.1),
        defenders: Vec::new(),
    };
    let run = |alarmed: bool| {
        let mut judge = Judge::new(square(), 0.01);
        if alarmed {
            judge.alarms(0.1, vec![(0, Segment::new(v(0.0, 0.0), v(4.0, 0.0)))]);
        }
        (0..50).for_each(|k| judge.observe(step(k)));
        judge.finish(0.5, Some(50)).report
    };
    let (quiet, alarmed) = (run(false), run(true));
    assert_eq!((quiet.missed, quiet.missed_unexpected), (1, 1));
    assert_eq!((alarmed.missed, alarmed.missed_expected, alarmed.missed_unexpected), (1, 1, 0));
    assert!((alarmed.crossing_events[0].time - 0.3).abs() < 1e-9);
}

#[test]
fn the_perimeter_is_rebuilt_from_the_plans_stretches() {
    let plan = paper_plan();
    let stretches: Vec<(usize, Vec2, Vec2)> =
        plan.assignments.iter().map(|a| (a.side, a.law.segment().left, a.law.segment().right)).collect();
    assert_eq!(perimeter_of(&stretches).unwrap().vertices(), paper_polygon().vertices());
    let without_side_2: Vec<_> = stretches.iter().copied().filter(|s| s.0 != 2).collect();
    assert_eq!(perimeter_of(&without_side_2).unwrap_err(), PerimeterError::MissingSide(2));
    assert!(perimeter_of(&[]).is_err());
}
