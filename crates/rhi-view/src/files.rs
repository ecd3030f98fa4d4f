//! Writing files safely: a file appears whole or not at all ([`AtomicFile`],
//! [`write_atomic`]), and one writer at a time owns a path ([`PathLock`]).
//!
//! - [`AtomicFile`] writes to a temporary beside the final path,
//!   `.NAME.tmp-<pid>-<n>` (`<pid>` the writing process, `<n>` a counter of that process),
//!   and renames it into place on [`AtomicFile::commit`] after an fsync. Dropped
//!   uncommitted, it removes its temporary; a process killed outright leaves only the
//!   temporary, never a half-written final file. [`temporaries`] lists such leftovers;
//!   [`remove_stale_temporaries`] removes those of dead writers.
//! - [`PathLock`] holds an exclusive lock ([`File::try_lock`]) on `.NAME.lock` beside a
//!   file, or `.rhi.lock` inside a folder. A second writer, another thread or another
//!   process, gets [`ViewError::Locked`]. The lock is released on drop and by the operating
//!   system when the process dies, so a killed writer never leaves a stale lock.

use std::ffi::OsString;
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::ViewError;

/// Counter of the temporaries created by this process (the `<n>` of their names).
static TEMPORARY_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Marker between a file's name and the writer's pid in a temporary's name.
const TEMPORARY_MARKER: &str = ".tmp-";

/// The lock file inside a locked folder.
const FOLDER_LOCK_NAME: &str = ".rhi.lock";

/// How often [`PathLock::acquire`] retries when the lock file is removed under it.
const LOCK_ATTEMPTS: usize = 64;

/// A file written under a temporary name beside its final path and renamed into place
/// by [`AtomicFile::commit`], so readers see the old file or the whole new one, never
/// a part.
///
/// Writes are buffered. [`Seek`] is supported (the MCAP writer needs it). Dropping an
/// uncommitted `AtomicFile` removes its temporary and leaves an existing file at the final
/// path untouched.
///
/// ```no_run
/// # fn main() -> Result<(), rhi_view::ViewError> {
/// use std::io::Write;
/// let mut file = rhi_view::files::AtomicFile::create("results/trials.csv")?;
/// writeln!(file, "seed,drift_cm").map_err(|e| file.io_error(e))?;
/// file.commit()?;
/// # Ok(()) }
/// ```
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    temporary: PathBuf,
    /// `None` once committed (or after a failed commit, whose temporary is then removed).
    file: Option<BufWriter<File>>,
    /// The first error of a write, a flush or a seek, for a writer that reports only its
    /// own later failure (the MCAP writer: "attempted another write after a write method
    /// failed").
    first_error: FirstError,
}

/// The first I/O error of an [`AtomicFile`] (e.g. "No space left on device"), shared with
/// whoever wraps the file in a writer that does not pass the error on.
#[derive(Debug, Clone, Default)]
pub struct FirstError(std::sync::Arc<std::sync::Mutex<Option<String>>>);

impl FirstError {
    /// The error, in words, if one happened.
    pub fn get(&self) -> Option<String> {
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    fn record<T>(&self, result: io::Result<T>) -> io::Result<T> {
        if let Err(e) = &result {
            let mut first = self
                .0
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            first.get_or_insert_with(|| e.to_string());
        }
        result
    }
}

impl AtomicFile {
    /// Creates a new temporary `.NAME.tmp-<pid>-<n>` beside `path`; nothing appears at
    /// `path` until [`AtomicFile::commit`].
    ///
    /// # Errors
    /// [`ViewError::Io`] naming the temporary when it cannot be created (e.g. the folder
    /// does not exist), or [`ViewError::Io`] naming `path` when it has no file name.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, ViewError> {
        let path = path.as_ref().to_path_buf();
        let name = file_name(&path)?;
        let pid = std::process::id();
        loop {
            let n = TEMPORARY_COUNTER.fetch_add(1, Ordering::Relaxed);
            let mut temporary_name = OsString::from(".");
            temporary_name.push(&name);
            temporary_name.push(format!("{TEMPORARY_MARKER}{pid}-{n}"));
            let temporary = path.with_file_name(temporary_name);
            match OpenOptions::new()
                .write(true)
                .read(true)
                .create_new(true)
                .open(&temporary)
            {
                Ok(file) => {
                    return Ok(Self {
                        path,
                        temporary,
                        file: Some(BufWriter::new(file)),
                        first_error: FirstError::default(),
                    });
                }
                // A leftover of an earlier process with the same pid: take the next number.
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
                Err(source) => {
                    return Err(ViewError::Io {
                        path: temporary,
                        source,
                    });
                }
            }
        }
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary being written.
    pub fn temporary_path(&self) -> &Path {
        &self.temporary
    }

    /// The first error of a write, flush or seek of this file, shared: it stays readable
    /// after the file is handed to a writer.
    pub fn first_error(&self) -> FirstError {
        self.first_error.clone()
    }

    /// An I/O error of this file as a [`ViewError::Io`] naming its final path, for callers
    /// of the [`Write`] methods.
    pub fn io_error(&self, source: io::Error) -> ViewError {
        ViewError::Io {
            path: self.path.clone(),
            source,
        }
    }

    /// Flushes and fsyncs the temporary, renames it to the final path (replacing a file
    /// there) and fsyncs the folder (best effort: not every platform can), returning the
    /// final path.
    ///
    /// # Errors
    /// [`ViewError::Io`] naming the temporary when it cannot be flushed or synced, and
    /// [`ViewError::Commit`] when it cannot be renamed; the temporary is removed either way
    /// and the final path keeps its old content.
    pub fn commit(mut self) -> Result<PathBuf, ViewError> {
        let Some(writer) = self.file.take() else {
            return Err(ViewError::Io {
                path: self.temporary.clone(),
                source: io::Error::other("already committed"),
            });
        };
        let outcome = self.persist(writer);
        if outcome.is_err() {
            let _ = std::fs::remove_file(&self.temporary);
        }
        outcome.map(|()| self.path.clone())
    }

    fn persist(&self, writer: BufWriter<File>) -> Result<(), ViewError> {
        let io = |source| ViewError::Io {
            path: self.temporary.clone(),
            source,
        };
        let file = writer.into_inner().map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)?;
        drop(file);
        std::fs::rename(&self.temporary, &self.path).map_err(|source| ViewError::Commit {
            path: self.path.clone(),
            temporary: self.temporary.clone(),
            source,
        })?;
        sync_folder(&self.path);
        Ok(())
    }

    fn writer(&mut self) -> io::Result<&mut BufWriter<File>> {
        self.file
            .as_mut()
            .ok_or_else(|| io::Error::other("the file is already committed"))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let result = self.writer().and_then(|w| w.write(buf));
        self.first_error.record(result)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        let result = self.writer().and_then(|w| w.write_all(buf));
        self.first_error.record(result)
    }

    fn flush(&mut self) -> io::Result<()> {
        let result = self.writer().and_then(BufWriter::flush);
        self.first_error.record(result)
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        let result = self.writer().and_then(|w| w.seek(pos));
        self.first_error.record(result)
    }

    fn stream_position(&mut self) -> io::Result<u64> {
        let result = self.writer().and_then(Seek::stream_position);
        self.first_error.record(result)
    }
}

impl Drop for AtomicFile {
    /// Removes the temporary of an uncommitted file; the final path is left as it was.
    fn drop(&mut self) {
        if let Some(writer) = self.file.take() {
            drop(writer.into_parts());
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

/// Writes `bytes` to `path` atomically: readers see the old file or the new one whole.
///
/// # Errors
/// As [`AtomicFile::create`] and [`AtomicFile::commit`].
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), ViewError> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(bytes).map_err(|e| file.io_error(e))?;
    file.commit()?;
    Ok(())
}

/// The temporaries `.NAME.tmp-*` that writers of `path` left beside it (a writer killed
/// before its commit, or one still writing), newest first by modification time.
///
/// # Errors
/// [`ViewError::Io`] naming the folder when it cannot be listed (a missing folder lists
/// nothing).
pub fn temporaries(path: impl AsRef<Path>) -> Result<Vec<PathBuf>, ViewError> {
    let path = path.as_ref();
    let name = file_name(path)?;
    let mut prefix = OsString::from(".");
    prefix.push(&name);
    prefix.push(TEMPORARY_MARKER);
    let prefix = prefix.to_string_lossy().into_owned();
    let folder = folder_of(path);
    let entries = match std::fs::read_dir(&folder) {
        Ok(entries) => entries,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => {
            return Err(ViewError::Io {
                path: folder,
                source,
            });
        }
    };
    let mut found = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|source| ViewError::Io {
            path: folder.clone(),
            source,
        })?;
        if entry.file_name().to_string_lossy().starts_with(&prefix) {
            let modified = entry.metadata().and_then(|m| m.modified()).ok();
            found.push((modified, entry.path()));
        }
    }
    found.sort_by(|a, b| b.cmp(a));
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

/// Removes the temporaries (`.NAME.tmp-<pid>-<n>`, [`AtomicFile`]) in `folder` whose
/// writer is no longer running, and returns them: what a writer killed before its commit
/// left behind. A temporary of a running process (another writer of a file there, or
/// this process) is left alone, and so is one of a trial log (`.mcap`), which
/// `rhi.io.read_trial_log(recover=True)` can still read. Where a process's liveness cannot
/// be told (not Linux), nothing is removed. Call it while holding the folder's
/// [`PathLock`], so that no writer of the folder's own files is running.
///
/// # Errors
/// [`ViewError::Io`] naming the folder when it cannot be listed, or the temporary when it
/// cannot be removed (a missing folder has none).
pub fn remove_stale_temporaries(folder: impl AsRef<Path>) -> Result<Vec<PathBuf>, ViewError> {
    let folder = folder.as_ref();
    let entries = match std::fs::read_dir(folder) {
        Ok(entries) => entries,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => {
            return Err(ViewError::Io {
                path: folder.to_path_buf(),
                source,
            });
        }
    };
    let mut removed = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|source| ViewError::Io {
            path: folder.to_path_buf(),
            source,
        })?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = temporary_writer(&name) else {
            continue;
        };
        if pid == std::process::id() || !writer_is_gone(pid) {
            continue;
        }
        let path = entry.path();
        match std::fs::remove_file(&path) {
            Ok(()) => removed.push(path),
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(source) => return Err(ViewError::Io { path, source }),
        }
    }
    Ok(removed)
}

/// The writer's pid of a temporary's file name `.NAME.tmp-<pid>-<n>` (not of a log's).
fn temporary_writer(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let (target, tail) = rest.rsplit_once(TEMPORARY_MARKER)?;
    if target.is_empty() || target.ends_with(".mcap") {
        return None;
    }
    let (pid, n) = tail.split_once('-')?;
    n.parse::<u64>().ok()?;
    pid.parse().ok()
}

/// Whether process `pid` is known to be gone.
fn writer_is_gone(pid: u32) -> bool {
    cfg!(target_os = "linux")
        && Path::new("/proc/self").exists()
        && !Path::new("/proc").join(pid.to_string()).exists()
}

/// An exclusive lock on a path (a file, or a folder), held until dropped.
///
/// The lock is [`File::try_lock`] on a lock file: `.NAME.lock` beside a file `NAME`, or
/// `.rhi.lock` inside an existing folder. It excludes other threads of this process as
/// well as other processes, and the operating system releases it when the process dies,
/// so there are no stale locks. The lock file is removed when the lock is dropped
/// (on Unix; elsewhere it stays, empty and unlocked).
#[derive(Debug)]
pub struct PathLock {
    path: PathBuf,
    lock_path: PathBuf,
    file: File,
}

impl PathLock {
    /// Takes the lock of `path` without waiting.
    ///
    /// # Errors
    /// [`ViewError::Locked`] when another thread or process holds it; [`ViewError::Io`]
    /// naming the lock file when it cannot be created or locked (e.g. a missing folder).
    pub fn acquire(path: impl AsRef<Path>) -> Result<Self, ViewError> {
        let path = path.as_ref().to_path_buf();
        let lock_path = if path.is_dir() {
            path.join(FOLDER_LOCK_NAME)
        } else {
            let mut name = OsString::from(".");
            name.push(file_name(&path)?);
            name.push(".lock");
            path.with_file_name(name)
        };
        let io = |source| ViewError::Io {
            path: lock_path.clone(),
            source,
        };
        // A holder removes the lock file before unlocking it, so a file opened just before
        // the removal can be locked once it is gone: retry until the locked file is the
        // one at the lock path. Each retry means another writer came and went.
        for _ in 0..LOCK_ATTEMPTS {
            let file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&lock_path)
                .map_err(io)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(TryLockError::WouldBlock) => {
                    return Err(ViewError::Locked {
                        path: path.clone(),
                        lock: lock_path.clone(),
                    });
                }
                Err(TryLockError::Error(source)) => return Err(io(source)),
            }
            if is_same_file(&file, &lock_path) {
                return Ok(Self {
                    path,
                    lock_path,
                    file,
                });
            }
        }
        Err(io(io::Error::other(format!(
            "the lock file was replaced {LOCK_ATTEMPTS} times while locking it"
        ))))
    }

    /// The locked path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The lock file.
    pub fn lock_path(&self) -> &Path {
        &self.lock_path
    }
}

impl Drop for PathLock {
    /// Removes the lock file while still holding it, then unlocks it.
    fn drop(&mut self) {
        if cfg!(unix) {
            let _ = std::fs::remove_file(&self.lock_path);
        }
        let _ = self.file.unlock();
    }
}

/// Whether the open `file` is the file now at `path` (Unix: same device and inode).
#[cfg(unix)]
fn is_same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(open), Ok(now)) => open.dev() == now.dev() && open.ino() == now.ino(),
        _ => false,
    }
}

/// Elsewhere the lock file is never removed, so the open file is always the one there.
#[cfg(not(unix))]
fn is_same_file(_file: &File, _path: &Path) -> bool {
    true
}

fn file_name(path: &Path) -> Result<OsString, ViewError> {
    path.file_name()
        .map(OsString::from)
        .ok_or_else(|| ViewError::Io {
            path: path.to_path_buf(),
            source: io::Error::new(io::ErrorKind::InvalidInput, "not a file path"),
        })
}

/// The folder holding `path` (`.` for a bare file name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Makes a rename in the folder of `path` durable. Best effort: folders cannot be opened
/// or synced on every platform, and the rename itself has already succeeded.
fn sync_folder(path: &Path) {
    if let Ok(folder) = File::open(folder_of(path)) {
        let _ = folder.sync_all();
    }
}
