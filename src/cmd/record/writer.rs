//! The recorder's writing thread: it takes what the Zenoh callbacks hand it through a bounded
//! channel, so that a slow disk never reaches the network (a full channel drops and counts,
//! see [`Feed::push`]), creates each channel when its first message comes, draws the scene,
//! and finishes the file (summary and indexes) when told to stop.

use std::collections::HashMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::Arc;

use anyhow::anyhow;
use mcap::records::MessageHeader;
use protocol::{decode_any, MessageKind};
use serde_json::Value;

use super::scene::Scene;
use crate::cmd::recording::{
    schema_name, Origin, JSON, JSONSCHEMA, LIVELINESS, LIVELINESS_JSON_SCHEMA, LOG_JSON_SCHEMA, LOG_SCHEMA,
    LOG_TOPIC, ORIGIN, POSTCARD, SCENE_JSON_SCHEMA, SCENE_SCHEMA, SCENE_TOPIC, UNDECODABLE,
};

/// What the writer is handed.
pub enum Input {
    /// A frame on `key`, as it came.
    Frame { key: String, payload: Vec<u8>, log_time: u64, origin: Origin },
    /// A liveliness token appeared or vanished.
    Liveliness { key: String, alive: bool, log_time: u64 },
    /// Finish the file.
    Stop,
}

/// Counters the terminal display and the final summary read: arrivals by kind (index 0 for
/// frames of no known kind, the kind's byte otherwise, [`LIVELINESS_SLOT`] for tokens), and
/// what the full channel dropped.
#[derive(Default)]
pub struct Counters {
    pub arrived: [AtomicU64; 16],
    pub dropped: AtomicU64,
}

/// The counters' slot of liveliness changes.
pub const LIVELINESS_SLOT: usize = 15;

impl Counters {
    /// The name of a slot, for the display.
    pub fn slot_name(slot: usize) -> String {
        match slot {
            LIVELINESS_SLOT => "liveliness".to_string(),
            _ => MessageKind::from_byte(slot as u8).map_or("undecodable".to_string(), |k| format!("{k:?}")),
        }
    }

    /// A snapshot of the arrivals.
    pub fn arrivals(&self) -> [u64; 16] {
        std::array::from_fn(|i| self.arrived[i].load(Ordering::Relaxed))
    }
}

/// The sending side, cloned into every callback.
#[derive(Clone)]
pub struct Feed {
    tx: SyncSender<Input>,
    counters: Arc<Counters>,
}

impl Feed {
    pub fn new(tx: SyncSender<Input>, counters: Arc<Counters>) -> Self {
        Self { tx, counters }
    }

    /// Hands `input` to the writer without ever waiting: a full channel drops it and counts.
    pub fn push(&self, input: Input) {
        let slot = match &input {
            Input::Frame { payload, .. } => {
                payload.get(2).and_then(|&b| MessageKind::from_byte(b)).map_or(0, |k| usize::from(k.byte()))
            }
            Input::Liveliness { .. } => LIVELINESS_SLOT,
            Input::Stop => return,
        };
        self.counters.arrived[slot].fetch_add(1, Ordering::Relaxed);
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) = self.tx.try_send(input) {
            self.counters.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Tells the writer to finish; waits for room (the caller is not a Zenoh thread).
    pub fn stop(&self) {
        let _ = self.tx.send(Input::Stop);
    }
}

/// What the written file holds.
#[derive(Debug, Default, Clone, Copy)]
pub struct Written {
    pub messages: u64,
    pub undecodable: u64,
    pub channels: usize,
    pub scene_updates: u64,
    pub logs: u64,
}

/// A channel's identity: its topic, schema and origin.
type ChannelKey = (String, String, Origin);

struct Recorder {
    mcap: mcap::Writer<BufWriter<File>>,
    schemas: HashMap<String, u16>,
    channels: HashMap<ChannelKey, u16>,
    sequence: u32,
    scene: Scene,
    written: Written,
}

/// Writes everything `rx` brings into `file` (at `path`) until [`Input::Stop`] (or every
/// sender is gone).
pub fn run(file: File, path: &Path, rx: Receiver<Input>) -> anyhow::Result<Written> {
    let options = mcap::WriteOptions::new().compression_threads(1).library("perimeter record");
    let mcap = options.create(BufWriter::new(file)).map_err(|err| anyhow!("{}: {err}", path.display()))?;
    let mut recorder = Recorder {
        mcap,
        schemas: HashMap::new(),
        channels: HashMap::new(),
        sequence: 0,
        scene: Scene::default(),
        written: Written::default(),
    };
    while let Ok(input) = rx.recv() {
        match input {
            Input::Frame { key, payload, log_time, origin } => {
                recorder.frame(&key, &payload, log_time, origin)
            }
            Input::Liveliness { key, alive, log_time } => recorder.liveliness(&key, alive, log_time),
            Input::Stop => break,
        }
        .map_err(|err| anyhow!("writing {}: {err}", path.display()))?;
    }
    recorder.mcap.finish().map_err(|err| anyhow!("finishing {}: {err}", path.display()))?;
    recorder.written.channels = recorder.channels.len();
    Ok(recorder.written)
}

impl Recorder {
    fn frame(&mut self, key: &str, payload: &[u8], log_time: u64, origin: Origin) -> mcap::McapResult<()> {
        let (schema, publish_time) = match decode_any(payload) {
            Ok(msg) => {
                if let Some(log) = self.scene.feed(&msg, log_time) {
                    self.json(LOG_TOPIC, LOG_SCHEMA, LOG_JSON_SCHEMA, &log, log_time)?;
                    self.written.logs += 1;
                }
                (schema_name(msg.kind()), msg.stamp_ns().unwrap_or(log_time))
            }
            Err(err) => {
                tracing::debug!(key, error = %err, "recording an undecodable frame raw");
                self.written.undecodable += 1;
                (UNDECODABLE.to_string(), log_time)
            }
        };
        let channel = self.channel((key.to_string(), schema, origin), "", POSTCARD)?;
        self.write(channel, payload, log_time, publish_time)?;
        if let Some(update) = self.scene.update_due(log_time) {
            self.json(SCENE_TOPIC, SCENE_SCHEMA, SCENE_JSON_SCHEMA, &update, log_time)?;
            self.written.scene_updates += 1;
        }
        Ok(())
    }

    fn liveliness(&mut self, key: &str, alive: bool, log_time: u64) -> mcap::McapResult<()> {
        let body = serde_json::json!({ "alive": alive });
        self.json(key, LIVELINESS, LIVELINESS_JSON_SCHEMA, &body, log_time)
    }

    fn json(
        &mut self,
        topic: &str,
        schema: &str,
        data: &str,
        body: &Value,
        log_time: u64,
    ) -> mcap::McapResult<()> {
        let channel = self.channel((topic.to_string(), schema.to_string(), Origin::Put), data, JSON)?;
        self.write(channel, body.to_string().as_bytes(), log_time, log_time)
    }

    /// The channel of `key`, created with its schema (`schema_data` in JSON Schema, or none).
    fn channel(&mut self, key: ChannelKey, schema_data: &str, encoding: &str) -> mcap::McapResult<u16> {
        if let Some(&id) = self.channels.get(&key) {
            return Ok(id);
        }
        let schema = match self.schemas.get(&key.1) {
            Some(&id) => id,
            None => {
                let encoding = if schema_data.is_empty() { "" } else { JSONSCHEMA };
                let id = self.mcap.add_schema(&key.1, encoding, schema_data.as_bytes())?;
                self.schemas.insert(key.1.clone(), id);
                id
            }
        };
        let metadata = [(ORIGIN.to_string(), key.2.as_str().to_string())].into_iter().collect();
        let id = self.mcap.add_channel(schema, &key.0, encoding, &metadata)?;
        self.channels.insert(key, id);
        Ok(id)
    }

    fn write(
        &mut self,
        channel_id: u16,
        data: &[u8],
        log_time: u64,
        publish_time: u64,
    ) -> mcap::McapResult<()> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader { channel_id, sequence: self.sequence, log_time, publish_time };
        self.mcap.write_to_known_channel(&header, data)?;
        self.written.messages += 1;
        Ok(())
    }
}
