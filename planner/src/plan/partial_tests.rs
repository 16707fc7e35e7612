//! Plans with a partial layer (`intruder.partial_layer`, docs/multi-intruder.md): the covers
//! stay complete and keep `cover_margin`, the defenders they do not need hold stretches of one
//! more layer, and those stretches are reported as covered more than `k` times.

use super::tests::check_cover;
use super::*;
use crate::Scenario;

const PARTIAL: &str = include_str!("../../../scenarios/paper-partial-layer.toml");

fn partial_scenario(edit: (&str, &str)) -> Scenario {
    Scenario::parse(&PARTIAL.replace(edit.0, edit.1), "paper-partial-layer.toml").unwrap()
}

fn least_margin<'a>(assignments: impl Iterator<Item = &'a Assignment>) -> f64 {
    assignments.map(Assignment::margin).fold(f64::INFINITY, f64::min)
}

#[test]
fn the_covers_keep_the_cover_margin_and_the_rest_hold_a_partial_layer() {
    let scenario = partial_scenario(("", ""));
    assert_eq!(scenario.cover_margin, Some(0.2));
    let plan = plan(&scenario).unwrap();
    assert!(plan.feasible && plan.partial, "{:?}", plan.uncovered);
    assert_eq!((plan.layers, plan.guaranteed), (1, 1));
    let cover = Plan {
        assignments: plan.assignments.iter().filter(|a| a.layer == 0).cloned().collect(),
        ..plan.clone()
    };
    check_cover(&cover, &scenario.polygon);
    assert!(least_margin(cover.assignments.iter()) >= 0.2 - 1e-12);
    let partial: Vec<&Assignment> = plan.assignments.iter().filter(|a| a.layer == 1).collect();
    assert!(!partial.is_empty(), "13 robots where 9 cover the pentagon leave some to spare");
    for a in &partial {
        assert!(
            (a.margin() - 0.2).abs() < 1e-6,
            "{} is planned at the cover margin: {}",
            a.defender,
            a.margin()
        );
        assert!(a.initially_safe, "{}", a.defender);
    }
    // Each defender once, in one layer.
    let mut ids: Vec<&str> = plan.assignments.iter().map(|a| a.defender.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len() + plan.unused.len(), scenario.defenders.len());
    // The stretches beyond k are the partial layer's stretches, none overlapping another.
    let beyond = plan.beyond();
    let held: f64 = partial.iter().map(|a| a.law.length()).sum();
    let reported: f64 = beyond.iter().map(|(_, s)| s.length()).sum();
    assert!((held - reported).abs() < 1e-9, "{held} vs {reported}");
    for (k, (side, s)) in beyond.iter().enumerate() {
        let edge = scenario.polygon.side(*side);
        for (other_side, t) in &beyond[k + 1..] {
            let apart = other_side != side
                || edge.along(&s.right) <= edge.along(&t.left) + 1e-9
                || edge.along(&t.right) <= edge.along(&s.left) + 1e-9;
            assert!(apart, "{s:?} and {t:?} overlap");
        }
    }
}

#[test]
fn without_a_cover_margin_the_covers_give_up_nothing_of_their_best() {
    let scenario = partial_scenario(("cover_margin = 0.2\n", ""));
    let with_partial = plan(&scenario).unwrap();
    let plain = plan(&partial_scenario(("partial_layer = true\ncover_margin = 0.2\n", ""))).unwrap();
    assert!(
        !plain.partial && plain.beyond().is_empty(),
        "without a partial layer no stretch is covered twice"
    );
    let covers = least_margin(with_partial.assignments.iter().filter(|a| a.layer == 0));
    let best = least_margin(plain.assignments.iter());
    assert!(covers >= best - 1e-12, "{covers} < {best}");
}

#[test]
fn a_fixed_placement_may_name_the_partial_layer() {
    let scenario = partial_scenario((
        "id = \"e4\"\nmax_speed = 8.5\nguard = 0.5\n",
        "id = \"e4\"\nmax_speed = 8.5\nguard = 0.5\nsegment = [[-3.0, 0.0], [0.0, 0.0]]\nlayer = 1\n",
    ));
    let plan = plan(&scenario).unwrap();
    let e4 = plan.assignments.iter().find(|a| a.defender == "e4").expect("e4 is assigned");
    assert_eq!((e4.layer, e4.side, e4.explicit), (1, 1, true));
    assert!(plan.beyond().iter().any(|(side, s)| *side == 1 && s.left == Vec2::new(-3.0, 0.0)));
    let wrong = PARTIAL.replace("partial_layer = true\ncover_margin = 0.2\n", "")
        + "\n[[defender]]\nid = \"x\"\nmax_speed = 8.5\nguard = 0.5\nsegment = [[-3.0, 0.0], [0.0, 0.0]]\nlayer = 1\n";
    let err = Scenario::parse(&wrong, "x.toml").unwrap_err().to_string();
    assert!(
        err.contains("defender x: layer must be from 0 to 0 (intruder.simultaneous = 1), got 1"),
        "{err}"
    );
}
