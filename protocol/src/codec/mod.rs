//! The one encode/decode pair of the project: every message on the wire goes through
//! [`encode`] and [`decode`], and no other code names the serialization format.
//!
//! # Frame
//! ```text
//! +----------------------+--------------+-----------------------+
//! | version: u16, LE (2) | kind: u8 (1) | body: postcard (rest) |
//! +----------------------+--------------+-----------------------+
//! ```
//! The version is [`PROTOCOL_VERSION`]; the kind is the message type's [`MessageKind`], so a
//! frame published on the wrong key, or by a process of another version, is refused with a
//! typed error instead of being read as something else. The body is the message in
//! [postcard](https://docs.rs/postcard) (varint integers, little-endian `f64`, fields in
//! declaration order, no field names).
//!
//! # What decoding checks, in order
//! 1. at least the 3-byte header: [`DecodeError::Truncated`];
//! 2. the version: [`DecodeError::Version`];
//! 3. the kind: [`DecodeError::Kind`];
//! 4. the body parses: [`DecodeError::Body`] (postcard's error text);
//! 5. nothing follows the body: [`DecodeError::TrailingBytes`];
//! 6. the message's numbers can be trusted ([`Message::validate`]): [`DecodeError::Invalid`];
//! 7. the frame is the one [`encode`] gives for the value: [`DecodeError::NonCanonical`].
//!
//! Step 7 exists because postcard accepts over-long varints (`0x80 0x00` for 0). Refusing
//! them gives every value exactly one wire form, so frames can be compared as bytes and the
//! fuzz target can check that whatever decodes re-encodes identically.
//!
//! # JSON
//! Intruder samples, poses and commands also have a JSON form for programs outside the
//! project ([`json`]), sent with the Zenoh encoding `application/json`. Receivers decode every
//! payload with [`decode_payload`], which picks the frame decoder or the JSON one by the
//! sample's encoding; both end in the same `validate()`. The JSON forms are not versioned by
//! [`PROTOCOL_VERSION`]: their fields are named, and unknown fields are refused.

mod any;
mod drop_counter;
pub mod json;
mod payload;

use serde::{de::DeserializeOwned, Serialize};

pub use crate::messages::InvalidMessage;
use crate::messages::{
    AgentAlarms, AgentState, Alarms, Announce, Command, Forgotten, IntruderSample, Lateness, Lease, LeaseAck,
    PlanAnnouncement, Pose, SimClock, SimReportMsg, StatusReport, World,
};
use crate::DefenderId;
pub use any::{decode_any, Msg};
pub use drop_counter::DropCounter;
pub use payload::{decode_payload, Encoding, Received, FRAME_ENCODING};

/// The version of the wire format, the first two bytes of every frame.
///
/// Bump it when the bytes of any message change: a field added, removed, reordered or
/// retyped, a kind renumbered, a change of the body format. Then update the golden frames in
/// `protocol/tests/golden.rs` in the same commit. A process refuses frames of any other
/// version ([`DecodeError::Version`]), so mixed versions fail loudly instead of misreading.
///
/// Changelog:
/// - 1: the first format (`IntruderSample` .. `SimReportMsg`, kinds 1 to 12).
/// - 2: the robust law's timing budget: `Grant` gains `period` and `latency_budget`,
///   `AgentState` gains `budget_exceeded` and `over_budget_samples`, `DefenderStatus` gains
///   `sample_age_max`.
/// - 3: `Command` gains `pose_tick`, so that an answer computed from a lost (older) pose shows;
///   `DefenderStatus` gains `budget_exceeded` and `over_budget_samples`.
/// - 4: `IntruderSample` gains `lockstep`, so that an agent measures ages on the clock of the
///   world the sample comes from.
/// - 5: honest lateness. `Grant` gains `tolerance`; `Command` gains `sample_time`,
///   `sample_stamp_ns` and `tolerance`, so whoever executes it can measure the age of what it
///   acts on; the new `Lateness` (kind 13) reports it; alarms are `Alarm`s with a `reason`
///   (and the `defender` of a late one); `DefenderStatus` gains `late`.
/// - 6: the sim bridge's `World` (kind 14): the intruder sample and every pose of an instant in
///   one message, instead of one message each.
/// - 7: several intruders: `IntruderSample` gains `intruder`, the id of the track it is of.
/// - 8: layers at runtime: `Grant` gains `layer` and `intruder` (the track its law answers),
///   `PlannedStretch` gains `layer`, `PlanAnnouncement` gains `layers` (which intruder each
///   layer follows), `Alarm` gains `intruder` and the reasons `outnumbered` and `switching`,
///   `World` gains `others` (the other intruders' samples).
/// - 9: robot dynamics and the agents' own alarms. `Announce` and `AgentState` gain
///   `max_accel` and `position_error`, `Grant` gains `max_accel`, `cruise_speed` and
///   `position_error`; `Command` gains `alarms`, `AgentState` and `DefenderStatus` gain
///   `raised`; the new `AgentAlarms` (kind 15) carries an agent's alarms; `AlarmReason` gains
///   `outside`, `stale_sample`, `stale_pose` and `not_following`.
/// - 10: departed defenders. `StatusReport` gains `departed` (the defenders lost or left, with
///   when, why and what they held); the new `Forgotten` (kind 16) is the coordinator's answer
///   to a forget query.
pub const PROTOCOL_VERSION: u16 = 10;

/// Bytes before the body: the version (2) and the kind (1).
pub const HEADER_LEN: usize = 3;

/// The message type of a frame, its third byte. The numbers are part of the wire format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum MessageKind {
    IntruderSample = 1,
    Pose = 2,
    Announce = 3,
    Lease = 4,
    LeaseAck = 5,
    Command = 6,
    AgentState = 7,
    PlanAnnouncement = 8,
    Alarms = 9,
    StatusReport = 10,
    SimClock = 11,
    SimReport = 12,
    Lateness = 13,
    World = 14,
    AgentAlarms = 15,
    Forgotten = 16,
}

impl MessageKind {
    /// Every kind, in the order of their numbers.
    pub const ALL: [MessageKind; 16] = [
        Self::IntruderSample,
        Self::Pose,
        Self::Announce,
        Self::Lease,
        Self::LeaseAck,
        Self::Command,
        Self::AgentState,
        Self::PlanAnnouncement,
        Self::Alarms,
        Self::StatusReport,
        Self::SimClock,
        Self::SimReport,
        Self::Lateness,
        Self::World,
        Self::AgentAlarms,
        Self::Forgotten,
    ];

    /// The kind's byte in a frame.
    pub const fn byte(self) -> u8 {
        self as u8
    }

    /// The kind a frame's byte names, if any.
    pub fn from_byte(byte: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|kind| kind.byte() == byte)
    }
}

impl std::fmt::Display for MessageKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({self:?})", self.byte())
    }
}

fn describe_kind(byte: u8) -> String {
    MessageKind::from_byte(byte).map_or_else(|| format!("{byte} (unknown)"), |kind| kind.to_string())
}

/// Why a frame was refused. Each variant is one step of [`decode`]'s checks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    #[error("frame of {0} bytes is shorter than its {HEADER_LEN}-byte header")]
    Truncated(usize),
    #[error("frame has protocol version {found}, this build speaks version {expected}")]
    Version { found: u16, expected: u16 },
    #[error("frame holds message kind {}, expected kind {expected}", describe_kind(*found))]
    Kind { found: u8, expected: MessageKind },
    #[error("message body does not decode: {0}")]
    Body(String),
    #[error("{0} bytes follow the message body")]
    TrailingBytes(usize),
    #[error("message is not valid: {0}")]
    Invalid(#[from] InvalidMessage),
    #[error("frame is not in canonical form (an over-long integer encoding)")]
    NonCanonical,
    /// The sample's Zenoh encoding is neither a frame's nor JSON.
    #[error("payload has encoding {0:?}, expected zenoh/bytes (a frame) or application/json")]
    Encoding(String),
    /// JSON for a message type that has no JSON form (only intruder samples, poses and
    /// commands have one).
    #[error("message kind {0} has no JSON form")]
    NoJsonForm(MessageKind),
    /// The JSON is malformed or does not have the form's fields and types (serde_json's
    /// error text, with the line and column).
    #[error("JSON does not decode: {0}")]
    Json(String),
    /// A JSON pose arrived on a key that names no defender.
    #[error("JSON pose on {0}, which names no defender")]
    KeyNamesNoDefender(String),
    /// A message naming one defender arrived on another defender's key: an agent speaks only
    /// for itself (a secured router lets only defender `id` publish on its keys).
    #[error("message names defender {names} but arrived on {key}, another defender's key")]
    ForeignKey { names: String, key: String },
}

mod sealed {
    pub trait Sealed {}
}

/// A type that travels on the wire. Sealed: the list of message types is this crate's.
pub trait Message: Serialize + DeserializeOwned + sealed::Sealed {
    /// The type's byte in a frame.
    const KIND: MessageKind;

    /// Refuses values a receiver must not act on; [`decode`] calls it.
    fn validate(&self) -> Result<(), InvalidMessage>;

    /// The message from its JSON form ([`json`]), before `validate()`; refused for the types
    /// that have none. [`decode_payload`] calls it.
    fn from_json(json: &[u8], received: &Received<'_>) -> Result<Self, DecodeError> {
        let _ = (json, received);
        Err(DecodeError::NoJsonForm(Self::KIND))
    }

    /// The defender the message speaks for or to, for the types that name one: on a key of
    /// one defender ([`crate::keys::defender_of`]) it must be that defender
    /// ([`decode_payload`] refuses it otherwise).
    fn defender(&self) -> Option<&DefenderId> {
        None
    }
}

macro_rules! message_kinds {
    ($($ty:ident => $kind:ident $(@ $field:ident)? $(, json $from_json:path)?;)*) => {$(
        impl sealed::Sealed for $ty {}
        impl Message for $ty {
            const KIND: MessageKind = MessageKind::$kind;
            fn validate(&self) -> Result<(), InvalidMessage> {
                $ty::validate(self)
            }
            $(fn defender(&self) -> Option<&DefenderId> {
                Some(&self.$field)
            })?
            $(fn from_json(json: &[u8], received: &Received<'_>) -> Result<Self, DecodeError> {
                $from_json(json, received)
            })?
        }
    )*};
}

// `@ field`: the message names a defender in `field` (`Message::defender`).
message_kinds! {
    IntruderSample => IntruderSample, json json::intruder_from_json;
    Pose => Pose @ defender, json json::pose_from_json;
    Announce => Announce @ defender;
    Lease => Lease @ defender;
    LeaseAck => LeaseAck @ defender;
    Command => Command @ defender, json json::command_from_json;
    AgentState => AgentState @ defender;
    PlanAnnouncement => PlanAnnouncement;
    Alarms => Alarms;
    StatusReport => StatusReport;
    SimClock => SimClock;
    SimReportMsg => SimReport;
    Lateness => Lateness @ defender;
    World => World;
    AgentAlarms => AgentAlarms @ defender;
    Forgotten => Forgotten @ defender;
}

/// The frame of `msg`: header and postcard body.
pub fn encode<M: Message>(msg: &M) -> Vec<u8> {
    let mut frame = Vec::with_capacity(64);
    frame.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    frame.push(M::KIND.byte());
    postcard::to_extend(msg, frame).expect(
        "postcard cannot fail on protocol messages: every sequence has a known length and no \
         Serialize impl returns a custom error",
    )
}

/// The message in `frame`, after the checks listed in the module documentation. Never
/// panics, whatever the bytes.
pub fn decode<M: Message>(frame: &[u8]) -> Result<M, DecodeError> {
    let (header, body) = frame.split_at_checked(HEADER_LEN).ok_or(DecodeError::Truncated(frame.len()))?;
    let found = u16::from_le_bytes([header[0], header[1]]);
    if found != PROTOCOL_VERSION {
        return Err(DecodeError::Version { found, expected: PROTOCOL_VERSION });
    }
    if header[2] != M::KIND.byte() {
        return Err(DecodeError::Kind { found: header[2], expected: M::KIND });
    }
    let (msg, rest) = postcard::take_from_bytes::<M>(body).map_err(body_error)?;
    if !rest.is_empty() {
        return Err(DecodeError::TrailingBytes(rest.len()));
    }
    msg.validate()?;
    if encode(&msg) != frame {
        return Err(DecodeError::NonCanonical);
    }
    Ok(msg)
}

fn body_error(err: postcard::Error) -> DecodeError {
    match err {
        // Postcard drops the text of serde's custom errors. In these message types the only
        // source of one is a validated name (`DefenderId`) refusing its string, so say that.
        postcard::Error::SerdeDeCustom => DecodeError::Invalid(InvalidMessage::BadName),
        other => DecodeError::Body(other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::SimClock;

    #[test]
    fn kinds_round_trip_through_their_bytes_and_are_numbered_from_one() {
        for (i, kind) in MessageKind::ALL.into_iter().enumerate() {
            assert_eq!(usize::from(kind.byte()), i + 1);
            assert_eq!(MessageKind::from_byte(kind.byte()), Some(kind));
        }
        assert_eq!(MessageKind::from_byte(0), None);
        assert_eq!(MessageKind::from_byte(17), None);
    }

    #[test]
    fn frame_starts_with_version_and_kind() {
        let frame = encode(&SimClock { tick: 1, time: 0.5, done: false });
        assert_eq!(frame[..HEADER_LEN], [0x0a, 0x00, MessageKind::SimClock.byte()]);
    }

    #[test]
    fn errors_read_as_one_sentence() {
        let kind = DecodeError::Kind { found: 2, expected: MessageKind::Command };
        assert_eq!(kind.to_string(), "frame holds message kind 2 (Pose), expected kind 6 (Command)");
        let unknown = DecodeError::Kind { found: 200, expected: MessageKind::Pose };
        assert_eq!(unknown.to_string(), "frame holds message kind 200 (unknown), expected kind 2 (Pose)");
        let version = DecodeError::Version { found: 7, expected: 2 };
        assert_eq!(version.to_string(), "frame has protocol version 7, this build speaks version 2");
    }

    #[test]
    fn over_long_varints_are_refused() {
        // tick 1 written in two bytes (0x81 0x00) instead of one (0x01).
        let mut frame = encode(&SimClock { tick: 1, time: 0.0, done: true });
        frame.splice(3..4, [0x81, 0x00]);
        assert_eq!(decode::<SimClock>(&frame), Err(DecodeError::NonCanonical));
    }
}
