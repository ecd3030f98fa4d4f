//! The world streams a [`Lab`](crate::Lab) has simulated, kept for reuse: every trial of a
//! sweep, a calibration step or a participant fit that needs the same seed and synchrony
//! views the same stream, so a second sweep on the same lab (a loss evaluation of a fit, a
//! parameter scan) pays for the estimator only. The key is everything that determines a
//! stream besides the lab's fixed configuration: the seed, the synchrony and the number of
//! ticks. Memory is bounded: past [`DEFAULT_STREAM_CACHE_BYTES`] (or the lab's own bound)
//! the least recently used streams are dropped.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use crate::ExperimentError;
use rhi_sim::experimenter::Synchrony;
use rhi_sim::stream::WorldStream;

/// The default bound on the memory of a lab's cached streams, bytes (256 MiB: the streams
/// of about 600 trials of 12 s, see benches/README.md).
pub const DEFAULT_STREAM_CACHE_BYTES: usize = 256 << 20;

/// What determines a cached stream besides the lab: seed, synchrony, ticks.
type Key = (u64, Synchrony, usize);

/// How the cache is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct StreamCacheStats {
    /// Streams held.
    pub streams: usize,
    /// Their estimated size ([`WorldStream::approx_bytes`]), bytes.
    pub bytes: usize,
    /// The bound, bytes.
    pub limit_bytes: usize,
    /// Requests served from the cache.
    pub hits: u64,
    /// Requests that simulated the world.
    pub misses: u64,
}

#[derive(Debug, Default)]
struct Inner {
    streams: HashMap<Key, (Arc<WorldStream>, u64, usize)>,
    bytes: usize,
    clock: u64,
    hits: u64,
    misses: u64,
}

/// The bounded cache of a lab's world streams.
#[derive(Debug)]
pub struct StreamCache {
    inner: Mutex<Inner>,
    limit_bytes: usize,
}

impl Default for StreamCache {
    fn default() -> Self {
        Self::with_limit(DEFAULT_STREAM_CACHE_BYTES)
    }
}

impl StreamCache {
    /// An empty cache holding at most `limit_bytes` (0: nothing is kept).
    #[must_use]
    pub fn with_limit(limit_bytes: usize) -> Self {
        Self {
            inner: Mutex::new(Inner::default()),
            limit_bytes,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        // A panic while holding the lock leaves only counters half-updated: keep going.
        self.inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The stream of `key`, from the cache or by `simulate` (outside the lock, so that
    /// streams of different keys are simulated in parallel), then kept within the bound.
    ///
    /// # Errors
    /// The error of `simulate`.
    pub(crate) fn get_or_simulate(
        &self,
        seed: u64,
        synchrony: Synchrony,
        ticks: usize,
        simulate: impl FnOnce() -> Result<WorldStream, ExperimentError>,
    ) -> Result<Arc<WorldStream>, ExperimentError> {
        let key = (seed, synchrony, ticks);
        if let Some(stream) = self.get(seed, synchrony, ticks) {
            return Ok(stream);
        }
        let stream = Arc::new(simulate()?);
        let bytes = stream.approx_bytes();
        if bytes > self.limit_bytes {
            return Ok(stream);
        }
        let mut inner = self.lock();
        inner.clock += 1;
        let now = inner.clock;
        if let Some(old) = inner.streams.insert(key, (Arc::clone(&stream), now, bytes)) {
            inner.bytes -= old.2;
        }
        inner.bytes += bytes;
        while inner.bytes > self.limit_bytes {
            let Some(oldest) = inner
                .streams
                .iter()
                .min_by_key(|(_, (_, used, _))| *used)
                .map(|(k, _)| *k)
            else {
                break;
            };
            if let Some((_, _, b)) = inner.streams.remove(&oldest) {
                inner.bytes -= b;
            }
        }
        Ok(stream)
    }

    /// The stream of `key` if the cache holds it (a hit), without simulating or keeping
    /// anything (a miss is counted).
    pub(crate) fn get(
        &self,
        seed: u64,
        synchrony: Synchrony,
        ticks: usize,
    ) -> Option<Arc<WorldStream>> {
        let mut inner = self.lock();
        inner.clock += 1;
        let now = inner.clock;
        match inner.streams.get_mut(&(seed, synchrony, ticks)) {
            Some(entry) => {
                entry.1 = now;
                let stream = Arc::clone(&entry.0);
                inner.hits += 1;
                Some(stream)
            }
            None => {
                inner.misses += 1;
                None
            }
        }
    }

    /// The bound, bytes.
    #[must_use]
    pub fn limit_bytes(&self) -> usize {
        self.limit_bytes
    }

    /// Drops every cached stream (the counters are kept).
    pub fn clear(&self) {
        let mut inner = self.lock();
        inner.streams.clear();
        inner.bytes = 0;
    }

    /// The cache's size and counters.
    #[must_use]
    pub fn stats(&self) -> StreamCacheStats {
        let inner = self.lock();
        StreamCacheStats {
            streams: inner.streams.len(),
            bytes: inner.bytes,
            limit_bytes: self.limit_bytes,
            hits: inner.hits,
            misses: inner.misses,
        }
    }
}
