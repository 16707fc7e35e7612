//! One place that turns a received payload into a message whatever its encoding: the Zenoh
//! encoding of the sample says which decoder applies, a postcard frame ([`decode`]) or a JSON
//! form ([`super::json`]), and both end in the message's `validate()`. The network layer
//! hands it the encoding's name, the key and its clock; this module knows no Zenoh.

use super::{decode, json::JSON_ENCODING, DecodeError, Message};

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
/// Never panics, whatever the bytes.
pub fn decode_payload<M: Message>(
    payload: &[u8],
    encoding: Encoding,
    received: &Received<'_>,
) -> Result<M, DecodeError> {
    match encoding {
        Encoding::Postcard => decode(payload),
        Encoding::Json => {
            let msg = M::from_json(payload, received)?;
            msg.validate()?;
            Ok(msg)
        }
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
}
