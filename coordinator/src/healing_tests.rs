//! Healing: after a loss and a return the fleet goes back to the plan of a fresh start, growing
//! stretches before shrinking any; a re-plan stretches a neighbour only as far as its loop
//! tolerates, and alarms the rest `unfit`.

use super::tests::{ack, announce, deployed_trio, holding_at, id, leases, lose};
use super::*;
use protocol::messages::{AlarmReason, Tolerance};

fn stretch(lease: &Lease) -> (f64, f64) {
    let grant = lease.grant.as_ref().expect("a stretch");
    (grant.from[0], grant.to[0])
}

fn held_stretch(c: &Coordinator, name: &str) -> (f64, f64) {
    let lease = c.leases().into_iter().find(|l| l.defender == id(name)).expect("a lease in force");
    stretch(&lease)
}

fn accept_all(c: &mut Coordinator, issued: &[Lease]) -> Vec<Lease> {
    issued.iter().flat_map(|l| leases(&c.handle(ack(l), Now::at(0.0)))).collect()
}

#[test]
fn a_defender_that_comes_back_heals_the_fleet_to_the_plan_of_a_fresh_start() {
    let (mut c, first) = deployed_trio();
    let stretched = leases(&lose(&mut c, "b", 1.0));
    assert!(accept_all(&mut c, &stretched).is_empty());
    assert_eq!((held_stretch(&c, "a").1, held_stretch(&c, "c").0), (2.0, 2.0), "a and c took b's over");

    // b comes back where it stood: the re-plan is the fresh start's, and only b's lease goes
    // out first: a and c give up nothing before b holds it.
    c.handle(CoordinatorEvent::AgentAlive(id("b")), Now::at(200.0));
    c.handle(CoordinatorEvent::Pose { defender: id("b"), position: [2.0, 0.0] }, Now::at(200.0));
    let issued = leases(&c.handle(announce("b", 5.5), Now::at(200.0)));
    let to: Vec<&DefenderId> = issued.iter().map(|l| &l.defender).collect();
    assert_eq!(to, [&id("b")], "the returning defender first: {issued:?}");
    assert_eq!(stretch(&issued[0]), (1.5, 2.5), "its stretch of the fresh start");
    assert!(c.status().pending.iter().any(|p| p.defender == id("a")), "a waits to shrink");

    // Once b holds it, a and c shrink back, and nothing was unheld on the way.
    let shrinks = accept_all(&mut c, &issued);
    assert!(c.status().alarms.iter().all(|a| a.side != 0 || a.from[0] >= 4.0), "side 0 held throughout");
    assert_eq!(shrinks.len(), 2, "a and c: {shrinks:?}");
    accept_all(&mut c, &shrinks);
    for (lease, original) in ["a", "b", "c"].iter().map(|n| held_stretch(&c, n)).zip(&first) {
        assert_eq!(lease, stretch(original), "back on the first plan");
    }
    assert!(c.status().pending.is_empty());
}

/// `name`'s driver reports a command held `held` s, on time.
fn holding_for(name: &str, held: f64) -> CoordinatorEvent {
    CoordinatorEvent::Lateness(Lateness {
        defender: id(name),
        time: 0.5,
        late: false,
        since: 0.0,
        age: Some(0.0),
        held: Some(held),
        tolerance: Tolerance { age: 0.0, hold: 29e-3 },
    })
}

#[test]
fn a_neighbour_whose_loop_would_be_late_on_the_longer_stretch_leaves_it_alarmed_unfit() {
    let (mut c, _) = deployed_trio();
    // a and c execute commands held 15 ms, so their leases must tolerate 18.75 ms: the paper's
    // law does up to about 1.8 m (1/γ(63) falls with the length), short of where they would
    // meet over b's stretch (2 m each).
    for name in ["a", "c"] {
        c.handle(holding_for(name, 15e-3), Now::at(99.0));
    }
    let issued = leases(&lose(&mut c, "b", 1.0));
    accept_all(&mut c, &issued);
    let for_need =
        |name: &str| c.plan().and_then(|p| p.assignments.iter().find(|a| a.defender == name).cloned());
    for name in ["a", "c"] {
        let granted = for_need(name).expect("still planned");
        assert!(
            granted.tolerance().admits(0.0, fit::NEED_MARGIN * 15e-3),
            "{name}: {:?} {}",
            granted.tolerance(),
            granted.law.length()
        );
        assert!(granted.law.length() > 1.6, "{name} stretched as far as it could: {}", granted.law.length());
    }
    let unfit: Vec<_> = c.status().alarms.into_iter().filter(|a| a.reason == AlarmReason::Unfit).collect();
    let [alarm] = &unfit[..] else { panic!("one unfit alarm: {unfit:?}") };
    assert!(alarm.side == 0 && alarm.from[0] > 1.5 && alarm.to[0] < 2.5, "inside b's old stretch: {alarm:?}");
    assert!(
        c.status()
            .alarms
            .iter()
            .all(|a| a.reason != AlarmReason::Unguarded || a.side != 0 || a.from[0] >= 4.0),
        "none of b's stretch is merely unguarded"
    );
}

#[test]
fn an_unfit_alarm_clears_once_the_loops_allow_the_stretch() {
    let (mut c, _) = deployed_trio();
    for name in ["a", "c"] {
        c.handle(holding_for(name, 15e-3), Now::at(99.0));
    }
    let issued = leases(&lose(&mut c, "b", 1.0));
    accept_all(&mut c, &issued);
    assert!(c.status().alarms.iter().any(|a| a.reason == AlarmReason::Unfit));
    // Their loops speed up: once the slow measures leave the window, they stretch over the rest.
    let mut issued = Vec::new();
    for name in ["a", "c"] {
        issued.extend(leases(&c.handle(holding_for(name, 1e-3), Now::at(99.0 + fit::NEED_WINDOW + 1.0))));
    }
    assert_eq!(issued.len(), 2, "a and c stretch further: {issued:?}");
    accept_all(&mut c, &issued);
    let alarms = c.status().alarms;
    assert!(alarms.iter().all(|a| a.side != 0 || a.from[0] >= 4.0), "b's stretch is held again: {alarms:?}");
}

#[test]
fn a_defender_lost_for_good_keeps_the_fleet_stretched_when_another_comes_back() {
    let (mut c, _) = deployed_trio();
    let stretched = leases(&lose(&mut c, "b", 1.0));
    accept_all(&mut c, &stretched);
    let held_by_c = c.leases().into_iter().find(|l| l.defender == id("c")).expect("c holds a lease");
    // c is lost for a moment and comes back telling the lease it holds (no target yet here):
    // a fresh start would leave b's stretch open, so the fleet stays on the stretched plan.
    let again = leases(&lose(&mut c, "c", 2.0));
    accept_all(&mut c, &again);
    c.handle(CoordinatorEvent::AgentAlive(id("c")), Now::at(300.0));
    c.handle(CoordinatorEvent::Pose { defender: id("c"), position: [3.0, 0.0] }, Now::at(300.0));
    let back = CoordinatorEvent::AgentState(Box::new(holding_at("c", 5.5, &held_by_c)));
    let issued = leases(&c.handle(back, Now::at(300.0)));
    accept_all(&mut c, &issued);
    let pending = c.status().pending;
    assert!(
        pending.iter().all(|p| p.defender != id("a")),
        "a is not asked to give b's half back: {pending:?}"
    );
    assert!(held_stretch(&c, "a").1 >= 2.0, "a keeps b's half: {:?}", held_stretch(&c, "a"));
}

#[test]
fn a_fleet_that_lost_three_stays_stretched_when_one_comes_back_before_its_pose() {
    // The router-mesh failover: d3, d6 and d9 lost at once; d9 comes back (it tells its lease
    // before a pose arrives). A fresh start would reopen d3's and d6's stretches in full.
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper.toml")).unwrap();
    let mut c = Coordinator::new(planner::Scenario::parse(&text, "paper").unwrap());
    c.handle(CoordinatorEvent::TakeCharge, Now::at(0.0));
    let specs = [
        ("d1", 8.5, 0.5),
        ("d2", 7.0, 0.5),
        ("d3", 7.0, 0.5),
        ("d4", 5.5, 0.5),
        ("d5", 5.5, 0.5),
        ("d6", 5.5, 0.5),
        ("d7", 5.5, 1.5),
        ("d8", 5.5, 1.0),
        ("d9", 5.5, 0.5),
    ];
    let mut held = std::collections::BTreeMap::new();
    for (name, v, s) in specs {
        c.handle(CoordinatorEvent::AgentAlive(id(name)), Now::at(0.0));
        let a = CoordinatorEvent::Announce(Announce {
            defender: id(name),
            max_speed: v,
            guard: s,
            leaving: false,
            max_accel: None,
            position_error: 0.0,
        });
        for l in leases(&c.handle(a, Now::at(0.0))) {
            c.handle(ack(&l), Now::at(0.0));
            held.insert(l.defender.to_string(), l);
        }
    }
    for (name, l) in &held {
        let g = l.grant.as_ref().unwrap();
        let p = [(g.from[0] + g.to[0]) / 2.0, (g.from[1] + g.to[1]) / 2.0];
        c.handle(CoordinatorEvent::Pose { defender: id(name), position: p }, Now::at(0.0));
    }
    for name in ["d3", "d6", "d9"] {
        c.handle(CoordinatorEvent::AgentVanished(id(name)), Now::at(100.0));
    }
    let issued = leases(&c.handle(CoordinatorEvent::Tick, Now::at(100.0 + GONE_GRACE)));
    accept_all(&mut c, &issued);
    let d9 = held["d9"].clone();
    c.handle(CoordinatorEvent::AgentAlive(id("d9")), Now::at(200.0));
    let st = AgentState { defender: id("d9"), max_speed: 5.5, guard: 0.5, ..holding_at("d9", 5.5, &d9) };
    let issued = leases(&c.handle(CoordinatorEvent::AgentState(Box::new(st)), Now::at(200.0)));
    accept_all(&mut c, &issued);
    let pending = c.status().pending;
    assert!(pending.is_empty(), "nobody is asked to give back what the lost held: {pending:?}");
    assert!(held_stretch(&c, "d2").1 > 0.29, "d2 keeps d3's end: {:?}", held_stretch(&c, "d2"));
}
