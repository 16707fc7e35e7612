//! Feeds arbitrary bytes to `protocol::decode` as every message type. Decoding must never
//! panic, and whatever decodes must re-encode to exactly the input (the codec accepts only
//! canonical frames).

#![no_main]

use libfuzzer_sys::fuzz_target;
use protocol::messages::*;
use protocol::{decode, encode, Message};

fn check<M: Message>(data: &[u8]) {
    if let Ok(msg) = decode::<M>(data) {
        assert_eq!(encode(&msg), data, "a decoded frame re-encodes differently");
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
});
