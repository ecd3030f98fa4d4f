//! [`read`]: every complete message of a trial log, also of one whose writer was killed.
//!
//! The file is read front to back with the mcap crate's linear reader
//! ([`mcap::sans_io::LinearReader`], chunks taken whole), fed exactly the bytes it asks
//! for, so the end of each record it yields is a known byte offset. A file that stops
//! early (no summary, no footer, a record cut in the middle) ends at its last complete
//! record: every message of every complete chunk before it is returned, and
//! [`LogEnd::Truncated`] says how many bytes at the end could not be read. A chunk cut
//! in the middle is dropped whole, as the streaming readers of the official libraries do.
//! Anything else that is wrong (not an MCAP file, a bad CRC, a message that is not
//! JSON on a `json` channel) is an error naming the file and the byte offset. Messages of
//! other encodings (Foxglove's protobuf schemas) are returned as bytes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::McapError;
use mcap::read::{ChannelAccumulator, ChunkReader};
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::ViewError;
use crate::files;

/// One message of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedMessage {
    /// The topic, e.g. `/joints/true`.
    pub topic: String,
    /// The schema name of its channel, e.g. `rhi.Joints` (empty without a schema).
    pub schema_name: String,
    /// Sequence number within its channel.
    pub sequence: u32,
    /// Log time, ns of trial time.
    pub log_time_ns: u64,
    /// Publish time, ns of trial time.
    pub publish_time_ns: u64,
    /// The message encoding of its channel: `json` for the rhi topics, `protobuf` for
    /// those in Foxglove's schemas (`/tf`, `/scene`, `/camera/*`).
    pub message_encoding: String,
    /// The decoded JSON message (`null` for a message that is not JSON).
    pub data: serde_json::Value,
    /// The message's bytes when it is not JSON (empty for JSON messages).
    pub encoded: Vec<u8>,
}

/// One metadata record of a log (e.g. `rhi.trial` with the condition and seed).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoggedMetadata {
    /// The record's name.
    pub name: String,
    /// Its entries.
    pub entries: BTreeMap<String, String>,
}

/// Whether a log file was read to its end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogEnd {
    /// The file ends with its footer and end magic: it was finished.
    Complete,
    /// The file stops before its footer (its writer was killed, or is still writing).
    Truncated {
        /// Bytes from the start of the file to the end of its last complete record: all
        /// that was read.
        readable_bytes: u64,
        /// Bytes after that (a part of a record) that could not be read.
        unreadable_bytes: u64,
    },
}

/// What [`read`] found in a log file.
#[derive(Debug, Clone, PartialEq)]
pub struct LogContents {
    /// The file read.
    pub path: PathBuf,
    /// Every message of the data section, in file order.
    pub messages: Vec<LoggedMessage>,
    /// Every metadata record of the data section, in file order.
    pub metadata: Vec<LoggedMetadata>,
    /// Whether the file was complete.
    pub end: LogEnd,
    /// Size of the file, bytes.
    pub file_bytes: u64,
}

impl LogContents {
    /// Whether the file ends with its footer.
    pub fn is_complete(&self) -> bool {
        self.end == LogEnd::Complete
    }
}

/// Reads every complete message and metadata record of the MCAP log at `path`, whether
/// the file is finished or was cut short (see the [module](self) documentation).
///
/// # Errors
/// [`ViewError::Unfinished`] when `path` does not exist but a writer's temporary of it
/// does (read that temporary to recover it); [`ViewError::Io`] when the file cannot be
/// read; [`ViewError::Log`] naming the byte offset when it is not an MCAP file or is
/// corrupt other than by truncation (bad magic, bad CRC, a record that does not parse,
/// a message on a `json` channel that is not JSON, or one naming an unknown channel).
pub fn read(path: impl AsRef<Path>) -> Result<LogContents, ViewError> {
    let path = path.as_ref();
    let bytes = match std::fs::read(path) {
        Ok(bytes) => bytes,
        Err(source) if source.kind() == std::io::ErrorKind::NotFound => {
            if let Some(temporary) = files::temporaries(path)?.into_iter().next() {
                return Err(ViewError::Unfinished {
                    path: path.to_path_buf(),
                    temporary,
                });
            }
            return Err(ViewError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
        Err(source) => {
            return Err(ViewError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
    };
    Scan::new(path).run(&bytes)
}

/// The state of one pass over a file.
struct Scan<'p> {
    path: &'p Path,
    channels: ChannelAccumulator<'static>,
    messages: Vec<LoggedMessage>,
    metadata: Vec<LoggedMetadata>,
    /// Past the data end record: the summary repeats schemas and channels, and holds no
    /// messages.
    in_summary: bool,
    footer_seen: bool,
}

impl<'p> Scan<'p> {
    fn new(path: &'p Path) -> Self {
        Self {
            path,
            channels: ChannelAccumulator::default(),
            messages: Vec::new(),
            metadata: Vec::new(),
            in_summary: false,
            footer_seen: false,
        }
    }

    fn error(&self, offset: usize, reason: impl std::fmt::Display) -> ViewError {
        ViewError::Log {
            path: self.path.to_path_buf(),
            reason: format!("at byte {offset}: {reason}"),
        }
    }

    fn run(mut self, bytes: &[u8]) -> Result<LogContents, ViewError> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_check_finishes_after_end_magic(true),
        );
        // Bytes handed to the reader. It asks for exactly what its next step needs, and is
        // never given more, so when it yields a record, `fed` is that record's end.
        let mut fed = 0usize;
        // The end of the last complete record (or of the start magic).
        let mut readable = 0usize;
        let magic = bytes.starts_with(mcap::MAGIC);
        loop {
            match reader.next_event() {
                None => break,
                Some(Ok(LinearReadEvent::ReadRequest(need))) => {
                    // Never more than the file holds: a cut record may claim any length.
                    let n = need.min(bytes.len() - fed);
                    reader.insert(n).copy_from_slice(&bytes[fed..fed + n]);
                    reader.notify_read(n);
                    fed += n;
                }
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    let record = mcap::parse_record(opcode, data)
                        .map_err(|e| self.error(readable, format!("record {opcode:#04x}: {e}")))?;
                    self.record(record, readable)?;
                    readable = fed;
                }
                Some(Err(McapError::UnexpectedEof)) if fed == bytes.len() => {
                    if !magic {
                        return Err(self.error(0, "not an MCAP file: too short for its magic"));
                    }
                    let readable = readable.max(mcap::MAGIC.len());
                    return Ok(self.contents(
                        bytes,
                        LogEnd::Truncated {
                            readable_bytes: readable as u64,
                            unreadable_bytes: (bytes.len() - readable) as u64,
                        },
                    ));
                }
                Some(Err(McapError::BadMagic)) => {
                    let at = if self.footer_seen { readable } else { 0 };
                    return Err(self.error(at, "not an MCAP file: bad magic"));
                }
                Some(Err(e)) => return Err(self.error(readable, e)),
            }
        }
        if !self.footer_seen {
            return Err(self.error(readable, "the file ends without a footer"));
        }
        Ok(self.contents(bytes, LogEnd::Complete))
    }

    fn contents(self, bytes: &[u8], end: LogEnd) -> LogContents {
        LogContents {
            path: self.path.to_path_buf(),
            messages: self.messages,
            metadata: self.metadata,
            end,
            file_bytes: bytes.len() as u64,
        }
    }

    /// Takes one record of the file (at byte `offset`); a chunk is read whole.
    fn record(&mut self, record: Record<'_>, offset: usize) -> Result<(), ViewError> {
        match record {
            Record::Chunk { header, data } => {
                if self.in_summary {
                    return Err(self.error(offset, "a chunk after the data end record"));
                }
                let chunk = ChunkReader::new(header, &data)
                    .map_err(|e| self.error(offset, format!("chunk: {e}")))?;
                for inner in chunk {
                    let inner = inner.map_err(|e| self.error(offset, format!("chunk: {e}")))?;
                    if matches!(inner, Record::Chunk { .. }) {
                        return Err(self.error(offset, "a chunk inside a chunk"));
                    }
                    self.record(inner, offset)?;
                }
            }
            Record::Schema { header, data } => {
                self.channels
                    .add_schema_from_slice(header, &data)
                    .map_err(|e| self.error(offset, e))?;
            }
            Record::Channel(channel) => {
                self.channels
                    .add_channel(channel)
                    .map_err(|e| self.error(offset, e))?;
            }
            Record::Message { header, data } => {
                if self.in_summary {
                    return Err(self.error(offset, "a message after the data end record"));
                }
                let channel = self.channels.get(header.channel_id).ok_or_else(|| {
                    self.error(
                        offset,
                        format!("a message on unknown channel {}", header.channel_id),
                    )
                })?;
                let (value, encoded) = if channel.message_encoding == "json" {
                    let value = serde_json::from_slice(&data).map_err(|e| {
                        self.error(
                            offset,
                            format!("{}: not a JSON message: {e}", channel.topic),
                        )
                    })?;
                    (value, Vec::new())
                } else {
                    (serde_json::Value::Null, data.into_owned())
                };
                self.messages.push(LoggedMessage {
                    topic: channel.topic.clone(),
                    schema_name: channel
                        .schema
                        .as_ref()
                        .map(|s| s.name.clone())
                        .unwrap_or_default(),
                    sequence: header.sequence,
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    message_encoding: channel.message_encoding.clone(),
                    data: value,
                    encoded,
                });
            }
            Record::Metadata(metadata) if !self.in_summary => {
                self.metadata.push(LoggedMetadata {
                    name: metadata.name,
                    entries: metadata.metadata,
                });
            }
            Record::DataEnd(_) => self.in_summary = true,
            Record::Footer(_) => self.footer_seen = true,
            _ => {}
        }
        Ok(())
    }
}
