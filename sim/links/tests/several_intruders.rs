//! Several intruders at once (docs/multi-intruder.md), offline: a layer per intruder
//! intercepts every crossing of both; one layer against two does not, and says so (the second
//! intruder is outnumbered, so its misses are expected, never unexpected); and a coordinated
//! attack on both ends of one stretch beats one layer and not two.

use judge::report::Report;
use planner::scenario::FIRST_INTRUDER;
use planner::{MotionSpec, Plan, Scenario};
use world::motion::IntruderMotion;
use world::run::{run_offline_against, RunSettings};

const TWO_INTRUDERS: &str = include_str!("../../../scenarios/paper-two-intruders.toml");
const PAPER: &str = include_str!("../../../scenarios/paper.toml");

fn scenario(text: &str, origin: &str) -> (Scenario, Plan) {
    let scenario = Scenario::parse(text, origin).expect("the scenario parses");
    let plan = planner::plan::plan(&scenario).expect("the scenario plans");
    (scenario, plan)
}

/// Every intruder of `scenario` (the first replaced by `first` when given), in file order.
fn intruders(scenario: &Scenario, first: Option<MotionSpec>) -> Vec<(String, IntruderMotion)> {
    scenario
        .intruders()
        .into_iter()
        .enumerate()
        .map(|(k, (id, motion))| {
            let motion = match (k, &first) {
                (0, Some(first)) => first.clone(),
                _ => motion.clone(),
            };
            (id.to_string(), IntruderMotion::new(&motion).expect("a valid motion"))
        })
        .collect()
}

fn run(scenario: &Scenario, plan: &Plan, intruders: Vec<(String, IntruderMotion)>, duration: f64) -> Report {
    let settings = RunSettings::new(duration, 1e-4).expect("valid settings");
    run_offline_against(&scenario.polygon, plan, intruders, settings, &mut |_, _| {}).expect("the run").report
}

/// `(crossings, intercepted, missed)` of intruder `id` in `report`.
fn counts(report: &Report, id: &str) -> (usize, usize, usize) {
    let line = report.intruders.iter().find(|i| i.id == id).unwrap_or_else(|| panic!("{id} in the report"));
    (line.crossings, line.intercepted, line.missed)
}

#[test]
fn two_intruders_against_two_layers_are_intercepted_at_every_crossing_for_ten_seconds() {
    let (scenario, plan) = scenario(TWO_INTRUDERS, "paper-two-intruders.toml");
    assert!(plan.feasible);
    let report = run(&scenario, &plan, intruders(&scenario, None), 10.0);
    eprintln!("two layers, two intruders, 10 s: {:?}", report.intruders);
    assert!(report.initially_safe);
    assert_eq!(report.missed, 0, "{report}");
    for id in ["i1", "i2"] {
        let (crossings, intercepted, missed) = counts(&report, id);
        assert!(crossings >= 10, "{id} crossed {crossings} times: {report}");
        assert_eq!((intercepted, missed), (crossings, 0), "{id}");
    }
    // The invariant behind it: every defender stays in its C_i against its own layer's intruder.
    for d in &report.defenders {
        assert!(d.min_h >= -1e-9, "{}: min h {}", d.defender, d.min_h);
        assert!(d.max_u_ratio <= 1.0 + 1e-12, "{}", d.defender);
    }
    assert!(report.crossing_events.iter().all(|c| !c.outnumbered));
}

#[test]
fn one_intruder_in_a_multi_intruder_run_is_the_single_intruder_run_to_the_bit() {
    let (scenario, plan) = scenario(PAPER, "paper.toml");
    let motion = scenario.motion.clone().expect("a motion");
    let single = world::run::run_offline(
        &scenario.polygon,
        &plan,
        IntruderMotion::new(&motion).expect("a valid motion"),
        RunSettings::new(2.0, 1e-4).expect("valid settings"),
        &mut |_, _| {},
    )
    .expect("the run")
    .report;
    let many = run(&scenario, &plan, intruders(&scenario, None), 2.0);
    assert_eq!(single, many);
    assert_eq!(single.intruders.len(), 1);
    assert_eq!(single.intruders[0].id, FIRST_INTRUDER);
}

/// The paper's one layer against its intruder and a second one: the second gets through,
/// and every one of its misses is announced as expected (it is outnumbered).
#[test]
fn a_second_intruder_gets_through_one_layer_and_every_miss_is_expected() {
    let (scenario, plan) = scenario(PAPER, "paper.toml");
    let (two, _) = self::scenario(TWO_INTRUDERS, "paper-two-intruders.toml");
    let mut both = intruders(&scenario, None);
    both.extend(intruders(&two, None).into_iter().skip(1));
    let report = run(&scenario, &plan, both, 10.0);
    eprintln!("one layer, two intruders, 10 s: {:?}", report.intruders);
    let (_, _, missed_i1) = counts(&report, "i1");
    let (_, _, missed_i2) = counts(&report, "i2");
    assert_eq!(missed_i1, 0, "the layer's own intruder is intercepted: {report}");
    assert!(missed_i2 > 0, "the second intruder gets through: {report}");
    assert_eq!(report.missed_unexpected, 0, "{report}");
    assert!(report.crossing_events.iter().filter(|c| c.intruder == "i2").all(|c| c.outnumbered));
}

/// Two adversaries, each going for the weakest point of the fleet, from the two intruders'
/// starts: one layer lets them through, two layers do not.
#[test]
fn two_adversaries_get_through_one_layer_but_not_two() {
    let (two, two_plan) = scenario(TWO_INTRUDERS, "paper-two-intruders.toml");
    let (one, one_plan) = scenario(PAPER, "paper.toml");
    let adversaries = || -> Vec<(String, IntruderMotion)> {
        two.intruders()
            .into_iter()
            .enumerate()
            .map(|(k, (id, m))| {
                let spec = MotionSpec::adversary_from(m.initial_position(), two.limits.v_a(), k as u64);
                (id.to_string(), IntruderMotion::new(&spec).expect("a valid adversary"))
            })
            .collect()
    };
    let layered = run(&two, &two_plan, adversaries(), 3.0);
    eprintln!("two layers, two adversaries, 3 s: {:?}", layered.intruders);
    assert!(layered.crossings > 0, "{layered}");
    assert_eq!(layered.missed, 0, "{layered}");
    let single = run(&one, &one_plan, adversaries(), 3.0);
    eprintln!("one layer, two adversaries, 3 s: {:?}", single.intruders);
    assert!(single.missed > 0, "{single}");
    assert_eq!(single.missed_unexpected, 0, "{single}");
}

/// Two seconds of a pincer scenario, its plan feasible and every defender initially safe.
fn pincer(text: &str, origin: &str) -> Report {
    let (scenario, plan) = scenario(text, origin);
    let report = run(&scenario, &plan, intruders(&scenario, None), 2.0);
    eprintln!("{origin}: {:?}", report.crossing_events);
    assert!(report.initially_safe && plan.feasible, "{origin}");
    report
}

/// The coordinated attack of `scenarios/pincer-*.toml`: two intruders reach the two points
/// 0.5 m in from the ends of robot 1's stretch together, 0.6 s in. One defender cannot be over
/// both: against one layer the second gets through (it is outnumbered, so the miss is
/// expected); against two layers each has a layer of its own and both are intercepted.
#[test]
fn a_pincer_gets_through_one_layer_and_not_two() {
    let report = pincer(include_str!("../../../scenarios/pincer-one-layer.toml"), "pincer-one-layer.toml");
    assert_eq!((counts(&report, "i1"), counts(&report, "i2")), ((1, 1, 0), (1, 0, 1)), "{report}");
    let times: Vec<f64> = report.crossing_events.iter().map(|c| c.time).collect();
    assert!(times.iter().all(|t| (t - 0.6).abs() < 1e-3), "together: {times:?}");
    let sides: Vec<usize> = report.crossing_events.iter().map(|c| c.side).collect();
    assert_eq!(sides, [0, 0], "both on robot 1's side");
    assert_eq!(
        (report.missed_expected, report.missed_unexpected),
        (1, 0),
        "the miss is the outnumbered one's"
    );
    let in_charge = |r: &Report| {
        let mut by: Vec<(String, Option<usize>)> =
            r.crossing_events.iter().map(|c| (c.intruder.clone(), c.layer)).collect();
        by.sort();
        by
    };
    assert_eq!(in_charge(&report), [("i1".to_string(), Some(0)), ("i2".to_string(), None)]);

    let report = pincer(include_str!("../../../scenarios/pincer-two-layers.toml"), "pincer-two-layers.toml");
    assert_eq!((counts(&report, "i1"), counts(&report, "i2")), ((1, 1, 0), (1, 1, 0)), "{report}");
    let by: Vec<Option<&str>> = report.crossing_events.iter().map(|c| c.defender.as_deref()).collect();
    assert!(by.contains(&Some("d1")) && by.contains(&Some("d10")), "robot 1 of each layer: {by:?}");
    assert_eq!(in_charge(&report), [("i1".to_string(), Some(0)), ("i2".to_string(), Some(1))]);
}

/// The control loop of deployed agents with several intruders: each agent senses its own
/// layer's intruder. With perfect links and a command every step it is the plain offline run,
/// bit for bit; at a 50 ms period with 20 ms of sample latency the paper's law lets intruders
/// through (as errata 7 has it for one), and each miss names its intruder and the layer in
/// charge of it.
#[test]
fn the_control_loop_follows_each_layers_intruder() {
    use links::control::{run_controlled_against, ControlSettings, LoopLaw};
    use links::impair::Impairment;
    use links::Links;
    let (scenario, plan) = scenario(TWO_INTRUDERS, "paper-two-intruders.toml");
    let dt = 1e-3;
    let controlled = |duration: f64, period: f64, links: Links| {
        let settings = RunSettings::new(duration, dt).expect("valid settings");
        let control = ControlSettings::new(dt, period, LoopLaw::Nominal, links).expect("valid settings");
        run_controlled_against(
            &scenario.polygon,
            &plan,
            intruders(&scenario, None),
            settings,
            &control,
            &mut |_, _| {},
        )
        .expect("the run")
        .report
    };
    let settings = RunSettings::new(3.0, dt).expect("valid settings");
    let plain =
        run_offline_against(&scenario.polygon, &plan, intruders(&scenario, None), settings, &mut |_, _| {})
            .expect("the run")
            .report;
    let perfect = controlled(3.0, dt, Links::PERFECT);
    assert_eq!(perfect.crossing_events, plain.crossing_events);
    assert_eq!(perfect.intruders, plain.intruders);
    for (p, q) in perfect.defenders.iter().zip(&plain.defenders) {
        assert_eq!((p.min_h, p.max_u_ratio), (q.min_h, q.max_u_ratio), "{}", p.defender);
    }
    let late = Impairment { latency: 0.02, ..Impairment::NONE };
    let delayed = controlled(10.0, 0.05, Links { samples: late, ..Links::PERFECT });
    eprintln!("50 ms period, 20 ms late, two layers: {:?}", delayed.intruders);
    assert!(delayed.intruders.iter().all(|i| i.missed > 0), "{delayed}");
    let mut missed = delayed.crossing_events.iter().filter(|c| c.defender.is_none());
    assert!(missed.all(|c| c.layer == Some(usize::from(c.intruder == "i2"))), "{delayed}");
}
