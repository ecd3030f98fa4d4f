//! Result folders that are never half-written, never shared by two runs, and resumable.
//!
//! A [`ResultDir`] is an output folder owned by one run:
//!
//! - **Locked.** The run holds [`PathLock`] on the folder (`DIR/.rhi.lock`) from
//!   [`ResultDir::open`] to the end: a second writer, another thread or another process,
//!   gets [`rhi_view::ViewError::Locked`]. The operating system releases the lock when the process
//!   dies.
//! - **Atomic files.** Every table and figure is written under a temporary name in the
//!   folder, flushed and renamed into place ([`rhi_view::files`]); figures are drawn into a
//!   staging folder inside `DIR` and renamed out of it. A reader sees a file's old content
//!   or its whole new content, never a part.
//! - **A manifest**, `DIR/rhi-manifest.json` ([`Manifest`], [`MANIFEST_FILE`]): the
//!   command, a hash of its configuration, the rhi version, start and end times, the files
//!   of the run, and `complete`, which becomes `true` only after every file is in place.
//!   A new run into a folder with a manifest first removes the files that manifest lists
//!   (they are rhi's own outputs), so a folder never holds the tables of one run beside
//!   the figures of another; files rhi did not write are left alone.
//!   The manifest names each file *before* it is written, so that across kills, resumes
//!   and failed writes it always lists every file the folder holds from rhi (a listed
//!   file that never appeared is harmless: removing it finds nothing).
//! - **A journal of finished trials**, `DIR/.rhi-journal.jsonl` ([`Journal`]): one JSON
//!   line per finished trial, written as it finishes, each carrying the configuration
//!   hash of its study. A run that is killed or interrupted can be resumed
//!   ([`ResultDir::open`] with `resume`): the manifest must name the same command and
//!   configuration hash, every journal line must carry that hash and be the trial of its
//!   condition, and only the missing trials are run; the tables are then the same, byte
//!   for byte, as an uninterrupted run's (every trial is deterministic given its
//!   condition). A run without `resume` never reads a journal: it starts a new one. A
//!   last line cut short (a kill or a full disk in the middle of an append) is cut off
//!   before the resumed run appends. The journal, like every result file, is never
//!   written through a symbolic link. Opened with an index of its lines
//!   ([`ResultDir::journal_indexed`]), it also holds the run's rows: the tables are read
//!   back from it in order ([`Journal::into_rows`]), so a study's memory does not grow
//!   with its trials.
//! - **No leftovers.** Temporaries of writers that died before their commit
//!   (`.NAME.tmp-<pid>-<n>`, [`rhi_view::files::remove_stale_temporaries`]) are removed
//!   when the next run opens the folder.

use crate::ExperimentError;
use crate::config::Condition;
use crate::protocol::TrialRow;
use crate::sweep::Conditions;
use rhi_view::files::{PathLock, write_atomic};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fs::{File, OpenOptions};
use std::io::{self, BufRead, BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::SystemTime;

/// The manifest's file name inside a result folder.
pub const MANIFEST_FILE: &str = "rhi-manifest.json";

/// The journal's file name inside a result folder.
pub const JOURNAL_FILE: &str = ".rhi-journal.jsonl";

/// The staging folder's name inside a result folder (figures are drawn there, then
/// renamed into place).
pub const STAGING_DIR: &str = ".rhi-staging";

/// The version of the manifest's format.
pub const MANIFEST_FORMAT: u32 = 1;

/// What a result folder says about the run that wrote it (`rhi-manifest.json`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// The format of this file ([`MANIFEST_FORMAT`]).
    pub format: u32,
    /// The command that wrote the folder, e.g. `rhi sweep` or `rhi.Lab.replicate`.
    pub command: String,
    /// SHA-256 (hex) of the run's configuration ([`config_hash`]): a resumed run must
    /// have the same.
    pub config_hash: String,
    /// The rhi version that wrote the folder.
    pub rhi_version: String,
    /// When the run started (RFC 3339, UTC).
    pub started: String,
    /// When the last file was in place (RFC 3339, UTC); `None` while running.
    pub finished: Option<String>,
    /// The trials of the run.
    pub trials: usize,
    /// The files of the run, relative to the folder, in the order written.
    pub files: Vec<String>,
    /// `true` once every file of the run is in place; written last.
    pub complete: bool,
}

/// SHA-256 (hex) of a configuration's JSON (serde order; the same configuration always
/// gives the same hash), and of anything else that decides the run's rows (e.g. a
/// command's overriding flags, already folded into the configuration by the caller).
///
/// # Errors
/// [`ExperimentError::Config`] if the configuration cannot be serialised (it always can).
pub fn config_hash<T: Serialize>(config: &T) -> Result<String, ExperimentError> {
    let text = serde_json::to_string(config).map_err(|e| ExperimentError::Config {
        key: "config".to_owned(),
        value: String::new(),
        reason: format!("cannot be serialised for its hash: {e}"),
    })?;
    let digest = Sha256::digest(text.as_bytes());
    Ok(digest.iter().map(|b| format!("{b:02x}")).collect())
}

/// The current time as RFC 3339 (UTC, seconds).
fn now() -> String {
    humantime::format_rfc3339_seconds(SystemTime::now()).to_string()
}

fn io_at(path: &Path) -> impl Fn(io::Error) -> ExperimentError + '_ {
    move |source| ExperimentError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// An output folder owned by one run (module documentation).
#[derive(Debug)]
pub struct ResultDir {
    dir: PathBuf,
    manifest: Manifest,
    // Held to the end of the run: a second writer gets `rhi_view::ViewError::Locked`.
    _lock: PathLock,
}

impl ResultDir {
    /// Creates (if needed) and locks `dir` for a run of `command` with configuration hash
    /// `hash` and `trials` trials, and writes its manifest with `complete: false`.
    ///
    /// Without `resume`, the files an earlier manifest lists and its journal are removed
    /// first. With `resume`, the folder's manifest must be of the same command and hash;
    /// its journal is kept ([`ResultDir::journal`] reads it back).
    ///
    /// # Errors
    /// [`rhi_view::ViewError::Locked`] if another writer holds the folder; [`ExperimentError::Io`] naming
    /// the file that cannot be created, read or removed; [`ExperimentError::Config`] with key
    /// `resume` if there is nothing to resume or the folder holds another study.
    pub fn open(
        dir: &Path,
        command: &str,
        hash: &str,
        trials: usize,
        resume: bool,
    ) -> Result<Self, ExperimentError> {
        std::fs::create_dir_all(dir).map_err(io_at(dir))?;
        let lock = PathLock::acquire(dir)?;
        let manifest_path = dir.join(MANIFEST_FILE);
        let old = read_manifest(&manifest_path)?;
        let resume_error = |reason: String| ExperimentError::Config {
            key: "resume".to_owned(),
            value: dir.display().to_string(),
            reason,
        };
        if resume {
            match &old {
                None => {
                    return Err(resume_error(format!(
                        "there is nothing to resume: the folder has no {MANIFEST_FILE} \
                         (run without --resume)"
                    )));
                }
                Some(m) if m.command != command || m.config_hash != hash => {
                    return Err(resume_error(format!(
                        "the folder holds a run of `{}` with configuration {}, not this \
                         `{command}` with configuration {}: resume with the same \
                         command and configuration, or write elsewhere",
                        m.command,
                        short(&m.config_hash),
                        short(hash)
                    )));
                }
                Some(_) => {}
            }
        } else if let Some(m) = &old {
            // Only plain names inside the folder: a hand-edited manifest naming `../x` or
            // an absolute path never makes rhi remove a file elsewhere.
            for name in m.files.iter().filter(|n| is_plain_name(n)) {
                remove_if_present(&dir.join(name))?;
            }
        }
        if !resume {
            // A journal belongs to the run that wrote it: a new run never reuses one, with
            // or without a manifest beside it.
            remove_if_present(&dir.join(JOURNAL_FILE))?;
        }
        // Writers of this folder hold its lock, so a temporary here whose writer is gone
        // was left by a killed run.
        rhi_view::files::remove_stale_temporaries(dir)?;
        // Leftovers of an interrupted run's figures.
        let staging = dir.join(STAGING_DIR);
        if staging.exists() {
            std::fs::remove_dir_all(&staging).map_err(io_at(&staging))?;
        }
        let manifest = Manifest {
            format: MANIFEST_FORMAT,
            command: command.to_owned(),
            config_hash: hash.to_owned(),
            rhi_version: env!("CARGO_PKG_VERSION").to_owned(),
            started: match (&old, resume) {
                (Some(m), true) => m.started.clone(),
                _ => now(),
            },
            finished: None,
            trials,
            // A resumed run keeps listing what the earlier run left in the folder (its
            // tables, figures, journal): they are rhi's, whether or not this run rewrites
            // them, and a later run must find them listed to remove them.
            files: match (&old, resume) {
                (Some(m), true) => m
                    .files
                    .iter()
                    .filter(|n| is_plain_name(n) && dir.join(n).symlink_metadata().is_ok())
                    .cloned()
                    .collect(),
                _ => Vec::new(),
            },
            complete: false,
        };
        let this = Self {
            dir: dir.to_path_buf(),
            manifest,
            _lock: lock,
        };
        this.write_manifest()?;
        Ok(this)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The manifest as it stands.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    fn write_manifest(&self) -> Result<(), ExperimentError> {
        let path = self.dir.join(MANIFEST_FILE);
        let text =
            serde_json::to_string_pretty(&self.manifest).map_err(|e| ExperimentError::Io {
                path: path.clone(),
                source: e.into(),
            })?;
        Ok(write_atomic(&path, (text + "\n").as_bytes())?)
    }

    /// Lists `names` in the manifest and writes it, before the files are written: a run
    /// killed (or failing) while writing them leaves a manifest that still names them.
    fn record<S: AsRef<str>>(&mut self, names: &[S]) -> Result<(), ExperimentError> {
        let mut added = false;
        for name in names {
            let name = name.as_ref();
            if !self.manifest.files.iter().any(|f| f == name) {
                self.manifest.files.push(name.to_owned());
                added = true;
            }
        }
        if added {
            self.write_manifest()?;
        }
        Ok(())
    }

    /// Writes `rows` as CSV to `DIR/name`, atomically, and lists it in the manifest.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the file.
    pub fn write_csv<T: Serialize>(
        &mut self,
        name: &str,
        rows: &[T],
    ) -> Result<PathBuf, ExperimentError> {
        let path = self.dir.join(name);
        self.record(&[name])?;
        crate::output::write_csv(rows, &path)?;
        Ok(path)
    }

    /// Writes `rows` as a JSON array to `DIR/name`, atomically, and lists it.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the file.
    pub fn write_json<T: Serialize>(
        &mut self,
        name: &str,
        rows: &[T],
    ) -> Result<PathBuf, ExperimentError> {
        let path = self.dir.join(name);
        self.record(&[name])?;
        crate::output::write_json(rows, &path)?;
        Ok(path)
    }

    /// Writes `rows` as `DIR/stem.csv` and `DIR/stem.json` ([`ResultDir::write_csv`],
    /// [`ResultDir::write_json`]): a table in both of its forms.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the file.
    pub fn write_table<T: Serialize>(
        &mut self,
        stem: &str,
        rows: &[T],
    ) -> Result<(), ExperimentError> {
        self.record(&[format!("{stem}.csv"), format!("{stem}.json")])?;
        self.write_csv(&format!("{stem}.csv"), rows)?;
        self.write_json(&format!("{stem}.json"), rows)?;
        Ok(())
    }

    /// [`ResultDir::write_table`] of rows made one at a time, once for each file (read
    /// back from a journal, say): `csv` makes `DIR/stem.csv`'s, then `json`
    /// `DIR/stem.json`'s; the first `Err` of either leaves that file as it was.
    ///
    /// # Errors
    /// The first `Err` of the rows; [`ExperimentError::Io`] naming the file.
    pub fn write_table_each<T: Serialize, U: Serialize>(
        &mut self,
        stem: &str,
        csv: impl Iterator<Item = Result<T, ExperimentError>>,
        json: impl Iterator<Item = Result<U, ExperimentError>>,
    ) -> Result<(), ExperimentError> {
        let (csv_name, json_name) = (format!("{stem}.csv"), format!("{stem}.json"));
        self.record(&[&csv_name, &json_name])?;
        crate::output::write_csv_each(csv, &self.dir.join(&csv_name))?;
        crate::output::write_json_each(json, &self.dir.join(&json_name))?;
        Ok(())
    }

    /// A fresh staging folder inside the result folder: draw files there, then
    /// [`ResultDir::commit_staged`] moves them into place.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the staging folder.
    pub fn staging(&self) -> Result<PathBuf, ExperimentError> {
        let staging = self.dir.join(STAGING_DIR);
        std::fs::create_dir_all(&staging).map_err(io_at(&staging))?;
        Ok(staging)
    }

    /// Moves every file written into the staging folder into the result folder (each one
    /// rename, so each appears whole), lists them and removes the staging folder. Returns
    /// their final paths, sorted by name.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the file that cannot be moved.
    pub fn commit_staged(&mut self) -> Result<Vec<PathBuf>, ExperimentError> {
        let staging = self.dir.join(STAGING_DIR);
        let mut names = Vec::new();
        for entry in std::fs::read_dir(&staging).map_err(io_at(&staging))? {
            let entry = entry.map_err(io_at(&staging))?;
            if entry.file_type().map_err(io_at(&entry.path()))?.is_file() {
                names.push(entry.file_name().to_string_lossy().into_owned());
            }
        }
        names.sort();
        self.record(&names)?;
        let mut out = Vec::new();
        for name in names {
            let from = staging.join(&name);
            let to = self.dir.join(&name);
            // The figure writers close their files; flush them to disk before the rename.
            File::open(&from)
                .and_then(|f| f.sync_all())
                .map_err(io_at(&from))?;
            std::fs::rename(&from, &to).map_err(|source| rhi_view::ViewError::Commit {
                path: to.clone(),
                temporary: from.clone(),
                source,
            })?;
            out.push(to);
        }
        std::fs::remove_dir(&staging).map_err(io_at(&staging))?;
        Ok(out)
    }

    /// The run's journal of finished trials over `conditions` (the run's, in order): the
    /// rows a resumed run already has (by index), and the journal to append the others
    /// to. A fresh run (the folder opened without `resume`) starts an empty journal; a
    /// resumed one reads its lines, cuts off a last line left partial by a kill or a full
    /// disk, and appends after the last whole line.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the journal (also when it is a symbolic link);
    /// [`ExperimentError::Config`] with key `resume` naming the journal's line if a line
    /// is of another configuration or its row is not the trial of its condition (the
    /// journal belongs to another study).
    pub fn journal(
        &mut self,
        conditions: &[Condition],
    ) -> Result<(Journal, Vec<Option<TrialRow>>), ExperimentError> {
        self.journal_of(conditions.len(), |i, row: &TrialRow| {
            trial_check(i, row, &conditions[i])
        })
    }

    /// [`ResultDir::journal`] of the `units` trials of `conditions` that holds no row
    /// ([`ResultDir::journal_indexed`]).
    ///
    /// # Errors
    /// As [`ResultDir::journal`].
    pub fn trial_journal(
        &mut self,
        conditions: &dyn Conditions,
        units: usize,
    ) -> Result<Journal, ExperimentError> {
        self.journal_indexed(units, |i, row: &TrialRow| {
            trial_check(i, row, &conditions.condition(i))
        })
    }

    /// [`ResultDir::journal`] of any kind of row: `units` units of work (a study's
    /// trials, a design study's designs), each finished one a row of type `R`; `check(i,
    /// row)` says why a journal's row is not unit `i`'s (then the journal belongs to
    /// another study). The same journal file, lines, hash check and cut of a partial last
    /// line as for trials.
    ///
    /// # Errors
    /// As [`ResultDir::journal`].
    pub fn journal_of<R: Serialize + serde::de::DeserializeOwned>(
        &mut self,
        units: usize,
        check: impl Fn(usize, &R) -> Result<(), String>,
    ) -> Result<(Journal<R>, Vec<Option<R>>), ExperimentError> {
        let mut rows: Vec<Option<R>> = (0..units).map(|_| None).collect();
        let journal = self.open_journal(units, check, |i, row, _| rows[i] = Some(row))?;
        Ok((journal, rows))
    }

    /// [`ResultDir::journal_of`] that holds no row: the journal remembers where each
    /// finished unit's line is (8 bytes a unit), [`Journal::finished`] says which are
    /// done, and [`Journal::into_rows`] reads them back in order once all are.
    ///
    /// # Errors
    /// As [`ResultDir::journal`].
    pub fn journal_indexed<R: Serialize + serde::de::DeserializeOwned>(
        &mut self,
        units: usize,
        check: impl Fn(usize, &R) -> Result<(), String>,
    ) -> Result<Journal<R>, ExperimentError> {
        let mut offsets = vec![MISSING; units];
        let mut journal = self.open_journal(units, check, |i, _, at| offsets[i] = at)?;
        journal.offsets_mut().replace(offsets);
        Ok(journal)
    }

    /// The journal over `units` units, each whole line's row handed to `on_row(index, row,
    /// offset of its line)` (a fresh run's journal is empty).
    fn open_journal<R: serde::de::DeserializeOwned>(
        &mut self,
        units: usize,
        check: impl Fn(usize, &R) -> Result<(), String>,
        on_row: impl FnMut(usize, R, u64),
    ) -> Result<Journal<R>, ExperimentError> {
        let path = self.dir.join(JOURNAL_FILE);
        self.record(&[JOURNAL_FILE])?;
        let mut file = open_no_follow(&path)?;
        let whole = read_journal(
            &mut file,
            &path,
            &self.manifest.config_hash,
            units,
            check,
            on_row,
        )?;
        // Cut a partial last line, so that the next line starts on a line of its own.
        file.set_len(whole).map_err(io_at(&path))?;
        file.seek(SeekFrom::Start(whole)).map_err(io_at(&path))?;
        Ok(Journal {
            path,
            config_hash: self.manifest.config_hash.clone(),
            file: Mutex::new(JournalFile {
                file: Some(file),
                len: whole,
                offsets: None,
            }),
            row: std::marker::PhantomData,
        })
    }

    /// Marks the run complete: the end time and `complete: true`, written last (after
    /// every file is in place). The journal stays (a later `--resume` of a complete folder
    /// runs nothing and writes the same tables).
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the manifest.
    pub fn finish(mut self) -> Result<Manifest, ExperimentError> {
        self.manifest.finished = Some(now());
        self.manifest.complete = true;
        self.write_manifest()?;
        Ok(self.manifest.clone())
    }
}

/// Whether `name` is one normal path component (no folder, no `..`, not absolute).
fn is_plain_name(name: &str) -> bool {
    let mut parts = Path::new(name).components();
    matches!(parts.next(), Some(std::path::Component::Normal(_))) && parts.next().is_none()
}

fn short(hash: &str) -> &str {
    hash.get(..12).unwrap_or(hash)
}

fn remove_if_present(path: &Path) -> Result<(), ExperimentError> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(ExperimentError::Io {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// Reads a folder's manifest, `None` if there is none.
///
/// # Errors
/// [`ExperimentError::Io`] naming the manifest if it cannot be read or is not a manifest.
pub fn read_manifest(path: &Path) -> Result<Option<Manifest>, ExperimentError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(ExperimentError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| ExperimentError::Io {
            path: path.to_path_buf(),
            source: io::Error::new(
                io::ErrorKind::InvalidData,
                format!("not an rhi manifest: {e}"),
            ),
        })
}

/// Opens (creating it if needed) the journal at `path` for reading and writing, without
/// following a symbolic link there.
fn open_no_follow(path: &Path) -> Result<File, ExperimentError> {
    if path
        .symlink_metadata()
        .is_ok_and(|m| m.file_type().is_symlink())
    {
        return Err(ExperimentError::Io {
            path: path.to_path_buf(),
            source: io::Error::new(
                io::ErrorKind::InvalidInput,
                "is a symbolic link: rhi writes no result file through a link (remove it)",
            ),
        });
    }
    let mut options = OpenOptions::new();
    options.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // The check above, without its race: a link put there since fails to open.
        options.custom_flags(libc::O_NOFOLLOW);
    }
    options.open(path).map_err(io_at(path))
}

/// One line of the journal.
#[derive(Debug, Serialize, Deserialize)]
struct JournalLine<R> {
    /// The configuration hash of the study the trial belongs to ([`config_hash`]).
    config_hash: String,
    /// Index of the trial in the run's conditions.
    index: usize,
    row: R,
}

/// The journal's file and the length of its whole lines.
#[derive(Debug)]
struct JournalFile {
    /// `None` after a failed append: nothing is appended after a partial line.
    file: Option<File>,
    /// Bytes of whole lines.
    len: u64,
    /// Where each unit's line starts ([`MISSING`] until it is written), for a journal
    /// opened by [`ResultDir::journal_indexed`].
    offsets: Option<Vec<u64>>,
}

/// A unit without a line in the journal.
const MISSING: u64 = u64::MAX;

/// Where a run appends each finished trial (one JSON line, written whole in one write),
/// so that a killed run keeps every trial that finished.
///
/// `R` is the kind of row: a trial's ([`TrialRow`]) by default.
#[derive(Debug)]
pub struct Journal<R = TrialRow> {
    path: PathBuf,
    config_hash: String,
    file: Mutex<JournalFile>,
    row: std::marker::PhantomData<fn(&R)>,
}

impl<R: Serialize> Journal<R> {
    /// Appends the finished trial `index` (callable from worker threads).
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the journal. After a failed append (a full disk) the
    /// partial line is cut off where the file system allows it, and every later append
    /// fails too: the journal holds only whole lines, and a resumed run cuts what is left.
    pub fn append(&self, index: usize, row: &R) -> Result<(), ExperimentError> {
        let line = JournalLine {
            config_hash: self.config_hash.clone(),
            index,
            row,
        };
        let mut text = serde_json::to_string(&line).map_err(|e| ExperimentError::Io {
            path: self.path.clone(),
            source: e.into(),
        })?;
        text.push('\n');
        let mut journal = self
            .file
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let len = journal.len;
        let Some(file) = journal.file.as_mut() else {
            return Err(ExperimentError::Io {
                path: self.path.clone(),
                source: io::Error::other("an earlier append failed; the journal is closed"),
            });
        };
        match file.write_all(text.as_bytes()) {
            Ok(()) => {
                journal.len = len + text.len() as u64;
                if let Some(at) = journal.offsets.as_mut().and_then(|o| o.get_mut(index)) {
                    *at = len;
                }
                Ok(())
            }
            Err(source) => {
                let _ = file.set_len(len);
                journal.file = None;
                Err(ExperimentError::Io {
                    path: self.path.clone(),
                    source,
                })
            }
        }
    }

    /// The journal's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn offsets_mut(&mut self) -> &mut Option<Vec<u64>> {
        &mut self
            .file
            .get_mut()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .offsets
    }

    /// The units without a line in the journal, in order (`None` unless the journal was
    /// opened by [`ResultDir::journal_indexed`]).
    #[must_use]
    pub fn missing(&self) -> Option<Vec<usize>> {
        self.with_offsets(|o| (0..o.len()).filter(|&i| o[i] == MISSING).collect())
    }

    /// How many units have a line in the journal (`None` unless the journal was opened by
    /// [`ResultDir::journal_indexed`]).
    #[must_use]
    pub fn finished(&self) -> Option<usize> {
        self.with_offsets(|o| o.iter().filter(|&&at| at != MISSING).count())
    }

    fn with_offsets<T>(&self, f: impl FnOnce(&[u64]) -> T) -> Option<T> {
        let journal = self
            .file
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        journal.offsets.as_deref().map(f)
    }
}

impl<R: serde::de::DeserializeOwned> Journal<R> {
    /// The rows of a journal opened by [`ResultDir::journal_indexed`], read back from the
    /// file by index, once every unit has its line.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the journal if it was not opened by
    /// `journal_indexed`, an append failed, or a unit has no line.
    pub fn into_rows(self) -> Result<JournalRows<R>, ExperimentError> {
        let path = self.path;
        let journal = self
            .file
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let fail = |what: String| ExperimentError::Io {
            path: path.clone(),
            source: io::Error::other(what),
        };
        let Some(file) = journal.file else {
            return Err(fail(
                "an earlier append failed; the journal is closed".to_owned(),
            ));
        };
        let Some(offsets) = journal.offsets else {
            return Err(fail(
                "the journal was not opened with an index of its lines".to_owned(),
            ));
        };
        if let Some(i) = offsets.iter().position(|&at| at == MISSING) {
            return Err(fail(format!("trial {i} has no line in the journal")));
        }
        Ok(JournalRows {
            path,
            config_hash: self.config_hash,
            file,
            offsets,
            row: std::marker::PhantomData,
        })
    }
}

/// Every row of a finished journal, read by index ([`Journal::into_rows`]): the table of
/// a study without holding it.
#[derive(Debug)]
pub struct JournalRows<R> {
    path: PathBuf,
    config_hash: String,
    file: File,
    offsets: Vec<u64>,
    row: std::marker::PhantomData<fn() -> R>,
}

impl<R: serde::de::DeserializeOwned> JournalRows<R> {
    /// The number of rows.
    #[must_use]
    pub fn len(&self) -> usize {
        self.offsets.len()
    }

    /// Whether there is none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.offsets.is_empty()
    }

    /// The row of unit `i`.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the journal if `i` is out of range or its line cannot
    /// be read or is not unit `i`'s of this study.
    pub fn get(&self, i: usize) -> Result<R, ExperimentError> {
        let io = |source: io::Error| ExperimentError::Io {
            path: self.path.clone(),
            source,
        };
        let Some(&at) = self.offsets.get(i) else {
            return Err(io(io::Error::other(format!(
                "no trial {i} in a journal of {}",
                self.offsets.len()
            ))));
        };
        // `&File` reads and seeks: the rows are read through a shared reference.
        let mut file = &self.file;
        file.seek(SeekFrom::Start(at)).map_err(io)?;
        let mut bytes = Vec::new();
        let mut chunk = [0_u8; 1024];
        loop {
            let n = file.read(&mut chunk).map_err(io)?;
            if n == 0 {
                return Err(io(io::ErrorKind::UnexpectedEof.into()));
            }
            if let Some(end) = chunk[..n].iter().position(|&b| b == b'\n') {
                bytes.extend_from_slice(&chunk[..end]);
                break;
            }
            bytes.extend_from_slice(&chunk[..n]);
        }
        let line: JournalLine<R> = serde_json::from_slice(&bytes).map_err(|e| io(e.into()))?;
        if line.index != i || line.config_hash != self.config_hash {
            return Err(io(io::Error::other(format!(
                "the line at byte {at} is not trial {i} of this study"
            ))));
        }
        Ok(line.row)
    }
}

/// Why the journal's row of trial `i` is not the trial of its condition `c`, if it is not.
fn trial_check(i: usize, row: &TrialRow, c: &Condition) -> Result<(), String> {
    if is_trial_of(row, c) {
        Ok(())
    } else {
        Err(format!(
            "its row is not the trial of condition {i} ({c}): the journal belongs to another \
             study"
        ))
    }
}

/// Whether `row` is the trial of condition `c`.
fn is_trial_of(row: &TrialRow, c: &Condition) -> bool {
    row.distance_cm == c.distance_cm
        && row.side == c.side
        && row.modality == c.modality
        && row.synchrony == c.synchrony
        && row.variant == c.variant
        && row.seed == c.seed
        && row.params == c.params
}

/// Hands each row of the journal `file` (at `path`) over `units` units of work (`check`:
/// why a row is not its unit's) to `on_row(index, row, offset of its line)`, and returns
/// the length in bytes of its whole lines (a last line without its newline is a cut
/// append).
fn read_journal<R: serde::de::DeserializeOwned>(
    file: &mut File,
    path: &Path,
    hash: &str,
    units: usize,
    check: impl Fn(usize, &R) -> Result<(), String>,
    mut on_row: impl FnMut(usize, R, u64),
) -> Result<u64, ExperimentError> {
    let mismatch = |line: usize, reason: String| ExperimentError::Config {
        key: "resume".to_owned(),
        value: format!("{} line {line}", path.display()),
        reason,
    };
    let mut reader = BufReader::new(file);
    let mut bytes = Vec::new();
    let mut whole = 0_u64;
    let mut number = 0;
    loop {
        bytes.clear();
        let n = reader.read_until(b'\n', &mut bytes).map_err(io_at(path))?;
        if n == 0 || bytes.last() != Some(&b'\n') {
            // The end, or a last line a kill or a full disk cut short: that trial is
            // simply run again.
            break;
        }
        number += 1;
        let line: JournalLine<R> = serde_json::from_slice(&bytes)
            .map_err(|e| mismatch(number, format!("not a journal line: {e}")))?;
        if line.config_hash != hash {
            return Err(mismatch(
                number,
                format!(
                    "a trial of configuration {}, not of this run's {}: the journal belongs \
                     to another study (run without --resume to start afresh)",
                    short(&line.config_hash),
                    short(hash)
                ),
            ));
        }
        if line.index >= units {
            return Err(mismatch(
                number,
                format!(
                    "trial {} of a study with {} trials: the journal belongs to another study",
                    line.index, units
                ),
            ));
        }
        check(line.index, &line.row).map_err(|reason| mismatch(number, reason))?;
        on_row(line.index, line.row, whole);
        whole += n as u64;
    }
    Ok(whole)
}
