//! [`TrialLog`]: the MCAP file of one trial.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use foxglove::{Context, McapWriterHandle, PartialMetadata, RawChannel, Schema};
use serde::{Deserialize, Serialize};

use super::messages::LogMessage;
use super::topics::Topic;
use crate::ViewError;
use crate::files::{AtomicFile, PathLock};

/// Message encoding of every channel (MCAP well-known encoding).
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every schema (MCAP well-known encoding).
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Compression of the MCAP chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogCompression {
    /// No compression.
    None,
    /// Zstandard (the MCAP default; read by Foxglove and by `mcap` in Python with
    /// `zstandard` installed).
    #[default]
    Zstd,
    /// LZ4 frames.
    Lz4,
}

/// How a [`TrialLog`] writes its file. Write `LogOptions { flush_interval_s: 0.5,
/// ..Default::default() }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LogOptions {
    /// Chunk compression. Default [`LogCompression::Zstd`].
    pub compression: LogCompression,
    /// Target uncompressed size of a chunk, bytes; a chunk is closed once it is larger.
    /// Default 65 536 (64 KiB, about 2 s of a full trial at 20 Hz).
    pub chunk_size_bytes: u64,
    /// Trial time between forced flushes, s: the open chunk is closed and the file
    /// flushed to the operating system, so a process killed without unwinding loses at
    /// most this much (its temporary then lacks its summary; [`crate::log::read`] reads
    /// every complete message of it).
    /// Default 1.0 s; 0 flushes after every message; `inf` never (only chunk size).
    pub flush_interval_s: f64,
    /// Serve the log live as well ([`LiveOptions`]): a Foxglove WebSocket server on the
    /// log's [`Context`], and the writes paced at trial time. Default `None`.
    pub live: Option<LiveOptions>,
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            compression: LogCompression::Zstd,
            chunk_size_bytes: 64 * 1024,
            flush_interval_s: 1.0,
            live: None,
        }
    }
}

/// The live view of a log: the Foxglove SDK's WebSocket server (protocol
/// `foxglove.sdk.v1`) on 127.0.0.1, serving every channel of the log, with the writes
/// paced so that trial time runs `speed` times as fast as the wall clock.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LiveOptions {
    /// TCP port on 127.0.0.1; 0 picks a free one ([`TrialLog::live_port`] tells which).
    /// Default 8765 (Foxglove's default).
    pub port: u16,
    /// Trial seconds per wall-clock second (1 = real time). Default 1.
    pub speed: f64,
    /// Wait for the first client before the log is started: [`TrialLog::create_stoppable`]
    /// serves the (still empty) live view and returns only once a client has connected
    /// (or, with an error, once its stop flag is set; no file is created then). Through
    /// [`TrialLog::create_with`], which has no stop flag, it waits until a client comes.
    /// Default `false`.
    pub wait_for_client: bool,
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            port: 8765,
            speed: 1.0,
            wait_for_client: false,
        }
    }
}

impl LiveOptions {
    /// The slowest pacing: a thousandth of real time (a 12 s trial then lasts 3⅓ hours);
    /// slower is a mistake (`1e-300` would never reach its second message).
    pub const MIN_SPEED: f64 = 1e-3;

    /// Checks the options.
    ///
    /// # Errors
    /// [`ViewError::Config`] naming `log.live.speed` unless it is finite and at least
    /// [`LiveOptions::MIN_SPEED`].
    pub fn validate(&self) -> Result<(), ViewError> {
        if !(self.speed.is_finite() && self.speed >= Self::MIN_SPEED) {
            return Err(ViewError::Config {
                key: "log.live.speed".into(),
                value: self.speed.to_string(),
                reason: format!(
                    "trial seconds per wall-clock second must be finite and at least {} \
                     (1 = real time)",
                    Self::MIN_SPEED
                ),
            });
        }
        Ok(())
    }
}

/// Messages the live server queues for one client before it drops the oldest
/// (`message_backlog_size` of the SDK; its default is 1024): about a second of a trial's
/// channels at 20 Hz, so that a client that stops reading holds a few megabytes (its
/// camera images), not a gigabyte.
pub const LIVE_BACKLOG_MESSAGES: usize = 256;

/// How long closing a live log waits for its clients to take the server's goodbye: a
/// client that does not read (its socket full) would otherwise keep the graceful shutdown
/// waiting for ever. After it, the remaining client tasks are aborted (their connections
/// closed) and the log is finished.
pub const LIVE_SHUTDOWN_TIMEOUT: Duration = Duration::from_millis(100);

/// The longest single sleep of the live pacing, and of the wait for a first client: both
/// poll their stop flag ([`TrialLog::stop_pacing_on`]) at least this often.
const PACE_SLICE: Duration = Duration::from_millis(10);

/// The MCAP log of one trial: one channel per topic, JSON messages, a JSON Schema per
/// message type (schema encoding `jsonschema`), log and publish time in ns of trial time.
///
/// Atomic and locked: the log is written to a temporary beside the final path,
/// `.NAME.tmp-<pid>-<n>` ([`AtomicFile`]), renamed into place when it is finished, and
/// the path is locked for the log's lifetime ([`PathLock`], lock file `.NAME.lock`): a
/// second `TrialLog` on the same path, in another thread or process, fails with
/// [`ViewError::Locked`]. So the final path is never a half-written file, and an existing
/// file there is replaced only by a finished log.
///
/// Crash safety: dropping a `TrialLog` without [`TrialLog::finish`] (an error returned
/// with `?`, a panic unwinding) still finishes the file and renames it into place, so it
/// ends with its summary and holds every message written before. A process killed
/// without unwinding (SIGKILL, `mem::forget`) leaves only its temporary, which holds
/// every chunk flushed before: chunks are closed and flushed every
/// [`LogOptions::flush_interval_s`] of trial time, and [`crate::log::read`] reads them
/// back ([`crate::files::temporaries`] finds the temporary).
///
/// ```no_run
/// # fn main() -> Result<(), rhi_view::ViewError> {
/// use rhi_view::log::{topics, Joints, TrialLog};
/// let mut log = TrialLog::create("trial.mcap")?;
/// log.write(topics::JOINTS_TRUE, 0.05, &Joints { angles_rad: vec![0.1, -1.2, 1.5] })?;
/// let path = log.finish()?;
/// # let _ = path; Ok(()) }
/// ```
pub struct TrialLog {
    path: PathBuf,
    temporary: PathBuf,
    /// The log's own Foxglove context: its channels go to this file's writer and to the
    /// live server only (never to the SDK's global context).
    context: Arc<Context>,
    writer: Option<McapWriterHandle<AtomicFile>>,
    live: Option<Live>,
    /// Topic name → its channel on [`TrialLog::context`].
    channels: HashMap<&'static str, Arc<RawChannel>>,
    /// Encoding buffer, reused.
    buffer: Vec<u8>,
    flush_interval_s: f64,
    last_flush_s: f64,
    messages_written: u64,
    /// The file's first I/O error: the MCAP writer reports only that a later write came
    /// after a failed one, not why (a full disk, a file size limit).
    first_error: crate::files::FirstError,
    /// Held until the log is dropped, after the rename on finish. Declared last so it is
    /// released after the writer.
    _lock: PathLock,
}

impl std::fmt::Debug for TrialLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrialLog")
            .field("path", &self.path)
            .field("temporary", &self.temporary)
            .field("finished", &self.writer.is_none())
            .field("topics", &self.channels.len())
            .field("messages_written", &self.messages_written)
            .field("live_port", &self.live_port())
            .finish_non_exhaustive()
    }
}

/// Topics written once (at the start) that a live client subscribing later still gets:
/// Foxglove draws the arm from `/robot_description` and the image from
/// `/camera/calibration`, and a client cannot subscribe before they are written.
pub const LATCHED_TOPICS: [&str; 2] = ["/robot_description", "/camera/calibration"];

/// A latched message: its channel, its encoded bytes and its log time (ns).
type LatchedMessage = (Arc<RawChannel>, Vec<u8>, u64);

/// The last message of each latched topic, sent to every client that subscribes to it
/// (to that client only: its own sink), so the file holds each message once.
#[derive(Default)]
struct Latched {
    messages: std::sync::Mutex<HashMap<&'static str, LatchedMessage>>,
}

impl foxglove::websocket::ServerListener for Latched {
    fn on_subscribe(
        &self,
        client: foxglove::websocket::Client,
        channel: foxglove::websocket::ChannelView,
    ) {
        let Ok(messages) = self.messages.lock() else {
            return;
        };
        if let Some((raw, data, log_time)) = messages.get(channel.topic()) {
            raw.log_with_meta_to_sink(
                data,
                PartialMetadata::with_log_time(*log_time),
                client.sink_id(),
            );
        }
    }
}

/// The live server of a log and its pacing.
struct Live {
    server: Option<foxglove::WebSocketServerHandle>,
    /// The latched topics' messages, shared with the server's listener.
    latched: Arc<Latched>,
    port: u16,
    speed: f64,
    /// Wall-clock instant of trial time 0, set by the first write.
    start: Option<Instant>,
    /// Once set, the pacing stops waiting (the writes go on unpaced).
    stop: rhi_sim::cancel::Cancel,
}

impl TrialLog {
    /// Starts the log of `path` with [`LogOptions::default`]: locks the path and creates
    /// the temporary; a file at `path` is replaced when the log is finished.
    ///
    /// # Errors
    /// [`ViewError::Locked`] when another `TrialLog` (thread or process) writes `path`,
    /// [`ViewError::Io`] when the lock or temporary file cannot be created (e.g. a missing
    /// folder), [`ViewError::Log`] when the MCAP header cannot be written.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, ViewError> {
        Self::create_with(path, LogOptions::default())
    }

    /// Starts the log of `path` with the given options.
    ///
    /// # Errors
    /// As [`TrialLog::create`], and [`ViewError::Config`] for a zero chunk size or a
    /// negative or NaN flush interval.
    pub fn create_with(path: impl AsRef<Path>, options: LogOptions) -> Result<Self, ViewError> {
        Self::create_stoppable(path, options, &rhi_sim::cancel::Cancel::never())
    }

    /// Starts the log of `path` with the given options and the stop flag `stop` of its
    /// live view ([`TrialLog::stop_pacing_on`]). With [`LiveOptions::wait_for_client`] the
    /// server is started first and this waits until a client has connected; only then is
    /// the file created, so a wait that `stop` ends leaves no file (nor a temporary).
    ///
    /// # Errors
    /// As [`TrialLog::create_with`], and [`ViewError::Sim`] with
    /// [`rhi_sim::SimError::Cancelled`] when `stop` is set while waiting for a client.
    pub fn create_stoppable(
        path: impl AsRef<Path>,
        options: LogOptions,
        stop: &rhi_sim::cancel::Cancel,
    ) -> Result<Self, ViewError> {
        let path = path.as_ref().to_path_buf();
        if options.chunk_size_bytes == 0 {
            return Err(ViewError::Config {
                key: "log.chunk_size_bytes".into(),
                value: "0".into(),
                reason: "must be > 0".into(),
            });
        }
        if options.flush_interval_s.is_nan() || options.flush_interval_s < 0.0 {
            return Err(ViewError::Config {
                key: "log.flush_interval_s".into(),
                value: options.flush_interval_s.to_string(),
                reason: "must be ≥ 0 (inf = never)".into(),
            });
        }
        if let Some(live) = &options.live {
            live.validate()?;
        }
        let lock = PathLock::acquire(&path)?;
        let context = Context::new();
        // The server before the file: a wait for a client stopped by `stop` leaves none.
        let live = match &options.live {
            None => None,
            Some(live) => {
                let latched = Arc::new(Latched::default());
                let server = context
                    .websocket_server()
                    .name(concat!("rhi ", env!("CARGO_PKG_VERSION")))
                    .message_backlog_size(LIVE_BACKLOG_MESSAGES)
                    .listener(latched.clone())
                    .bind("127.0.0.1", live.port)
                    .start_blocking()
                    .map_err(|e| {
                        log_error(
                            &path,
                            format!("cannot serve the live view on 127.0.0.1:{}: {e}", live.port),
                        )
                    })?;
                // Stopped when dropped: by an error below, too.
                let live_view = Live {
                    port: server.port(),
                    server: Some(server),
                    latched,
                    speed: live.speed,
                    start: None,
                    stop: stop.clone(),
                };
                if live.wait_for_client {
                    live_view.wait_for_client()?;
                }
                Some(live_view)
            }
        };
        let file = AtomicFile::create(&path)?;
        let temporary = file.temporary_path().to_path_buf();
        let first_error = file.first_error();
        let compression = match options.compression {
            LogCompression::None => None,
            LogCompression::Zstd => Some(mcap::Compression::Zstd),
            LogCompression::Lz4 => Some(mcap::Compression::Lz4),
        };
        let write_options = mcap::WriteOptions::new()
            .compression(compression)
            // One compression thread per trial: sweeps run trials in parallel already.
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size_bytes))
            // Build each chunk in memory and write it whole: a process killed mid-chunk
            // then leaves a file that ends at a record boundary instead of a chunk with a
            // placeholder header, and a linear reader recovers everything flushed.
            .disable_seeking(true);
        let writer = context
            .mcap_writer_with_options(write_options)
            .create(file)
            .map_err(|e| log_error(&path, format!("cannot start the file: {e}")))?;
        Ok(Self {
            path,
            temporary,
            context,
            writer: Some(writer),
            live,
            channels: HashMap::new(),
            buffer: Vec::new(),
            flush_interval_s: options.flush_interval_s,
            last_flush_s: 0.0,
            messages_written: 0,
            first_error,
            _lock: lock,
        })
    }

    /// Stops the live pacing once `stop` is set (Ctrl-C): a paced write waits at most a
    /// few milliseconds past it, so that the trial's own poll of the flag comes promptly.
    pub fn stop_pacing_on(&mut self, stop: &rhi_sim::cancel::Cancel) {
        if let Some(live) = self.live.as_mut() {
            live.stop = stop.clone();
        }
    }

    /// The port of the live view on 127.0.0.1, if the log serves one.
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(|l| l.port)
    }

    /// The final path of the log (it appears there when the log is finished).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary being written, `.NAME.tmp-<pid>-<n>` beside [`TrialLog::path`].
    pub fn temporary_path(&self) -> &Path {
        &self.temporary
    }

    /// Number of messages written so far.
    pub fn messages_written(&self) -> u64 {
        self.messages_written
    }

    /// Writes `message` on `topic` at trial time `time_s` (log and publish time
    /// round(time_s·10⁹) ns), as JSON with the topic's JSON Schema. The topic's schema and
    /// channel are registered on its first message.
    ///
    /// # Errors
    /// [`ViewError::Log`] when `time_s` is negative or not finite, the message cannot be
    /// serialised, or the file cannot be written.
    pub fn write<M: LogMessage>(
        &mut self,
        topic: Topic<M>,
        time_s: f64,
        message: &M,
    ) -> Result<(), ViewError> {
        let info = topic.info();
        let mut buffer = std::mem::take(&mut self.buffer);
        buffer.clear();
        let encoded = serde_json::to_writer(&mut buffer, message)
            .map_err(|e| log_error(&self.path, format!("{}: cannot serialise: {e}", info.name)));
        let result = encoded.and_then(|()| {
            self.log_bytes(info.name, time_s, &buffer, || {
                (
                    Some(Schema::new(
                        info.schema_name,
                        SCHEMA_ENCODING,
                        (info.schema)().into_bytes(),
                    )),
                    MESSAGE_ENCODING.to_owned(),
                )
            })
        });
        self.buffer = buffer;
        result
    }

    /// Writes a message of one of Foxglove's schemas ([`foxglove::schemas`], protobuf
    /// encoded, e.g. `FrameTransforms` on `/tf`) on `topic` at trial time `time_s`, as
    /// [`TrialLog::write`] does.
    ///
    /// # Errors
    /// As [`TrialLog::write`].
    pub fn write_foxglove<T: foxglove::Encode>(
        &mut self,
        topic: Topic<T>,
        time_s: f64,
        message: &T,
    ) -> Result<(), ViewError> {
        let topic = topic.name();
        let mut buffer = std::mem::take(&mut self.buffer);
        buffer.clear();
        let encoded = message
            .encode(&mut buffer)
            .map_err(|e| log_error(&self.path, format!("{topic}: cannot encode: {e}")));
        let result = encoded.and_then(|()| {
            self.log_bytes(topic, time_s, &buffer, || {
                (T::get_schema(), T::get_message_encoding())
            })
        });
        self.buffer = buffer;
        result
    }

    /// Logs encoded `data` on `topic` (its channel built on first use from `describe`'s
    /// schema and message encoding), then paces and flushes.
    fn log_bytes(
        &mut self,
        topic: &'static str,
        time_s: f64,
        data: &[u8],
        describe: impl FnOnce() -> (Option<Schema>, String),
    ) -> Result<(), ViewError> {
        let log_time = time_to_ns(time_s)
            .ok_or_else(|| log_error(&self.path, format!("{topic}: bad time {time_s} s")))?;
        if self.writer.is_none() {
            return Err(log_error(&self.path, "the log is already finished"));
        }
        let channel = match self.channels.get(topic) {
            Some(channel) => channel,
            None => {
                let (schema, encoding) = describe();
                let channel = self
                    .context
                    .channel_builder(topic)
                    .schema(schema)
                    .message_encoding(encoding)
                    .build_raw()
                    .map_err(|e| log_error(&self.path, format!("channel {topic}: {e}")))?;
                self.channels.entry(topic).or_insert(channel)
            }
        };
        if let Some(live) = self.live.as_mut() {
            live.pace(time_s);
            if LATCHED_TOPICS.contains(&topic)
                && let Ok(mut latched) = live.latched.messages.lock()
            {
                latched.insert(topic, (channel.clone(), data.to_vec(), log_time));
            }
        }
        channel.log_with_meta(data, PartialMetadata::with_log_time(log_time));
        self.messages_written += 1;
        if time_s - self.last_flush_s >= self.flush_interval_s || time_s < self.last_flush_s {
            self.flush()?;
            self.last_flush_s = time_s;
        }
        Ok(())
    }

    /// Writes an MCAP metadata record (e.g. the trial's condition, seed and config as
    /// strings), readable with `iter_metadata` in Python.
    ///
    /// # Errors
    /// [`ViewError::Log`] when the file cannot be written.
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), ViewError> {
        self.writer_ref()?
            .write_metadata(name, entries)
            .map_err(|e| self.file_error(format!("metadata {name}: {e}")))
    }

    /// Closes the open chunk and flushes the temporary to the operating system.
    ///
    /// # Errors
    /// [`ViewError::Log`] when the file cannot be written.
    pub fn flush(&mut self) -> Result<(), ViewError> {
        self.writer_ref()?
            .flush()
            .map_err(|e| self.file_error(format!("cannot flush: {e}")))
    }

    /// Finishes the file (last chunk, summary, footer), fsyncs it, renames it to its
    /// final path and returns that path.
    ///
    /// # Errors
    /// [`ViewError::Log`] when the summary cannot be written, [`ViewError::Io`] when the
    /// file cannot be flushed, [`ViewError::Commit`] when it cannot be renamed. On an error
    /// the temporary is removed and the final path keeps its old content.
    pub fn finish(mut self) -> Result<PathBuf, ViewError> {
        self.close()?;
        Ok(std::mem::take(&mut self.path))
    }

    /// Finishes the file as [`TrialLog::finish`] does, renamed into place, but keeps its
    /// live view serving: the returned [`LiveServer`] (`None` for a log without one) serves
    /// until it is stopped or dropped.
    ///
    /// # Errors
    /// As [`TrialLog::finish`]; the live view is stopped then.
    pub fn finish_serving(mut self) -> Result<(PathBuf, Option<LiveServer>), ViewError> {
        let live = self.live.take();
        self.close()?;
        let server = live.map(|live| LiveServer {
            live,
            _context: self.context.clone(),
            _channels: std::mem::take(&mut self.channels),
        });
        Ok((std::mem::take(&mut self.path), server))
    }

    fn close(&mut self) -> Result<(), ViewError> {
        if let Some(server) = self.live.as_mut().and_then(|l| l.server.take()) {
            stop_live_server(server);
        }
        let Some(writer) = self.writer.take() else {
            return Ok(());
        };
        let file = writer
            .close()
            .map_err(|e| self.file_error(format!("cannot finish: {e}")))?;
        file.commit()?;
        Ok(())
    }

    /// [`ViewError::Log`] of this log with `reason`, and the file's first I/O error where
    /// there was one (what the MCAP writer's own message leaves out).
    fn file_error(&self, reason: String) -> ViewError {
        match self.first_error.get() {
            Some(io) => log_error(
                &self.path,
                format!("{reason} (the first failed write: {io})"),
            ),
            None => log_error(&self.path, reason),
        }
    }

    fn writer_ref(&self) -> Result<&McapWriterHandle<AtomicFile>, ViewError> {
        match self.writer.as_ref() {
            Some(writer) => Ok(writer),
            None => Err(log_error(&self.path, "the log is already finished")),
        }
    }
}

/// The live view of a finished log ([`TrialLog::finish_serving`]), still serving: its
/// clients keep their channels and what they were sent, and a client connecting now is
/// advertised every channel of the log and sent the latched topics ([`LATCHED_TOPICS`]).
/// Stopped by [`LiveServer::stop`] or when dropped.
pub struct LiveServer {
    live: Live,
    _context: Arc<Context>,
    /// The log's channels, kept advertised.
    _channels: HashMap<&'static str, Arc<RawChannel>>,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("port", &self.port())
            .field("clients", &self.client_count())
            .finish_non_exhaustive()
    }
}

impl LiveServer {
    /// The port on 127.0.0.1.
    pub fn port(&self) -> u16 {
        self.live.port
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        self.live.server.as_ref().map_or(0, |s| s.client_count())
    }

    /// Stops the server, as finishing a log does ([`LIVE_SHUTDOWN_TIMEOUT`]).
    pub fn stop(self) {
        drop(self);
    }
}

/// Stops the live server: every client is told the server stops and its tasks end, for
/// at most [`LIVE_SHUTDOWN_TIMEOUT`]; then the shutdown handle is dropped, which aborts
/// the tasks of clients still not done (a client that never reads), closing their
/// connections. The SDK's `ShutdownHandle::wait_blocking` has no timeout, so the handle's
/// future is awaited under `tokio::time::timeout` on a small runtime of its own.
fn stop_live_server(server: foxglove::WebSocketServerHandle) {
    let handle = server.stop();
    match tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()
    {
        Ok(runtime) => {
            // The timer is made inside the runtime (it needs the runtime's clock).
            runtime.block_on(async {
                let _ = tokio::time::timeout(LIVE_SHUTDOWN_TIMEOUT, handle.wait()).await;
            });
        }
        // No runtime: abort at once rather than risk waiting for ever.
        Err(_) => drop(handle),
    }
}

impl Live {
    /// Waits until a client is connected, polling [`Live::stop`] every [`PACE_SLICE`].
    fn wait_for_client(&self) -> Result<(), ViewError> {
        let Some(server) = self.server.as_ref() else {
            return Ok(());
        };
        while server.client_count() == 0 {
            self.stop.check()?;
            std::thread::sleep(PACE_SLICE);
        }
        Ok(())
    }

    /// Sleeps until the wall clock reaches trial time `time_s` (at `speed`), in slices of
    /// [`PACE_SLICE`], returning early once [`Live::stop`] is set.
    fn pace(&mut self, time_s: f64) {
        let start = *self.start.get_or_insert_with(Instant::now);
        let due = Duration::try_from_secs_f64(time_s / self.speed).unwrap_or(Duration::ZERO);
        while let Some(wait) = due.checked_sub(start.elapsed()) {
            if self.stop.is_cancelled() || wait.is_zero() {
                return;
            }
            std::thread::sleep(wait.min(PACE_SLICE));
        }
    }
}

impl Drop for Live {
    /// The SDK's server handle does not stop its server when dropped: a live view dropped
    /// without [`TrialLog::finish`] (an error while starting the log) stops it here.
    fn drop(&mut self) {
        if let Some(server) = self.server.take() {
            stop_live_server(server);
        }
    }
}

impl Drop for TrialLog {
    /// Finishes the file and renames it into place if [`TrialLog::finish`] was not called,
    /// so a trial that fails midway still leaves a complete, readable log at its path.
    /// An error here cannot be returned;
    /// it is reported on stderr.
    fn drop(&mut self) {
        if let Err(e) = self.close() {
            eprintln!("rhi-sim: closing a dropped trial log failed: {e}");
        }
    }
}

/// Trial time in s to MCAP time in ns; `None` when negative, not finite or beyond u64.
fn time_to_ns(time_s: f64) -> Option<u64> {
    let ns = (time_s * 1e9).round();
    // 1.8e19 < u64::MAX ≈ 1.845e19, so the cast below cannot saturate.
    (ns.is_finite() && (0.0..1.8e19).contains(&ns)).then_some(ns as u64)
}

fn log_error(path: &Path, reason: impl Into<String>) -> ViewError {
    ViewError::Log {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::{LiveOptions, LogOptions, TrialLog, time_to_ns};

    #[test]
    fn a_wait_for_a_client_that_is_stopped_leaves_no_file() {
        let dir = std::env::temp_dir().join(format!("rhi-view-wait-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("trial.mcap");
        let stop = rhi_sim::cancel::Cancel::new();
        let stopper = stop.clone();
        let timer = std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(100));
            stopper.cancel();
        });
        let options = LogOptions {
            live: Some(LiveOptions {
                port: 0,
                wait_for_client: true,
                ..LiveOptions::default()
            }),
            ..LogOptions::default()
        };
        let result = TrialLog::create_stoppable(&path, options, &stop);
        timer.join().unwrap();
        assert!(matches!(
            result,
            Err(crate::ViewError::Sim(rhi_sim::SimError::Cancelled))
        ));
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert!(left.is_empty(), "left behind: {left:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn trial_time_converts_to_whole_nanoseconds() {
        assert_eq!(time_to_ns(0.0), Some(0));
        assert_eq!(time_to_ns(0.05), Some(50_000_000));
        assert_eq!(time_to_ns(12.0), Some(12_000_000_000));
        assert_eq!(time_to_ns(-1e-3), None);
        assert_eq!(time_to_ns(f64::NAN), None);
        assert_eq!(time_to_ns(f64::INFINITY), None);
    }
}
