//! One test per transition of the budget alarm: under a lease with a timing budget the agent
//! runs the robust law on samples within the latency budget, raises the alarm and degrades on
//! an older one, and recovers on the next sample within it.

use barrier::robust::RobustGuardLaw;

use super::tests::{agent, agent_on, sample};
use super::*;
use crate::lease::tests::{grant, id, robust_grant};
use barrier::Law;
use protocol::messages::Epoch;

/// The latency budget of the leases below, in seconds.
const TAU: f64 = 0.004;

fn lease_with(grant: protocol::messages::Grant, seq: u64) -> Lease {
    Lease { defender: id("d1"), epoch: Epoch { term: 1, seq }, grant: Some(grant) }
}

/// An agent holding a lease on [0, 6] x {0} with a 4 ms latency budget at a 1 ms period, at
/// x = `x`.
fn robust_agent(x: f64) -> Agent {
    let mut a = agent();
    a.handle(AgentEvent::Lease(lease_with(robust_grant(TAU), 1)), Now::at(0.0));
    a.handle(
        AgentEvent::Pose(Pose { defender: id("d1"), tick: 0, time: 0.0, position: [x, 0.0] }),
        Now::at(0.0),
    );
    a
}

fn robust_law(a: &Agent) -> RobustGuardLaw {
    match a.held().and_then(|h| h.law) {
        Some(Law::Robust(law)) => law,
        other => panic!("expected a robust law, got {other:?}"),
    }
}

/// The one command the agent answers a sample of `age` seconds with.
fn answer(a: &mut Agent, tick: u64, position: [f64; 2], age: f64, now: f64) -> Command {
    let sample = sample(tick, position, now);
    let mut commands: Vec<Command> = a
        .handle(AgentEvent::Intruder { sample, age }, Now::at(now))
        .into_iter()
        .filter_map(|action| match action {
            AgentAction::Command(c) => Some(c),
            _ => None,
        })
        .collect();
    assert_eq!(commands.len(), 1, "{commands:?}");
    commands.remove(0)
}

#[test]
fn a_sample_within_the_budget_gets_the_robust_law() {
    let mut a = robust_agent(3.0);
    let law = robust_law(&a);
    // 2.97 from the right end: (67) pushes right at about half speed (h_R = 2.9 ms, gain
    // 173), the robust law, 4 ms tightened (h̃_R < 0), at full speed.
    let x_a = [6.0, 2.97];
    let c = answer(&mut a, 1, x_a, 0.002, 0.0);
    let (x_d, x_a) = (Vec2::new(3.0, 0.0), Vec2::from(x_a));
    assert_eq!(c.u, law.command(&x_d, &x_a));
    let nominal = law.nominal().barriers(&x_d, &x_a);
    assert_eq!((c.h_l, c.h_r), (nominal.h_l, nominal.h_r), "commands report the untightened barriers");
    assert!(
        c.u > law.nominal().control(&nominal),
        "robust {} vs nominal {}",
        c.u,
        law.nominal().control(&nominal)
    );
    assert!(!c.degraded && !a.degraded() && !a.budget_exceeded());
    assert_eq!(a.state(0).over_budget_samples, 0);
}

#[test]
fn a_sample_exactly_at_the_budget_is_within_it() {
    let mut a = robust_agent(3.0);
    let c = answer(&mut a, 1, [3.0, 5.0], TAU, 0.0);
    assert!(!c.degraded && !a.budget_exceeded());
}

#[test]
fn a_sample_older_than_the_budget_raises_the_alarm_and_holds_the_neutral_point() {
    let mut a = robust_agent(1.0);
    let law = robust_law(&a);
    let fresh = answer(&mut a, 1, [3.0, 5.0], 0.001, 0.0);
    // The intruder close to the left end: the law would push left; the agent, no longer
    // trusting the sample, steers from x = 1 towards the midpoint x = 3 instead.
    let old = answer(&mut a, 2, [0.2, 0.1], 1.5 * TAU, 0.01);
    assert!(old.degraded && a.degraded() && a.budget_exceeded());
    assert!(law.command(&Vec2::new(1.0, 0.0), &Vec2::new(0.2, 0.1)) < 0.0);
    let toward_midpoint = (law.gamma() * (3.0 - 1.0)).min(8.5);
    assert_eq!(old.u, toward_midpoint);
    assert_eq!((old.h_l, old.h_r), (fresh.h_l, fresh.h_r), "the last trusted barriers are kept");
    assert_eq!((old.tick, old.sample_age), (2, 1.5 * TAU));
    let state = a.state(0);
    assert!(state.degraded && state.budget_exceeded);
    assert_eq!(state.over_budget_samples, 1);
    assert_eq!(state.sample_age_max, 1.5 * TAU);
}

#[test]
fn the_next_sample_within_the_budget_recovers_and_the_count_stays() {
    let mut a = robust_agent(3.0);
    answer(&mut a, 1, [3.0, 5.0], 2.0 * TAU, 0.0);
    answer(&mut a, 2, [3.0, 5.0], 3.0 * TAU, 0.001);
    assert_eq!(a.state(0).over_budget_samples, 2);
    let c = answer(&mut a, 3, [3.0, 5.0], 0.5 * TAU, 0.002);
    assert!(!c.degraded && !a.degraded() && !a.budget_exceeded());
    let state = a.state(0);
    assert!(!state.budget_exceeded && !state.degraded);
    assert_eq!(state.over_budget_samples, 2, "the count is of the run, not of the episode");
    assert_eq!(state.sample_age_max, 3.0 * TAU);
}

#[test]
fn without_a_budget_an_old_sample_is_no_alarm() {
    let mut a = agent();
    a.handle(AgentEvent::Lease(lease_with(grant(), 1)), Now::at(0.0));
    a.handle(
        AgentEvent::Pose(Pose { defender: id("d1"), tick: 0, time: 0.0, position: [3.0, 0.0] }),
        Now::at(0.0),
    );
    let c = answer(&mut a, 1, [3.0, 5.0], 0.5, 0.0);
    assert!(!c.degraded && !a.budget_exceeded());
    assert_eq!(a.state(0).over_budget_samples, 0);
}

#[test]
fn a_new_lease_without_a_budget_clears_the_alarm_on_the_next_sample() {
    let mut a = robust_agent(3.0);
    answer(&mut a, 1, [3.0, 5.0], 2.0 * TAU, 0.0);
    assert!(a.budget_exceeded());
    a.handle(AgentEvent::Lease(lease_with(grant(), 2)), Now::at(0.0));
    assert!(matches!(a.held().and_then(|h| h.law), Some(Law::Nominal(_))));
    let c = answer(&mut a, 2, [3.0, 5.0], 2.0 * TAU, 0.001);
    assert!(!c.degraded && !a.budget_exceeded());
}

#[test]
fn stale_data_and_the_alarm_both_end_with_a_sample_within_the_budget() {
    let mut a = robust_agent(3.0);
    answer(&mut a, 1, [3.0, 5.0], 2.0 * TAU, 0.0);
    let actions = a.handle(AgentEvent::Tick, Now::at(1.5));
    assert!(
        matches!(actions.as_slice(), [AgentAction::Command(c), AgentAction::Alarms { .. }] if c.degraded)
    );
    assert!(a.degraded() && a.budget_exceeded());
    let c = answer(&mut a, 2, [3.0, 5.0], 0.001, 1.6);
    assert!(!c.degraded && !a.degraded() && !a.budget_exceeded());
}

#[test]
fn on_the_run_clock_the_age_is_the_newest_pose_time_minus_the_sample_time() {
    let mut a = agent_on(AgeClock::Run);
    a.handle(AgentEvent::Lease(lease_with(robust_grant(TAU), 1)), Now::at(0.0));
    a.handle(
        AgentEvent::Pose(Pose { defender: id("d1"), tick: 10, time: 0.010, position: [3.0, 0.0] }),
        Now::at(0.0),
    );
    let taken_at = |tick, time| sample(tick, [3.0, 3.0], time);
    // The wall clock says 9 ms (a loaded machine); the run's clock says 3 ms: within budget.
    a.handle(AgentEvent::Intruder { sample: taken_at(10, 0.007), age: 0.009 }, Now::at(1.0));
    assert!(!a.budget_exceeded());
    assert_eq!(a.state(0).sample_age_max, 0.010 - 0.007);
    // 5 ms on the run's clock is over the 4 ms budget, however fast the wall clock was.
    a.handle(AgentEvent::Intruder { sample: taken_at(11, 0.005), age: 0.0001 }, Now::at(1.001));
    assert!(a.budget_exceeded());
}
