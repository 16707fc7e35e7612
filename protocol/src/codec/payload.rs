//! One place that turns a received payload into a message whatever its encoding: the Zenoh
//! encoding of the sample says which decoder applies, a postcard frame ([`decode`]) or a JSON
//! form ([`super::json`]), and both end in the message's `validate()`. The Zenoh shell
//! hands it the encoding's name, the key and its clock; this module knows no Zenoh.

use super::{decode, json::JSON_ENCODING, DecodeError, Message};
use crate::keys;

/// The Zenoh encoding of the project's frames: Zenoh's default, which every publisher of the
/// project sends (it never sets another).
pub const FRAME_ENCODING: &str = "zenoh/bytes";

/// How a payload is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// A frame: header and postcard body ([`super::encode`]); Zenoh encoding `zenoh/bytes`.
    Postcard,
    /// A JSON form ([`super::json`]); Zenoh encoding `application/json`.
    Json,
}

impl Encoding {
    /// The encoding a sample's Zenoh encoding names (its text form, `type` or `type;schema`;
    /// the schema is ignored). Any type but `zenoh/bytes` and `application/json` is refused:
    /// [`DecodeError::Encoding`].
    pub fn from_zenoh(name: &str) -> Result<Self, DecodeError> {
        match name.split_once(';').map_or(name, |(kind, _schema)| kind) {
            FRAME_ENCODING => Ok(Self::Postcard),
            JSON_ENCODING => Ok(Self::Json),
            _ => Err(DecodeError::Encoding(name.to_owned())),
        }
    }
}

/// What the receiver knows of a payload besides its bytes, which a JSON form may need: the
/// key it arrived on (a JSON pose names its defender only there) and the receiver's wall
/// clock on arrival (a JSON intruder sample's stamp).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Received<'a> {
    /// The sample's key expression.
    pub key: &'a str,
    /// The receiver's wall clock when the sample arrived, in nanoseconds since the UNIX epoch.
    pub at_ns: u64,
}

/// The message in `payload`, decoded as `encoding` says: a frame with every check of
/// [`decode`], or a JSON form with the checks of [`super::json`] and then the message's
/// `validate()`. Message types without a JSON form refuse JSON ([`DecodeError::NoJsonForm`]).
/// A message that names a defender, on a key of another one, is refused
/// ([`DecodeError::ForeignKey`]): every receiver gets the rule from here. Never panics,
/// whatever the bytes.
pub fn decode_payload<M: Message>(
    payload: &[u8],
    encoding: Encoding,
    received: &Received<'_>,
) -> Result<M, DecodeError> {
    let msg: M = match encoding {
        Encoding::Postcard => decode(payload)?,
        Encoding::Json => {
            let msg = M::from_json(payload, received)?;
            msg.validate()?;
            msg
        }
    };
    match (msg.defender(), keys::defender_of(received.key)) {
        (Some(names), Some(owner)) if *names != owner => {
            Err(DecodeError::ForeignKey { names: names.to_string(), key: received.key.to_owned() })
        }
        _ => Ok(msg),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{IntruderSample, SimClock};
    use crate::{encode, MessageKind};

    #[test]
    fn encodings_are_read_from_zenohs_names() {
        assert_eq!(Encoding::from_zenoh("zenoh/bytes"), Ok(Encoding::Postcard));
        assert_eq!(Encoding::from_zenoh("application/json"), Ok(Encoding::Json));
        assert_eq!(Encoding::from_zenoh("application/json;intruder"), Ok(Encoding::Json));
        for other in ["text/plain", "application/octet-stream", "", "application/json5"] {
            assert_eq!(Encoding::from_zenoh(other), Err(DecodeError::Encoding(other.into())), "{other}");
        }
        assert_eq!(
            DecodeError::Encoding("text/plain".into()).to_string(),
            "payload has encoding \"text/plain\", expected zenoh/bytes (a frame) or application/json"
        );
    }

    #[test]
    fn each_encoding_goes_to_its_own_decoder() {
        let received = Received { key: "perimeter/north/sim/clock", at_ns: 0 };
        let clock = SimClock { tick: 3, time: 0.5, done: false };
        let frame = encode(&clock);
        assert_eq!(decode_payload::<SimClock>(&frame, Encoding::Postcard, &received), Ok(clock));
        assert!(matches!(
            decode_payload::<SimClock>(&frame, Encoding::Json, &received),
            Err(DecodeError::NoJsonForm(_))
        ));
        let json = br#"{"time": 1, "position": [0, 0]}"#;
        assert!(matches!(
            decode_payload::<IntruderSample>(json, Encoding::Postcard, &received),
            Err(DecodeError::Version { .. })
        ));
        assert!(decode_payload::<IntruderSample>(json, Encoding::Json, &received).is_ok());
        assert_eq!(
            DecodeError::NoJsonForm(MessageKind::SimClock).to_string(),
            "message kind 11 (SimClock) has no JSON form"
        );
    }

    /// A message is refused on another defender's key, in either encoding, whatever its kind,
    /// and kept on its own and on keys of no defender (a query reply, a test's own key).
    #[test]
    fn a_message_naming_another_defender_than_its_key_is_refused() {
        use crate::messages::AgentAlarms;
        use crate::{keys, DefenderId, Site};
        let (site, d1, d2) =
            (Site::new("north").expect("site"), DefenderId::new("d1"), DefenderId::new("d2"));
        let (d1, d2) = (d1.expect("id"), d2.expect("id"));
        let alarms = AgentAlarms { defender: d1.clone(), time: 1.0, epoch: None, raised: Vec::new() };
        let frame = encode(&alarms);
        let on = |key: &str| {
            decode_payload::<AgentAlarms>(&frame, Encoding::Postcard, &Received { key, at_ns: 0 })
        };
        assert_eq!(on(&keys::agent_alarms(&site, &d1)), Ok(alarms.clone()));
        assert_eq!(on("perimeter/north/somewhere"), Ok(alarms.clone()));
        let foreign = keys::agent_alarms(&site, &d2);
        let refused = on(&foreign);
        assert_eq!(refused, Err(DecodeError::ForeignKey { names: "d1".into(), key: foreign.clone() }));
        assert_eq!(
            refused.expect_err("refused").to_string(),
            format!("message names defender d1 but arrived on {foreign}, another defender's key")
        );
        let command = br#"{"defender":"d1","time":0.03,"u":1,"velocity":[1,0],"h_l":0.41,"h_r":0.37,
            "degraded":false,"tick":300,"pose_tick":299,"epoch":{"term":2,"seq":5},"sample_age":0.002,
            "sample_stamp_ns":1099511627776,"tolerance":{"age":0.004,"hold":0.001}}"#;
        let json = decode_payload::<crate::messages::Command>(
            command,
            Encoding::Json,
            &Received { key: &keys::agent_command(&site, &d2), at_ns: 0 },
        );
        assert!(matches!(json, Err(DecodeError::ForeignKey { .. })), "{json:?}");
    }
}
