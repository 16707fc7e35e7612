use super::*;
use crate::ends::Links;
use crate::impair::Impairment;
use planner::MotionSpec;
use world::run::run_offline;
use world::testing::{bottom_plan, square, v};

fn crossing_intruder() -> IntruderMotion {
    let points = vec![v(3.5, -3.0), v(3.5, 2.0)];
    IntruderMotion::new(&MotionSpec::Waypoints { points, speed: 10.0, repeat: false }).unwrap()
}

fn still_intruder() -> IntruderMotion {
    IntruderMotion::new(&MotionSpec::Still { position: v(3.0, -5.0) }).unwrap()
}

fn links(sample_latency: f64, command_latency: f64) -> Links {
    Links {
        samples: Impairment::new(sample_latency, 0.0, 0.0).unwrap(),
        commands: Impairment::new(command_latency, 0.0, 0.0).unwrap(),
        seed: 0,
    }
}

fn controlled(intruder: IntruderMotion, settings: RunSettings, control: ControlSettings) -> Outcome {
    run_controlled(&square(), &bottom_plan(2.0), intruder, settings, &control, &mut |_, _| {}).unwrap()
}

#[test]
fn perfect_links_at_every_step_are_the_offline_run() {
    let settings = RunSettings::new(0.5, 1e-4).unwrap();
    let control = ControlSettings::new(1e-4, 1e-4, LoopLaw::Nominal, Links::PERFECT).unwrap();
    let mut ours = controlled(crossing_intruder(), settings, control);
    let theirs =
        run_offline(&square(), &bottom_plan(2.0), crossing_intruder(), settings, &mut |_, _| {}).unwrap();
    let section = ours.report.control.take().expect("a controlled run reports its control");
    assert_eq!(ours.report, theirs.report);
    assert_eq!(ours.trace, theirs.trace);
    assert_eq!((section.law, section.samples.sent, section.samples.lost), (LawName::Nominal, 5_000, 0));
    assert_eq!(section.observed.max_sample_age, 0.0);
}

#[test]
fn the_period_is_a_whole_number_of_steps() {
    let make = |period| ControlSettings::new(1e-4, period, LoopLaw::Nominal, Links::PERFECT);
    assert_eq!(make(1e-3).unwrap().steps_per_command(), 10);
    assert_eq!(make(1.5e-4), Err(ControlError::PeriodNotWholeSteps { period: 1.5e-4, dt: 1e-4 }));
    assert!(matches!(make(5e-5), Err(ControlError::PeriodNotWholeSteps { .. })));
    assert_eq!(make(0.0), Err(ControlError::BadPeriod(0.0)));
    assert!(matches!(make(f64::NAN), Err(ControlError::BadPeriod(_))));
}

#[test]
fn the_default_budget_rounds_each_links_delay_up_to_the_grid() {
    let l = Links {
        samples: Impairment::new(4.5e-3, 0.0, 0.0).unwrap(),
        commands: Impairment::new(1e-3, 0.5e-3, 0.0).unwrap(),
        seed: 0,
    };
    let b = default_budget(1e-3, 1e-2, &l).unwrap();
    // 5 ms of sample, 2 ms of command, and the 2 ms the defender moves meanwhile (A4).
    assert!((b.latency() - 9e-3).abs() < 1e-15 && (b.period() - 11e-3).abs() < 1e-15, "{b:?}");
    // A delay that is a whole number of steps is not rounded up by a rounding error.
    let b = default_budget(1e-4, 1e-3, &links(0.02, 0.0)).unwrap();
    assert!((b.latency() - 0.02).abs() < 1e-15 && (b.period() - 1e-3).abs() < 1e-15, "{b:?}");
}

#[test]
fn the_run_sees_the_age_and_hold_the_links_make() {
    let settings = RunSettings::new(1.0, 1e-3).unwrap();
    let control = ControlSettings::new(1e-3, 0.05, LoopLaw::Nominal, links(0.02, 0.003)).unwrap();
    let section = controlled(still_intruder(), settings, control).report.control.unwrap();
    assert!((section.observed.max_sample_age - 0.023).abs() < 1e-9, "{:?}", section.observed);
    assert!((section.observed.max_hold - 0.05).abs() < 1e-9, "{:?}", section.observed);
    assert_eq!((section.samples.sent, section.commands.sent), (1_000, 20));
    assert_eq!(section.commands.delivered, 20, "the last one is due at 0.953 s");
    let budget = default_budget(1e-3, 0.05, &links(0.02, 0.003)).unwrap();
    assert!(section.observed.max_sample_age <= budget.latency() + 1e-12);
}

#[test]
fn a_command_takes_effect_after_its_link_delay() {
    // An intruder standing just past the right end pulls the defender there at full speed;
    // nothing moves it before the first command arrives 5 steps in.
    let near_the_end = IntruderMotion::new(&MotionSpec::Still { position: v(4.2, -0.3) }).unwrap();
    let settings = RunSettings::new(0.01, 1e-3).unwrap();
    let control = ControlSettings::new(1e-3, 1e-3, LoopLaw::Nominal, links(0.0, 0.005)).unwrap();
    let trace = controlled(near_the_end, settings, control).trace;
    let u = &trace.defenders[0].u;
    assert!(u[..5].iter().all(|&u| u == 0.0) && u[5] == 8.5, "{u:?}");
}

#[test]
fn the_robust_law_is_refused_over_its_budget_naming_the_defender() {
    // δ_max of the 4-long bottom side (v_D = 8.5, s = 0.5) is about 23.4 ms.
    let over = Budget::new(0.03, 1e-3).unwrap();
    let control = ControlSettings::new(1e-3, 1e-3, LoopLaw::Robust(over), Links::PERFECT).unwrap();
    let settings = RunSettings::new(0.1, 1e-3).unwrap();
    let err =
        run_controlled(&square(), &bottom_plan(2.0), still_intruder(), settings, &control, &mut |_, _| {})
            .unwrap_err();
    assert!(matches!(&err, ControlError::Robust { defender, .. } if defender == "d1"), "{err}");
    assert!(
        err.to_string().starts_with("defender d1: the robust law cannot be used: timing budget"),
        "{err}"
    );
}

#[test]
fn a_robust_run_reports_its_budget_and_the_fleets_tolerance() {
    let budget = Budget::new(0.005, 1e-3).unwrap();
    let control = ControlSettings::new(1e-3, 1e-3, LoopLaw::Robust(budget), links(0.005, 0.0)).unwrap();
    let report = controlled(crossing_intruder(), RunSettings::new(0.5, 1e-3).unwrap(), control).report;
    assert_eq!((report.crossings, report.missed), (1, 0), "{report}");
    let section = report.control.as_ref().unwrap();
    let tolerance = section.tolerance.as_ref().unwrap();
    let b = section.budget.as_ref().unwrap();
    assert_eq!((b.bottleneck.as_str(), tolerance.bottleneck.as_str()), ("d1", "d1"));
    assert!(b.held, "no loss: the run kept to the budget");
    // slack = δ_max - τ - Δt and τ_max = δ_max - Δt.
    assert!((b.slack - (tolerance.max_latency - 0.005)).abs() < 1e-12, "{b:?} {tolerance:?}");
    let text = report.to_string();
    assert!(text.contains("law:                robust every 1.000 ms"), "{text}");
    assert!(text.contains("robust budget:      latency 5.000 ms, period 1.000 ms"), "{text}");
}

#[test]
fn loss_breaks_the_budget_and_the_report_says_so() {
    // Half the samples lost: the newest one a command finds is often older than the 5 ms link.
    let lossy =
        Links { samples: Impairment::new(0.005, 0.0, 0.5).unwrap(), commands: Impairment::NONE, seed: 3 };
    let budget = default_budget(1e-3, 1e-3, &lossy).unwrap();
    let control = ControlSettings::new(1e-3, 1e-3, LoopLaw::Robust(budget), lossy).unwrap();
    let report = controlled(crossing_intruder(), RunSettings::new(0.5, 1e-3).unwrap(), control).report;
    let section = report.control.as_ref().unwrap();
    assert!(section.observed.max_sample_age > budget.latency(), "{:?}", section.observed);
    assert!(!section.budget.as_ref().unwrap().held);
    assert!(report.to_string().contains("the run BROKE it: no guarantee"), "{report}");
}
