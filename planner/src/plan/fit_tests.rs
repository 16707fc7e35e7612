//! [`longest_tolerating`]: the longest stretch whose law tolerates a measured loop, the bound
//! on how far a re-plan stretches a defender.

use barrier::robust::Budget;
use barrier::{DefenderParams, Tolerance};
use proptest::prelude::*;

use super::tests::limits;
use super::*;

/// Robot 9 of Table I (`v_D = 5.5`, `s = 0.5`), optionally acceleration-limited.
fn robot(max_accel: Option<f64>) -> DefenderSpec {
    let params = DefenderParams::new(5.5, 0.5, &limits()).expect("robot 9");
    DefenderSpec { id: "d9".into(), params, placement: None, max_accel }
}

fn tolerance_of(spec: &DefenderSpec, control: Option<&Budget>, length: f64) -> Tolerance {
    control::tolerance_at(spec, &limits(), control, length).expect("a law binds")
}

#[test]
fn the_papers_law_tolerates_a_shorter_hold_as_its_stretch_grows_and_no_latency() {
    let spec = robot(None);
    let capacity = capacity(&spec, &limits(), None).expect("bounded");
    let lockstep = Tolerance { age: 0.0, hold: 1e-3 };
    let longest = longest_tolerating(&spec, &limits(), None, &lockstep, capacity).expect("1 ms fits");
    assert!(longest < capacity, "a 1 ms hold does not fit the whole capacity: {longest} vs {capacity}");
    assert!(tolerance_of(&spec, None, longest).admits(0.0, 1e-3));
    assert!(!tolerance_of(&spec, None, longest * (1.0 + 1e-9)).admits(0.0, 1e-3), "the longest, to 1e-9");
    let latency = Tolerance { age: 1e-4, hold: 1e-3 };
    assert_eq!(longest_tolerating(&spec, &limits(), None, &latency, capacity), None, "no latency at all");
}

#[test]
fn a_loop_within_the_budget_fits_every_stretch_the_robust_capacity_allows() {
    let spec = robot(None);
    let budget = Budget::new(2e-3, 1e-3).expect("a budget");
    let capacity = capacity(&spec, &limits(), Some(&budget)).expect("bounded");
    let up_to = 0.99 * capacity;
    let within = Tolerance { age: 1.5e-3, hold: 1e-3 };
    assert_eq!(longest_tolerating(&spec, &limits(), Some(&budget), &within, up_to), Some(up_to));
    let over = Tolerance { age: 3e-3, hold: 1e-3 };
    assert_eq!(longest_tolerating(&spec, &limits(), Some(&budget), &over, up_to), None, "over the budget");
}

proptest! {
    /// The answer tolerates the loop, and no longer stretch up to the bound does (to 1e-9 of it):
    /// the tolerance falls as the stretch grows.
    #[test]
    fn the_longest_fit_tolerates_the_loop_and_nothing_longer_does(
        hold_ms in 0.05f64..8.0,
        share in 0.5f64..0.99,
        accel in prop::option::of(20.0f64..200.0),
    ) {
        let spec = robot(accel);
        let capacity = capacity(&spec, &limits(), None).expect("bounded");
        let up_to = share * capacity;
        let need = Tolerance { age: 0.0, hold: hold_ms * 1e-3 };
        match longest_tolerating(&spec, &limits(), None, &need, up_to) {
            Some(longest) => {
                prop_assert!(longest <= up_to);
                prop_assert!(tolerance_of(&spec, None, longest).admits(need.age, need.hold));
                if longest < up_to {
                    let longer = (longest * (1.0 + 1e-9)).min(up_to);
                    prop_assert!(!tolerance_of(&spec, None, longer).admits(need.age, need.hold));
                }
            }
            None => {
                let shortest = (2.0 * spec.params.s()).min(up_to);
                let tolerance = control::tolerance_at(&spec, &limits(), None, shortest);
                prop_assert!(tolerance.is_none_or(|t| !t.admits(need.age, need.hold)), "not even the shortest fits");
            }
        }
    }

    #[test]
    fn the_tolerance_never_grows_with_the_stretch(a in 1.0f64..2.1, b in 1.0f64..2.1) {
        let spec = robot(None);
        let (short, long) = (a.min(b), a.max(b));
        let (t_short, t_long) = (tolerance_of(&spec, None, short), tolerance_of(&spec, None, long));
        prop_assert!(t_long.hold <= t_short.hold && t_long.age <= t_short.age);
    }
}
