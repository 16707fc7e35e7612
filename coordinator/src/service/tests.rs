//! One test per transition of the coordinator's state machine.

use super::*;
use protocol::messages::Epoch;

/// A 6 x 6 square; d1 has an explicit placement on the bottom side, d2 and d3 are free.
const SCENARIO: &str = r#"
[intruder]
max_speed = 10.0
epsilon = 0.001

[intruder.motion]
kind = "still"
position = [3.0, 20.0]

[perimeter]
vertices = [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0]]

[[defender]]
id = "d1"
max_speed = 10.0
guard = 0.5
segment = [[0.0, 0.0], [6.0, 0.0]]
"#;

fn id(name: &str) -> DefenderId {
    DefenderId::new(name).expect("valid id")
}

fn coordinator() -> Coordinator {
    Coordinator::new(Scenario::parse(SCENARIO, "test").expect("valid scenario"), 1)
}

fn announce(name: &str, v_d: f64) -> CoordinatorEvent {
    CoordinatorEvent::Announce(Announce { defender: id(name), max_speed: v_d, guard: 0.5, leaving: false })
}

fn leases(actions: &[CoordinatorAction]) -> Vec<&Lease> {
    actions
        .iter()
        .filter_map(|a| match a {
            CoordinatorAction::Lease(l) => Some(l),
            _ => None,
        })
        .collect()
}

fn plans(actions: &[CoordinatorAction]) -> Vec<&PlanAnnouncement> {
    actions
        .iter()
        .filter_map(|a| match a {
            CoordinatorAction::Plan(p) => Some(p),
            _ => None,
        })
        .collect()
}

/// d1 alive and announced: one plan, one lease.
fn with_d1() -> (Coordinator, Lease) {
    let mut c = coordinator();
    assert!(c.handle(CoordinatorEvent::AgentAlive(id("d1"))).is_empty(), "alive but not announced: nothing");
    let actions = c.handle(announce("d1", 10.0));
    let lease = leases(&actions)[0].clone();
    (c, lease)
}

#[test]
fn a_defender_is_planned_once_alive_and_announced() {
    let (c, lease) = with_d1();
    assert_eq!(lease.epoch, Epoch { term: 1, seq: 1 });
    let grant = lease.grant.expect("d1 gets a stretch");
    assert_eq!((grant.from, grant.to), ([0.0, 0.0], [6.0, 0.0]), "the scenario's placement");
    assert_eq!(c.epoch(), Epoch { term: 1, seq: 1 });
}

#[test]
fn an_announcement_before_liveliness_waits_for_the_token() {
    let mut c = coordinator();
    assert!(c.handle(announce("d1", 10.0)).is_empty());
    let actions = c.handle(CoordinatorEvent::AgentAlive(id("d1")));
    assert_eq!(leases(&actions).len(), 1);
    assert_eq!(plans(&actions).len(), 1);
}

#[test]
fn a_repeated_announcement_changes_nothing() {
    let (mut c, _) = with_d1();
    assert!(c.handle(announce("d1", 10.0)).is_empty());
    assert!(c.handle(CoordinatorEvent::AgentAlive(id("d1"))).is_empty());
}

#[test]
fn a_new_defender_replans_and_only_changed_grants_are_reissued() {
    let (mut c, first) = with_d1();
    c.handle(CoordinatorEvent::AgentAlive(id("d2")));
    let actions = c.handle(announce("d2", 10.0));
    let issued = leases(&actions);
    assert!(
        issued.iter().all(|l| l.defender == id("d2")),
        "d1's explicit stretch did not change: {issued:?}"
    );
    assert_eq!(issued[0].epoch, Epoch { term: 1, seq: 2 });
    let plan = plans(&actions)[0];
    assert_eq!(plan.epoch, Epoch { term: 1, seq: 2 });
    assert!(plan.assignments.iter().any(|a| a.defender == id("d1")));
    assert_eq!(
        c.status()
            .defenders
            .iter()
            .find(|d| d.defender == id("d1"))
            .and_then(|d| d.lease.clone())
            .map(|l| l.epoch),
        Some(first.epoch)
    );
}

#[test]
fn a_lost_defender_is_removed_and_the_plan_redone() {
    let (mut c, _) = with_d1();
    c.handle(CoordinatorEvent::AgentAlive(id("d2")));
    c.handle(announce("d2", 10.0));
    let actions = c.handle(CoordinatorEvent::AgentGone(id("d2")));
    let plan = plans(&actions)[0];
    assert_eq!(plan.epoch.seq, 3);
    assert!(!plan.assignments.iter().any(|a| a.defender == id("d2")));
    assert!(c.status().defenders.iter().all(|d| d.defender != id("d2")));
    assert!(c.handle(CoordinatorEvent::AgentGone(id("d2"))).is_empty(), "already gone");
}

#[test]
fn a_leaving_announcement_is_a_departure() {
    let (mut c, _) = with_d1();
    let leaving = Announce { defender: id("d1"), max_speed: 10.0, guard: 0.5, leaving: true };
    let actions = c.handle(CoordinatorEvent::Announce(leaving));
    assert!(plans(&actions)[0].assignments.is_empty());
    assert!(!plans(&actions)[0].uncovered.is_empty(), "nobody covers the square any more");
}

#[test]
fn only_an_ack_of_the_lease_in_force_counts() {
    let (mut c, lease) = with_d1();
    let ack = |epoch, accepted| {
        CoordinatorEvent::Ack(LeaseAck { defender: id("d1"), epoch, accepted, reason: None })
    };
    c.handle(ack(Epoch { term: 0, seq: 9 }, true));
    assert!(!c.status().defenders[0].acknowledged, "an ack of another epoch");
    c.handle(ack(lease.epoch, true));
    assert!(c.status().defenders[0].acknowledged);
    c.handle(ack(lease.epoch, false));
    assert!(!c.status().defenders[0].acknowledged, "a refusal");
}

#[test]
fn status_shows_the_roster_and_the_uncovered_stretches() {
    let (c, _) = with_d1();
    let status = c.status();
    assert_eq!((status.term, status.seq), (1, 1));
    assert_eq!(status.defenders.len(), 1);
    assert!(status.defenders[0].alive);
    assert_eq!(status.uncovered.len(), 3, "one defender holds only the bottom side");
}
