//! One fixed sample of every message type, their frames in the order of
//! [`MessageKind::ALL`], and the dispatch that decodes a frame as a given kind: the golden
//! frames and the malformed-input tests start from these.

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
        departed: vec![sample_departed()],
    }
}

/// A defender lost while it held a stretch.
pub fn sample_departed() -> Departed {
    Departed {
        defender: id("d5"),
        reason: DepartureReason::Lost,
        grace: Some(0.25),
        since: 3.5,
        since_unix: 1_767_225_600.25,
        held: Some(LeaseSummary { epoch: epoch(1, 9), side: 2, from: [3.0, 0.0], to: [1.0, 0.0] }),
    }
}

pub fn sample_forgotten() -> Forgotten {
    Forgotten { defender: id("d5"), departed: Some(sample_departed()) }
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
        (MessageKind::Forgotten, encode(&sample_forgotten())),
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
        MessageKind::Forgotten => decode::<Forgotten>(frame).map(|m| encode(&m)),
    }
}
