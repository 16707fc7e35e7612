//! The coordinator with a plan of two layers: which intruder each layer follows, the switch of
//! a layer to a new track only once it is safe, and the alarms of tracks without a layer.

use super::tests::{ack, alarms, announce, holding_at, id, leases, plans};
use super::*;
use protocol::messages::AlarmReason;

/// A 6 x 6 square guarded twice: layer 0 (a0..a3) and layer 1 (b0..b3), one defender as fast
/// as the intruders on each side of each layer. i1 starts far above, i2 far below.
fn two_layer_scenario() -> Scenario {
    let sides = [
        [[0.0, 0.0], [6.0, 0.0]],
        [[6.0, 0.0], [6.0, 6.0]],
        [[6.0, 6.0], [0.0, 6.0]],
        [[0.0, 6.0], [0.0, 0.0]],
    ];
    let mut text = String::from(
        "[intruder]\nmax_speed = 10.0\nepsilon = 0.001\nsimultaneous = 2\n\n\
         [intruder.motion]\nkind = \"still\"\nposition = [3.0, 30.0]\n\n\
         [[intruder.extra]]\nid = \"i2\"\n\n[intruder.extra.motion]\nkind = \"still\"\nposition = [3.0, -24.0]\n\n\
         [perimeter]\nvertices = [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0]]\n",
    );
    for layer in 0..2 {
        for (k, [from, to]) in sides.iter().enumerate() {
            let name = format!("{}{k}", ["a", "b"][layer]);
            text += &format!(
                "\n[[defender]]\nid = \"{name}\"\nmax_speed = 10.0\nguard = 0.5\n\
                 segment = [{from:?}, {to:?}]\nlayer = {layer}\n"
            );
        }
    }
    Scenario::parse(&text, "two layers").expect("a valid scenario")
}

fn names() -> Vec<String> {
    ["a", "b"].iter().flat_map(|l| (0..4).map(move |k| format!("{l}{k}"))).collect()
}

fn intruder(name: &str, position: [f64; 2]) -> CoordinatorEvent {
    CoordinatorEvent::Intruder { intruder: IntruderId::new(name).expect("a valid id"), position }
}

fn reasons_for(actions: &[CoordinatorAction], intruder: &str) -> Vec<(u32, AlarmReason)> {
    reasons_in(&alarms(actions).map(|a| a.alarms.clone()).unwrap_or_default(), intruder)
}

/// `(side, reason)` of each of `alarms` about `intruder`.
fn reasons_in(alarms: &[protocol::messages::Alarm], intruder: &str) -> Vec<(u32, AlarmReason)> {
    alarms
        .iter()
        .filter(|a| a.intruder.as_ref().is_some_and(|i| i.as_str() == intruder))
        .map(|a| (a.side, a.reason))
        .collect()
}

/// The fleet of [`two_layer_scenario`] in charge, every lease accepted, every defender deployed
/// at its planned position, both tracks seen at their starts; and the leases.
fn guarded_twice() -> (Coordinator, Vec<Lease>) {
    let mut c = Coordinator::new(two_layer_scenario());
    for name in names() {
        c.handle(CoordinatorEvent::AgentAlive(id(&name)), Now::at(0.0));
        c.handle(announce(&name, 10.0), Now::at(0.0));
    }
    let issued = leases(&c.handle(CoordinatorEvent::TakeCharge, Now::at(0.0)));
    assert_eq!(issued.len(), 8, "one lease each");
    for lease in &issued {
        c.handle(ack(lease), Now::at(0.0));
        let at = lease.grant.as_ref().and_then(|g| g.position).expect("a planned position");
        c.handle(CoordinatorEvent::Pose { defender: lease.defender.clone(), position: at }, Now::at(0.0));
    }
    c.handle(intruder("i1", [3.0, 30.0]), Now::at(0.0));
    c.handle(intruder("i2", [3.0, -24.0]), Now::at(0.0));
    (c, issued)
}

#[test]
fn each_layer_follows_the_scenarios_intruder_of_its_rank_and_says_so() {
    let mut c = Coordinator::new(two_layer_scenario());
    for name in names() {
        c.handle(CoordinatorEvent::AgentAlive(id(&name)), Now::at(0.0));
        c.handle(announce(&name, 10.0), Now::at(0.0));
    }
    let actions = c.handle(CoordinatorEvent::TakeCharge, Now::at(0.0));
    for lease in leases(&actions) {
        let grant = lease.grant.expect("a stretch");
        let layer = usize::from(lease.defender.as_str().starts_with('b'));
        assert_eq!(
            (grant.layer, grant.intruder.as_str()),
            (layer as u32, ["i1", "i2"][layer]),
            "{}",
            lease.defender
        );
    }
    let plan = plans(&actions)[0];
    let following: Vec<(u32, &str)> = plan.layers.iter().map(|l| (l.layer, l.intruder.as_str())).collect();
    assert_eq!(following, [(0, "i1"), (1, "i2")]);
    assert!(plan.assignments.iter().all(|a| a.layer == u32::from(a.defender.as_str().starts_with('b'))));
}

#[test]
fn with_every_lease_held_nothing_is_alarmed_and_a_third_track_is_outnumbered_everywhere() {
    let (mut c, _) = guarded_twice();
    assert!(c.status().alarms.is_empty(), "{:?}", c.status().alarms);
    let actions = c.handle(intruder("i3", [3.0, 40.0]), Now::at(0.1));
    assert_eq!(
        reasons_for(&actions, "i3"),
        (0..4).map(|side| (side, AlarmReason::Outnumbered)).collect::<Vec<_>>()
    );
    assert!(reasons_for(&actions, "i1").is_empty() && reasons_for(&actions, "i2").is_empty());
    // i3 falls silent while the others go on: its alarm clears.
    c.handle(intruder("i1", [3.0, 30.0]), Now::at(0.9));
    c.handle(intruder("i2", [3.0, -24.0]), Now::at(0.9));
    let actions = c.handle(CoordinatorEvent::Clock { run_time: 1.2 }, Now::at(0.1 + layers::TRACK_EXPIRES));
    assert_eq!(alarms(&actions).map(|a| a.alarms.len()), Some(0), "i3's track vanished");
}

#[test]
fn a_lost_defender_alarms_its_stretch_against_its_layers_intruder_only() {
    let (mut c, _) = guarded_twice();
    let actions = c.handle(CoordinatorEvent::AgentVanished(id("b2")), Now::at(0.1));
    assert_eq!(reasons_for(&actions, "i2"), [(2, AlarmReason::Unguarded)]);
    assert!(reasons_for(&actions, "i1").is_empty(), "layer 0 still guards side 2 against i1");
}

#[test]
fn a_layer_switches_to_a_new_track_only_once_every_defender_of_it_is_safe() {
    let (mut c, held) = guarded_twice();
    // i2 falls silent; a new track t7 appears right at b0's side: b0 is outside its safe set.
    c.handle(intruder("i1", [3.0, 30.0]), Now::at(0.9));
    let appeared = 0.1 + layers::TRACK_EXPIRES;
    let actions = c.handle(intruder("t7", [5.9, 0.1]), Now::at(appeared));
    let everywhere = |reason| (0..4).map(|side| (side, reason)).collect::<Vec<_>>();
    assert_eq!(reasons_for(&actions, "t7"), everywhere(AlarmReason::Outnumbered), "until it settles");
    let actions = c.handle(intruder("t7", [5.9, 0.1]), Now::at(appeared + layers::TRACK_SETTLES));
    assert!(leases(&actions).is_empty(), "not safe yet: no lease names t7");
    assert_eq!(
        reasons_for(&actions, "t7"),
        (0..4).map(|side| (side, AlarmReason::Switching)).collect::<Vec<_>>()
    );
    assert!(c.status().alarms.iter().all(|a| a.reason != AlarmReason::Outnumbered), "t7 has a layer to come");
    // t7 moves off: every defender of layer 1 is safe against it, and the layer switches.
    let epoch = c.epoch();
    let actions = c.handle(intruder("t7", [3.0, -30.0]), Now::at(1.2));
    let switched = leases(&actions);
    let mut who: Vec<&str> = switched.iter().map(|l| l.defender.as_str()).collect();
    who.sort_unstable();
    assert_eq!(who, ["b0", "b1", "b2", "b3"], "the whole layer, and only it");
    assert!(switched
        .iter()
        .all(|l| l.epoch > epoch && l.grant.as_ref().is_some_and(|g| g.intruder.as_str() == "t7")));
    let plan = plans(&actions)[0];
    assert_eq!(plan.layers[1].intruder.as_str(), "t7");
    assert_eq!(plan.epoch, switched[0].epoch, "announced with the leases' epoch");
    // Until they accept, the layer still holds i2's leases: t7 is unguarded everywhere.
    assert!(c.status().alarms.iter().any(
        |a| a.intruder.as_ref().is_some_and(|i| i.as_str() == "t7") && a.reason == AlarmReason::Unguarded
    ));
    let mut last = Vec::new();
    for lease in &switched {
        last = c.handle(ack(lease), Now::at(1.3));
    }
    assert_eq!(alarms(&last).map(|a| a.alarms.len()), Some(0), "t7 is guarded by layer 1");
    // Layer 0 kept its leases.
    assert!(held.iter().filter(|l| l.defender.as_str().starts_with('a')).all(|l| {
        c.status()
            .defenders
            .iter()
            .any(|d| d.defender == l.defender && d.lease.as_ref().map(|s| s.epoch) == Some(l.epoch))
    }));
}

#[test]
fn a_new_coordinator_keeps_a_layer_switched_under_its_predecessor() {
    let (mut c, issued) = guarded_twice();
    c.handle(intruder("i1", [3.0, 30.0]), Now::at(0.9));
    c.handle(intruder("t7", [3.0, -30.0]), Now::at(1.1));
    let switched = leases(&c.handle(intruder("t7", [3.0, -30.0]), Now::at(1.2)));
    assert_eq!(switched.len(), 4, "layer 1 switched to t7");
    for lease in &switched {
        c.handle(ack(lease), Now::at(1.3));
    }
    let in_force: Vec<&Lease> =
        issued.iter().filter(|l| l.defender.as_str().starts_with('a')).chain(&switched).collect();
    let mut next = Coordinator::new(two_layer_scenario());
    for lease in in_force {
        next.handle(CoordinatorEvent::AgentAlive(lease.defender.clone()), Now::at(2.0));
        let state = holding_at(lease.defender.as_str(), 10.0, lease);
        next.handle(CoordinatorEvent::AgentState(Box::new(state)), Now::at(2.0));
    }
    next.handle(intruder("i1", [3.0, 30.0]), Now::at(2.0));
    next.handle(intruder("t7", [3.0, -30.0]), Now::at(2.0));
    let actions = next.handle(CoordinatorEvent::TakeCharge, Now::at(2.0));
    assert!(leases(&actions).is_empty(), "nothing is switched back: {:?}", leases(&actions));
    let plan = plans(&actions)[0];
    assert_eq!(plan.layers[1].intruder.as_str(), "t7", "learnt from the leases in force");
    // Both layers guard their tracks. The scenario's i2, which this coordinator has never seen
    // leave, has no layer now: were it to come back, it would cross unguarded, so it is alarmed.
    let everywhere: Vec<(u32, AlarmReason)> = (0..4).map(|side| (side, AlarmReason::Outnumbered)).collect();
    assert_eq!(reasons_in(&next.status().alarms, "i2"), everywhere);
    assert_eq!(next.status().alarms.len(), 4, "{:?}", next.status().alarms);
}

/// The square guarded once by a0..a3 (layer 0) and, with `partial_layer = true`, on side 0
/// only by b0 (the partial layer 1), with `spare` more defenders the planner places; `extra`
/// second intruders (i2, far below).
fn partial_scenario(spares: usize, extra: bool) -> Scenario {
    let mut text = String::from(
        "[intruder]\nmax_speed = 10.0\nepsilon = 0.001\npartial_layer = true\n\n\
         [intruder.motion]\nkind = \"still\"\nposition = [3.0, 30.0]\n\n",
    );
    if extra {
        text += "[[intruder.extra]]\nid = \"i2\"\n\n[intruder.extra.motion]\nkind = \"still\"\nposition = [3.0, -24.0]\n\n";
    }
    text += "[perimeter]\nvertices = [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0]]\n";
    let sides = [
        [[0.0, 0.0], [6.0, 0.0]],
        [[6.0, 0.0], [6.0, 6.0]],
        [[6.0, 6.0], [0.0, 6.0]],
        [[0.0, 6.0], [0.0, 0.0]],
    ];
    let placed = sides.iter().enumerate().map(|(k, s)| (format!("a{k}"), s, 0)).chain([(
        "b0".to_string(),
        &sides[0],
        1,
    )]);
    for (name, [from, to], layer) in placed {
        text += &format!(
            "\n[[defender]]\nid = \"{name}\"\nmax_speed = 10.0\nguard = 0.5\nsegment = [{from:?}, {to:?}]\nlayer = {layer}\n"
        );
    }
    for k in 0..spares {
        text += &format!("\n[[defender]]\nid = \"c{k}\"\nmax_speed = 10.0\nguard = 0.5\n");
    }
    Scenario::parse(&text, "a partial layer").expect("a valid scenario")
}

/// Every defender of `scenario` alive, announced, in charge, leased and deployed at its planned
/// position; the leases.
fn deployed(c: &mut Coordinator, names: &[&str]) -> Vec<Lease> {
    for name in names {
        c.handle(CoordinatorEvent::AgentAlive(id(name)), Now::at(0.0));
        c.handle(announce(name, 10.0), Now::at(0.0));
    }
    let issued = leases(&c.handle(CoordinatorEvent::TakeCharge, Now::at(0.0)));
    for lease in &issued {
        c.handle(ack(lease), Now::at(0.0));
        let at = lease.grant.as_ref().and_then(|g| g.position).expect("a planned position");
        c.handle(CoordinatorEvent::Pose { defender: lease.defender.clone(), position: at }, Now::at(0.0));
    }
    issued
}

#[test]
fn a_partial_layer_guards_the_second_intruder_where_it_holds_and_alarms_the_rest() {
    let mut c = Coordinator::new(partial_scenario(1, true));
    let issued = deployed(&mut c, &["a0", "a1", "a2", "a3", "b0", "c0"]);
    let layer_of = |name: &str| {
        let lease = issued.iter().find(|l| l.defender.as_str() == name).expect("a lease");
        let grant = lease.grant.as_ref().expect("a stretch");
        (grant.layer, grant.side, grant.intruder.as_str().to_string())
    };
    assert_eq!(layer_of("a2"), (0, 2, "i1".to_string()));
    assert_eq!(layer_of("b0"), (1, 0, "i2".to_string()), "the partial layer follows the second intruder");
    assert_eq!(
        layer_of("c0"),
        (1, 1, "i2".to_string()),
        "the spare takes the first side the partial layer lacks"
    );
    c.handle(intruder("i1", [3.0, 30.0]), Now::at(0.0));
    c.handle(intruder("i2", [3.0, -24.0]), Now::at(0.0));
    assert_eq!(
        reasons_in(&c.status().alarms, "i2"),
        [(2, AlarmReason::Unguarded), (3, AlarmReason::Unguarded)],
        "i2 is guarded on sides 0 and 1"
    );
    assert!(
        c.status().alarms.iter().all(|a| a.intruder.as_ref().is_some_and(|i| i.as_str() == "i2")),
        "i1 is guarded everywhere"
    );
    let actions = c.handle(intruder("i3", [3.0, 40.0]), Now::at(0.1));
    assert_eq!(
        reasons_for(&actions, "i3"),
        (0..4).map(|side| (side, AlarmReason::Outnumbered)).collect::<Vec<_>>()
    );
}

/// A scenario of one intruder: both layers follow it, and the partial layer is free for the
/// first new track.
#[test]
fn a_partial_layer_that_doubles_the_cover_takes_a_new_track() {
    let mut c = Coordinator::new(partial_scenario(0, false));
    let issued = deployed(&mut c, &["a0", "a1", "a2", "a3", "b0"]);
    assert!(issued.iter().all(|l| l.grant.as_ref().is_some_and(|g| g.intruder.as_str() == "i1")));
    c.handle(intruder("i1", [3.0, 30.0]), Now::at(0.0));
    assert!(c.status().alarms.is_empty(), "{:?}", c.status().alarms);
    c.handle(intruder("t7", [3.0, -30.0]), Now::at(0.1));
    let actions = c.handle(intruder("t7", [3.0, -30.0]), Now::at(0.1 + layers::TRACK_SETTLES));
    let switched = leases(&actions);
    assert_eq!(
        switched.iter().map(|l| l.defender.as_str()).collect::<Vec<_>>(),
        ["b0"],
        "only the partial layer"
    );
    assert!(switched[0].grant.as_ref().is_some_and(|g| g.intruder.as_str() == "t7"));
    for lease in &switched {
        c.handle(ack(lease), Now::at(0.2));
    }
    assert_eq!(
        reasons_in(&c.status().alarms, "t7"),
        (1..4).map(|side| (side, AlarmReason::Unguarded)).collect::<Vec<_>>()
    );
}

/// One layer, and the scenario declares a second intruder: it is alarmed as outnumbered from
/// the moment the coordinator takes charge, before any sample of it, so that it cannot cross
/// unannounced in the time its first sample takes to arrive.
#[test]
fn a_declared_second_intruder_is_outnumbered_before_its_first_sample() {
    let one_layer = Scenario::parse(
        "[intruder]\nmax_speed = 10.0\nepsilon = 0.001\n\n\
         [intruder.motion]\nkind = \"still\"\nposition = [3.0, 30.0]\n\n\
         [[intruder.extra]]\nid = \"i2\"\n\n[intruder.extra.motion]\nkind = \"still\"\nposition = [3.0, -24.0]\n\n\
         [perimeter]\nvertices = [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0]]\n\n\
         [[defender]]\nid = \"a\"\nmax_speed = 10.0\nguard = 0.5\n",
        "one layer, two intruders",
    )
    .expect("a valid scenario");
    let mut c = Coordinator::new(one_layer);
    deployed(&mut c, &["a"]);
    let everywhere: Vec<(u32, AlarmReason)> = (0..4).map(|side| (side, AlarmReason::Outnumbered)).collect();
    assert_eq!(reasons_in(&c.status().alarms, "i2"), everywhere, "no sample of i2 has come yet");
    let named = c.status().alarms.iter().filter(|a| a.intruder.is_some()).count();
    assert_eq!(named, 4, "one layer: the other alarms (one defender's unguarded sides) name no intruder");
}

/// The partial layer follows i2; when i1 vanishes its complete layer switches to i2, which is
/// then guaranteed everywhere, and the partial layer is free for the next track.
#[test]
fn a_track_on_the_partial_layer_moves_up_to_a_freed_complete_layer() {
    let mut c = Coordinator::new(partial_scenario(1, true));
    deployed(&mut c, &["a0", "a1", "a2", "a3", "b0", "c0"]);
    c.handle(intruder("i1", [3.0, 30.0]), Now::at(0.0));
    c.handle(intruder("i2", [3.0, -24.0]), Now::at(0.0));
    c.handle(intruder("i2", [3.0, -24.0]), Now::at(0.9));
    let actions = c.handle(intruder("i2", [3.0, -24.0]), Now::at(0.1 + layers::TRACK_EXPIRES));
    let switched = leases(&actions);
    assert_eq!(
        names_of(&switched),
        ["a0", "a1", "a2", "a3"],
        "layer 0, safe against i2 far below, switches at once"
    );
    assert!(switched.iter().all(|l| l.grant.as_ref().is_some_and(|g| g.intruder.as_str() == "i2")));
    let during = reasons_in(&c.status().alarms, "i2");
    assert!(during.iter().all(|(_, r)| *r == AlarmReason::Unguarded), "no switching alarm: {during:?}");
    for lease in &switched {
        c.handle(ack(lease), Now::at(1.2));
    }
    assert!(reasons_in(&c.status().alarms, "i2").is_empty(), "{:?}", c.status().alarms);
    c.handle(intruder("t7", [3.0, 40.0]), Now::at(1.3));
    let actions = c.handle(intruder("t7", [3.0, 40.0]), Now::at(1.3 + layers::TRACK_SETTLES));
    assert_eq!(names_of(&leases(&actions)), ["b0", "c0"], "the partial layer takes the new track");
}

/// The defenders the leases go to, sorted.
fn names_of(leases: &[Lease]) -> Vec<String> {
    let mut names: Vec<String> = leases.iter().map(|l| l.defender.to_string()).collect();
    names.sort_unstable();
    names
}
