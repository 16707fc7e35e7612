//! Layered plans (`docs/multi-intruder.md`): `k` complete covers from one fleet, each defender
//! in at most one, the detection condition against every intruder's start, and how many
//! layers a fleet too small for `k` can make.

use barrier::Vec2;

use super::tests::{check_cover, defender, limits, square};
use super::*;
use crate::Scenario;

const PAPER_AUTO: &str = include_str!("../../../scenarios/paper-auto.toml");
const TWO_INTRUDERS: &str = include_str!("../../../scenarios/paper-two-intruders.toml");

/// The plan of one layer alone, as [`check_cover`] checks a single-layer plan.
fn layer_of(plan: &Plan, layer: usize) -> Plan {
    let assignments = plan.assignments.iter().filter(|a| a.layer == layer).cloned().collect();
    let uncovered = plan.uncovered.iter().filter(|s| s.layer == layer).cloned().collect();
    Plan { assignments, uncovered, unused: Vec::new(), ..plan.clone() }
}

/// The paper's nine robots of Table I, `copies` times over, unplaced (ids d1, d2, ...).
fn paper_fleet(copies: usize) -> (Scenario, Vec<DefenderSpec>) {
    let scenario = Scenario::parse(PAPER_AUTO, "paper-auto.toml").unwrap();
    let nine = scenario.defenders.clone();
    let fleet = (0..copies)
        .flat_map(|c| nine.iter().map(move |d| (c, d)))
        .enumerate()
        .map(|(k, (_, d))| DefenderSpec { id: format!("d{}", k + 1), ..d.clone() })
        .collect();
    (scenario, fleet)
}

fn request<'a>(
    scenario: &'a Scenario,
    fleet: &'a [DefenderSpec],
    starts: &'a [Vec2],
    layers: usize,
) -> Request<'a> {
    Request {
        polygon: &scenario.polygon,
        limits: &scenario.limits,
        fleet,
        intruders: starts,
        control: scenario.control,
        layering: Layering::covers(layers),
    }
}

#[test]
fn the_doubled_paper_fleet_makes_two_complete_layers() {
    let (scenario, fleet) = paper_fleet(2);
    let starts = scenario.intruder_starts();
    let plan = plan_layers(&request(&scenario, &fleet, &starts, 2)).unwrap();
    assert!(plan.feasible, "{:?}", plan.uncovered);
    assert_eq!((plan.layers, plan.guaranteed), (2, 2));
    assert_eq!(plan.assignments.len() + plan.unused.len(), 18);
    for layer in 0..2 {
        let alone = layer_of(&plan, layer);
        assert!(alone.uncovered.is_empty());
        check_cover(&alone, &scenario.polygon);
    }
    // Dealt out, each layer gets one copy of the nine: as good as the best single-layer plan of
    // one copy (the joint heuristic alone reached 6.17% against its 6.26%).
    let (_, nine) = paper_fleet(1);
    let single = plan_layers(&request(&scenario, &nine, &starts, 1)).unwrap();
    let least = |p: &Plan| p.assignments.iter().map(Assignment::margin).fold(f64::INFINITY, f64::min);
    assert!(least(&plan) >= least(&single) - 1e-12, "{} < {}", least(&plan), least(&single));
    // Each defender in one layer only: check_cover saw each once per layer, and no id twice overall.
    let mut ids: Vec<&str> = plan.assignments.iter().map(|a| a.defender.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), plan.assignments.len());
}

#[test]
fn one_paper_fleet_cannot_make_two_layers_and_says_it_guarantees_one() {
    let (scenario, fleet) = paper_fleet(1);
    let starts = scenario.intruder_starts();
    let plan = plan_layers(&request(&scenario, &fleet, &starts, 2)).unwrap();
    assert!(!plan.feasible);
    assert_eq!((plan.layers, plan.guaranteed), (2, 1));
    assert!(!plan.uncovered.is_empty());
    assert!(plan.uncovered.iter().all(|s| s.layer < 2 && s.shortfall > 0.0));
    // The same fleet in one layer is the paper's feasible plan.
    let one = plan_layers(&request(&scenario, &fleet, &starts, 1)).unwrap();
    assert!(one.feasible);
    assert_eq!(one.guaranteed, 1);
}

#[test]
fn a_fleet_that_covers_nothing_guarantees_no_intruder() {
    let fleet = vec![defender("a", 8.5, 0.5)];
    let polygon = square(40.0);
    let plan = plan_layers(&Request {
        polygon: &polygon,
        limits: &limits(),
        fleet: &fleet,
        intruders: &[],
        control: None,
        layering: Layering::covers(3),
    })
    .unwrap();
    assert!(!plan.feasible);
    assert_eq!(plan.guaranteed, 0);
}

#[test]
fn one_layer_is_the_single_intruder_plan() {
    let (scenario, fleet) = paper_fleet(1);
    let at = scenario.motion.as_ref().map(|m| m.initial_position());
    let single = plan_fleet_with_control(&scenario.polygon, &scenario.limits, &fleet, at, None).unwrap();
    let starts = scenario.intruder_starts();
    let layered = plan_layers(&request(&scenario, &fleet, &starts, 1)).unwrap();
    assert_eq!(single, layered);
    assert!(single.assignments.iter().all(|a| a.layer == 0));
}

#[test]
fn the_two_intruder_scenario_is_the_paper_design_twice_and_safe_against_both_starts() {
    let scenario = Scenario::parse(TWO_INTRUDERS, "paper-two-intruders.toml").unwrap();
    assert_eq!(scenario.simultaneous, 2);
    assert_eq!(scenario.intruders().iter().map(|(id, _)| *id).collect::<Vec<_>>(), ["i1", "i2"]);
    let plan = plan(&scenario).unwrap();
    assert!(plan.feasible, "{plan:#?}");
    assert_eq!(plan.intruders.len(), 2);
    for layer in 0..2 {
        let alone = layer_of(&plan, layer);
        assert_eq!(alone.assignments.len(), 9);
        check_cover(&alone, &scenario.polygon);
    }
    for a in &plan.assignments {
        for x_a in &plan.intruders {
            assert!(a.law.barriers(&a.position, x_a).in_safe_set(), "{} against {x_a:?}", a.defender);
        }
    }
    // Layer 1's positions are the planner's, best against both starts.
    let d10 = plan.assignments.iter().find(|a| a.defender == "d10").unwrap();
    assert_eq!(d10.position, d10.law.best_position_against(&plan.intruders));
}

#[test]
fn detection_is_checked_against_every_intruders_start() {
    let scenario = Scenario::parse(TWO_INTRUDERS, "paper-two-intruders.toml").unwrap();
    // A second intruder right above d2's stretch: inside its detection distance.
    let starts = [scenario.intruder_starts()[0], Vec2::new(-1.5, -0.2)];
    let plan = plan_layers(&request(&scenario, &scenario.defenders, &starts, 2)).unwrap();
    assert!(!plan.feasible);
    assert!(plan.assignments.iter().any(|a| !a.initially_safe));
    assert!(plan.uncovered.is_empty());
}

#[test]
fn placements_of_different_layers_may_overlap_but_not_of_one() {
    let scenario = Scenario::parse(TWO_INTRUDERS, "paper-two-intruders.toml").unwrap();
    let starts = scenario.intruder_starts();
    let mut fleet = scenario.defenders.clone();
    let d11 = fleet.iter_mut().find(|d| d.id == "d11").unwrap();
    d11.placement.as_mut().unwrap().layer = 0;
    let err = plan_layers(&request(&scenario, &fleet, &starts, 2)).unwrap_err();
    let PlanError::Invalid(message) = err;
    assert!(message.contains("overlap on side 1 in layer 0"), "{message}");
    assert!(message.contains("d11"), "{message}");
    let err = plan_layers(&request(&scenario, &scenario.defenders, &starts, 1)).unwrap_err();
    let PlanError::Invalid(message) = err;
    assert!(message.contains("layer 1 does not exist"), "{message}");
}

#[test]
fn explicit_layers_and_planned_ones_mix() {
    // Layer 0 the paper's placements; nine unplaced robots fill layer 1.
    let scenario = Scenario::parse(TWO_INTRUDERS, "paper-two-intruders.toml").unwrap();
    let mut fleet: Vec<DefenderSpec> = scenario.defenders[..9].to_vec();
    let (_, spares) = paper_fleet(1);
    fleet.extend(spares.into_iter().map(|d| DefenderSpec { id: format!("s{}", d.id), ..d }));
    let starts = scenario.intruder_starts();
    let plan = plan_layers(&request(&scenario, &fleet, &starts, 2)).unwrap();
    assert!(plan.feasible, "{:?}", plan.uncovered);
    assert!(plan.assignments.iter().all(|a| a.explicit == (a.layer == 0)));
    check_cover(&layer_of(&plan, 1), &scenario.polygon);
}
