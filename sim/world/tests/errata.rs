//! paper-notes 7, measured by the simulator on `scenarios/paper.toml` as planned by the
//! coordinator: the law's guarantee is a continuous-time one. A coarser control period makes
//! the barriers dip below zero, and a delayed intruder sample on top of it lets crossings
//! through; the oracle sees it.
//!
//! The delayed runs drive [`Simulation`] from outside, as the networked bridge does: the
//! controls are computed by the caller (here from an old sample, every `period` ticks) and
//! only held and integrated by the world.

use std::collections::VecDeque;

use judge::report::Report;
use planner::{Plan, Scenario};
use world::motion::IntruderMotion;
use world::run::{run_offline, RunSettings};
use world::simulation::Simulation;

fn paper() -> (Scenario, Plan, IntruderMotion) {
    let text = include_str!("../../../scenarios/paper.toml");
    let scenario = Scenario::parse(text, "scenarios/paper.toml").expect("the paper's scenario parses");
    let plan = planner::plan::plan(&scenario).expect("the paper's scenario plans");
    let motion = scenario.motion.as_ref().expect("the paper's scenario has a motion");
    let intruder = IntruderMotion::new(motion).expect("the paper's motion is valid");
    (scenario, plan, intruder)
}

/// 10 s of the offline simulator with control period (and step) `dt`.
fn periodic_run(dt: f64) -> Report {
    let (scenario, plan, intruder) = paper();
    let settings = RunSettings::new(10.0, dt).expect("valid settings");
    run_offline(&scenario.polygon, &plan, intruder, settings, &mut |_, _| {})
        .expect("the run completes")
        .report
}

/// 10 s integrated at 1 ms, with the law computed every `period` ms from the intruder as it
/// was `delay` ms before (the oldest sample while fewer exist) and held in between.
fn delayed_run(period: u64, delay: usize) -> Report {
    let (scenario, plan, intruder) = paper();
    let mut sim = Simulation::new(&scenario.polygon, &plan, intruder, 1e-3).expect("dt is valid");
    let mut samples = VecDeque::new();
    let mut controls = vec![0.0; plan.assignments.len()];
    for tick in 0..10_000 {
        samples.push_back(sim.intruder().position());
        if samples.len() > delay + 1 {
            samples.pop_front();
        }
        if tick % period == 0 {
            let x_a = samples[0];
            controls =
                sim.defenders().iter().map(|d| d.law.control(&d.law.barriers(&d.position, &x_a))).collect();
        }
        sim.advance(&controls).expect("the law's controls are valid");
    }
    sim.report(10.0)
}

fn min_h(report: &Report) -> f64 {
    report.defenders.iter().map(|d| d.min_h).fold(f64::INFINITY, f64::min)
}

#[test]
fn a_one_millisecond_period_keeps_every_barrier_non_negative() {
    let report = periodic_run(1e-3);
    assert_eq!((report.crossings, report.missed), (14, 0));
    assert!(min_h(&report) >= 0.0, "{report}");
}

#[test]
fn a_ten_millisecond_period_dips_to_about_minus_three_milliseconds() {
    let report = periodic_run(1e-2);
    let least = min_h(&report);
    assert!((least + 0.003).abs() < 1e-3, "min h = {least}, paper-notes 7 says about -0.003");
    assert_eq!((report.crossings, report.missed), (14, 0), "{report}");
}

#[test]
fn a_fifty_millisecond_period_with_twenty_of_delay_misses_four_of_fourteen() {
    let report = delayed_run(50, 20);
    assert_eq!((report.crossings, report.missed, report.missed_unexpected), (14, 4, 4), "{report}");
    let without_delay = delayed_run(50, 0);
    assert_eq!(without_delay.missed, 0, "the period alone does not let any through: {without_delay}");
}
