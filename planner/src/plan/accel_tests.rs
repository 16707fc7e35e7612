//! The planner with robots of limited acceleration (`max_accel`, docs/robust-control.md
//! sections 13-17): capacities over cruise speeds, the law bound at the cruise speed of each
//! stretch, the fleet's shortfall and the bound no law beats, and the refusals.

use barrier::dynamics::bounds::{accel_capacity, accel_tolerance, dash_limit};
use barrier::{Budget, Law, VelocityBounds};

use super::*;
use crate::Scenario;

const PAPER: &str = include_str!("../../../scenarios/paper.toml");
const PAPER_AUTO: &str = include_str!("../../../scenarios/paper-auto.toml");
const ACCEL_15: &str = include_str!("../../../scenarios/accel-15.toml");
const ACCEL_40: &str = include_str!("../../../scenarios/accel-40.toml");

/// `text` with `max_accel = accel` added to every defender.
fn limited(text: &str, accel: f64) -> Scenario {
    let text = text.replace("[[defender]]", &format!("[[defender]]\nmax_accel = {accel}"));
    Scenario::parse(&text, "test.toml").expect("a valid scenario")
}

fn message(err: PlanError) -> String {
    let PlanError::Invalid(message) = err;
    assert!(!message.contains('\n'), "not one line: {message}");
    message
}

#[test]
fn the_papers_nine_cannot_hold_the_perimeter_under_any_law_at_15_or_40() {
    for accel in [15.0, 40.0] {
        let plan = plan(&limited(PAPER_AUTO, accel)).expect("a plan");
        assert!(!plan.feasible, "{accel}");
        let report = json::PlanReport::from(&plan);
        let fleet = report.fleet.expect("the fleet's capacities");
        let (needed, capacity, any_law) =
            (fleet.needed, fleet.capacity.expect("bounded"), fleet.any_law.expect("bounded"));
        assert!((needed - 30.49).abs() < 1e-3, "{needed}");
        assert!(
            capacity < any_law && any_law < needed,
            "{accel}: law {capacity}, any law {any_law}, needed {needed}"
        );
        assert!(!plan.uncovered.is_empty());
        let table = table::render(&plan, None);
        assert!(table.contains("no law holds it with this fleet"), "{table}");
    }
}

#[test]
fn the_doubled_paper_fleet_cannot_either_and_at_15_no_law_can() {
    // Table I's nine twice: the same defenders again, with ids e1..e9, before `[sim]`.
    let (head, sim) = PAPER_AUTO.split_at(PAPER_AUTO.find("[sim]").unwrap_or(PAPER_AUTO.len()));
    let again = head[head.find("[[defender]]").expect("defenders")..].replace("id = \"d", "id = \"e");
    let doubled = |accel: f64| limited(&format!("{head}{again}{sim}"), accel);
    for (accel, no_law) in [(15.0, true), (40.0, false)] {
        let report = json::PlanReport::from(&plan(&doubled(accel)).expect("a plan"));
        let fleet = report.fleet.expect("capacities");
        assert!(!report.feasible);
        assert!(fleet.capacity.expect("bounded") < fleet.needed, "{accel}");
        assert_eq!(fleet.any_law.expect("bounded") < fleet.needed, no_law, "{accel}: {fleet:?}");
    }
}

#[test]
fn a_fleet_with_wide_guards_holds_at_15_and_40() {
    for (text, accel) in [(ACCEL_15, 15.0), (ACCEL_40, 40.0)] {
        let scenario = Scenario::parse(text, "accel.toml").expect("parses");
        assert!(scenario.defenders.iter().all(|d| d.max_accel == Some(accel)));
        let plan = plan(&scenario).expect("a plan");
        assert!(plan.feasible && plan.uncovered.is_empty(), "{accel}: {:?}", plan.uncovered);
        for a in &plan.assignments {
            let law = a.accel.expect("every defender runs the acceleration-limited law");
            let (s, v_d) = (a.law.defender().s(), a.top_speed());
            assert_eq!(v_d, 5.5);
            assert!(law.cruise_speed() > 0.0 && law.cruise_speed() <= v_d);
            // The margin is against l*_a (D10), and the stretch leaves a positive budget (D9).
            let capacity = accel_capacity(v_d, s, accel, 10.0, 0.001, 0.0, 0.0).length.expect("bounded");
            assert_eq!(a.robust_capacity(), Some(capacity));
            assert!((a.margin() - (1.0 - a.law.length() / capacity)).abs() < 1e-12);
            let left = accel_tolerance(a.law.length(), s, law.cruise_speed(), 10.0, 0.001, accel);
            assert!(left > 0.0 && (a.max_latency() - left).abs() < 1e-12, "{}: {left}", a.defender);
            assert_eq!(a.any_law_limit, dash_limit(s, accel, v_d, 10.0));
            // Starting at rest, each starts inside its safe set (D3) against the intruder's start.
            let start = plan.intruders[0];
            let h = Law::Accel(law).barriers(&a.position, VelocityBounds::AT_REST, &start);
            assert!(a.initially_safe && h.in_safe_set(), "{}: {h:?}", a.defender);
            // Without a budget the hold the law tolerates is 1/(2 gamma) (D8).
            assert!((a.tolerance().hold - 1.0 / (2.0 * law.gamma())).abs() < 1e-15);
            assert_eq!(a.tolerance().age, 0.0);
        }
    }
}

#[test]
fn a_budget_costs_twice_its_period_under_an_acceleration_limit() {
    let scenario = Scenario::parse(ACCEL_40, "accel-40.toml").expect("parses");
    let free = plan(&scenario).expect("a plan");
    let budget = Budget::new(0.010, 0.004).expect("a budget");
    let timed = plan(&Scenario { control: Some(budget), ..scenario }).expect("a plan");
    assert!(timed.feasible);
    for (a, b) in free.assignments.iter().zip(&timed.assignments) {
        assert_eq!(a.defender, b.defender);
        // (D9): τ_max = m_a/2 - 2Δt on the same stretch at the same cruise speed.
        let expected = a.max_latency() - 2.0 * 0.004;
        assert!(
            (b.max_latency() - expected).abs() < 1e-12,
            "{}: {} vs {expected}",
            a.defender,
            b.max_latency()
        );
        assert_eq!(b.tolerance().age, 0.010);
        assert_eq!(b.tolerance().hold, 0.004);
        let law = b.accel.expect("acceleration-limited");
        assert!(law.gamma() <= 1.0 / (2.0 * 0.004) + 1e-9, "inside the window (D8)");
    }
}

#[test]
fn the_trackers_error_tightens_like_latency() {
    let with_error = ACCEL_40.replace("epsilon = 0.001", "epsilon = 0.001\nposition_error = 0.05")
        + "\n[control]\nperiod = 0.004\nlatency_budget = 0.010\n";
    let scenario = Scenario::parse(&with_error, "accel-40.toml").expect("parses");
    assert_eq!(scenario.position_error, 0.05);
    let errorless =
        Scenario { control: Some(Budget::new(0.010, 0.004).expect("a budget")), ..scenario.clone() };
    let (a, b) = (plan(&errorless).expect("a plan"), plan(&scenario).expect("a plan"));
    for (x, y) in a.assignments.iter().zip(&b.assignments) {
        // 5 cm at 10 m/s is 5 ms of latency (D6).
        assert!(
            (x.max_latency() - y.max_latency() - 0.005).abs() < 1e-12,
            "{} {}",
            x.max_latency(),
            y.max_latency()
        );
    }
    let report = json::PlanReport::from(&b);
    assert_eq!(report.intruder.position_error, 0.05);
}

#[test]
fn an_explicit_stretch_beyond_the_acceleration_capacity_is_refused_naming_both_bounds() {
    let err = plan(&limited(PAPER, 40.0)).expect_err("d1's 6-long side at 40 m/s^2");
    let message = message(err);
    assert!(
        message.starts_with("defender d1: stretch length 6 is not below its capacity l*_a = 1.0555"),
        "{message}"
    );
    assert!(
        message.contains("l* = 6.6553")
            && message.contains("no law lets this defender alone hold more than 1.127"),
        "{message}"
    );
}

#[test]
fn an_acceleration_limit_keeps_the_papers_plan_without_it() {
    let (with, without) = (
        plan(&limited(PAPER_AUTO, 1e12)).expect("a plan"),
        plan(&Scenario::parse(PAPER_AUTO, "p").expect("parses")).expect("a plan"),
    );
    // An acceleration limit of 10^12 m/s^2 costs 10^-11 s: the same stretches, within rounding.
    for (a, b) in with.assignments.iter().zip(&without.assignments) {
        assert_eq!((a.defender.as_str(), a.side), (b.defender.as_str(), b.side));
        assert!((a.law.length() - b.law.length()).abs() < 1e-6, "{} {}", a.law.length(), b.law.length());
        assert_eq!(a.accel.map(|l| l.cruise_speed()), Some(a.top_speed()), "cruise at the top speed");
    }
}
