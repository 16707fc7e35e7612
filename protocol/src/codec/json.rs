//! The JSON forms of the three messages outside programs exchange with the runtime: what a
//! tracker publishes ([`IntruderSample`]), what a robot driver publishes ([`Pose`]) and what
//! an agent started with `--command-encoding json` publishes ([`Command`]). They travel on the
//! same keys as the postcard frames, with the Zenoh encoding `application/json`, so that a
//! program in any language with a Zenoh client and a JSON parser can take part without
//! knowing postcard.
//!
//! # Strictness
//! A JSON payload is held to the same standard as a frame: exactly one JSON object, nothing
//! after it, no unknown field, no duplicate field, every required field present with the
//! right type (integers for ticks and stamps: no sign, no fraction), numbers within `f64`
//! (JSON has no NaN or infinity; `1e400` is refused), and then the message's `validate()`.
//!
//! # What the JSON forms leave out, and what the receiver puts in
//! - intruder `{"time", "position", "velocity"?, "id"?}` (`id` the track, default `i1`): `tick` 0 (a tracker has no bridge tick;
//!   with equal ticks an agent takes no sample for out of order), `stamp_ns` the receiver's wall
//!   clock on arrival (so the sample's age counts from its arrival: transit time is not
//!   measured), `lockstep` false (a tracker's world runs on its own);
//! - pose `{"time", "position"}`: `defender` the id of the key it arrives on
//!   (`perimeter/{site}/pose/{id}`), `tick` 0;
//! - command: nothing; it carries every field of [`Command`] (with `sample_time` named
//!   `time`) and `velocity`, the command in world coordinates, which a receiver checks against
//!   `u` (its length must be `|u|`) and otherwise drops.

use std::marker::PhantomData;

use serde::de::value::MapAccessDeserializer;
use serde::de::{Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};

use super::{DecodeError, Received};
use crate::keys;
use crate::messages::{AlarmReason, Command, Epoch, Grant, IntruderSample, InvalidMessage, Pose, Tolerance};
use crate::names::{DefenderId, IntruderId};

/// The Zenoh encoding of a JSON payload.
pub const JSON_ENCODING: &str = "application/json";

/// Relative slack of the check that a command's `velocity` has the length `|u|`: the
/// rounding of a product of a speed and a unit vector.
const VELOCITY_SLACK: f64 = 1e-9;

/// The JSON form of one `M`, built by this module's encoders only, so that a publisher
/// cannot send JSON for a type that has none.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Json<M> {
    bytes: Vec<u8>,
    _message: PhantomData<fn(&M)>,
}

impl<M> Json<M> {
    fn of(value: &impl Serialize) -> Self {
        let bytes = serde_json::to_vec(value)
            .expect("serde_json cannot fail on these forms: plain structs with string keys");
        Self { bytes, _message: PhantomData }
    }

    /// The payload: UTF-8 JSON text, one object.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// The payload, owned.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct IntruderJson {
    time: f64,
    position: [f64; 2],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    velocity: Option<[f64; 2]>,
    /// The track; absent means the first intruder's.
    #[serde(default = "IntruderId::first", skip_serializing_if = "IntruderId::is_first")]
    id: IntruderId,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseJson {
    time: f64,
    position: [f64; 2],
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CommandJson {
    defender: DefenderId,
    time: f64,
    u: f64,
    velocity: [f64; 2],
    h_l: f64,
    h_r: f64,
    degraded: bool,
    tick: u64,
    pose_tick: u64,
    #[serde(default)]
    epoch: Option<Object<EpochJson>>,
    sample_age: f64,
    sample_stamp_ns: u64,
    #[serde(default)]
    tolerance: Option<Object<ToleranceJson>>,
    /// Optional on reading, so that a command of an agent before the agents' own alarms still
    /// reads (as none).
    #[serde(default)]
    alarms: Vec<AlarmReason>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EpochJson {
    term: u64,
    seq: u64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ToleranceJson {
    age: f64,
    hold: f64,
}

/// The JSON form of an intruder sample: `{"time", "position", "velocity", "id"}` (no
/// `velocity` when the sample has none, no `id` for the first intruder's). Its tick, stamp and
/// lockstep flag are not part of the form.
pub fn intruder_json(sample: &IntruderSample) -> Json<IntruderSample> {
    Json::of(&IntruderJson {
        time: sample.time,
        position: sample.position,
        velocity: sample.velocity,
        id: sample.intruder.clone(),
    })
}

/// The JSON form of a pose: `{"time", "position"}`; the defender is the key's, the tick is not
/// part of the form.
pub fn pose_json(pose: &Pose) -> Json<Pose> {
    Json::of(&PoseJson { time: pose.time, position: pose.position })
}

/// The JSON form of a command, with its `velocity` in world coordinates: `u` along the
/// stretch of `grant` (the lease the command was computed under; see [`world_velocity`]).
pub fn command_json(command: &Command, grant: Option<&Grant>) -> Json<Command> {
    Json::of(&CommandJson {
        defender: command.defender.clone(),
        time: command.sample_time,
        u: command.u,
        velocity: world_velocity(command.u, grant),
        h_l: command.h_l,
        h_r: command.h_r,
        degraded: command.degraded,
        tick: command.tick,
        pose_tick: command.pose_tick,
        epoch: command.epoch.map(|Epoch { term, seq }| Object(EpochJson { term, seq })),
        sample_age: command.sample_age,
        sample_stamp_ns: command.sample_stamp_ns,
        tolerance: command.tolerance.map(|Tolerance { age, hold }| Object(ToleranceJson { age, hold })),
        alarms: command.alarms.clone(),
    })
}

/// What a robot base executes for the signed speed `u` along `grant`'s stretch: `u` times the
/// unit vector from the grant's `from` to its `to`. Zero without a grant (the agent then
/// commands `u = 0`) or for a stretch of no length.
pub fn world_velocity(u: f64, grant: Option<&Grant>) -> [f64; 2] {
    let Some(grant) = grant else { return [0.0, 0.0] };
    // Halves, so that the difference of any two finite points is finite.
    let (dx, dy) = (grant.to[0] / 2.0 - grant.from[0] / 2.0, grant.to[1] / 2.0 - grant.from[1] / 2.0);
    let length = dx.hypot(dy);
    if !(length.is_finite() && length > 0.0) {
        return [0.0, 0.0];
    }
    // The unit vector first, each component clamped to [-1, 1] (rounding can put one a hair
    // above 1), so that no product overflows for any finite u.
    [u * (dx / length).clamp(-1.0, 1.0), u * (dy / length).clamp(-1.0, 1.0)]
}

/// An intruder sample from its JSON form (the checks of the module documentation; the
/// caller validates the result).
pub(super) fn intruder_from_json(
    json: &[u8],
    received: &Received<'_>,
) -> Result<IntruderSample, DecodeError> {
    let IntruderJson { time, position, velocity, id } = parse(json)?;
    Ok(IntruderSample {
        tick: 0,
        time,
        position,
        velocity,
        stamp_ns: received.at_ns,
        lockstep: false,
        intruder: id,
    })
}

/// A pose from its JSON form, for the defender its key names.
pub(super) fn pose_from_json(json: &[u8], received: &Received<'_>) -> Result<Pose, DecodeError> {
    let PoseJson { time, position } = parse(json)?;
    let defender = keys::defender_of(received.key)
        .ok_or_else(|| DecodeError::KeyNamesNoDefender(received.key.to_owned()))?;
    Ok(Pose { defender, tick: 0, time, position })
}

/// A command from its JSON form; its `velocity` must have the length `|u|`.
pub(super) fn command_from_json(json: &[u8], _received: &Received<'_>) -> Result<Command, DecodeError> {
    let c: CommandJson = parse(json)?;
    check_velocity(c.u, c.velocity)?;
    Ok(Command {
        defender: c.defender,
        tick: c.tick,
        pose_tick: c.pose_tick,
        u: c.u,
        h_l: c.h_l,
        h_r: c.h_r,
        epoch: c.epoch.map(|Object(EpochJson { term, seq })| Epoch { term, seq }),
        degraded: c.degraded,
        sample_age: c.sample_age,
        sample_time: c.time,
        sample_stamp_ns: c.sample_stamp_ns,
        tolerance: c.tolerance.map(|Object(ToleranceJson { age, hold })| Tolerance { age, hold }),
        alarms: c.alarms,
    })
}

fn check_velocity(u: f64, velocity: [f64; 2]) -> Result<(), InvalidMessage> {
    let speed = velocity[0].hypot(velocity[1]);
    // |speed - |u|| <= slack * max(|u|, 1), computed on the scaled values so that the length
    // of a velocity near the largest float cannot overflow. A non-finite u or velocity fails
    // here too (every comparison with NaN is false).
    let scale = u.abs().max(1.0);
    let scaled = (velocity[0] / scale).hypot(velocity[1] / scale);
    if (scaled - u.abs() / scale).abs() <= VELOCITY_SLACK {
        Ok(())
    } else {
        Err(InvalidMessage::VelocityNotU { speed, u })
    }
}

/// One JSON object of type `T` and nothing after it.
fn parse<'a, T: Deserialize<'a>>(json: &'a [u8]) -> Result<T, DecodeError> {
    serde_json::from_slice::<Object<T>>(json)
        .map(|Object(t)| t)
        .map_err(|err| DecodeError::Json(err.to_string()))
}

/// A form that reads from a JSON object only. Serde's derived structs also read from an
/// array of their fields in order (`[1.5, [0, 0]]` for an intruder sample); the forms are
/// objects with named fields, so this refuses arrays.
#[derive(Serialize)]
#[serde(transparent)]
struct Object<T>(T);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Object<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ObjectVisitor<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for ObjectVisitor<T> {
            type Value = T;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
                T::deserialize(MapAccessDeserializer::new(map))
            }
        }
        deserializer.deserialize_map(ObjectVisitor(PhantomData)).map(Object)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::{decode_payload, Encoding};
    use crate::fixtures::grant;

    const POSE_KEY: &str = "perimeter/north/pose/d1";

    fn received(key: &str) -> Received<'_> {
        Received { key, at_ns: 42 }
    }

    fn decode_as<M: crate::Message>(json: &str, key: &str) -> Result<M, DecodeError> {
        decode_payload::<M>(json.as_bytes(), Encoding::Json, &received(key))
    }

    fn command() -> Command {
        Command {
            defender: DefenderId::new("d2").expect("valid id"),
            tick: 12,
            pose_tick: 11,
            u: -3.5,
            h_l: 0.25,
            h_r: 0.5,
            epoch: Some(Epoch { term: 1, seq: 2 }),
            degraded: false,
            sample_age: 0.002,
            sample_time: 1.25,
            sample_stamp_ns: 1_700_000_000_000_000_000,
            tolerance: Some(Tolerance { age: 0.01, hold: 0.02 }),
            alarms: vec![AlarmReason::NotFollowing],
        }
    }

    /// A sample names its track with `id`; without one it is the first intruder's, and the
    /// first intruder's sample is written without it (the form outside programs already read).
    #[test]
    fn an_intruder_sample_names_its_track() {
        let second: IntruderSample =
            decode_as(r#"{"time": 1, "position": [0, 0], "id": "i2"}"#, "k").unwrap();
        assert_eq!(second.intruder.as_str(), "i2");
        assert_eq!(
            String::from_utf8_lossy(intruder_json(&second).as_bytes()),
            r#"{"time":1.0,"position":[0.0,0.0],"id":"i2"}"#
        );
        let first: IntruderSample = decode_as(r#"{"time": 1, "position": [0, 0]}"#, "k").unwrap();
        assert!(first.intruder.is_first());
        assert_eq!(
            String::from_utf8_lossy(intruder_json(&first).as_bytes()),
            r#"{"time":1.0,"position":[0.0,0.0]}"#
        );
        let bad = decode_as::<IntruderSample>(r#"{"time": 1, "position": [0, 0], "id": "a/b"}"#, "k");
        assert!(matches!(bad, Err(DecodeError::Json(ref e)) if e.contains("intruder id")), "{bad:?}");
    }

    #[test]
    fn intruder_takes_the_receivers_stamp_and_no_tick() {
        let sample: IntruderSample = decode_as(r#"{"time": 1.5, "position": [1, -2.5]}"#, "k").unwrap();
        assert_eq!(
            sample,
            IntruderSample {
                tick: 0,
                time: 1.5,
                position: [1.0, -2.5],
                velocity: None,
                stamp_ns: 42,
                lockstep: false,
                intruder: IntruderId::first(),
            }
        );
        let with_velocity: IntruderSample =
            decode_as(r#"{"time": 0, "position": [0, 0], "velocity": [3, 4]}"#, "k").unwrap();
        assert_eq!(with_velocity.velocity, Some([3.0, 4.0]));
        let null_velocity: IntruderSample =
            decode_as(r#"{"time": 0, "position": [0, 0], "velocity": null}"#, "k").unwrap();
        assert_eq!(null_velocity.velocity, None);
    }

    #[test]
    fn pose_takes_the_defender_of_its_key() {
        let pose: Pose = decode_as(r#"{"time": 2.0, "position": [-1.5, 0.0]}"#, POSE_KEY).unwrap();
        assert_eq!(pose.defender.as_str(), "d1");
        assert_eq!((pose.tick, pose.time, pose.position), (0, 2.0, [-1.5, 0.0]));
        let elsewhere = decode_as::<Pose>(r#"{"time": 2.0, "position": [0, 0]}"#, "perimeter/north/intruder");
        assert_eq!(elsewhere, Err(DecodeError::KeyNamesNoDefender("perimeter/north/intruder".into())));
    }

    #[test]
    fn velocity_is_u_along_the_stretch_from_from_to_to() {
        let g = grant([3.0, 0.0], [6.0, 4.0]);
        assert_eq!(world_velocity(5.0, Some(&g)), [3.0, 4.0]);
        assert_eq!(world_velocity(-5.0, Some(&g)), [-3.0, -4.0]);
        assert_eq!(world_velocity(2.0, None), [0.0, 0.0]);
        assert_eq!(world_velocity(2.0, Some(&grant([1.0, 1.0], [1.0, 1.0]))), [0.0, 0.0]);
    }

    #[test]
    fn a_command_round_trips_with_its_velocity() {
        let c = command();
        let g = grant([0.0, 0.0], [-3.0, 0.0]);
        let json = command_json(&c, Some(&g));
        let value: serde_json::Value = serde_json::from_slice(json.as_bytes()).unwrap();
        assert_eq!(value["velocity"], serde_json::json!([3.5, 0.0]));
        assert_eq!(value["time"], serde_json::json!(1.25));
        assert_eq!(value["epoch"], serde_json::json!({"term": 1, "seq": 2}));
        let back: Command = decode_payload(json.as_bytes(), Encoding::Json, &received("k")).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn a_command_without_lease_writes_nulls_and_reads_them_back() {
        let c = Command { u: 0.0, epoch: None, tolerance: None, ..command() };
        let json = command_json(&c, None);
        let text = std::str::from_utf8(json.as_bytes()).unwrap();
        assert!(text.contains(r#""epoch":null"#) && text.contains(r#""tolerance":null"#), "{text}");
        assert_eq!(decode_payload::<Command>(json.as_bytes(), Encoding::Json, &received("k")), Ok(c));
    }

    #[test]
    fn a_velocity_that_is_not_u_is_refused() {
        let c = command();
        let mut value: serde_json::Value =
            serde_json::from_slice(command_json(&c, Some(&grant([0.0, 0.0], [1.0, 0.0]))).as_bytes())
                .unwrap();
        value["velocity"] = serde_json::json!([1.0, 0.0]);
        let err = decode_as::<Command>(&value.to_string(), "k").unwrap_err();
        assert_eq!(err, DecodeError::Invalid(InvalidMessage::VelocityNotU { speed: 1.0, u: -3.5 }));
        assert_eq!(err.to_string(), "message is not valid: Command.velocity has length 1, but |u| is 3.5");
    }

    fn json_error(json: &str) -> String {
        match decode_as::<IntruderSample>(json, "k") {
            Err(DecodeError::Json(text)) => text,
            other => panic!("{json}: expected a JSON error, got {other:?}"),
        }
    }

    #[test]
    fn malformed_json_is_refused_with_serdes_reason() {
        assert!(
            json_error(r#"{"time": 1, "position": [0, 0], "speed": 3}"#).contains("unknown field `speed`")
        );
        assert!(json_error(r#"{"time": 1}"#).contains("missing field `position`"));
        assert!(json_error(r#"{"time": "1", "position": [0, 0]}"#).contains("invalid type"));
        assert!(json_error(r#"{"time": 1, "position": [0, 0, 0]}"#).contains("trailing"));
        assert!(json_error(r#"{"time": 1, "position": [0]}"#).contains("invalid length"));
        assert!(json_error(r#"{"time": 1, "time": 2, "position": [0, 0]}"#).contains("duplicate field"));
        assert!(json_error(r#"{"time": 1, "position": [0, 0]} {}"#).contains("trailing characters"));
        assert!(json_error(r#"{"time": 1e400, "position": [0, 0]}"#).contains("number out of range"));
        assert!(json_error(r#"{"time": NaN, "position": [0, 0]}"#).contains("expected value"));
        assert!(json_error(r#"[1, [0, 0]]"#).contains("expected a JSON object"));
        assert!(json_error("").contains("EOF"));
        assert!(json_error("\u{0}\u{ff}").contains("expected value"));
    }

    #[test]
    fn ticks_and_stamps_must_be_unsigned_integers() {
        let c = command_json(&command(), Some(&grant([0.0, 0.0], [1.0, 0.0])));
        let text = String::from_utf8(c.into_bytes()).unwrap();
        for (from, to) in [(r#""tick":12"#, r#""tick":-1"#), (r#""tick":12"#, r#""tick":1.5"#)] {
            let bad = text.replacen(from, to, 1);
            assert!(matches!(decode_as::<Command>(&bad, "k"), Err(DecodeError::Json(_))), "{bad}");
        }
        let epoch_array = text.replacen(r#""epoch":{"term":1,"seq":2}"#, r#""epoch":[1,2]"#, 1);
        assert_ne!(epoch_array, text);
        let err = decode_as::<Command>(&epoch_array, "k").unwrap_err().to_string();
        assert!(err.contains("expected a JSON object"), "{err}");
        let bad_id = text.replacen(r#""defender":"d2""#, r#""defender":"d/2""#, 1);
        let err = decode_as::<Command>(&bad_id, "k").unwrap_err().to_string();
        assert!(err.contains("defender id"), "{err}");
    }
}
