//! Frames that must be refused, each with its typed error, and random bytes that must never
//! make `decode` panic.
//!
//! The randomized tests here are also the bounded stand-in for the fuzz target
//! (`protocol/fuzz`) in the normal test suite: random bodies behind a valid header (so the
//! postcard decoder is reached), mutations of valid frames, and raw bytes, for every kind.

mod common;

use common::*;
use proptest::prelude::*;
use protocol::messages::{Announce, Command, IntruderSample, InvalidMessage, Lease, Pose, SimClock};
use protocol::{decode, encode, DecodeError, MessageKind, PROTOCOL_VERSION};

#[test]
fn every_prefix_of_every_frame_is_refused() {
    for (kind, frame) in sample_frames() {
        for len in 0..frame.len() {
            let err = decode_and_reencode(kind, &frame[..len]).expect_err("a prefix cannot decode");
            match len {
                0..=2 => assert_eq!(err, DecodeError::Truncated(len), "{kind:?} at {len}"),
                _ => assert!(matches!(err, DecodeError::Body(_)), "{kind:?} at {len}: {err}"),
            }
        }
    }
}

#[test]
fn one_appended_byte_is_refused_as_trailing() {
    for (kind, mut frame) in sample_frames() {
        frame.push(0);
        assert_eq!(decode_and_reencode(kind, &frame), Err(DecodeError::TrailingBytes(1)), "{kind:?}");
    }
}

#[test]
fn another_version_is_refused() {
    for found in [0, 1, PROTOCOL_VERSION + 1, 0x0100, u16::MAX] {
        for (kind, mut frame) in sample_frames() {
            frame[..2].copy_from_slice(&u16::to_le_bytes(found));
            let expected = DecodeError::Version { found, expected: PROTOCOL_VERSION };
            assert_eq!(decode_and_reencode(kind, &frame), Err(expected), "{kind:?}");
        }
    }
}

#[test]
fn a_pose_is_not_a_command() {
    let frame = encode(&sample_pose());
    let err = decode::<Command>(&frame).expect_err("a pose frame is not a command");
    assert_eq!(err, DecodeError::Kind { found: 2, expected: MessageKind::Command });
}

#[test]
fn every_frame_is_refused_as_every_other_kind() {
    for (kind, frame) in sample_frames() {
        for other in MessageKind::ALL.into_iter().filter(|k| *k != kind) {
            let expected = DecodeError::Kind { found: kind.byte(), expected: other };
            assert_eq!(decode_and_reencode(other, &frame), Err(expected), "{kind:?} as {other:?}");
        }
    }
}

#[test]
fn a_frame_of_an_unknown_kind_is_refused() {
    let mut frame = encode(&sample_clock());
    frame[2] = 0;
    assert_eq!(
        decode::<SimClock>(&frame),
        Err(DecodeError::Kind { found: 0, expected: MessageKind::SimClock })
    );
}

#[test]
fn nonsense_numbers_that_parse_are_refused_by_name() {
    let nan_position = IntruderSample { position: [f64::NAN, 0.0], ..sample_intruder() };
    let err = decode::<IntruderSample>(&encode(&nan_position)).expect_err("NaN position");
    assert!(
        matches!(
            err,
            DecodeError::Invalid(InvalidMessage::NotFinite { field: "IntruderSample.position", .. })
        ),
        "{err}"
    );

    let backwards = Announce { max_speed: -8.5, ..sample_announce() };
    assert_eq!(
        decode::<Announce>(&encode(&backwards)).map_err(|e| e.to_string()),
        Err("message is not valid: Announce.max_speed must be positive, got -8.5".to_owned())
    );

    let mut lease = sample_lease();
    if let Some(grant) = lease.grant.as_mut() {
        grant.gamma = f64::INFINITY;
    }
    let err = decode::<Lease>(&encode(&lease)).expect_err("infinite gain");
    assert!(
        matches!(err, DecodeError::Invalid(InvalidMessage::NotFinite { field: "Grant.gamma", .. })),
        "{err}"
    );

    let mut half_budget = sample_lease();
    if let Some(grant) = half_budget.grant.as_mut() {
        grant.latency_budget = None;
    }
    assert_eq!(
        decode::<Lease>(&encode(&half_budget)).map_err(|e| e.to_string()),
        Err("message is not valid: Grant.period is given without Grant.latency_budget".to_owned())
    );

    let stale = Command { sample_age: -1.0, ..sample_command() };
    let err = decode::<Command>(&encode(&stale)).expect_err("negative age");
    assert!(matches!(
        err,
        DecodeError::Invalid(InvalidMessage::Negative { field: "Command.sample_age", .. })
    ));

    let clock = SimClock { time: f64::NEG_INFINITY, ..sample_clock() };
    assert!(matches!(decode::<SimClock>(&encode(&clock)), Err(DecodeError::Invalid(_))));
}

#[test]
fn an_invalid_defender_id_on_the_wire_is_refused() {
    // The pose frame holds the id "d1" as `02 64 31`; make it "d*".
    let mut frame = encode(&sample_pose());
    assert_eq!(frame[3..6], [0x02, b'd', b'1']);
    frame[5] = b'*';
    assert_eq!(decode::<Pose>(&frame), Err(DecodeError::Invalid(InvalidMessage::BadName)));
    frame[3] = 0x00; // the empty id
    frame.drain(4..6);
    assert_eq!(decode::<Pose>(&frame), Err(DecodeError::Invalid(InvalidMessage::BadName)));
}

#[test]
fn invalid_utf8_in_a_string_is_a_body_error() {
    let mut frame = encode(&sample_report());
    let last = frame.len() - 1;
    frame[last] = 0xff;
    assert!(matches!(decode::<protocol::messages::SimReportMsg>(&frame), Err(DecodeError::Body(_))));
}

/// Decoding never panics, and whatever decodes re-encodes to exactly the input.
fn check_any_bytes(kind: MessageKind, bytes: &[u8]) -> Result<(), TestCaseError> {
    if let Ok(reencoded) = decode_and_reencode(kind, bytes) {
        prop_assert_eq!(reencoded, bytes);
    }
    Ok(())
}

fn header(kind: MessageKind) -> Vec<u8> {
    let mut frame = PROTOCOL_VERSION.to_le_bytes().to_vec();
    frame.push(kind.byte());
    frame
}

fn kinds() -> impl Strategy<Value = MessageKind> {
    prop::sample::select(MessageKind::ALL.to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn raw_random_bytes(kind in kinds(), bytes in prop::collection::vec(any::<u8>(), 0..64)) {
        check_any_bytes(kind, &bytes)?;
    }

    #[test]
    fn random_bodies_behind_a_valid_header(kind in kinds(), body in prop::collection::vec(any::<u8>(), 0..160)) {
        let mut frame = header(kind);
        frame.extend(body);
        check_any_bytes(kind, &frame)?;
    }

    #[test]
    fn mutated_valid_frames(
        index in 0..MessageKind::ALL.len(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0..3u8), 1..4),
    ) {
        let (kind, mut frame) = sample_frames().swap_remove(index);
        for (at, byte, edit) in edits {
            let i = at.index(frame.len() + 1);
            match edit {
                0 if i < frame.len() => frame[i] = byte,
                1 => frame.insert(i, byte),
                _ if i < frame.len() => { frame.remove(i); }
                _ => frame.push(byte),
            }
        }
        check_any_bytes(kind, &frame)?;
    }
}
