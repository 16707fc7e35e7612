//! The departed list as the machine keeps it: lost after the grace, left by announcement,
//! back when heard again, forgotten by an operator, expired after the timeout on the
//! coordinator's clock.

use protocol::messages::{Announce, Departed, DepartureReason, Forgotten, Lease, LeaseSummary};
use protocol::{DefenderId, Now};

use crate::tests::{ack, announce, holding_at, id, leases, SCENARIO};
use crate::{Coordinator, CoordinatorAction, CoordinatorEvent, DEPARTED_KEPT_FOR, GONE_GRACE};

/// The wall clock of the instants below: 2026-01-01T00:00:00Z.
const UNIX_NS: u64 = 1_767_225_600_000_000_000;

/// `mono` on the coordinator's clock, with a wall clock that runs alongside it.
fn at(mono: f64) -> Now {
    Now { mono, unix_ns: UNIX_NS + (mono * 1e9) as u64 }
}

/// In charge, with d1 and d2 alive, announced and holding the leases they accepted (d1's
/// first), on the sim's run clock at 2.0 s.
fn fleet() -> (Coordinator, Lease) {
    let scenario = planner::Scenario::parse(SCENARIO, "test").expect("a valid scenario");
    let mut c = Coordinator::new(scenario);
    c.handle(CoordinatorEvent::TakeCharge, at(0.0));
    c.handle(CoordinatorEvent::Clock { run_time: 2.0 }, at(0.0));
    let mut held = Vec::new();
    for name in ["d1", "d2"] {
        c.handle(CoordinatorEvent::AgentAlive(id(name)), at(0.0));
        for lease in leases(&c.handle(announce(name, 10.0), at(0.0))) {
            c.handle(ack(&lease), at(0.0));
            held.push(lease);
        }
    }
    let d1 = held.into_iter().find(|l| l.defender == id("d1")).expect("d1 was given a lease");
    (c, d1)
}

fn summary_of(lease: &Lease) -> LeaseSummary {
    let g = lease.grant.as_ref().expect("a lease with a stretch");
    LeaseSummary { epoch: lease.epoch, side: g.side, from: g.from, to: g.to }
}

fn departed(c: &Coordinator) -> Vec<Departed> {
    c.status().departed
}

fn in_roster(c: &Coordinator, name: &str) -> bool {
    c.status().defenders.iter().any(|d| d.defender == id(name))
}

/// d1's token vanishes at 100 s of the coordinator's clock and stays away for the grace.
fn lose_d1(c: &mut Coordinator) {
    c.handle(CoordinatorEvent::AgentVanished(id("d1")), at(100.0));
    c.handle(CoordinatorEvent::Tick, at(100.0 + GONE_GRACE));
}

/// `name` announces its departure.
fn leaving(name: &str) -> CoordinatorEvent {
    CoordinatorEvent::Announce(Announce {
        defender: id(name),
        max_speed: 10.0,
        guard: 0.5,
        leaving: true,
        max_accel: None,
        position_error: 0.0,
    })
}

fn forgot(actions: &[CoordinatorAction]) -> Vec<&Forgotten> {
    actions
        .iter()
        .filter_map(|a| match a {
            CoordinatorAction::Forgot(f) => Some(f),
            _ => None,
        })
        .collect()
}

#[test]
fn a_defender_whose_token_stays_away_for_the_grace_is_listed_lost_with_what_it_held() {
    let (mut c, d1_lease) = fleet();
    c.handle(CoordinatorEvent::AgentVanished(id("d1")), at(100.0));
    c.handle(CoordinatorEvent::Tick, at(100.0 + 0.9 * GONE_GRACE));
    assert!(departed(&c).is_empty(), "within the grace it is still in the roster");
    assert!(in_roster(&c, "d1"));
    c.handle(CoordinatorEvent::Tick, at(100.0 + GONE_GRACE));
    assert!(!in_roster(&c, "d1"));
    let expected = Departed {
        defender: id("d1"),
        reason: DepartureReason::Lost,
        grace: Some(GONE_GRACE),
        since: 2.0,
        since_unix: (UNIX_NS + ((100.0 + GONE_GRACE) * 1e9) as u64) as f64 * 1e-9,
        held: Some(summary_of(&d1_lease)),
    };
    assert_eq!(departed(&c), vec![expected]);
}

#[test]
fn a_defender_that_announces_its_departure_is_listed_left_at_once() {
    let (mut c, d1_lease) = fleet();
    c.handle(CoordinatorEvent::Clock { run_time: 4.5 }, at(50.0));
    c.handle(leaving("d1"), at(50.0));
    let listed = departed(&c);
    assert_eq!(listed.len(), 1, "{listed:?}");
    let d1 = &listed[0];
    assert_eq!((d1.defender.clone(), d1.reason, d1.grace), (id("d1"), DepartureReason::Left, None));
    assert_eq!((d1.since, d1.held.clone()), (4.5, Some(summary_of(&d1_lease))));
    // Its token then vanishes, as the agent's session closes: nothing changes.
    c.handle(CoordinatorEvent::AgentVanished(id("d1")), at(50.1));
    c.handle(CoordinatorEvent::Tick, at(60.0));
    assert_eq!(departed(&c), listed);
}

#[test]
fn a_departed_defender_heard_again_is_no_longer_listed_at_once() {
    let d1_state = |lease: &Lease| CoordinatorEvent::AgentState(Box::new(holding_at("d1", 10.0, lease)));
    for back in ["token", "announcement", "state"] {
        let (mut c, d1_lease) = fleet();
        lose_d1(&mut c);
        assert_eq!(departed(&c).len(), 1);
        let event = match back {
            "token" => CoordinatorEvent::AgentAlive(id("d1")),
            "announcement" => announce("d1", 10.0),
            _ => d1_state(&d1_lease),
        };
        c.handle(event, at(101.0));
        assert!(departed(&c).is_empty(), "back by its {back}");
        assert!(in_roster(&c, "d1"), "back by its {back}");
    }
}

#[test]
fn a_defender_that_departs_again_is_listed_once_with_its_new_departure() {
    let (mut c, _) = fleet();
    lose_d1(&mut c);
    c.handle(CoordinatorEvent::AgentAlive(id("d1")), at(101.0));
    c.handle(CoordinatorEvent::Clock { run_time: 9.0 }, at(102.0));
    c.handle(leaving("d1"), at(102.0));
    let listed = departed(&c);
    assert_eq!(listed.len(), 1, "{listed:?}");
    assert_eq!((listed[0].reason, listed[0].since), (DepartureReason::Left, 9.0));
}

#[test]
fn an_operator_forgets_a_departed_defender_and_is_told_what_was_forgotten() {
    let (mut c, _) = fleet();
    lose_d1(&mut c);
    c.handle(leaving("d2"), at(101.0));
    let listed = departed(&c);
    assert_eq!(listed.iter().map(|d| d.defender.clone()).collect::<Vec<DefenderId>>(), [id("d1"), id("d2")]);
    let actions = c.handle(CoordinatorEvent::Forget(id("d2")), at(102.0));
    assert_eq!(forgot(&actions), [&Forgotten { defender: id("d2"), departed: Some(listed[1].clone()) }]);
    assert_eq!(departed(&c), [listed[0].clone()], "d1 stays listed");
    let again = c.handle(CoordinatorEvent::Forget(id("d2")), at(103.0));
    assert_eq!(forgot(&again), [&Forgotten { defender: id("d2"), departed: None }], "d2 is not departed now");
    let stranger = c.handle(CoordinatorEvent::Forget(id("d7")), at(103.0));
    assert_eq!(forgot(&stranger), [&Forgotten { defender: id("d7"), departed: None }]);
}

#[test]
fn a_departure_is_listed_until_the_timeout_on_the_coordinators_clock() {
    let (mut c, _) = fleet();
    lose_d1(&mut c);
    let since = 100.0 + GONE_GRACE;
    // The sim's run clock jumping ahead does not expire it: the timeout runs on the
    // coordinator's own clock.
    c.handle(CoordinatorEvent::Clock { run_time: 2.0 + 2.0 * DEPARTED_KEPT_FOR }, at(since + 1.0));
    c.handle(CoordinatorEvent::Tick, at(since + DEPARTED_KEPT_FOR - 1.0));
    assert_eq!(departed(&c).len(), 1, "listed until the timeout");
    c.handle(CoordinatorEvent::Tick, at(since + DEPARTED_KEPT_FOR));
    assert!(departed(&c).is_empty(), "expired");
    let late = c.handle(CoordinatorEvent::Forget(id("d1")), at(since + DEPARTED_KEPT_FOR + 1.0));
    assert_eq!(forgot(&late), [&Forgotten { defender: id("d1"), departed: None }]);
}

#[test]
fn a_defender_whose_token_was_never_seen_here_is_not_listed() {
    let (mut c, _) = fleet();
    c.handle(announce("d9", 10.0), at(10.0));
    c.handle(CoordinatorEvent::AgentVanished(id("d9")), at(10.0));
    assert!(!in_roster(&c, "d9"));
    assert!(departed(&c).is_empty(), "{:?}", departed(&c));
}

#[test]
fn a_defender_that_left_holding_nothing_is_listed_with_nothing_held() {
    let (mut c, _) = fleet();
    c.handle(CoordinatorEvent::AgentAlive(id("d3")), at(10.0));
    c.handle(leaving("d3"), at(11.0));
    let listed = departed(&c);
    assert_eq!(listed.len(), 1, "{listed:?}");
    assert_eq!((listed[0].defender.clone(), listed[0].held.clone()), (id("d3"), None));
}
