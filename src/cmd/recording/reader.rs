//! A recording read back as far as it goes. A recorder killed (SIGKILL, a crash, a power cut)
//! leaves a file with no summary and perhaps half a record at its end; `report` and `replay`
//! must still give what it holds, and say where it stops.
//!
//! The file is walked record by record (an MCAP record is its opcode, its length on 8 bytes and
//! its body, after the 8-byte magic): a chunk counts only when it is whole and decodes whole
//! (its CRC checked), so a prefix of a file reads the messages of the chunks it holds entirely
//! and no others, and a longer prefix never reads fewer. Reading stops at the first record
//! that is cut short or does not decode; what came before is kept, and [`Extent`] says where
//! and why. Only a file without the MCAP magic is refused.

use std::borrow::Cow;

use mcap::read::{parse_record, ChannelAccumulator};
use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::MAGIC;

use super::{Entry, Origin, ORIGIN};

/// The largest chunk (uncompressed) and record inside one that is read: far more than any
/// chunk `perimeter record` writes (1 MiB and the message that crosses it), so that a damaged
/// length is an error rather than an allocation of its size.
const CHUNK_LIMIT: usize = 64 << 20;

/// Why bytes are not a recording at all.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NotMcap {
    #[error("it is empty")]
    Empty,
    #[error("it does not start with the MCAP magic")]
    NoMagic,
}

/// How much of a recording was read, and why not more.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Extent {
    /// The file's size.
    pub file_bytes: u64,
    /// Where the last record read whole ends (the file's size when it is finished).
    pub bytes_read: u64,
    /// Why reading stopped before a finished file's end (its footer and closing magic), or
    /// `None` when the file is finished.
    pub stopped: Option<String>,
}

impl Extent {
    /// Whether the file ends before a finished recording would (no footer was reached).
    pub fn truncated(&self) -> bool {
        self.stopped.is_some()
    }

    /// One line for stderr when the file is truncated: how much was read and why it stops.
    pub fn notice(&self, file: &str, entries: &[Entry]) -> Option<String> {
        let stopped = self.stopped.as_ref()?;
        let span = match (entries.first(), entries.last()) {
            (Some(first), Some(last)) => format!(
                "{} messages over {:.3} s of log time",
                entries.len(),
                (last.log_time - first.log_time) as f64 * 1e-9
            ),
            _ => "no message".to_string(),
        };
        Some(format!(
            "{file} is truncated (the recorder did not finish it): read {} of {} bytes, {span}; {stopped}",
            self.bytes_read, self.file_bytes
        ))
    }
}

/// The messages of a recording (in file order) and how far it was read.
#[derive(Debug)]
pub struct Read {
    pub entries: Vec<Entry>,
    pub extent: Extent,
}

/// Reads `bytes` as far as they go (see the module's documentation).
pub fn read_bytes(bytes: &[u8]) -> Result<Read, NotMcap> {
    if bytes.is_empty() {
        return Err(NotMcap::Empty);
    }
    if !bytes.starts_with(MAGIC) {
        return Err(NotMcap::NoMagic);
    }
    let mut walk = Walk::default();
    let mut at = MAGIC.len();
    let stopped = loop {
        let Some(header) = bytes.get(at..at + 9) else {
            break Some(if at == bytes.len() {
                format!("it ends after {} whole records, {}", walk.records, walk.missing())
            } else {
                format!("it ends inside the opcode and length of a record at byte {at}")
            });
        };
        let opcode = header[0];
        let mut length = [0; 8];
        length.copy_from_slice(&header[1..]);
        let length = u64::from_le_bytes(length);
        let end = usize::try_from(length).ok().and_then(|n| (at + 9).checked_add(n));
        let Some(body) = end.and_then(|end| bytes.get(at + 9..end)) else {
            break Some(format!(
                "it ends inside a {} record at byte {at} ({} of its {length} bytes)",
                record_name(opcode),
                bytes.len() - at - 9
            ));
        };
        match walk.take(opcode, &bytes[at..at + 9 + body.len()]) {
            Ok(Step::Next) => {
                walk.records += 1;
                at += 9 + body.len();
            }
            Ok(Step::Footer) => {
                at += 9 + body.len();
                let rest = &bytes[at..];
                break match rest {
                    _ if rest == MAGIC => {
                        at = bytes.len();
                        None
                    }
                    _ if MAGIC.starts_with(rest) => Some("it ends inside its closing magic".to_string()),
                    _ => Some(format!(
                        "its footer is followed by {} bytes that are not the MCAP magic",
                        rest.len()
                    )),
                };
            }
            Err(err) => {
                break Some(format!("its {} record at byte {at} does not read: {err}", record_name(opcode)))
            }
        }
    };
    let extent = Extent { file_bytes: bytes.len() as u64, bytes_read: at as u64, stopped };
    Ok(Read { entries: walk.entries, extent })
}

/// What the walk has read so far.
#[derive(Default)]
struct Walk {
    channels: ChannelAccumulator<'static>,
    entries: Vec<Entry>,
    data_ended: bool,
    /// Records read whole.
    records: usize,
}

/// What to do after a record.
enum Step {
    Next,
    Footer,
}

impl Walk {
    /// What a file that stops here lacks.
    fn missing(&self) -> &'static str {
        if self.data_ended {
            "in its summary, before its footer"
        } else {
            "without its data end, summary and footer"
        }
    }

    /// Reads one whole record (its opcode, length and body).
    fn take(&mut self, opcode: u8, record: &[u8]) -> mcap::McapResult<Step> {
        if opcode == op::FOOTER {
            return Ok(Step::Footer);
        }
        // The summary repeats the schemas and channels and holds no message.
        if self.data_ended {
            return Ok(Step::Next);
        }
        match opcode {
            op::CHUNK => {
                let mut chunk = self.chunk(record)?;
                self.entries.append(&mut chunk);
            }
            op::DATA_END => self.data_ended = true,
            _ => {
                if let Some(entry) = self.inner(parse_record(opcode, &record[9..])?)? {
                    self.entries.push(entry);
                }
            }
        }
        Ok(Step::Next)
    }

    /// The messages of a whole chunk record, all or none: its CRC is checked before any of its
    /// records is read (so a damaged one cannot give a length to allocate), and any length in
    /// it past [`CHUNK_LIMIT`] is an error.
    fn chunk(&mut self, record: &[u8]) -> mcap::McapResult<Vec<Entry>> {
        let options = LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(CHUNK_LIMIT);
        let mut reader = LinearReader::new_with_options(options);
        let mut rest = record;
        let mut entries = Vec::new();
        while let Some(event) = reader.next_event() {
            match event? {
                LinearReadEvent::ReadRequest(need) => {
                    let n = need.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                LinearReadEvent::Record { data, opcode } => {
                    if let Some(entry) = self.inner(parse_record(opcode, data)?)? {
                        entries.push(entry);
                    }
                }
            }
        }
        Ok(entries)
    }

    /// Learns a schema or channel, or makes a message an entry; skips the rest.
    fn inner(&mut self, record: Record<'_>) -> mcap::McapResult<Option<Entry>> {
        match record {
            Record::Schema { header, data } => {
                self.channels.add_schema(header, Cow::Owned(data.into_owned()))?
            }
            Record::Channel(channel) => self.channels.add_channel(channel)?,
            Record::Message { header, data } => {
                let channel = self
                    .channels
                    .get(header.channel_id)
                    .ok_or(mcap::McapError::UnknownChannel(header.sequence, header.channel_id))?;
                return Ok(Some(Entry {
                    topic: channel.topic.clone(),
                    schema: channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
                    encoding: channel.message_encoding.clone(),
                    origin: Origin::parse(channel.metadata.get(ORIGIN)),
                    log_time: header.log_time,
                    data: data.into_owned(),
                }));
            }
            _ => {}
        }
        Ok(None)
    }
}

/// A record's kind, for the messages.
fn record_name(opcode: u8) -> Cow<'static, str> {
    let name = match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        other => return Cow::Owned(format!("opcode 0x{other:02x}")),
    };
    Cow::Borrowed(name)
}
