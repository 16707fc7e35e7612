//! What the integration tests share: one fixed sample of every message type, proptest
//! strategies for every message type, and a dispatch that decodes a frame as a given kind.

#![allow(dead_code)] // each test file uses its own part of this module

use proptest::prelude::*;
use protocol::messages::*;
use protocol::{decode, encode, DecodeError, DefenderId, IntruderId, MessageKind};

pub fn id(name: &str) -> DefenderId {
    DefenderId::new(name).expect("test ids are valid")
}

pub fn epoch(term: u64, seq: u64) -> Epoch {
    Epoch { term, seq }
}

pub fn grant() -> Grant {
    Grant {
        side: 0,
        from: [-6.0, 5.196152],
        to: [-3.0, 0.0],
        intruder_speed: 10.0,
        epsilon: 0.001,
        gamma: 172.94,
        guard: 0.5,
        max_speed: 8.5,
        position: Some([-4.5, 2.598076]),
        period: Some(0.001),
        latency_budget: Some(0.004),
        tolerance: Tolerance { age: 0.004, hold: 0.001 },
        layer: 1,
        intruder: IntruderId::new("i2").expect("a valid id"),
        max_accel: Some(40.0),
        cruise_speed: Some(1.25),
        position_error: 0.05,
    }
}

pub fn sample_intruder() -> IntruderSample {
    IntruderSample {
        tick: 300,
        time: 0.03,
        position: [5.0, 2.7713],
        velocity: Some([-1.5, 9.0]),
        stamp_ns: 1 << 40,
        lockstep: true,
        intruder: IntruderId::new("i2").expect("a valid id"),
    }
}

pub fn sample_pose() -> Pose {
    Pose { defender: id("d1"), tick: 7, time: 0.0007, position: [-4.5, 2.598076] }
}

pub fn sample_announce() -> Announce {
    Announce {
        defender: id("d1"),
        max_speed: 8.5,
        guard: 0.5,
        leaving: false,
        max_accel: Some(40.0),
        position_error: 0.05,
    }
}

pub fn sample_lease() -> Lease {
    Lease { defender: id("d1"), epoch: epoch(2, 5), grant: Some(grant()) }
}

pub fn sample_lease_ack() -> LeaseAck {
    LeaseAck { defender: id("d2"), epoch: epoch(2, 5), accepted: false, reason: Some("over capacity".into()) }
}

pub fn sample_command() -> Command {
    Command {
        defender: id("d1"),
        tick: 300,
        pose_tick: 299,
        u: -8.5,
        h_l: 0.41,
        h_r: 0.37,
        epoch: Some(epoch(2, 5)),
        degraded: false,
        sample_age: 0.002,
        sample_time: 0.03,
        sample_stamp_ns: 1 << 40,
        tolerance: Some(Tolerance { age: 0.004, hold: 0.001 }),
        alarms: vec![AlarmReason::Outside, AlarmReason::NotFollowing],
    }
}

pub fn raised() -> Vec<RaisedAlarm> {
    vec![
        RaisedAlarm { reason: AlarmReason::StaleSample, since: 1.5 },
        RaisedAlarm { reason: AlarmReason::NotFollowing, since: 2.25 },
    ]
}

pub fn sample_agent_alarms() -> AgentAlarms {
    AgentAlarms { defender: id("d1"), time: 2.5, epoch: Some(epoch(2, 5)), raised: raised() }
}

pub fn sample_agent_state() -> AgentState {
    AgentState {
        defender: id("d1"),
        max_speed: 8.5,
        guard: 0.5,
        lease: Some(sample_lease()),
        degraded: true,
        h: None,
        sample_age_p50: 0.001,
        sample_age_max: 0.25,
        dropped: 3,
        budget_exceeded: true,
        over_budget_samples: 17,
        max_accel: Some(40.0),
        position_error: 0.05,
        raised: raised(),
    }
}

pub fn stretch() -> StretchMsg {
    StretchMsg { side: 3, from: [6.0, 5.196152], to: [3.9, 4.46], since: Some(12.5) }
}

pub fn alarm() -> Alarm {
    Alarm {
        side: 3,
        from: [6.0, 5.196152],
        to: [3.9, 4.46],
        since: Some(12.5),
        reason: AlarmReason::Late,
        defender: Some(id("d8")),
        intruder: Some(IntruderId::new("i2").expect("a valid id")),
    }
}

pub fn planned() -> PlannedStretch {
    PlannedStretch { defender: id("d10"), side: 3, from: [0.0, 3.464102], to: [6.0, 5.196152], layer: 1 }
}

pub fn sample_plan() -> PlanAnnouncement {
    PlanAnnouncement {
        epoch: epoch(2, 5),
        assignments: vec![planned()],
        uncovered: vec![StretchMsg { since: None, ..stretch() }],
        layers: vec![
            LayerFollowing { layer: 0, intruder: IntruderId::first() },
            LayerFollowing { layer: 1, intruder: IntruderId::new("i2").expect("a valid id") },
        ],
    }
}

pub fn sample_alarms() -> Alarms {
    Alarms {
        epoch: epoch(2, 6),
        alarms: vec![
            alarm(),
            Alarm { reason: AlarmReason::Unguarded, defender: None, intruder: None, ..alarm() },
            Alarm { reason: AlarmReason::Outnumbered, defender: None, ..alarm() },
        ],
    }
}

pub fn sample_status() -> StatusReport {
    StatusReport {
        term: 2,
        seq: 5,
        defenders: vec![DefenderStatus {
            defender: id("d1"),
            alive: true,
            degraded: false,
            lease: Some(LeaseSummary {
                epoch: epoch(2, 5),
                side: 0,
                from: [-6.0, 5.196152],
                to: [-3.0, 0.0],
            }),
            acknowledged: true,
            h: Some([0.41, 0.37]),
            sample_age: Some(0.002),
            sample_age_max: Some(0.004),
            budget_exceeded: Some(true),
            over_budget_samples: Some(12),
            late: Some(true),
            raised: raised(),
        }],
        alarms: vec![alarm()],
        pending: vec![planned()],
        uncovered: vec![],
        dropped: 1,
    }
}

pub fn sample_clock() -> SimClock {
    SimClock { tick: 100_000, time: 10.0, done: true }
}

pub fn sample_report() -> SimReportMsg {
    SimReportMsg { json: r#"{"missed":0}"#.into() }
}

pub fn sample_world() -> World {
    World {
        sample: sample_intruder(),
        poses: vec![sample_pose(), Pose { defender: id("d2"), ..sample_pose() }],
        others: vec![IntruderSample {
            intruder: IntruderId::new("i3").expect("a valid id"),
            ..sample_intruder()
        }],
    }
}

pub fn sample_lateness() -> Lateness {
    Lateness {
        defender: id("d1"),
        time: 2.5,
        late: true,
        since: 2.25,
        age: Some(0.034),
        held: Some(0.004),
        tolerance: Tolerance { age: 0.0, hold: 0.0057824 },
    }
}

/// The encoded frame of the sample of every kind, in the order of [`MessageKind::ALL`].
pub fn sample_frames() -> Vec<(MessageKind, Vec<u8>)> {
    vec![
        (MessageKind::IntruderSample, encode(&sample_intruder())),
        (MessageKind::Pose, encode(&sample_pose())),
        (MessageKind::Announce, encode(&sample_announce())),
        (MessageKind::Lease, encode(&sample_lease())),
        (MessageKind::LeaseAck, encode(&sample_lease_ack())),
        (MessageKind::Command, encode(&sample_command())),
        (MessageKind::AgentState, encode(&sample_agent_state())),
        (MessageKind::PlanAnnouncement, encode(&sample_plan())),
        (MessageKind::Alarms, encode(&sample_alarms())),
        (MessageKind::StatusReport, encode(&sample_status())),
        (MessageKind::SimClock, encode(&sample_clock())),
        (MessageKind::SimReport, encode(&sample_report())),
        (MessageKind::Lateness, encode(&sample_lateness())),
        (MessageKind::World, encode(&sample_world())),
        (MessageKind::AgentAlarms, encode(&sample_agent_alarms())),
    ]
}

/// Decodes `frame` as the message type of `kind` and encodes the result again.
pub fn decode_and_reencode(kind: MessageKind, frame: &[u8]) -> Result<Vec<u8>, DecodeError> {
    match kind {
        MessageKind::IntruderSample => decode::<IntruderSample>(frame).map(|m| encode(&m)),
        MessageKind::Pose => decode::<Pose>(frame).map(|m| encode(&m)),
        MessageKind::Announce => decode::<Announce>(frame).map(|m| encode(&m)),
        MessageKind::Lease => decode::<Lease>(frame).map(|m| encode(&m)),
        MessageKind::LeaseAck => decode::<LeaseAck>(frame).map(|m| encode(&m)),
        MessageKind::Command => decode::<Command>(frame).map(|m| encode(&m)),
        MessageKind::AgentState => decode::<AgentState>(frame).map(|m| encode(&m)),
        MessageKind::PlanAnnouncement => decode::<PlanAnnouncement>(frame).map(|m| encode(&m)),
        MessageKind::Alarms => decode::<Alarms>(frame).map(|m| encode(&m)),
        MessageKind::StatusReport => decode::<StatusReport>(frame).map(|m| encode(&m)),
        MessageKind::SimClock => decode::<SimClock>(frame).map(|m| encode(&m)),
        MessageKind::SimReport => decode::<SimReportMsg>(frame).map(|m| encode(&m)),
        MessageKind::Lateness => decode::<Lateness>(frame).map(|m| encode(&m)),
        MessageKind::World => decode::<World>(frame).map(|m| encode(&m)),
        MessageKind::AgentAlarms => decode::<AgentAlarms>(frame).map(|m| encode(&m)),
    }
}

// ---- strategies -------------------------------------------------------------------------

/// Any finite `f64`, with the edges (zeros of both signs, subnormals, extremes) often.
pub fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => prop::sample::select(vec![0.0, -0.0, f64::MIN_POSITIVE, -f64::MIN_POSITIVE, 5e-324, f64::MAX, f64::MIN, 1e-300, -1e300]),
        3 => prop::num::f64::POSITIVE | prop::num::f64::NEGATIVE | prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
    ]
}

/// Any positive finite `f64` (speeds, guards, gains), edges often.
pub fn positive() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => prop::sample::select(vec![f64::MIN_POSITIVE, 5e-324, f64::MAX, 1e-300, 1.0]),
        3 => prop::num::f64::POSITIVE | prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL,
    ]
}

/// Any non-negative finite `f64` (ages, ε), both zeros included.
pub fn non_negative() -> impl Strategy<Value = f64> {
    prop_oneof![1 => prop::sample::select(vec![0.0, -0.0]), 4 => positive()]
}

pub fn point() -> impl Strategy<Value = [f64; 2]> {
    [finite(), finite()]
}

pub fn defender_id() -> impl Strategy<Value = DefenderId> {
    "[A-Za-z0-9_-]{1,64}".prop_map(|s| DefenderId::new(s).expect("the regex only makes valid ids"))
}

pub fn any_epoch() -> impl Strategy<Value = Epoch> {
    (any::<u64>(), any::<u64>()).prop_map(|(term, seq)| Epoch { term, seq })
}

pub fn intruder_ids() -> impl Strategy<Value = IntruderId> {
    prop::sample::select(vec!["i1", "i2", "track-17"]).prop_map(|id| IntruderId::new(id).unwrap())
}

pub fn intruder_samples() -> impl Strategy<Value = IntruderSample> {
    (any::<u64>(), finite(), point(), prop::option::of(point()), any::<u64>(), any::<bool>(), intruder_ids())
        .prop_map(|(tick, time, position, velocity, stamp_ns, lockstep, intruder)| IntruderSample {
            tick,
            time,
            position,
            velocity,
            stamp_ns,
            lockstep,
            intruder,
        })
}

pub fn poses() -> impl Strategy<Value = Pose> {
    (defender_id(), any::<u64>(), finite(), point()).prop_map(|(defender, tick, time, position)| Pose {
        defender,
        tick,
        time,
        position,
    })
}

pub fn announces() -> impl Strategy<Value = Announce> {
    (defender_id(), positive(), positive(), any::<bool>(), prop::option::of(positive()), non_negative())
        .prop_map(|(defender, max_speed, guard, leaving, max_accel, position_error)| Announce {
            defender,
            max_speed,
            guard,
            leaving,
            max_accel,
            position_error,
        })
}

/// A set of an agent's own alarms: each reason at most once, in their order.
pub fn own_alarms() -> impl Strategy<Value = Vec<AlarmReason>> {
    prop::bits::u8::between(0, 4).prop_map(|bits| {
        AlarmReason::RAISED_BY_AGENTS
            .into_iter()
            .enumerate()
            .filter(|(k, _)| bits & (1 << k) != 0)
            .map(|(_, r)| r)
            .collect()
    })
}

pub fn raised_alarms() -> impl Strategy<Value = Vec<RaisedAlarm>> {
    (own_alarms(), finite()).prop_map(|(reasons, since)| {
        reasons.into_iter().map(|reason| RaisedAlarm { reason, since }).collect()
    })
}

pub fn agent_alarm_sets() -> impl Strategy<Value = AgentAlarms> {
    (defender_id(), finite(), prop::option::of(any_epoch()), raised_alarms())
        .prop_map(|(defender, time, epoch, raised)| AgentAlarms { defender, time, epoch, raised })
}

pub fn tolerances() -> impl Strategy<Value = Tolerance> {
    (non_negative(), non_negative()).prop_map(|(age, hold)| Tolerance { age, hold })
}

pub fn grants() -> impl Strategy<Value = Grant> {
    (
        any::<u32>(),
        point(),
        point(),
        (positive(), non_negative(), positive(), positive(), positive()),
        prop::option::of(point()),
        prop::option::of((positive(), non_negative())),
        tolerances(),
        (any::<u32>(), intruder_ids()),
        (prop::option::of((positive(), positive())), non_negative()),
    )
        .prop_map(
            |(
                side,
                from,
                to,
                (intruder_speed, epsilon, gamma, guard, max_speed),
                position,
                budget,
                tolerance,
                (layer, intruder),
                (dynamics, position_error),
            )| Grant {
                side,
                from,
                to,
                intruder_speed,
                epsilon,
                gamma,
                guard,
                max_speed,
                position,
                period: budget.map(|b| b.0),
                latency_budget: budget.map(|b| b.1),
                tolerance,
                layer,
                intruder,
                max_accel: dynamics.map(|d| d.0),
                cruise_speed: dynamics.map(|d| d.1),
                position_error,
            },
        )
}

pub fn leases() -> impl Strategy<Value = Lease> {
    (defender_id(), any_epoch(), prop::option::of(grants())).prop_map(|(defender, epoch, grant)| Lease {
        defender,
        epoch,
        grant,
    })
}

pub fn lease_acks() -> impl Strategy<Value = LeaseAck> {
    (defender_id(), any_epoch(), any::<bool>(), prop::option::of(any::<String>()))
        .prop_map(|(defender, epoch, accepted, reason)| LeaseAck { defender, epoch, accepted, reason })
}

pub fn commands() -> impl Strategy<Value = Command> {
    (
        defender_id(),
        (any::<u64>(), any::<u64>()),
        (finite(), finite(), finite()),
        prop::option::of(any_epoch()),
        any::<bool>(),
        non_negative(),
        (finite(), any::<u64>(), prop::option::of(tolerances())),
        own_alarms(),
    )
        .prop_map(
            |(
                defender,
                (tick, pose_tick),
                (u, h_l, h_r),
                epoch,
                degraded,
                sample_age,
                (time, stamp, tolerance),
                alarms,
            )| {
                Command {
                    defender,
                    tick,
                    pose_tick,
                    u,
                    h_l,
                    h_r,
                    epoch,
                    degraded,
                    sample_age,
                    sample_time: time,
                    sample_stamp_ns: stamp,
                    tolerance,
                    alarms,
                }
            },
        )
}

pub fn agent_states() -> impl Strategy<Value = AgentState> {
    (
        defender_id(),
        (positive(), positive()),
        prop::option::of(leases()),
        any::<bool>(),
        prop::option::of(point()),
        (non_negative(), non_negative()),
        (any::<u64>(), any::<bool>(), any::<u64>()),
        (prop::option::of(positive()), non_negative(), raised_alarms()),
    )
        .prop_map(
            |(
                defender,
                (max_speed, guard),
                lease,
                degraded,
                h,
                (p50, max),
                (dropped, exceeded, over),
                (max_accel, position_error, raised),
            )| {
                AgentState {
                    defender,
                    max_speed,
                    guard,
                    lease,
                    degraded,
                    h,
                    sample_age_p50: p50,
                    sample_age_max: max,
                    dropped,
                    budget_exceeded: exceeded,
                    over_budget_samples: over,
                    max_accel,
                    position_error,
                    raised,
                }
            },
        )
}

pub fn planned_stretches() -> impl Strategy<Value = PlannedStretch> {
    (defender_id(), any::<u32>(), point(), point(), any::<u32>())
        .prop_map(|(defender, side, from, to, layer)| PlannedStretch { defender, side, from, to, layer })
}

pub fn stretches() -> impl Strategy<Value = StretchMsg> {
    (any::<u32>(), point(), point(), prop::option::of(finite()))
        .prop_map(|(side, from, to, since)| StretchMsg { side, from, to, since })
}

pub fn alarms() -> impl Strategy<Value = Alarm> {
    let reason = prop_oneof![
        Just(AlarmReason::Unguarded),
        Just(AlarmReason::Late),
        Just(AlarmReason::Outnumbered),
        Just(AlarmReason::Switching),
        Just(AlarmReason::Outside),
        Just(AlarmReason::StaleSample),
        Just(AlarmReason::StalePose),
        Just(AlarmReason::NotFollowing)
    ];
    let who = (prop::option::of(defender_id()), prop::option::of(intruder_ids()));
    (any::<u32>(), point(), point(), prop::option::of(finite()), reason, who).prop_map(
        |(side, from, to, since, reason, (defender, intruder))| Alarm {
            side,
            from,
            to,
            since,
            reason,
            defender,
            intruder,
        },
    )
}

pub fn plans() -> impl Strategy<Value = PlanAnnouncement> {
    let layers = prop::collection::vec(
        (any::<u32>(), intruder_ids()).prop_map(|(layer, intruder)| LayerFollowing { layer, intruder }),
        0..4,
    );
    (
        any_epoch(),
        prop::collection::vec(planned_stretches(), 0..6),
        prop::collection::vec(stretches(), 0..6),
        layers,
    )
        .prop_map(|(epoch, assignments, uncovered, layers)| PlanAnnouncement {
            epoch,
            assignments,
            uncovered,
            layers,
        })
}

pub fn alarm_sets() -> impl Strategy<Value = Alarms> {
    (any_epoch(), prop::collection::vec(alarms(), 0..6)).prop_map(|(epoch, alarms)| Alarms { epoch, alarms })
}

pub fn defender_statuses() -> impl Strategy<Value = DefenderStatus> {
    let summary = (any_epoch(), any::<u32>(), point(), point())
        .prop_map(|(epoch, side, from, to)| LeaseSummary { epoch, side, from, to });
    (
        defender_id(),
        (any::<bool>(), any::<bool>(), any::<bool>()),
        prop::option::of(summary),
        prop::option::of(point()),
        (prop::option::of(non_negative()), prop::option::of(non_negative())),
        (prop::option::of(any::<bool>()), prop::option::of(any::<u64>()), prop::option::of(any::<bool>())),
        raised_alarms(),
    )
        .prop_map(
            |(
                defender,
                (alive, degraded, acknowledged),
                lease,
                h,
                ages,
                (budget_exceeded, over_budget_samples, late),
                raised,
            )| {
                DefenderStatus {
                    defender,
                    alive,
                    degraded,
                    lease,
                    acknowledged,
                    h,
                    sample_age: ages.0,
                    sample_age_max: ages.1,
                    budget_exceeded,
                    over_budget_samples,
                    late,
                    raised,
                }
            },
        )
}

pub fn status_reports() -> impl Strategy<Value = StatusReport> {
    (
        (any::<u64>(), any::<u64>()),
        prop::collection::vec(defender_statuses(), 0..5),
        prop::collection::vec(alarms(), 0..4),
        prop::collection::vec(planned_stretches(), 0..4),
        prop::collection::vec(stretches(), 0..4),
        any::<u64>(),
    )
        .prop_map(|((term, seq), defenders, alarms, pending, uncovered, dropped)| StatusReport {
            term,
            seq,
            defenders,
            alarms,
            pending,
            uncovered,
            dropped,
        })
}

pub fn sim_clocks() -> impl Strategy<Value = SimClock> {
    (any::<u64>(), finite(), any::<bool>()).prop_map(|(tick, time, done)| SimClock { tick, time, done })
}

pub fn sim_reports() -> impl Strategy<Value = SimReportMsg> {
    any::<String>().prop_map(|json| SimReportMsg { json })
}

pub fn latenesses() -> impl Strategy<Value = Lateness> {
    (
        defender_id(),
        (finite(), finite()),
        any::<bool>(),
        (prop::option::of(finite()), prop::option::of(non_negative())),
        tolerances(),
    )
        .prop_map(|(defender, (time, since), late, (age, held), tolerance)| Lateness {
            defender,
            time,
            late,
            since,
            age,
            held,
            tolerance,
        })
}

pub fn worlds() -> impl Strategy<Value = World> {
    (
        intruder_samples(),
        prop::collection::vec(poses(), 0..10),
        prop::collection::vec(intruder_samples(), 0..3),
    )
        .prop_map(|(sample, poses, others)| World { sample, poses, others })
}
