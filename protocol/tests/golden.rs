//! The exact bytes of one fixed value of every message type.
//!
//! These pin the wire format: a dependency bump, a field reordered or retyped, or a kind
//! renumbered changes a frame, and this test fails. When the format changes on purpose, bump
//! `protocol::PROTOCOL_VERSION` (and its changelog) and update the frames here in the same
//! commit; never update a frame without bumping the version.

mod common;

use common::{decode_and_reencode, sample_frames};
use protocol::MessageKind;

/// The layout, read by hand for `SimClock { tick: 100_000, time: 10.0, done: true }`:
/// `0a00` version 10 (u16 little-endian), `0b` kind 11, `a08d06` the varint 100000,
/// `0000000000002440` the `f64` 10.0 little-endian, `01` true.
#[test]
fn the_sim_clock_frame_reads_as_documented() {
    let frame = protocol::encode(&common::sample_clock());
    assert_eq!(hex(&frame), ["0a00", "0b", "a08d06", "0000000000002440", "01"].concat());
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

const GOLDEN: [(MessageKind, &str); 16] = [
    (MessageKind::IntruderSample, "0a0001ac02b81e85eb51b89e3f0000000000001440083d9b559f2b064001000000000000f8bf000000000000224080808080802001026932"),
    (MessageKind::Pose, "0a000202643107c7bab88d06f0463f00000000000012c0122ee411dcc80440"),
    (MessageKind::Announce, "0a00030264310000000000002140000000000000e03f000100000000000044409a9999999999a93f"),
    (MessageKind::Lease, "0a00040264310205010000000000000018c0122ee411dcc8144000000000000008c000000000000000000000000000002440fca9f1d24d62503fae47e17a149e6540000000000000e03f00000000000021400100000000000012c0122ee411dcc8044001fca9f1d24d62503f01fca9f1d24d62703ffca9f1d24d62703ffca9f1d24d62503f0102693201000000000000444001000000000000f43f9a9999999999a93f"),
    (MessageKind::LeaseAck, "0a0005026432020500010d6f766572206361706163697479"),
    (MessageKind::Command, "0a0006026431ac02ab0200000000000021c03d0ad7a3703dda3fae47e17a14aed73f01020500fca9f1d24d62603fb81e85eb51b89e3f80808080802001fca9f1d24d62703ffca9f1d24d62503f020407"),
    (MessageKind::AgentState, "0a00070264310000000000002140000000000000e03f010264310205010000000000000018c0122ee411dcc8144000000000000008c000000000000000000000000000002440fca9f1d24d62503fae47e17a149e6540000000000000e03f00000000000021400100000000000012c0122ee411dcc8044001fca9f1d24d62503f01fca9f1d24d62703ffca9f1d24d62703ffca9f1d24d62503f0102693201000000000000444001000000000000f43f9a9999999999a93f0100fca9f1d24d62503f000000000000d03f0301110100000000000044409a9999999999a93f0205000000000000f83f070000000000000240"),
    (MessageKind::PlanAnnouncement, "0a000802050103643130030000000000000000c710001c7bb60b400000000000001840122ee411dcc814400101030000000000001840122ee411dcc814403333333333330f40d7a3703d0ad7114000020002693101026932"),
    (MessageKind::Alarms, "0a0009020603030000000000001840122ee411dcc814403333333333330f40d7a3703d0ad71140010000000000002940010102643801026932030000000000001840122ee411dcc814403333333333330f40d7a3703d0ad71140010000000000002940000000030000000000001840122ee411dcc814403333333333330f40d7a3703d0ad71140010000000000002940020001026932"),
    (MessageKind::StatusReport, "0a000a02050102643101000102050000000000000018c0122ee411dcc8144000000000000008c0000000000000000001013d0ad7a3703dda3fae47e17a14aed73f01fca9f1d24d62603f01fca9f1d24d62703f0101010c01010205000000000000f83f07000000000000024001030000000000001840122ee411dcc814403333333333330f40d7a3703d0ad711400100000000000029400101026438010269320103643130030000000000000000c710001c7bb60b400000000000001840122ee411dcc81440010001010264350001000000000000d03f0000000000000c40000010406e55da410101090200000000000008400000000000000000000000000000f03f0000000000000000"),
    (MessageKind::SimClock, "0a000ba08d06000000000000244001"),
    (MessageKind::SimReport, "0a000c0c7b226d6973736564223a307d"),
    (MessageKind::Lateness, "0a000d0264310000000000000440010000000000000240019cc420b07268a13f01fca9f1d24d62703f0000000000000000283b472e49af773f"),
    (MessageKind::World, "0a000eac02b81e85eb51b89e3f0000000000001440083d9b559f2b064001000000000000f8bf0000000000002240808080808020010269320202643107c7bab88d06f0463f00000000000012c0122ee411dcc8044002643207c7bab88d06f0463f00000000000012c0122ee411dcc8044001ac02b81e85eb51b89e3f0000000000001440083d9b559f2b064001000000000000f8bf000000000000224080808080802001026933"),
    (MessageKind::AgentAlarms, "0a000f02643100000000000004400102050205000000000000f83f070000000000000240"),
    (MessageKind::Forgotten, "0a0010026435010264350001000000000000d03f0000000000000c40000010406e55da410101090200000000000008400000000000000000000000000000f03f0000000000000000"),
];

#[test]
fn every_message_type_has_its_pinned_bytes() {
    let frames = sample_frames();
    // The current frames, in the table's form (see them with `-- --nocapture`).
    for (kind, frame) in &frames {
        println!("    (MessageKind::{kind:?}, \"{}\"),", hex(frame));
    }
    assert_eq!(frames.len(), GOLDEN.len(), "one golden frame per message kind");
    for ((kind, frame), (golden_kind, golden)) in frames.iter().zip(GOLDEN) {
        assert_eq!(*kind, golden_kind);
        assert_eq!(hex(frame), golden, "the wire format of {kind:?} changed");
    }
}

#[test]
fn every_golden_frame_decodes_to_its_sample() {
    for ((kind, frame), (_, golden)) in sample_frames().into_iter().zip(GOLDEN) {
        let bytes = unhex(golden);
        assert_eq!(decode_and_reencode(kind, &bytes), Ok(frame), "{kind:?}");
    }
}

/// The fuzz target's seeds (`protocol/fuzz/seeds/{Kind}`) are the golden frames.
#[test]
fn fuzz_seeds_are_the_golden_frames() {
    let seeds = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds");
    for (kind, golden) in GOLDEN {
        let path = seeds.join(format!("{kind:?}"));
        let seed = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(hex(&seed), golden, "{} is stale (see protocol/fuzz/README.md)", path.display());
    }
}

fn unhex(text: &str) -> Vec<u8> {
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).expect("golden frames are hex"))
        .collect()
}
