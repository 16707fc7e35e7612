//! One test per transition of the coordinator's state machine.

use super::*;
use protocol::messages::{AlarmReason, DefenderStatus, Epoch, Lateness, Tolerance};

/// A 6 x 6 square; d1 has an explicit placement on the bottom side; d2, d3 and spares are
/// placed by the planner. Defenders with v_D = 5.5, s = 0.5 have l* = 2.2198.
pub(super) const SCENARIO: &str = r#"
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

pub(super) fn id(name: &str) -> DefenderId {
    DefenderId::new(name).expect("valid id")
}

/// A sample of the first intruder's track at `position`.
fn intruder_at(position: [f64; 2]) -> CoordinatorEvent {
    CoordinatorEvent::Intruder { intruder: IntruderId::first(), position }
}

fn in_charge() -> Coordinator {
    let mut c = Coordinator::new(Scenario::parse(SCENARIO, "test").expect("valid scenario"));
    assert!(c
        .handle(CoordinatorEvent::TakeCharge, Now::at(0.0))
        .iter()
        .all(|a| !matches!(a, CoordinatorAction::Lease(_))));
    c
}

pub(super) fn announce(name: &str, v_d: f64) -> CoordinatorEvent {
    CoordinatorEvent::Announce(Announce {
        defender: id(name),
        max_speed: v_d,
        guard: 0.5,
        leaving: false,
        max_accel: None,
        position_error: 0.0,
    })
}

pub(super) fn ack(lease: &Lease) -> CoordinatorEvent {
    CoordinatorEvent::Ack(LeaseAck {
        defender: lease.defender.clone(),
        epoch: lease.epoch,
        accepted: true,
        reason: None,
    })
}

pub(super) fn leases(actions: &[CoordinatorAction]) -> Vec<Lease> {
    actions
        .iter()
        .filter_map(|a| match a {
            CoordinatorAction::Lease(l) => Some(l.clone()),
            _ => None,
        })
        .collect()
}

pub(super) fn plans(actions: &[CoordinatorAction]) -> Vec<&PlanAnnouncement> {
    actions
        .iter()
        .filter_map(|a| match a {
            CoordinatorAction::Plan(p) => Some(p),
            _ => None,
        })
        .collect()
}

pub(super) fn alarms(actions: &[CoordinatorAction]) -> Option<&Alarms> {
    actions.iter().find_map(|a| match a {
        CoordinatorAction::Alarms(al) => Some(al),
        _ => None,
    })
}

/// Joins `name` (alive + announced) and accepts the lease it is given.
pub(super) fn join(c: &mut Coordinator, name: &str, v_d: f64) -> Lease {
    c.handle(CoordinatorEvent::AgentAlive(id(name)), Now::at(0.0));
    let actions = c.handle(announce(name, v_d), Now::at(0.0));
    let lease =
        leases(&actions).into_iter().find(|l| l.defender == id(name)).expect("a lease for the new defender");
    c.handle(ack(&lease), Now::at(0.0));
    lease
}

fn status_of(c: &Coordinator, name: &str) -> DefenderStatus {
    c.status().defenders.into_iter().find(|d| d.defender == id(name)).expect("in the roster")
}

#[test]
fn nothing_is_published_before_taking_charge() {
    let mut c = Coordinator::new(Scenario::parse(SCENARIO, "test").unwrap());
    assert!(c.handle(CoordinatorEvent::AgentAlive(id("d1")), Now::at(0.0)).is_empty());
    assert!(c.handle(announce("d1", 10.0), Now::at(0.0)).is_empty());
    assert!(!c.in_charge());
    let actions = c.handle(CoordinatorEvent::TakeCharge, Now::at(0.0));
    assert_eq!(leases(&actions).len(), 1, "in charge, it plans the roster it learnt");
    assert_eq!(c.epoch(), Epoch { term: 1, seq: 1 });
}

#[test]
fn a_defender_is_planned_once_alive_and_announced() {
    let mut c = in_charge();
    assert!(
        leases(&c.handle(CoordinatorEvent::AgentAlive(id("d1")), Now::at(0.0))).is_empty(),
        "alive but not announced"
    );
    let actions = c.handle(announce("d1", 10.0), Now::at(0.0));
    let lease = &leases(&actions)[0];
    assert_eq!(lease.epoch, Epoch { term: 1, seq: 1 });
    let grant = lease.grant.as_ref().expect("d1 gets a stretch");
    assert_eq!((grant.from, grant.to), ([0.0, 0.0], [6.0, 0.0]), "the scenario's placement");
    assert_eq!(plans(&actions).len(), 1);
}

#[test]
fn an_agent_alive_but_unannounced_is_asked_for_its_state_until_it_answers() {
    let mut c = in_charge();
    let asks = |actions: &[CoordinatorAction]| {
        actions.iter().filter(|a| matches!(a, CoordinatorAction::AskState(d) if *d == id("d1"))).count()
    };
    assert_eq!(asks(&c.handle(CoordinatorEvent::AgentAlive(id("d1")), Now::at(10.0))), 1, "asked at once");
    assert_eq!(
        asks(&c.handle(CoordinatorEvent::Clock { run_time: 0.1 }, Now::at(10.5))),
        0,
        "not again too soon"
    );
    assert_eq!(
        asks(&c.handle(CoordinatorEvent::Clock { run_time: 0.2 }, Now::at(10.0 + ASK_AGAIN_AFTER))),
        1
    );
    // Its answer (or announcement) makes it plannable, and nobody asks any more.
    let actions = c.handle(announce("d1", 10.0), Now::at(11.2));
    assert_eq!(leases(&actions).len(), 1);
    assert_eq!(asks(&c.handle(CoordinatorEvent::Clock { run_time: 0.3 }, Now::at(20.0))), 0);
}

#[test]
fn an_announcement_before_liveliness_waits_for_the_token() {
    let mut c = in_charge();
    assert!(leases(&c.handle(announce("d1", 10.0), Now::at(0.0))).is_empty());
    assert_eq!(leases(&c.handle(CoordinatorEvent::AgentAlive(id("d1")), Now::at(0.0))).len(), 1);
}

#[test]
fn a_repeated_announcement_changes_nothing() {
    let mut c = in_charge();
    join(&mut c, "d1", 10.0);
    assert!(leases(&c.handle(announce("d1", 10.0), Now::at(0.0))).is_empty());
    assert!(leases(&c.handle(CoordinatorEvent::AgentAlive(id("d1")), Now::at(0.0))).is_empty());
}

#[test]
fn only_an_ack_of_the_lease_offered_counts() {
    let mut c = in_charge();
    c.handle(CoordinatorEvent::AgentAlive(id("d1")), Now::at(0.0));
    let lease = leases(&c.handle(announce("d1", 10.0), Now::at(0.0)))[0].clone();
    let other =
        LeaseAck { defender: id("d1"), epoch: Epoch { term: 0, seq: 9 }, accepted: true, reason: None };
    c.handle(CoordinatorEvent::Ack(other), Now::at(0.0));
    assert!(!status_of(&c, "d1").acknowledged, "an ack of another epoch");
    let refusal =
        LeaseAck { defender: id("d1"), epoch: lease.epoch, accepted: false, reason: Some("no".into()) };
    c.handle(CoordinatorEvent::Ack(refusal), Now::at(0.0));
    assert!(!status_of(&c, "d1").acknowledged, "a refusal");
    assert!(status_of(&c, "d1").lease.is_none());
}

#[test]
fn an_accepted_lease_clears_the_alarms_it_covers() {
    let mut c = in_charge();
    c.handle(CoordinatorEvent::Clock { run_time: 0.5 }, Now::at(0.0));
    c.handle(CoordinatorEvent::AgentAlive(id("d1")), Now::at(0.0));
    let lease = leases(&c.handle(announce("d1", 10.0), Now::at(0.0)))[0].clone();
    assert_eq!(c.status().alarms.len(), 4, "nothing is held yet: every side is alarmed");
    let actions = c.handle(ack(&lease), Now::at(0.0));
    let published = alarms(&actions).expect("the alarms changed");
    assert_eq!(published.alarms.len(), 3, "the bottom side is held now");
    assert!(
        published.alarms.iter().all(|a| a.side != 0 && a.since == Some(0.0)),
        "alarmed since taking charge"
    );
    assert!(status_of(&c, "d1").acknowledged);
}

#[test]
fn an_unchanged_stretch_keeps_its_lease_when_others_join() {
    let mut c = in_charge();
    let first = join(&mut c, "d1", 10.0);
    c.handle(CoordinatorEvent::AgentAlive(id("d2")), Now::at(0.0));
    let actions = c.handle(announce("d2", 10.0), Now::at(0.0));
    assert!(leases(&actions).iter().all(|l| l.defender == id("d2")), "d1's stretch did not change");
    assert_eq!(plans(&actions)[0].epoch, Epoch { term: 1, seq: 2 });
    assert_eq!(status_of(&c, "d1").lease.map(|l| l.epoch), Some(first.epoch));
}

/// Three slow defenders on the bottom side, deployed (poses known), intruder far away.
pub(super) fn deployed_trio() -> (Coordinator, Vec<Lease>) {
    let text = SCENARIO.replace("segment = [[0.0, 0.0], [6.0, 0.0]]\n", "")
        + "\n[[defender]]\nid = \"a\"\nmax_speed = 5.5\nguard = 0.5\nsegment = [[0.0, 0.0], [1.5, 0.0]]\n"
        + "\n[[defender]]\nid = \"b\"\nmax_speed = 5.5\nguard = 0.5\nsegment = [[1.5, 0.0], [2.5, 0.0]]\n"
        + "\n[[defender]]\nid = \"c\"\nmax_speed = 5.5\nguard = 0.5\nsegment = [[2.5, 0.0], [4.0, 0.0]]\n";
    let mut c = Coordinator::new(Scenario::parse(&text, "test").unwrap());
    c.handle(CoordinatorEvent::TakeCharge, Now::at(0.0));
    let held: Vec<Lease> = [("a", 0.75), ("b", 2.0), ("c", 3.25)]
        .iter()
        .map(|(name, x)| {
            let lease = join(&mut c, name, 5.5);
            c.handle(CoordinatorEvent::Pose { defender: id(name), position: [*x, 0.0] }, Now::at(0.0));
            lease
        })
        .collect();
    (c, held)
}

/// `name`'s token vanishes and stays away for the grace, at run time `run_time`: what the
/// coordinator then publishes.
pub(super) fn lose(c: &mut Coordinator, name: &str, run_time: f64) -> Vec<CoordinatorAction> {
    c.handle(CoordinatorEvent::AgentVanished(id(name)), Now::at(100.0));
    c.handle(CoordinatorEvent::Clock { run_time }, Now::at(100.0 + GONE_GRACE))
}

#[test]
fn a_lost_defender_is_taken_over_by_its_neighbours_as_far_as_they_can() {
    let (mut c, _) = deployed_trio();
    c.handle(CoordinatorEvent::Clock { run_time: 3.0 }, Now::at(0.0));
    let actions = lose(&mut c, "b", 3.0);
    let issued = leases(&actions);
    let a = issued.iter().find(|l| l.defender == id("a")).expect("a stretches right");
    let cc = issued.iter().find(|l| l.defender == id("c")).expect("c stretches left");
    let (a_to, c_from) = (a.grant.as_ref().unwrap().to[0], cc.grant.as_ref().unwrap().from[0]);
    assert!(
        (a_to - 2.0).abs() < 1e-12 && c_from == a_to,
        "equal capacities meet in the middle of b's stretch: {a_to} {c_from}"
    );
    assert_eq!(a.epoch, Epoch { term: 1, seq: 4 }, "three joins, one loss");
    // Until they accept, b's old stretch is alarmed (nobody holds it), since the loss.
    let alarm = c.status().alarms.into_iter().find(|s| s.side == 0).expect("b's stretch is alarmed");
    assert_eq!((alarm.from[0], alarm.to[0], alarm.since), (1.5, 2.5, Some(3.0)));
    c.handle(ack(a), Now::at(0.0));
    let actions = c.handle(ack(cc), Now::at(0.0));
    let cleared = alarms(&actions).expect("the alarms changed");
    assert!(
        cleared.alarms.iter().all(|s| s.side != 0 || s.from[0] >= 4.0),
        "side 0 is covered up to c's end"
    );
}

#[test]
fn a_switch_waits_until_it_is_safe_and_is_reported_pending() {
    let (mut c, _) = deployed_trio();
    // The intruder sits at a's new right end: a at x = 0 cannot be inside its stretched set.
    c.handle(CoordinatorEvent::Pose { defender: id("a"), position: [0.0, 0.0] }, Now::at(0.0));
    c.handle(intruder_at([1.95, 0.05]), Now::at(0.0));
    let actions = lose(&mut c, "b", 0.0);
    assert!(leases(&actions).iter().all(|l| l.defender != id("a")), "a's switch is not safe yet");
    assert!(c.status().pending.iter().any(|p| p.defender == id("a")));
    assert!(leases(&c.handle(CoordinatorEvent::Clock { run_time: 1.0 }, Now::at(0.0)))
        .iter()
        .all(|l| l.defender != id("a")));
    // The intruder moves away: the switch goes out at once.
    let actions = c.handle(intruder_at([3.0, 20.0]), Now::at(0.0));
    assert!(leases(&actions).iter().any(|l| l.defender == id("a")), "safe now: issued");
}

#[test]
fn a_spare_that_joins_covers_an_alarmed_stretch() {
    let (mut c, _) = deployed_trio();
    for lease in leases(&lose(&mut c, "b", 0.0)) {
        c.handle(ack(&lease), Now::at(0.0));
    }
    let before = c.status().alarms.len();
    let spare = join(&mut c, "spare", 10.0);
    let grant = spare.grant.expect("the spare is given a stretch");
    assert!(c.status().alarms.len() < before, "an alarm the spare covers cleared: {:?}", grant);
}

#[test]
fn a_leaving_announcement_is_a_departure() {
    let mut c = in_charge();
    join(&mut c, "d1", 10.0);
    let leaving = Announce {
        defender: id("d1"),
        max_speed: 10.0,
        guard: 0.5,
        leaving: true,
        max_accel: None,
        position_error: 0.0,
    };
    let actions = c.handle(CoordinatorEvent::Announce(leaving), Now::at(0.0));
    assert!(plans(&actions)[0].assignments.is_empty());
    assert!(c.status().defenders.is_empty());
    assert_eq!(alarms(&actions).map(|a| a.alarms.len()), Some(4), "nobody covers the square any more");
}

/// What agent `name` (v_D 5.5, s 0.5) answers when asked, holding `lease`.
fn holding(name: &str, lease: &Lease) -> AgentState {
    holding_at(name, 5.5, lease)
}

/// What agent `name` of top speed `v_d` says when it holds `lease`.
pub(super) fn holding_at(name: &str, v_d: f64, lease: &Lease) -> AgentState {
    AgentState {
        defender: id(name),
        max_speed: v_d,
        guard: 0.5,
        lease: Some(lease.clone()),
        degraded: false,
        h: None,
        sample_age_p50: 0.0,
        sample_age_max: 0.0,
        dropped: 0,
        budget_exceeded: false,
        over_budget_samples: 0,
        max_accel: None,
        position_error: 0.0,
        raised: Vec::new(),
    }
}

#[test]
fn a_new_coordinator_learns_the_leases_takes_a_higher_term_and_changes_nothing() {
    let (old, held) = deployed_trio();
    let mut c = Coordinator::new(old.scenario.clone());
    for (lease, name) in held.iter().zip(["a", "b", "c"]) {
        c.handle(CoordinatorEvent::AgentAlive(id(name)), Now::at(0.0));
        let state = holding(name, lease);
        assert!(
            c.handle(CoordinatorEvent::AgentState(Box::new(state)), Now::at(0.0)).is_empty(),
            "not in charge yet"
        );
    }
    let actions = c.handle(CoordinatorEvent::TakeCharge, Now::at(0.0));
    assert!(leases(&actions).is_empty(), "nothing changed: no lease is issued");
    assert_eq!(c.epoch().term, 2, "a term above the leases' term 1");
    assert!(c.status().defenders.iter().all(|d| d.acknowledged));
}

#[test]
fn a_coordinator_that_learnt_nothing_in_time_takes_a_term_above_the_leases_it_learns_later() {
    let (old, held) = deployed_trio();
    let mut c = Coordinator::new(old.scenario.clone());
    // The learning window closed before any agent answered: in charge at term 1, the term of
    // the leases the agents hold.
    c.handle(CoordinatorEvent::TakeCharge, Now::at(0.0));
    assert_eq!(c.epoch().term, 1);
    let mut issued = Vec::new();
    for (lease, name) in held.iter().zip(["a", "b", "c"]) {
        c.handle(CoordinatorEvent::AgentAlive(id(name)), Now::at(0.0));
        let state = holding(name, lease);
        issued.extend(leases(&c.handle(CoordinatorEvent::AgentState(Box::new(state)), Now::at(0.0))));
    }
    assert_eq!(c.epoch().term, 2, "a term above the learnt leases' term 1");
    assert!(
        issued.iter().all(|l| l.epoch.term == 2 && held.iter().all(|h| l.epoch > h.epoch)),
        "every lease issued is newer than every lease held: {issued:?}"
    );
}

#[test]
fn status_shows_the_roster_and_the_uncovered_stretches() {
    let mut c = in_charge();
    join(&mut c, "d1", 10.0);
    let status = c.status();
    assert_eq!((status.term, status.seq), (1, 1));
    assert_eq!(status.defenders.len(), 1);
    assert!(status.defenders[0].alive);
    assert_eq!(status.uncovered.len(), 3, "one defender holds only the bottom side");
    assert_eq!(status.alarms.len(), 3);
}

#[test]
fn a_vanished_token_alarms_the_stretch_at_once_and_a_returning_one_changes_nothing() {
    let (mut c, _) = deployed_trio();
    let b_alarmed =
        |c: &Coordinator| c.status().alarms.iter().any(|s| s.side == 0 && s.from[0] < 2.5 && s.to[0] > 1.5);
    assert!(!b_alarmed(&c), "b holds its stretch: {:?}", c.status().alarms);
    let b_lease = status_of(&c, "b").lease;
    c.handle(CoordinatorEvent::Clock { run_time: 2.0 }, Now::at(0.0));
    let actions = c.handle(CoordinatorEvent::AgentVanished(id("b")), Now::at(0.0));
    assert!(leases(&actions).is_empty(), "no re-plan before the loss is decided");
    let alarm = alarms(&actions).and_then(|a| a.alarms.iter().find(|s| s.side == 0)).expect("b's stretch");
    assert_eq!((alarm.from[0], alarm.to[0], alarm.since), (1.5, 2.5, Some(2.0)));
    assert!(!status_of(&c, "b").alive, "its token is not present");
    // The token comes back (a flap): the alarm clears, and no lease or plan changes.
    let actions = c.handle(CoordinatorEvent::AgentAlive(id("b")), Now::at(0.0));
    assert!(leases(&actions).is_empty() && plans(&actions).is_empty(), "{actions:?}");
    assert!(alarms(&actions).is_some() && !b_alarmed(&c), "{:?}", c.status().alarms);
    assert_eq!(status_of(&c, "b").lease, b_lease);
    assert!(status_of(&c, "b").alive);
}

#[test]
fn a_vanished_defender_that_stays_away_for_the_grace_is_replanned_as_lost() {
    let (mut c, _) = deployed_trio();
    c.handle(CoordinatorEvent::AgentVanished(id("b")), Now::at(10.0));
    let within = c.handle(CoordinatorEvent::Clock { run_time: 1.0 }, Now::at(10.0 + 0.9 * GONE_GRACE));
    assert!(leases(&within).is_empty(), "within the grace b keeps its place in the plan");
    assert!(status_of(&c, "b").lease.is_some());
    let issued = leases(&c.handle(CoordinatorEvent::Clock { run_time: 1.1 }, Now::at(10.0 + GONE_GRACE)));
    assert!(issued.iter().any(|l| l.defender == id("a")) && issued.iter().any(|l| l.defender == id("c")));
    assert!(c.status().defenders.iter().all(|d| d.defender != id("b")), "b has left the roster");
}

#[test]
fn a_token_that_was_never_seen_here_and_vanishes_is_forgotten_at_once() {
    let mut c = in_charge();
    c.handle(announce("d9", 5.5), Now::at(0.0));
    assert_eq!(c.status().defenders.len(), 1, "announced, its token not seen yet");
    c.handle(CoordinatorEvent::AgentVanished(id("d9")), Now::at(0.0));
    assert!(c.status().defenders.is_empty());
}

#[test]
fn the_lease_carries_the_plans_budget() {
    let load = |text: &str| Scenario::parse(text, "scenario").expect("a valid scenario");
    let robust = load(include_str!("../../scenarios/paper-robust.toml"));
    let plan = planner::plan::plan(&robust).expect("the robust paper plan");
    let d1 = plan.assignments.iter().find(|a| a.defender == "d1").expect("d1 is assigned");
    let grant = grant_of(d1, IntruderId::first());
    assert_eq!((grant.period, grant.latency_budget), (Some(0.001), Some(0.004)));
    assert_eq!(grant.gamma, d1.law.gamma());
    assert_eq!(grant.validate(), Ok(()));
    let nominal =
        planner::plan::plan(&load(include_str!("../../scenarios/paper.toml"))).expect("the paper plan");
    let d1 = nominal.assignments.iter().find(|a| a.defender == "d1").expect("d1 is assigned");
    assert_eq!(
        (grant_of(d1, IntruderId::first()).period, grant_of(d1, IntruderId::first()).latency_budget),
        (None, None)
    );
}

fn late(name: &str, late: bool, since: f64) -> CoordinatorEvent {
    CoordinatorEvent::Lateness(Lateness {
        defender: id(name),
        time: since,
        late,
        since,
        age: Some(0.034),
        held: Some(0.004),
        tolerance: Tolerance { age: 0.0, hold: 0.0058 },
    })
}

#[test]
fn a_late_defender_has_its_stretch_alarmed_as_late_at_once_until_its_driver_says_it_is_fresh() {
    let (mut c, held) = deployed_trio();
    let b = held.iter().find(|l| l.defender == id("b")).and_then(|l| l.grant.clone()).expect("b's grant");
    let raised = c.handle(late("b", true, 1.5), Now::at(0.0));
    let published = alarms(&raised).expect("the alarms changed at once");
    let alarm = published.alarms.iter().find(|a| a.reason == AlarmReason::Late).expect("a late alarm");
    assert_eq!((alarm.side, alarm.from, alarm.to), (b.side, b.from, b.to), "on b's stretch");
    assert_eq!((alarm.since, alarm.defender.clone()), (Some(1.5), Some(id("b"))), "since the driver saw it");
    assert_eq!(status_of(&c, "b").late, Some(true));
    assert!(c.status().alarms.iter().any(|a| a.reason == AlarmReason::Late));
    assert!(leases(&raised).is_empty(), "lateness changes no lease");
    let cleared = c.handle(late("b", false, 2.0), Now::at(0.0));
    assert!(alarms(&cleared).expect("changed").alarms.iter().all(|a| a.reason != AlarmReason::Late));
    assert_eq!(status_of(&c, "b").late, Some(false));
}

#[test]
fn a_vanished_late_defender_is_alarmed_once_as_unguarded() {
    let (mut c, _) = deployed_trio();
    c.handle(late("b", true, 1.0), Now::at(0.0));
    c.handle(CoordinatorEvent::AgentVanished(id("b")), Now::at(0.0));
    let reasons: Vec<AlarmReason> = c.status().alarms.iter().map(|a| a.reason).collect();
    assert!(
        reasons.contains(&AlarmReason::Unguarded) && !reasons.contains(&AlarmReason::Late),
        "{reasons:?}"
    );
}

#[test]
fn the_alarms_in_force_are_published_again_every_second() {
    let (mut c, _) = deployed_trio();
    c.handle(late("b", true, 1.0), Now::at(10.0));
    let within = c.handle(intruder_at([3.0, 20.0]), Now::at(10.0 + 0.5 * ALARMS_AGAIN_AFTER));
    assert!(alarms(&within).is_none(), "nothing changed, and not a second yet");
    let again = c.handle(intruder_at([3.0, 20.0]), Now::at(10.0 + ALARMS_AGAIN_AFTER));
    assert_eq!(alarms(&again).expect("published again").alarms, c.status().alarms);
}

#[test]
fn a_lateness_report_no_driver_repeats_is_forgotten() {
    let (mut c, _) = deployed_trio();
    c.handle(late("b", true, 1.0), Now::at(10.0));
    assert_eq!(status_of(&c, "b").late, Some(true));
    let still = c.handle(CoordinatorEvent::Clock { run_time: 2.0 }, Now::at(10.0 + 0.9 * LATENESS_EXPIRES));
    assert!(alarms(&still).is_none_or(|a| a.alarms.iter().any(|x| x.reason == AlarmReason::Late)));
    let forgotten = c.handle(CoordinatorEvent::Clock { run_time: 3.0 }, Now::at(10.0 + LATENESS_EXPIRES));
    let published = alarms(&forgotten).expect("the late alarm went");
    assert!(published.alarms.iter().all(|a| a.reason != AlarmReason::Late));
    assert_eq!(status_of(&c, "b").late, None);
}
