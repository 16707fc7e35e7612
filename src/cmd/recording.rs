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
//!
//! The file must outlive its recorder: chunks are written whole, at least once a second, so
//! a recorder killed mid-run leaves every chunk but its last in the file (and no summary), and
//! [`read`] reads such a file up to its cut and says where that is ([`Extent`]).

pub mod reader;

use std::path::Path;

use anyhow::{anyhow, bail};
use protocol::MessageKind;

pub use reader::Extent;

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

/// A recording read back: its messages in log-time order, and how far the file was read.
#[derive(Debug)]
pub struct Recording {
    pub entries: Vec<Entry>,
    pub extent: Extent,
}

impl Recording {
    /// The one-line warning of a truncated recording at `path`, for stderr.
    pub fn notice(&self, path: &Path) -> Option<String> {
        self.extent.notice(&path.display().to_string(), &self.entries)
    }
}

/// Every message of the recording at `path` that can be read, in log-time order: all of a
/// finished file, and of a truncated one (a recorder killed before it finished) the messages
/// of every chunk before the cut ([`reader`]). A file that is missing, is not MCAP or holds no
/// readable message is a one-line error.
pub fn read(path: &Path) -> anyhow::Result<Recording> {
    let bytes = std::fs::read(path).map_err(|err| anyhow!("cannot read {}: {err}", path.display()))?;
    let reader::Read { mut entries, extent } = reader::read_bytes(&bytes)
        .map_err(|err| anyhow!("{} is not an MCAP recording: {err}", path.display()))?;
    if entries.is_empty() {
        match &extent.stopped {
            Some(stopped) => bail!(
                "{} holds no readable message (it is truncated: read {} of {} bytes; {stopped})",
                path.display(),
                extent.bytes_read,
                extent.file_bytes
            ),
            None => bail!("{} holds no messages", path.display()),
        }
    }
    entries.sort_by_key(|e| e.log_time);
    Ok(Recording { entries, extent })
}

/// The channels of the recording at `path`, from its summary, one line each: topic, schema
/// (and its encoding), message encoding, origin and message count. A file without a summary
/// (not finished) is an error.
pub fn channels(path: &Path) -> anyhow::Result<String> {
    let bytes = std::fs::read(path).map_err(|err| anyhow!("cannot read {}: {err}", path.display()))?;
    if !bytes.starts_with(mcap::MAGIC) {
        bail!("{} is not an MCAP recording: it does not start with the MCAP magic", path.display());
    }
    let unfinished = |why: String| {
        anyhow!(
            "{} has no readable summary ({why}): a recorder that did not finish its file leaves none; `perimeter report` reads what it holds",
            path.display()
        )
    };
    let summary = mcap::Summary::read(&bytes)
        .map_err(|err| unfinished(err.to_string()))?
        .ok_or_else(|| unfinished("none was written".into()))?;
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
