//! The layout of a perimeter recording (an MCAP file), shared by `record`, which writes it,
//! and `report` and `replay`, which read it back.
//!
//! - One channel per Zenoh key that carried a message (the topic is the key), message
//!   encoding `postcard`: the frame exactly as it came (protocol's 3-byte header and postcard
//!   body), with a schema that names the message type (`perimeter.World`, ...) and no schema
//!   data (postcard is not self-describing; the type's definition is protocol's). A frame that
//!   does not decode is kept raw, under the schema `perimeter.Undecodable`, and counted.
//! - The channel's metadata says where a message came from (`origin`): `put` for a published
//!   message, `reply` for a recorded answer to one of the recorder's own queries (the plan, the
//!   leases, the agents' states, and the coordinator's status every second).
//! - One channel per liveliness token (the topic is the token's key), encoding `json`, schema
//!   `perimeter.Liveliness`: `{"alive": true|false}` at each change.
//! - `foxglove/scene` (`foxglove.SceneUpdate`) and `foxglove/alarms` (`foxglove.Log`), JSON,
//!   for Foxglove and Lichtblick; derived from the rest, and never replayed.
//!
//! Log time is the recorder's wall clock when the message arrived (ns since the UNIX epoch);
//! publish time is the publisher's own wall-clock stamp where the message carries one (a
//! `World`'s or `IntruderSample`'s `stamp_ns`), the log time otherwise.

use std::path::Path;

use anyhow::{anyhow, bail};
use protocol::MessageKind;

/// The message encoding of the protocol's frames.
pub const POSTCARD: &str = "postcard";
/// The message encoding of the liveliness and Foxglove channels.
pub const JSON: &str = "json";
/// The schema encoding of the JSON channels' schemas.
pub const JSONSCHEMA: &str = "jsonschema";
/// The schema of a liveliness token's changes.
pub const LIVELINESS: &str = "perimeter.Liveliness";
/// The schema of frames that did not decode.
pub const UNDECODABLE: &str = "perimeter.Undecodable";
/// The channel metadata key that says where a message came from.
pub const ORIGIN: &str = "origin";
/// The scene, for Foxglove's 3D panel.
pub const SCENE_TOPIC: &str = "foxglove/scene";
pub const SCENE_SCHEMA: &str = "foxglove.SceneUpdate";
/// The alarms, for Foxglove's log panel.
pub const LOG_TOPIC: &str = "foxglove/alarms";
pub const LOG_SCHEMA: &str = "foxglove.Log";
/// Foxglove's schemas, written as JSON Schema (assets/foxglove/).
pub const SCENE_JSON_SCHEMA: &str = include_str!("../../assets/foxglove/SceneUpdate.json");
pub const LOG_JSON_SCHEMA: &str = include_str!("../../assets/foxglove/Log.json");
pub const LIVELINESS_JSON_SCHEMA: &str = include_str!("../../assets/perimeter/Liveliness.json");

/// Where a recorded message came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Origin {
    /// Published on its key.
    Put,
    /// An answer to the recorder's query.
    Reply,
}

impl Origin {
    pub fn as_str(self) -> &'static str {
        match self {
            Origin::Put => "put",
            Origin::Reply => "reply",
        }
    }

    fn parse(text: Option<&String>) -> Origin {
        match text.map(String::as_str) {
            Some("reply") => Origin::Reply,
            _ => Origin::Put,
        }
    }
}

/// The schema name of a message kind: `perimeter.` and the type's name.
pub fn schema_name(kind: MessageKind) -> String {
    format!("perimeter.{kind:?}")
}

/// One message of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub topic: String,
    pub schema: String,
    pub encoding: String,
    pub origin: Origin,
    pub log_time: u64,
    pub data: Vec<u8>,
}

impl Entry {
    /// A frame of the protocol (not a liveliness change nor a Foxglove message).
    pub fn is_frame(&self) -> bool {
        self.encoding == POSTCARD
    }

    /// A liveliness change: the token's key and whether it appeared.
    pub fn liveliness(&self) -> Option<(&str, bool)> {
        if self.schema != LIVELINESS {
            return None;
        }
        let value: serde_json::Value = serde_json::from_slice(&self.data).ok()?;
        Some((self.topic.as_str(), value.get("alive")?.as_bool()?))
    }
}

/// Every message of the recording at `path`, in log-time order. A file that is missing, is
/// not MCAP, or is cut short is a one-line error.
pub fn read(path: &Path) -> anyhow::Result<Vec<Entry>> {
    let bytes = std::fs::read(path).map_err(|err| anyhow!("cannot read {}: {err}", path.display()))?;
    let stream = mcap::MessageStream::new(&bytes)
        .map_err(|err| anyhow!("{} is not an MCAP recording: {err}", path.display()))?;
    let mut entries = Vec::new();
    for message in stream {
        let message =
            message.map_err(|err| anyhow!("{} is not a valid MCAP recording: {err}", path.display()))?;
        let channel = &message.channel;
        entries.push(Entry {
            topic: channel.topic.clone(),
            schema: channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
            encoding: channel.message_encoding.clone(),
            origin: Origin::parse(channel.metadata.get(ORIGIN)),
            log_time: message.log_time,
            data: message.data.into_owned(),
        });
    }
    if entries.is_empty() {
        bail!("{} holds no messages", path.display());
    }
    entries.sort_by_key(|e| e.log_time);
    Ok(entries)
}

/// The channels of the recording at `path`, from its summary, one line each: topic, schema
/// (and its encoding), message encoding, origin and message count. A file without a summary
/// (not finished) is an error.
pub fn channels(path: &Path) -> anyhow::Result<String> {
    let bytes = std::fs::read(path).map_err(|err| anyhow!("cannot read {}: {err}", path.display()))?;
    let summary = mcap::Summary::read(&bytes)
        .map_err(|err| anyhow!("{} is not a valid MCAP recording: {err}", path.display()))?
        .ok_or_else(|| anyhow!("{} has no summary (the recorder did not finish it)", path.display()))?;
    let counts = summary.stats.map(|s| s.channel_message_counts).unwrap_or_default();
    let mut channels: Vec<_> = summary.channels.values().collect();
    channels.sort_by(|a, b| a.topic.cmp(&b.topic));
    let mut out = format!(
        "{:<44} {:<24} {:<10} {:<8} {:<6} {:>8}\n",
        "topic", "schema", "(encoding)", "encoding", "origin", "messages"
    );
    for c in channels {
        let (schema, encoding) =
            c.schema.as_ref().map_or(("", ""), |s| (s.name.as_str(), s.encoding.as_str()));
        let origin = c.metadata.get(ORIGIN).map_or("", String::as_str);
        let n = counts.get(&c.id).copied().unwrap_or(0);
        out += &format!(
            "{:<44} {schema:<24} {encoding:<10} {:<8} {origin:<6} {n:>8}\n",
            c.topic, c.message_encoding
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_schema_names_its_kind() {
        assert_eq!(schema_name(MessageKind::World), "perimeter.World");
    }

    #[test]
    fn the_schemas_are_json() {
        for schema in [SCENE_JSON_SCHEMA, LOG_JSON_SCHEMA, LIVELINESS_JSON_SCHEMA] {
            let value: serde_json::Value = serde_json::from_str(schema).expect("a schema is JSON");
            assert_eq!(value["type"], "object");
        }
    }
}
