//! The fold, message by message, without a network.

use protocol::messages::{
    Alarm, AlarmReason, Alarms, Command, DefenderStatus, Epoch, Grant, Lateness, Lease, LeaseAck,
    LeaseSummary, PlanAnnouncement, PlannedStretch, Pose, SimClock, StatusReport, StretchMsg, Tolerance,
    World,
};
use protocol::IntruderId;

use super::*;

fn heard(msg: Msg) -> ViewEvent {
    ViewEvent::Heard(Box::new(msg))
}

fn id(name: &str) -> DefenderId {
    DefenderId::new(name).expect("valid id")
}

fn epoch(term: u64, seq: u64) -> Epoch {
    Epoch { term, seq }
}

fn sample(time: f64, position: [f64; 2]) -> IntruderSample {
    IntruderSample {
        tick: 0,
        time,
        position,
        velocity: None,
        stamp_ns: 0,
        lockstep: false,
        intruder: IntruderId::first(),
    }
}

fn pose(name: &str, position: [f64; 2]) -> Pose {
    Pose { defender: id(name), tick: 0, time: 0.0, position }
}

fn world(time: f64, intruder: [f64; 2], poses: &[(&str, [f64; 2])]) -> ViewEvent {
    let poses = poses.iter().map(|&(name, p)| pose(name, p)).collect();
    heard(Msg::World(World { sample: sample(time, intruder), poses, others: Vec::new() }))
}

fn grant(side: u32, from: [f64; 2], to: [f64; 2]) -> Grant {
    Grant {
        side,
        from,
        to,
        intruder_speed: 10.0,
        epsilon: 0.001,
        gamma: 170.0,
        guard: 0.5,
        max_speed: 8.5,
        position: None,
        period: None,
        latency_budget: None,
        tolerance: Tolerance { age: 0.0, hold: 0.005 },
        layer: 0,
        intruder: IntruderId::first(),
        max_accel: None,
        cruise_speed: None,
        position_error: 0.0,
    }
}

fn lease(name: &str, e: Epoch, grant: Option<Grant>) -> ViewEvent {
    heard(Msg::Lease(Lease { defender: id(name), epoch: e, grant }))
}

/// The lease offered to `name`, and `name`'s acknowledgement of it: then it holds it.
fn hold(state: &mut ViewState, name: &str, e: Epoch, grant: Option<Grant>) {
    state.apply(lease(name, e, grant), 0.0);
    let ack = LeaseAck { defender: id(name), epoch: e, accepted: true, reason: None };
    state.apply(heard(Msg::LeaseAck(ack)), 0.0);
}

fn command(name: &str, sample_time: f64, h: [f64; 2], degraded: bool) -> ViewEvent {
    heard(Msg::Command(Command {
        defender: id(name),
        tick: 0,
        pose_tick: 0,
        u: 0.0,
        h_l: h[0],
        h_r: h[1],
        epoch: None,
        degraded,
        sample_age: 0.0,
        sample_time,
        sample_stamp_ns: 0,
        tolerance: None,
        alarms: Vec::new(),
    }))
}

fn alarm(side: u32, reason: AlarmReason) -> Alarm {
    Alarm { side, from: [0.0, 0.0], to: [1.0, 0.0], since: Some(1.0), reason, defender: None, intruder: None }
}

fn defender_status(name: &str, alive: bool, lease: Option<LeaseSummary>) -> DefenderStatus {
    DefenderStatus {
        defender: id(name),
        alive,
        degraded: true,
        lease,
        acknowledged: true,
        h: Some([0.3, 0.4]),
        sample_age: None,
        sample_age_max: None,
        budget_exceeded: Some(true),
        over_budget_samples: Some(2),
        late: Some(false),
        raised: Vec::new(),
    }
}

fn status(term: u64, defenders: Vec<DefenderStatus>, alarms: Vec<Alarm>) -> ViewEvent {
    heard(Msg::Status(StatusReport {
        term,
        seq: 0,
        defenders,
        alarms,
        pending: vec![],
        uncovered: vec![],
        dropped: 0,
        departed: vec![],
    }))
}

fn only(state: &ViewState) -> DefenderSnapshot {
    let snapshot = state.snapshot(0);
    assert_eq!(snapshot.defenders.len(), 1, "{snapshot:?}");
    snapshot.defenders[0].clone()
}

#[test]
fn the_world_places_the_intruder_and_every_defender() {
    let mut state = ViewState::new(None);
    state.apply(world(1.5, [2.0, 3.0], &[("d1", [0.0, 0.0]), ("d2", [1.0, 0.0])]), 0.0);
    let snapshot = state.snapshot(7);
    assert_eq!(snapshot.run_time, Some(1.5));
    assert_eq!(snapshot.dropped, 7);
    assert_eq!(snapshot.intruders.len(), 1);
    assert_eq!(snapshot.intruders[0].id, INTRUDER_ID);
    assert_eq!(snapshot.intruders[0].position, [2.0, 3.0]);
    let positions: Vec<_> = snapshot.defenders.iter().map(|d| (d.id.as_str(), d.position)).collect();
    assert_eq!(positions, [("d1", Some([0.0, 0.0])), ("d2", Some([1.0, 0.0]))]);
    state.apply(heard(Msg::Pose(pose("d1", [0.5, 0.0]))), 0.0);
    state.apply(heard(Msg::IntruderSample(sample(1.6, [2.5, 3.0]))), 0.0);
    let snapshot = state.snapshot(0);
    assert_eq!(snapshot.defenders[0].position, Some([0.5, 0.0]));
    assert_eq!(snapshot.intruders[0].position, [2.5, 3.0]);
}

#[test]
fn every_intruder_of_a_world_and_every_track_is_drawn_the_first_first() {
    let mut state = ViewState::new(None);
    let of = |name: &str, time, position| IntruderSample {
        intruder: IntruderId::new(name).expect("a valid id"),
        ..sample(time, position)
    };
    let two = World {
        sample: sample(1.0, [2.0, 3.0]),
        poses: Vec::new(),
        others: vec![of("i2", 1.0, [5.0, -1.0])],
    };
    state.apply(heard(Msg::World(two)), 0.0);
    state.apply(heard(Msg::IntruderSample(of("a7", 1.1, [0.0, 9.0]))), 0.0);
    let shown: Vec<(String, [f64; 2])> =
        state.snapshot(0).intruders.iter().map(|i| (i.id.clone(), i.position)).collect();
    let expected = [(INTRUDER_ID, [2.0, 3.0]), ("a7", [0.0, 9.0]), ("i2", [5.0, -1.0])];
    assert_eq!(shown, expected.map(|(id, p)| (id.to_string(), p)));
}

#[test]
fn the_trail_keeps_a_point_a_step_over_a_short_span_and_restarts_with_a_new_run() {
    let mut state = ViewState::new(None);
    for k in 0..=100 {
        let t = k as f64 * 0.01;
        state.apply(heard(Msg::IntruderSample(sample(t, [t, 0.0]))), 0.0);
    }
    let trail = state.snapshot(0).intruders[0].trail.clone();
    let times: Vec<f64> = trail.iter().map(|p| p[0]).collect();
    assert!(times.windows(2).all(|w| w[1] - w[0] >= TRAIL_STEP - 1e-9), "{times:?}");
    let newest = *times.last().expect("a trail");
    assert!(newest > 0.97 && times[0] >= newest - TRAIL_SPAN - 1e-9, "{times:?}");
    assert!(times[0] < newest - TRAIL_SPAN + TRAIL_STEP, "the trail covers its span: {times:?}");
    state.apply(heard(Msg::IntruderSample(sample(0.0, [9.0, 9.0]))), 0.0);
    assert_eq!(state.snapshot(0).intruders[0].trail, [[9.0, 9.0]]);
}

#[test]
fn a_lease_shows_once_held_a_newer_one_replaces_it_and_a_revocation_clears_it() {
    let mut state = ViewState::new(None);
    state.apply(lease("d1", epoch(1, 2), Some(grant(0, [0.0, 0.0], [2.0, 0.0]))), 0.0);
    assert_eq!(only(&state).lease, None, "offered, not yet held");
    hold(&mut state, "d1", epoch(1, 2), Some(grant(0, [0.0, 0.0], [2.0, 0.0])));
    hold(&mut state, "d1", epoch(1, 1), Some(grant(3, [5.0, 5.0], [6.0, 5.0])));
    let held = only(&state).lease.expect("a lease");
    assert_eq!((held.epoch, held.side, held.guard), (epoch(1, 2), 0, Some(0.5)));
    hold(&mut state, "d1", epoch(2, 0), None);
    assert_eq!(only(&state).lease, None);
    hold(&mut state, "d1", epoch(1, 9), Some(grant(0, [0.0, 0.0], [2.0, 0.0])));
    assert_eq!(only(&state).lease, None, "older than the revocation");
}

#[test]
fn the_status_fills_in_what_the_messages_have_not_said() {
    let mut state = ViewState::new(None);
    hold(&mut state, "d1", epoch(1, 2), Some(grant(0, [0.0, 0.0], [2.0, 0.0])));
    let summary = LeaseSummary { epoch: epoch(1, 2), side: 0, from: [0.0, 0.0], to: [2.0, 0.0] };
    state.apply(status(1, vec![defender_status("d1", true, Some(summary))], vec![]), 0.0);
    let d = only(&state);
    assert_eq!(d.lease.expect("a lease").guard, Some(0.5), "the lease message's guard is kept");
    assert_eq!(
        (d.h, d.degraded, d.late, d.budget_exceeded),
        (Some([0.3, 0.4]), true, Some(false), Some(true))
    );
    assert!(d.alive);
    state.apply(command("d1", 1.0, [0.1, 0.2], false), 0.0);
    let newer = LeaseSummary { epoch: epoch(2, 0), side: 1, from: [2.0, 0.0], to: [3.0, 1.0] };
    state.apply(status(2, vec![defender_status("d1", true, Some(newer))], vec![]), 0.0);
    let d = only(&state);
    assert_eq!((d.h, d.degraded), (Some([0.1, 0.2]), false), "the agent's own command wins");
    let held = d.lease.expect("a lease");
    assert_eq!((held.epoch, held.side, held.guard), (epoch(2, 0), 1, None));
}

#[test]
fn a_liveliness_token_overrides_the_coordinators_word() {
    let mut state = ViewState::new(None);
    state.apply(status(1, vec![defender_status("d1", true, None)], vec![]), 0.0);
    assert!(only(&state).alive);
    state.apply(ViewEvent::Alive(id("d1"), false), 0.0);
    assert!(!only(&state).alive);
    state.apply(status(1, vec![defender_status("d1", true, None)], vec![]), 0.0);
    assert!(!only(&state).alive, "the token says more than a status answered before it vanished");
    state.apply(ViewEvent::Alive(id("d1"), true), 0.0);
    assert!(only(&state).alive);
}

#[test]
fn commands_give_h_degraded_and_a_trace_of_h() {
    let mut state = ViewState::new(None);
    for k in 0..=100 {
        let t = k as f64 * 0.004;
        state.apply(command("d1", t, [t, 1.0 - t], k == 100), 0.0);
    }
    let d = only(&state);
    assert_eq!(d.h, Some([0.4, 0.6]));
    assert!(d.degraded);
    let times: Vec<f64> = d.trace.iter().map(|p| p[0]).collect();
    assert_eq!(times.len(), 4, "one point every {TRACE_STEP} s over 0.4 s: {times:?}");
    assert!(d.trace.iter().all(|&[t, l, r]| l == t && (r - (1.0 - t)).abs() < 1e-12));
}

#[test]
fn lateness_marks_a_defender_late() {
    let mut state = ViewState::new(None);
    state.apply(
        heard(Msg::Lateness(Lateness {
            defender: id("d1"),
            time: 2.0,
            late: true,
            since: 1.0,
            age: None,
            held: None,
            tolerance: Tolerance { age: 0.0, hold: 0.005 },
        })),
        0.0,
    );
    assert_eq!(only(&state).late, Some(true));
}

#[test]
fn the_alarms_of_the_newest_plan_are_in_force() {
    let mut state = ViewState::new(None);
    let alarms = |e, list| heard(Msg::Alarms(Alarms { epoch: e, alarms: list }));
    state.apply(alarms(epoch(1, 1), vec![alarm(2, AlarmReason::Unguarded)]), 0.0);
    state.apply(alarms(epoch(1, 0), vec![]), 0.0);
    assert_eq!(state.snapshot(0).alarms.len(), 1, "older alarms are ignored");
    state
        .apply(alarms(epoch(1, 1), vec![alarm(2, AlarmReason::Late), alarm(3, AlarmReason::Unguarded)]), 0.0);
    assert_eq!(state.snapshot(0).alarms.len(), 2);
    state.apply(status(2, vec![], vec![]), 0.0);
    assert!(state.snapshot(0).alarms.is_empty(), "the status of a newer term says none");
}

fn plan(e: Epoch) -> ViewEvent {
    let stretch =
        |name: &str, side, from, to| PlannedStretch { defender: id(name), side, from, to, layer: 0 };
    heard(Msg::Plan(PlanAnnouncement {
        epoch: e,
        assignments: vec![
            stretch("d1", 0, [0.0, 0.0], [2.0, 0.0]),
            stretch("d2", 0, [2.0, 0.0], [4.0, 0.0]),
            stretch("d3", 1, [4.0, 0.0], [4.0, 3.0]),
        ],
        uncovered: vec![StretchMsg { side: 2, from: [4.0, 3.0], to: [0.0, 0.0], since: None }],
        layers: Vec::new(),
    }))
}

#[test]
fn the_plan_names_the_roster_and_without_a_polygon_draws_the_sides() {
    let mut state = ViewState::new(None);
    state.apply(plan(epoch(1, 3)), 0.0);
    let snapshot = state.snapshot(0);
    assert_eq!(snapshot.epoch, Some(epoch(1, 3)));
    let ids: Vec<&str> = snapshot.defenders.iter().map(|d| d.id.as_str()).collect();
    assert_eq!(ids, ["d1", "d2", "d3"]);
    assert!(snapshot.defenders.iter().all(|d| !d.alive && d.position.is_none()));
    let sides: Vec<u32> = snapshot.sides.iter().map(|s| s.side).collect();
    assert_eq!(sides, [0, 1, 2]);
    let side0 = &snapshot.sides[0];
    let mut ends = [side0.from[0], side0.to[0]];
    ends.sort_by(f64::total_cmp);
    assert_eq!(ends, [0.0, 4.0]);
    state.apply(
        heard(Msg::Plan(PlanAnnouncement {
            epoch: epoch(1, 2),
            assignments: vec![],
            uncovered: vec![],
            layers: Vec::new(),
        })),
        0.0,
    );
    assert_eq!(state.snapshot(0).epoch, Some(epoch(1, 3)), "an older plan is ignored");
}

#[test]
fn a_given_polygon_draws_the_sides() {
    let triangle = vec![[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]];
    let mut state = ViewState::new(Some(triangle.clone()));
    state.apply(plan(epoch(1, 0)), 0.0);
    let snapshot = state.snapshot(0);
    assert_eq!(snapshot.polygon, Some(triangle));
    assert_eq!(snapshot.sides.len(), 3);
    assert_eq!((snapshot.sides[1].from, snapshot.sides[1].to), ([4.0, 0.0], [4.0, 3.0]));
}

#[test]
fn a_change_is_reported_once() {
    let mut state = ViewState::new(None);
    assert!(state.take_changed(), "the first snapshot is news");
    assert!(!state.take_changed());
    state.apply(heard(Msg::Clock(SimClock { tick: 5, time: 0.5, done: false })), 0.0);
    assert!(state.take_changed());
    assert!(!state.take_changed());
    assert_eq!(state.snapshot(0).run_time, Some(0.5));
}

#[test]
fn the_snapshot_has_the_contracts_field_names() {
    let mut state = ViewState::new(None);
    state.apply(world(1.0, [2.0, 3.0], &[("d1", [0.0, 0.0])]), 0.0);
    hold(&mut state, "d1", epoch(1, 2), Some(grant(0, [0.0, 0.0], [2.0, 0.0])));
    state.apply(
        heard(Msg::Alarms(Alarms { epoch: epoch(1, 2), alarms: vec![alarm(1, AlarmReason::Late)] })),
        0.0,
    );
    let json = serde_json::to_value(state.snapshot(0)).expect("serializes");
    assert_eq!(json["run_time"], 1.0);
    let d = &json["defenders"][0];
    assert_eq!(d["id"], "d1");
    assert_eq!(d["position"], serde_json::json!([0.0, 0.0]));
    assert_eq!(d["lease"]["epoch"], serde_json::json!([1, 2]));
    assert_eq!(d["lease"]["side"], 0);
    assert_eq!(d["h"], serde_json::Value::Null);
    assert_eq!(d["alive"], false);
    assert_eq!(json["intruders"][0]["id"], INTRUDER_ID);
    assert_eq!(json["alarms"][0]["side"], 1);
    assert_eq!(json["alarms"][0]["reason"], "late");
}
