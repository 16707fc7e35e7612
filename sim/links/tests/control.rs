//! The control loop of `sim::control` on the paper's scenario with its own intruder: paper-notes 7's
//! measurements, taken again through the impaired links (they must agree with
//! `tests/errata.rs`, which drives the world by hand), and the links' counts.

use judge::report::Report;
use links::control::{run_controlled, ControlError, ControlSettings, LoopLaw};
use links::impair::Impairment;
use links::Links;
use planner::{Plan, Scenario};
use world::motion::IntruderMotion;
use world::run::RunSettings;

fn paper() -> (Scenario, Plan) {
    let text = include_str!("../../../scenarios/paper.toml");
    let scenario = Scenario::parse(text, "scenarios/paper.toml").expect("the paper's scenario parses");
    let plan = planner::plan::plan(&scenario).expect("the paper's scenario plans");
    (scenario, plan)
}

fn run(dt: f64, period: f64, law: LoopLaw, samples: Impairment) -> Result<Report, ControlError> {
    let (scenario, plan) = paper();
    let motion = scenario.motion.as_ref().expect("the paper's scenario has a motion");
    let intruder = IntruderMotion::new(motion).expect("the paper's motion is valid");
    let links = Links { samples, commands: Impairment::NONE, seed: 11 };
    let control = ControlSettings::new(dt, period, law, links)?;
    let settings = RunSettings::new(10.0, dt)?;
    Ok(run_controlled(&scenario.polygon, &plan, intruder, settings, &control, &mut |_, _| {})?.report)
}

fn min_h(report: &Report) -> f64 {
    report.defenders.iter().map(|d| d.min_h).fold(f64::INFINITY, f64::min)
}

fn delay(latency: f64) -> Impairment {
    Impairment::new(latency, 0.0, 0.0).expect("a valid latency")
}

#[test]
fn a_ten_millisecond_hold_dips_to_about_minus_three_milliseconds() {
    let report = run(1e-4, 0.01, LoopLaw::Nominal, Impairment::NONE).expect("a valid run");
    assert!((min_h(&report) + 0.003).abs() < 1e-3, "paper-notes 7 says about -0.003: {report}");
    assert_eq!((report.crossings, report.missed), (14, 0), "{report}");
    // A 10 ms hold is over robot 1's 1/γ = 5.78 ms (and robot 7's 17.15 ms is the only one
    // above it): the guarantee is not claimed, and the report says so, misses or not.
    let late: Vec<&str> = report.late.iter().map(|e| e.defender.as_str()).collect();
    assert!(late.contains(&"d1") && !late.contains(&"d7"), "{late:?}");
}

#[test]
fn fifty_milliseconds_with_twenty_of_delay_misses_four_of_fourteen() {
    let report = run(1e-3, 0.05, LoopLaw::Nominal, delay(0.02)).expect("a valid run");
    assert_eq!((report.crossings, report.missed), (14, 4), "{report}");
    assert_eq!(report.missed_unexpected, 0, "every defender was late, every miss announced: {report}");
    let observed = report.control.as_ref().expect("a controlled run").observed;
    assert!((observed.max_sample_age - 0.02).abs() < 1e-9 && (observed.max_hold - 0.05).abs() < 1e-9);
}

#[test]
fn the_robust_law_has_no_gain_for_a_ten_millisecond_period() {
    // δ_max = 5.78 ms for robot 1: a 10 ms period alone exceeds it.
    let budget = barrier::robust::Budget::new(0.0, 0.01).expect("a valid budget");
    let err = run(1e-4, 0.01, LoopLaw::Robust(budget), Impairment::NONE).expect_err("over budget");
    assert!(err.to_string().starts_with("defender d1: the robust law cannot be used"), "{err}");
}

#[test]
fn jitter_reorders_and_loss_drops_about_as_configured() {
    // 2 ms of jitter on samples sent every 1 ms: some overtake; 10 % are lost.
    let samples = Impairment::new(0.001, 0.002, 0.1).expect("valid impairments");
    let report = run(1e-3, 1e-3, LoopLaw::Nominal, samples).expect("a valid run");
    let link = report.control.as_ref().expect("a controlled run").samples;
    assert_eq!(link.sent, 9 * 10_000);
    let rate = link.lost as f64 / link.sent as f64;
    assert!((rate - 0.1).abs() < 0.01, "loss rate {rate}");
    assert!(link.reordered > 0 && link.delivered + link.lost <= link.sent, "{link:?}");
}
