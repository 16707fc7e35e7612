//! The planner with a `[control]` timing budget (`docs/robust-control.md`): robust
//! capacities and gains, the refusals, and the tolerable latencies of the paper's fleet
//! (section 9 of the note gives the expected figures).

use barrier::robust::{bounds, Budget};
use barrier::{Segment, Vec2};

use super::tests::{check_cover, defender, limits, square};
use super::*;
use crate::{Placement, Scenario};

const PAPER: &str = include_str!("../../../scenarios/paper.toml");
const PAPER_ROBUST: &str = include_str!("../../../scenarios/paper-robust.toml");
const PAPER_AUTO: &str = include_str!("../../../scenarios/paper-auto.toml");

fn scenario(text: &str) -> Scenario {
    Scenario::parse(text, "test.toml").expect("a valid scenario")
}

/// The paper's scenario with `[control]` of `period` and `latency` seconds.
fn paper_with(period: f64, latency: f64) -> Scenario {
    Scenario { control: Some(Budget::new(latency, period).expect("a valid budget")), ..scenario(PAPER) }
}

fn message(err: PlanError) -> String {
    let PlanError::Invalid(message) = err;
    assert!(!message.contains('\n'), "not one line: {message}");
    message
}

fn by_id<'a>(plan: &'a Plan, id: &str) -> &'a Assignment {
    plan.assignments.iter().find(|a| a.defender == id).unwrap_or_else(|| panic!("{id} not assigned"))
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// robust-control.md section 9: `τ_max` at `Δt = 1 ms`, in ms (for the lengths of its table;
/// the scenario's coordinates make d7's side 6.2449996 long, 0.1 µs more tolerance).
const TAU_MAX_AT_1_MS: [(&str, f64); 9] = [
    ("d1", 4.7824),
    ("d2", 6.0429),
    ("d3", 6.0429),
    ("d4", 7.9910),
    ("d5", 7.9910),
    ("d6", 7.9910),
    ("d7", 16.1500),
    ("d8", 8.9000),
    ("d9", 6.1500),
];

#[test]
fn the_scenario_file_carries_the_budget() {
    let s = scenario(PAPER_ROBUST);
    assert_eq!(s.control, Some(Budget::new(0.004, 0.001).unwrap()));
    assert_eq!(scenario(PAPER).control, None);
}

#[test]
fn the_paper_placement_holds_with_a_4_ms_latency_at_1_ms_and_tolerates_4_78_ms() {
    let s = scenario(PAPER_ROBUST);
    let plan = plan(&s).unwrap();
    check_cover(&plan, &s.polygon);
    assert!(plan.feasible, "{}", table::render(&plan, None));
    assert_eq!(plan.control, s.control);
    for (id, tau_ms) in TAU_MAX_AT_1_MS {
        let a = by_id(&plan, id);
        assert_eq!(a.budget, s.control, "{id}");
        assert!(close(a.max_latency() * 1e3, tau_ms, 2e-4), "{id}: {} ms", a.max_latency() * 1e3);
    }
    let (latency, weakest) = plan.max_latency().unwrap();
    assert_eq!(weakest.defender, "d1");
    assert!(close(latency, 4.7824e-3, 5e-8), "{latency}");
    // Robot 1: l*(5 ms) = 6.0887 (section 9), above its 6.
    let d1 = by_id(&plan, "d1");
    assert!(close(d1.robust_capacity().unwrap(), 6.0887, 5e-5), "{:?}", d1.robust_capacity());
    assert!(close(d1.capacity.unwrap(), 6.6553, 5e-5));
    assert!(close(d1.margin(), 1.0 - d1.law.length() / d1.robust_capacity().unwrap(), 1e-15));
}

#[test]
fn gains_are_the_lower_end_of_the_robust_window() {
    let plan = plan(&scenario(PAPER_ROBUST)).unwrap();
    for a in &plan.assignments {
        let (d, lim) = (a.law.defender(), a.law.limits());
        let low =
            bounds::robust_gain_lower_bound(a.law.length(), d.s(), d.v_d(), lim.v_a(), lim.epsilon(), 0.004);
        assert_eq!(a.law.gamma(), low, "{}", a.defender);
        assert!(a.law.gamma() <= bounds::gain_upper_bound(0.001), "{}: γΔt > 1", a.defender);
        let paper = equations_gain(a);
        assert!(a.law.gamma() > paper, "{}: the robust gain exceeds (63)", a.defender);
    }
}

fn equations_gain(a: &Assignment) -> f64 {
    let (d, lim) = (a.law.defender(), a.law.limits());
    barrier::equations::gain_lower_bound(a.law.length(), d.s(), d.v_d(), lim.v_a(), lim.epsilon())
}

#[test]
fn without_control_the_latency_is_for_a_vanishing_period_and_the_law_is_the_papers() {
    let plan = plan(&scenario(PAPER)).unwrap();
    assert_eq!(plan.control, None);
    for (id, tau_ms) in TAU_MAX_AT_1_MS {
        let a = by_id(&plan, id);
        assert_eq!(a.budget, None);
        assert_eq!(a.robust_capacity(), a.capacity, "{id}");
        assert_eq!(a.law.gamma(), equations_gain(a), "{id}");
        // δ_max(ℓ) = τ_max + 1 ms.
        assert!(close(a.max_latency() * 1e3, tau_ms + 1.0, 2e-4), "{id}: {} ms", a.max_latency() * 1e3);
    }
    let (latency, weakest) = plan.max_latency().unwrap();
    assert!(close(latency, 5.7824e-3, 5e-8) && weakest.defender == "d1", "{latency}");
}

#[test]
fn a_placement_over_its_robust_capacity_is_refused_naming_both_capacities_and_the_largest_period() {
    // δ = 4 + 2 ms exceeds robot 1's 5.78 ms; the largest period left is 5.7824 - 4 ms.
    let err = message(plan(&paper_with(0.002, 0.004)).unwrap_err());
    for part in [
        "defender d1: stretch length 6 is not below its robust capacity l* = 5.9753",
        "control.latency_budget = 0.004 s and control.period = 0.002 s",
        "(nominal l* = 6.6553)",
        "the law cannot run at that period there: the largest admissible period is 1.7824 ms",
    ] {
        assert!(err.contains(part), "expected {part:?} in {err}");
    }
}

#[test]
fn a_latency_budget_that_alone_exceeds_the_tolerance_leaves_no_period() {
    let err = message(plan(&paper_with(0.001, 0.009)).unwrap_err());
    assert!(
        err.starts_with("defender d1: stretch length 6 is not below its robust capacity l* = 5.522"),
        "{err}"
    );
    assert!(err.contains("no period is admissible, the latency budget 0.009 s alone reaches the tolerance delta_max = 5.7824 ms"), "{err}");
}

#[test]
fn the_robust_capacity_agrees_with_the_refusal() {
    // Just inside and just outside robot 1's tolerance, through the period alone (its side,
    // from the file's coordinates, is 5.9999996 long).
    let length = by_id(&plan(&scenario(PAPER)).unwrap(), "d1").law.length();
    let edge = bounds::budget_tolerance(length, 0.5, 8.5, 10.0, 0.001) - 0.004;
    assert!(plan(&paper_with(edge * (1.0 - 1e-6), 0.004)).is_ok());
    assert!(plan(&paper_with(edge * (1.0 + 1e-6), 0.004)).is_err());
}

#[test]
fn a_defender_to_place_that_cannot_run_at_the_period_is_refused() {
    // s = 0.1 tolerates at most T_A(0.1) = 9.9 ms on its shortest stretch.
    let fleet = [defender("a", 8.5, 1.0), defender("slow", 5.0, 0.1)];
    let control = Some(Budget::new(0.0, 0.0101).unwrap());
    let err = message(plan_fleet_with_control(&square(4.0), &limits(), &fleet, None, control).unwrap_err());
    assert!(
        err.starts_with("defender slow: the law cannot run at control.period = 0.0101 s with control.latency_budget = 0 s on any stretch, not even its shortest (2s = 0.2): the largest admissible period is 9.9005 ms"),
        "{err}"
    );
    let control = Some(Budget::new(0.011, 0.001).unwrap());
    let err = message(plan_fleet_with_control(&square(4.0), &limits(), &fleet, None, control).unwrap_err());
    assert!(err.contains("defender slow") && err.contains("no period is admissible"), "{err}");
}

#[test]
fn automatic_placement_respects_the_robust_capacities() {
    let s = Scenario { control: Some(Budget::new(0.004, 0.001).unwrap()), ..scenario(PAPER_AUTO) };
    let robust = plan(&s).unwrap();
    let nominal = plan(&Scenario { control: None, ..s.clone() }).unwrap();
    check_cover(&robust, &s.polygon);
    assert!(robust.feasible, "{}", table::render(&robust, None));
    for a in &robust.assignments {
        assert!(a.law.length() < a.robust_capacity().unwrap(), "{}", a.defender);
        assert!(a.max_latency() >= 0.004, "{}: tolerates {} s", a.defender, a.max_latency());
        assert_eq!(a.budget, s.control);
    }
    let margin = |p: &Plan| p.search.as_ref().and_then(|search| search.margin).unwrap();
    assert!(margin(&robust) < margin(&nominal), "a budget costs margin");
    assert!(robust.assignments.iter().all(|a| a.margin() >= margin(&robust) - 1e-9));
}

#[test]
fn a_budget_too_large_for_the_fleet_leaves_stretches_uncovered_not_an_error() {
    // Four defenders hold the 3-long sides of a square with the paper's law (l* = 6.66); with
    // 40 ms of budget each can still run (l*(40 ms) = 2.1 > 2s = 1), but not over a whole side.
    let fleet: Vec<DefenderSpec> = ["a", "b", "c", "d"].iter().map(|id| defender(id, 8.5, 0.5)).collect();
    assert!(plan_fleet(&square(3.0), &limits(), &fleet, None).unwrap().feasible);
    let control = Some(Budget::new(0.039, 0.001).unwrap());
    let plan = plan_fleet_with_control(&square(3.0), &limits(), &fleet, None, control).unwrap();
    assert!(!plan.feasible && plan.uncovered.len() == 4, "{}", table::render(&plan, None));
    check_cover(&plan, &square(3.0));
    assert!(plan.assignments.iter().all(|a| a.law.length() < a.robust_capacity().unwrap()));
}

#[test]
fn an_explicit_placement_keeps_its_robust_law() {
    let placement = Some(Placement {
        side: 0,
        segment: Segment::new(Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0)),
        position: None,
        layer: 0,
    });
    let fleet = [DefenderSpec { placement, ..defender("a", 8.5, 0.5) }];
    let control = Some(Budget::new(0.002, 0.001).unwrap());
    let plan = plan_fleet_with_control(&square(4.0), &limits(), &fleet, None, control).unwrap();
    let a = by_id(&plan, "a");
    assert!(a.explicit && a.budget == control);
    let expected = bounds::max_latency(4.0, 0.5, 8.5, 10.0, 0.001, 0.001, 0.0);
    assert_eq!(a.max_latency(), expected);
}

#[test]
fn the_table_and_the_report_show_both_capacities_and_the_tolerable_latency() {
    let s = scenario(PAPER_ROBUST);
    let plan = plan(&s).unwrap();
    let text = table::render(&plan, s.name.as_deref());
    assert!(text.contains("control: period 1 ms, latency budget 4 ms"), "{text}");
    assert!(text.contains("l* robust") && text.contains("6.0887") && text.contains("6.6553"), "{text}");
    let verdict = text.lines().last().unwrap();
    assert!(verdict.ends_with("; largest tolerable latency 4.7824 ms at the 1 ms period (d1)"), "{verdict}");
    let json = serde_json::to_value(json::PlanReport::from(&plan)).unwrap();
    assert_eq!(json["control"]["period"], 0.001);
    assert_eq!(json["control"]["latency_budget"], 0.004);
    assert!(close(json["max_latency"].as_f64().unwrap(), 4.7824e-3, 5e-8));
    let d1 = &json["assignments"][0];
    assert_eq!(d1["defender"], "d1");
    assert!(close(d1["robust_capacity"].as_f64().unwrap(), 6.0887, 5e-5));
    assert!(close(d1["capacity"].as_f64().unwrap(), 6.6553, 5e-5));
    assert_eq!(d1["gamma_max"], 1000.0);

    let nominal = plan_fleet(&s.polygon, &s.limits, &s.defenders, None).unwrap();
    let text = table::render(&nominal, None);
    assert!(text.contains("control: none") && !text.contains("l* robust"), "{text}");
    let verdict = text.lines().last().unwrap();
    assert!(
        verdict
            .ends_with("largest tolerable latency 5.7824 ms for a period -> 0, less the control period (d1)"),
        "{verdict}"
    );
    let json = serde_json::to_value(json::PlanReport::from(&nominal)).unwrap();
    assert!(json["control"].is_null() && json["assignments"][0]["gamma_max"].is_null());
    assert!(close(json["max_latency"].as_f64().unwrap(), 5.7824e-3, 5e-8));
}
