//! The adversarial intruder against the paper's fleet (`scenarios/paper.toml`), through the
//! control loop of a deployed agent (`sim::control`): what robust-control.md claims, shown
//! offline.
//!
//! - The fleet tolerates intruder samples up to `τ_max = min δ_max(ℓ) - Δt` old (R15): 4.78 ms
//!   at a 1 ms period, set by robot 1. Just inside it the robust law lets nothing through.
//! - The paper's law, with no latency, lets nothing through either (its continuous-time
//!   claim survives a 1 ms hold); with any latency the adversary finds the lag and gets
//!   through, and well outside `τ_max` it gets through every time. But never unannounced: any
//!   latency is outside the paper's law's tolerance, so every defender is late, its stretch
//!   alarmed, and every miss expected (`sim::lateness`).
//! - Beyond `τ_max` the robust law is refused; a robust law built for less latency than the
//!   link has is beaten, again with every miss announced. A plan with a stretch nobody covers
//!   is crossed there.

use judge::report::Report;
use links::control::{
    default_budget, fleet_max_latency, run_controlled, ControlError, ControlSettings, LoopLaw,
};
use links::impair::Impairment;
use links::Links;
use planner::{MotionSpec, Plan, Scenario};
use world::motion::IntruderMotion;
use world::run::RunSettings;

const DT: f64 = 1e-4;
const PERIOD: f64 = 1e-3;
/// Long enough for the adversary's first attacks on every side it tries (it crosses about
/// every 0.2 s).
const DURATION: f64 = 3.0;

fn paper() -> (Scenario, Plan) {
    let text = include_str!("../../../scenarios/paper.toml");
    let scenario = Scenario::parse(text, "scenarios/paper.toml").expect("the paper's scenario parses");
    let plan = planner::plan::plan(&scenario).expect("the paper's scenario plans");
    (scenario, plan)
}

/// The adversary, from where the paper's intruder starts.
fn adversary(scenario: &Scenario, seed: u64) -> IntruderMotion {
    let start = scenario.motion.as_ref().expect("the paper's scenario has a motion").initial_position();
    let spec = MotionSpec::Adversarial { start, speed: 10.0, seed, reaim_every: 1, depth: 1.0 };
    IntruderMotion::new(&spec).expect("a valid adversary")
}

fn links(latency: f64) -> Links {
    Links {
        samples: Impairment::new(latency, 0.0, 0.0).expect("a valid latency"),
        commands: Impairment::NONE,
        seed: 0,
    }
}

fn run(scenario: &Scenario, plan: &Plan, law: LoopLaw, latency: f64) -> Result<Report, ControlError> {
    let control = ControlSettings::new(DT, PERIOD, law, links(latency))?;
    let settings = RunSettings::new(DURATION, DT)?;
    Ok(run_controlled(&scenario.polygon, plan, adversary(scenario, 0), settings, &control, &mut |_, _| {})?
        .report)
}

fn robust(latency: f64) -> LoopLaw {
    LoopLaw::Robust(default_budget(DT, PERIOD, &links(latency)).expect("a valid budget"))
}

fn min_h(report: &Report) -> f64 {
    report.defenders.iter().map(|d| d.min_h).fold(f64::INFINITY, f64::min)
}

/// `τ_max` at the period, rounded down to the integration step: the largest latency on the
/// grid that is inside the tolerance.
fn just_inside(plan: &Plan) -> f64 {
    let (tau_max, bottleneck) = fleet_max_latency(plan, PERIOD).expect("the paper's plan has defenders");
    assert_eq!(bottleneck, "d1");
    assert!((tau_max - 4.7824e-3).abs() < 1e-7, "robust-control.md section 9: 4.7824 ms, got {tau_max}");
    (tau_max / DT).floor() * DT
}

/// Every defender of the paper's fleet was late once the delayed samples arrived and never
/// recovered: one open episode each, from the first command on a delayed sample.
fn assert_every_defender_late_throughout(report: &Report) {
    assert_eq!(report.late.len(), 9, "one episode per defender: {:?}", report.late);
    for e in &report.late {
        assert!(e.from < 0.03 && e.to.is_none(), "{e:?}");
    }
    assert!(report.crossing_events.iter().filter(|c| c.defender.is_none()).all(|c| c.late), "{report}");
}

#[test]
fn the_robust_law_stops_the_adversary_just_inside_the_fleets_tolerance() {
    let (scenario, plan) = paper();
    let latency = just_inside(&plan);
    let report = run(&scenario, &plan, robust(latency), latency).expect("the robust law is within budget");
    assert!(report.crossings >= 10, "the adversary attacks: {report}");
    assert_eq!(report.missed, 0, "{report}");
    assert!(report.late.is_empty(), "within its budget the law is never late: {report}");
    assert!(min_h(&report) >= -1e-9, "the true barriers stay non-negative: {report}");
    let observed = report.control.as_ref().expect("a controlled run").observed;
    assert!((observed.max_sample_age - latency).abs() < 1e-9, "{observed:?}");
}

#[test]
fn the_papers_law_holds_without_latency_and_is_beaten_with_it() {
    let (scenario, plan) = paper();
    let on_time = run(&scenario, &plan, LoopLaw::Nominal, 0.0).expect("a valid run");
    assert!(on_time.crossings >= 10 && on_time.missed == 0, "{on_time}");
    assert!(on_time.late.is_empty(), "a 1 ms hold is within every defender's 1/γ: {on_time}");
    let late = run(&scenario, &plan, LoopLaw::Nominal, 0.02).expect("a valid run");
    assert!(late.missed > 0 && late.missed == late.crossings, "{late}");
    assert!(min_h(&late) < -0.019, "the guard lags by the latency: {late}");
    let barely = run(&scenario, &plan, LoopLaw::Nominal, 0.001).expect("a valid run");
    assert!(barely.missed > 0, "a millisecond is enough for the adversary: {barely}");
    for report in [&late, &barely] {
        assert_eq!(report.missed_unexpected, 0, "every miss was on a late stretch: {report}");
        assert_every_defender_late_throughout(report);
    }
}

#[test]
fn outside_its_budget_the_robust_law_is_refused_and_one_built_for_less_is_beaten() {
    let (scenario, plan) = paper();
    let refused = run(&scenario, &plan, robust(0.02), 0.02).expect_err("20 ms is over budget");
    assert!(matches!(&refused, ControlError::Robust { defender, .. } if defender == "d1"), "{refused}");
    let built_for = just_inside(&plan);
    let beaten = run(&scenario, &plan, robust(built_for), 0.02).expect("the law itself is valid");
    assert!(beaten.missed > 0, "a 20 ms link against a law built for 4.7 ms: {beaten}");
    assert_eq!(beaten.missed_unexpected, 0, "and every miss announced: {beaten}");
    assert_every_defender_late_throughout(&beaten);
}

#[test]
fn the_adversary_goes_through_a_side_nobody_holds() {
    let (mut scenario, _) = paper();
    scenario.defenders.retain(|d| d.id != "d1");
    let plan = planner::plan::plan(&scenario).expect("the rest still plans");
    assert_eq!(plan.uncovered.len(), 1, "robot 1's side is left open");
    let report = run(&scenario, &plan, LoopLaw::Nominal, 0.0).expect("a valid run");
    assert!(report.missed_expected > 0, "{report}");
    assert_eq!(report.missed_unexpected, 0, "the rest of the fleet holds: {report}");
    assert!(report.crossing_events.iter().filter(|c| !c.covered).all(|c| c.side == 0), "{report}");
}

#[test]
fn the_adversary_is_reproducible() {
    let (scenario, plan) = paper();
    let control = ControlSettings::new(DT, PERIOD, LoopLaw::Nominal, links(0.002)).expect("valid settings");
    let settings = RunSettings::new(1.0, DT).expect("valid settings");
    let once = |seed| {
        run_controlled(
            &scenario.polygon,
            &plan,
            adversary(&scenario, seed),
            settings,
            &control,
            &mut |_, _| {},
        )
        .expect("a valid run")
        .report
    };
    assert_eq!(once(5), once(5));
}
