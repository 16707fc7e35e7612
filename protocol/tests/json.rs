//! The JSON forms of intruder samples, poses and commands: their exact text (the contract's
//! examples in docs/protocol.md), round trips for random values, and refusal of anything a
//! frame would refuse too.
//! Numbers come back exactly (bit for bit, -0.0 included): the workspace builds serde_json
//! with `float_roundtrip`.

mod common;

use common::*;
use proptest::prelude::*;
use protocol::codec::json::{command_json, intruder_json, pose_json, world_velocity};
use protocol::messages::{Command, IntruderSample, InvalidMessage, Pose};
use protocol::{decode_payload, DecodeError, Encoding, Message, Received};

const POSE_KEY: &str = "perimeter/north/pose/d1";
const ARRIVED_NS: u64 = 1_700_000_000_123_456_789;

fn received(key: &str) -> Received<'_> {
    Received { key, at_ns: ARRIVED_NS }
}

fn from_json<M: Message>(json: &[u8], key: &str) -> Result<M, DecodeError> {
    decode_payload(json, Encoding::Json, &received(key))
}

/// The forms of the common samples, byte for byte. A change here changes what outside
/// programs read: update docs/protocol.md with it.
const GOLDEN_INTRUDER: &str = r#"{"time":0.03,"position":[5.0,2.7713],"velocity":[-1.5,9.0],"id":"i2"}"#;
const GOLDEN_POSE: &str = r#"{"time":0.0007,"position":[-4.5,2.598076]}"#;
const GOLDEN_COMMAND: &str = concat!(
    r#"{"defender":"d1","time":0.03,"u":-8.5,"velocity":[-4.2500002593029125,7.361215782459116],"#,
    r#""h_l":0.41,"h_r":0.37,"degraded":false,"tick":300,"pose_tick":299,"epoch":{"term":2,"seq":5},"#,
    r#""sample_age":0.002,"sample_stamp_ns":1099511627776,"tolerance":{"age":0.004,"hold":0.001},"#,
    r#""alarms":["outside","not_following"]}"#
);

fn text<M>(json: protocol::codec::json::Json<M>) -> String {
    String::from_utf8(json.into_bytes()).expect("JSON is UTF-8")
}

#[test]
fn the_forms_have_their_pinned_text() {
    assert_eq!(text(intruder_json(&sample_intruder())), GOLDEN_INTRUDER);
    assert_eq!(text(pose_json(&sample_pose())), GOLDEN_POSE);
    assert_eq!(text(command_json(&sample_command(), Some(&grant()))), GOLDEN_COMMAND);
}

#[test]
fn the_golden_texts_decode_to_their_samples_with_the_receivers_defaults() {
    let intruder: IntruderSample = from_json(GOLDEN_INTRUDER.as_bytes(), "k").unwrap();
    let expected = IntruderSample { tick: 0, stamp_ns: ARRIVED_NS, lockstep: false, ..sample_intruder() };
    assert_eq!(intruder, expected);
    let pose: Pose = from_json(GOLDEN_POSE.as_bytes(), POSE_KEY).unwrap();
    assert_eq!(pose, Pose { tick: 0, ..sample_pose() });
    let command: Command = from_json(GOLDEN_COMMAND.as_bytes(), "k").unwrap();
    assert_eq!(command, sample_command());
}

/// The fuzz target's JSON seeds (`protocol/fuzz/seeds/json-{form}`) are the golden texts.
#[test]
fn json_fuzz_seeds_are_the_golden_texts() {
    let seeds = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds");
    for (name, golden) in [("intruder", GOLDEN_INTRUDER), ("pose", GOLDEN_POSE), ("command", GOLDEN_COMMAND)]
    {
        let path = seeds.join(format!("json-{name}"));
        let seed = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(seed, golden, "{} is stale", path.display());
    }
}

#[test]
fn validate_runs_on_json_as_on_frames() {
    let negative_age = GOLDEN_COMMAND.replace(r#""sample_age":0.002"#, r#""sample_age":-0.002"#);
    assert!(matches!(
        from_json::<Command>(negative_age.as_bytes(), "k"),
        Err(DecodeError::Invalid(InvalidMessage::Negative { field: "Command.sample_age", .. }))
    ));
    let negative_tolerance = GOLDEN_COMMAND.replace(r#""hold":0.001"#, r#""hold":-1"#);
    assert!(matches!(
        from_json::<Command>(negative_tolerance.as_bytes(), "k"),
        Err(DecodeError::Invalid(InvalidMessage::Negative { field: "Command.tolerance", .. }))
    ));
}

#[test]
fn only_the_three_forms_exist() {
    let lease = from_json::<protocol::messages::Lease>(b"{}", "k");
    assert!(matches!(lease, Err(DecodeError::NoJsonForm(protocol::MessageKind::Lease))));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn intruder_samples_round_trip(msg in intruder_samples()) {
        let back: IntruderSample = from_json(intruder_json(&msg).as_bytes(), "k").map_err(fail)?;
        let carried = IntruderSample { tick: 0, stamp_ns: ARRIVED_NS, lockstep: false, ..msg };
        // Frames compare bits, so that -0.0 and 0.0 are told apart.
        prop_assert_eq!(protocol::encode(&back), protocol::encode(&carried));
    }

    #[test]
    fn poses_round_trip(msg in poses()) {
        let key = format!("perimeter/north/pose/{}", msg.defender);
        let back: Pose = from_json(pose_json(&msg).as_bytes(), &key).map_err(fail)?;
        prop_assert_eq!(protocol::encode(&back), protocol::encode(&Pose { tick: 0, ..msg }));
    }

    #[test]
    fn commands_round_trip_along_any_stretch(
        msg in commands(),
        g in grants().prop_filter("a stretch of some length", |g| world_velocity(1.0, Some(g)) != [0.0, 0.0]),
    ) {
        let back: Command = from_json(command_json(&msg, Some(&g)).as_bytes(), "k").map_err(fail)?;
        prop_assert_eq!(protocol::encode(&back), protocol::encode(&msg));
        prop_assert!(world_velocity(msg.u, Some(&g)).iter().all(|v| v.is_finite()));
    }
}

fn fail(err: DecodeError) -> TestCaseError {
    TestCaseError::fail(err.to_string())
}

#[test]
fn a_command_lists_only_its_agents_own_alarms_once_each_in_their_order() {
    let with = |alarms: &str| GOLDEN_COMMAND.replace(r#""alarms":["outside","not_following"]"#, alarms);
    for bad in [
        r#""alarms":["unguarded"]"#,
        r#""alarms":["outside","outside"]"#,
        r#""alarms":["not_following","outside"]"#,
    ] {
        let err = from_json::<Command>(with(bad).as_bytes(), "k").unwrap_err();
        assert!(
            matches!(err, DecodeError::Invalid(InvalidMessage::NotAgentAlarms { field: "Command.alarms" })),
            "{bad}: {err}"
        );
    }
    assert!(matches!(
        from_json::<Command>(with(r#""alarms":["tired"]"#).as_bytes(), "k"),
        Err(DecodeError::Json(_))
    ));
    // A command written before the agents' own alarms reads as one with none.
    let older = GOLDEN_COMMAND.replace(r#","alarms":["outside","not_following"]"#, "");
    let command: Command = from_json(older.as_bytes(), "k").unwrap();
    assert_eq!(command, Command { alarms: vec![], ..sample_command() });
}
