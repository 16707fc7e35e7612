//! Proptest strategies for every message type, their fields' edges (zeros of both signs,
//! subnormals, extremes) drawn often: the round-trip, JSON and malformed-input properties
//! draw their messages from these.

use proptest::prelude::*;
use protocol::messages::*;
use protocol::{DefenderId, IntruderId};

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
        Just(AlarmReason::NotFollowing),
        Just(AlarmReason::Unfit)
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

pub fn lease_summaries() -> impl Strategy<Value = LeaseSummary> {
    (any_epoch(), any::<u32>(), point(), point()).prop_map(|(epoch, side, from, to)| LeaseSummary {
        epoch,
        side,
        from,
        to,
    })
}

pub fn defender_statuses() -> impl Strategy<Value = DefenderStatus> {
    let summary = lease_summaries();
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
        prop::collection::vec(departures(), 0..3),
    )
        .prop_map(|((term, seq), defenders, alarms, pending, uncovered, dropped, departed)| {
            StatusReport { term, seq, defenders, alarms, pending, uncovered, dropped, departed }
        })
}

/// A departed defender: lost with a grace, or left without one.
pub fn departures() -> impl Strategy<Value = Departed> {
    let why = prop_oneof![
        non_negative().prop_map(|grace| (DepartureReason::Lost, Some(grace))),
        Just((DepartureReason::Left, None)),
    ];
    (defender_id(), why, finite(), non_negative(), prop::option::of(lease_summaries())).prop_map(
        |(defender, (reason, grace), since, since_unix, held)| Departed {
            defender,
            reason,
            grace,
            since,
            since_unix,
            held,
        },
    )
}

/// The coordinator's answer to a forget query: what it forgot of that defender, or nothing.
pub fn forgottens() -> impl Strategy<Value = Forgotten> {
    (defender_id(), prop::option::of(departures())).prop_map(|(defender, departed)| Forgotten {
        departed: departed.map(|d| Departed { defender: defender.clone(), ..d }),
        defender,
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
