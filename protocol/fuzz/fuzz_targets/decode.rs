//! Feeds arbitrary bytes to `protocol::decode` as every message type, and to
//! `protocol::decode_payload` as JSON for the three types with a JSON form. Decoding must never
//! panic; whatever decodes as a frame must re-encode to exactly the input (the codec accepts
//! only canonical frames), and whatever decodes as JSON must survive its own JSON form
//! unchanged (JSON has many spellings of one value, so the text itself may differ).

#![no_main]

use libfuzzer_sys::fuzz_target;
use protocol::codec::json::{command_json, intruder_json, pose_json, Json};
use protocol::messages::*;
use protocol::{decode, decode_payload, encode, Encoding, IntruderId, Message, Received};

fn check<M: Message>(data: &[u8]) {
    if let Ok(msg) = decode::<M>(data) {
        assert_eq!(encode(&msg), data, "a decoded frame re-encodes differently");
    }
}

const RECEIVED: Received<'static> = Received { key: "perimeter/fuzz/pose/d1", at_ns: 1 };

fn check_json<M: Message>(data: &[u8], to_json: impl Fn(&M) -> Json<M>) {
    if let Ok(msg) = decode_payload::<M>(data, Encoding::Json, &RECEIVED) {
        let again = decode_payload::<M>(to_json(&msg).as_bytes(), Encoding::Json, &RECEIVED);
        let again = again.expect("the JSON form of a decoded message decodes");
        assert_eq!(encode(&again), encode(&msg), "a decoded JSON form changes on its way back");
    }
}

/// The stretch a fuzzed command is re-encoded along: its `velocity` is dropped on decoding,
/// any stretch of some length gives one of the right length back.
fn stretch() -> Grant {
    Grant {
        side: 0,
        from: [0.0, 0.0],
        to: [3.0, 4.0],
        intruder_speed: 10.0,
        epsilon: 0.001,
        gamma: 100.0,
        guard: 0.5,
        max_speed: 7.0,
        position: None,
        period: None,
        latency_budget: None,
        tolerance: Tolerance { age: 0.01, hold: 0.01 },
        layer: 0,
        intruder: IntruderId::first(),
        max_accel: None,
        cruise_speed: None,
        position_error: 0.0,
    }
}

fuzz_target!(|data: &[u8]| {
    check::<IntruderSample>(data);
    check::<Pose>(data);
    check::<Announce>(data);
    check::<Lease>(data);
    check::<LeaseAck>(data);
    check::<Command>(data);
    check::<AgentState>(data);
    check::<PlanAnnouncement>(data);
    check::<Alarms>(data);
    check::<StatusReport>(data);
    check::<SimClock>(data);
    check::<SimReportMsg>(data);
    check::<Lateness>(data);
    check::<World>(data);
    check::<AgentAlarms>(data);
    check::<Forgotten>(data);
    check_json::<IntruderSample>(data, intruder_json);
    check_json::<Pose>(data, pose_json);
    let grant = stretch();
    check_json::<Command>(data, |c| command_json(c, Some(&grant)));
});
