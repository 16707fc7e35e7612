//! The recorder's writing thread: it takes what the Zenoh callbacks hand it through a bounded
//! channel, so that a slow disk never reaches the network (a full channel drops and counts,
//! see [`Feed::push`]), creates each channel when its first message comes, draws the scene,
//! and finishes the file (summary and indexes) when told to stop.
//!
//! The file must survive a recorder that is killed (SIGKILL, a crash) and never finishes it:
//! each chunk is built in memory and written whole (the mcap writer's `disable_seeking`: no
//! placeholder header is left in the file while a chunk fills), and the open chunk is closed
//! and handed to the OS at the latest [`CLOSE_EVERY`] after its first message, even when
//! little comes ([`ChunkClock`], a timer on the channel's wait, besides the writer's own 1 MiB
//! size limit). So a killed recorder loses the open chunk only: its last second.

use std::collections::HashMap;
use std::io::{Seek, Write};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};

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

/// The longest a written message waits in the open chunk before the chunk reaches the file.
pub const CLOSE_EVERY: Duration = Duration::from_secs(1);

/// When the open chunk is due to be closed: [`CLOSE_EVERY`] after its first message.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct ChunkClock {
    opened: Option<Instant>,
}

impl ChunkClock {
    /// A message was written into the open chunk at `now`.
    pub fn wrote(&mut self, now: Instant) {
        self.opened.get_or_insert(now);
    }

    /// How long the writer may wait for its next input before the open chunk is due; `None`
    /// when no chunk is open (it may wait for ever).
    pub fn wait(&self, now: Instant) -> Option<Duration> {
        self.opened.map(|opened| (opened + CLOSE_EVERY).saturating_duration_since(now))
    }

    /// Whether the open chunk is due at `now`.
    pub fn due(&self, now: Instant) -> bool {
        self.wait(now) == Some(Duration::ZERO)
    }

    /// The open chunk was closed.
    pub fn closed(&mut self) {
        self.opened = None;
    }
}

/// The recording being written: the mcap writer, the schemas and channels made so far, the
/// scene, and the open chunk's clock.
pub struct Recorder<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    schemas: HashMap<String, u16>,
    channels: HashMap<ChannelKey, u16>,
    sequence: u32,
    scene: Scene,
    clock: ChunkClock,
    written: Written,
}

/// Starts the recording in `out` (the file at `path`): its magic and header are written and
/// handed to the OS before this returns, so that even a recorder killed at once leaves an MCAP
/// file that readers open.
pub fn create<W: Write + Seek>(out: W, path: &Path) -> anyhow::Result<Recorder<W>> {
    let options =
        mcap::WriteOptions::new().compression_threads(1).disable_seeking(true).library("perimeter record");
    let mut mcap = options.create(out).map_err(|err| anyhow!("{}: {err}", path.display()))?;
    mcap.flush().map_err(|err| anyhow!("writing {}: {err}", path.display()))?;
    Ok(Recorder {
        mcap,
        schemas: HashMap::new(),
        channels: HashMap::new(),
        sequence: 0,
        scene: Scene::default(),
        clock: ChunkClock::default(),
        written: Written::default(),
    })
}

/// Writes everything `rx` brings into the recording (the file at `path`) until
/// [`Input::Stop`] (or every sender is gone), closing the open chunk when its
/// [`ChunkClock`] says; then finishes the file.
pub fn run<W: Write + Seek>(
    mut recorder: Recorder<W>,
    path: &Path,
    rx: Receiver<Input>,
) -> anyhow::Result<Written> {
    let failed = |err: mcap::McapError| anyhow!("writing {}: {err}", path.display());
    loop {
        let input = match recorder.clock.wait(Instant::now()) {
            None => rx.recv().map_err(|_| RecvTimeoutError::Disconnected),
            Some(wait) => rx.recv_timeout(wait),
        };
        match input {
            Ok(Input::Stop) | Err(RecvTimeoutError::Disconnected) => break,
            Ok(input) => recorder.take(input).map_err(failed)?,
            Err(RecvTimeoutError::Timeout) => {}
        }
        if recorder.clock.due(Instant::now()) {
            recorder.close_chunk().map_err(failed)?;
        }
    }
    let (written, _) = recorder.finish().map_err(|err| anyhow!("finishing {}: {err}", path.display()))?;
    Ok(written)
}

impl<W: Write + Seek> Recorder<W> {
    /// Writes one input (not [`Input::Stop`], which [`run`] handles).
    pub fn take(&mut self, input: Input) -> mcap::McapResult<()> {
        match input {
            Input::Frame { key, payload, log_time, origin } => self.frame(&key, &payload, log_time, origin),
            Input::Liveliness { key, alive, log_time } => self.liveliness(&key, alive, log_time),
            Input::Stop => Ok(()),
        }
    }

    /// Closes the open chunk (if any) and hands what the file holds to the OS.
    pub fn close_chunk(&mut self) -> mcap::McapResult<()> {
        self.mcap.flush()?;
        self.clock.closed();
        Ok(())
    }

    /// Finishes the file (the last chunk, the summary and indexes, the footer), flushes it
    /// and gives it back.
    pub fn finish(mut self) -> mcap::McapResult<(Written, W)> {
        self.mcap.finish()?;
        let mut out = self.mcap.into_inner();
        out.flush()?;
        self.written.channels = self.channels.len();
        Ok((self.written, out))
    }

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
        self.clock.wrote(Instant::now());
        self.written.messages += 1;
        Ok(())
    }
}

#[cfg(test)]
#[path = "writer_tests.rs"]
mod tests;
