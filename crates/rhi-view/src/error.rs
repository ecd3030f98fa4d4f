//! The one error type of rhi-view.

use std::path::PathBuf;

/// Everything that can go wrong while rendering, logging or writing a result file. Every
/// variant names what was wrong and where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ViewError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A configuration value (of the board, the image rate, a scene input) is out of range.
    #[error("config `{key}` = {value}: {reason}")]
    Config {
        /// The key, dotted, e.g. `board.size_m`.
        key: String,
        /// The offending value, printed.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// Writing or reading an MCAP log failed.
    #[error("MCAP log {path}: {reason}")]
    Log {
        /// The log file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// Another writer holds the lock of a path ([`crate::files::PathLock`]).
    #[error(
        "{path}: another rhi process or thread is writing it (it holds the lock {lock}); \
         wait for it to finish or write elsewhere"
    )]
    Locked {
        /// The locked file or folder.
        path: PathBuf,
        /// The lock file.
        lock: PathBuf,
    },
    /// A finished temporary could not be renamed into place ([`crate::files::AtomicFile`]);
    /// the final path keeps its old content.
    #[error("{path}: cannot move the finished temporary {temporary} into place: {source}")]
    Commit {
        /// The final path.
        path: PathBuf,
        /// The temporary that was written.
        temporary: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A log was asked for whose file does not exist, but an unfinished temporary of its
    /// writer does (the writer was killed, or is still running).
    #[error(
        "{path}: no such file, but its writer's unfinished temporary {temporary} exists (the \
         writer was killed or is still writing); read that file to recover its complete \
         messages (rhi_view::log::read on it, or rhi.io.read_trial_log(path, recover=True))"
    )]
    Unfinished {
        /// The final path asked for.
        path: PathBuf,
        /// The newest temporary beside it.
        temporary: PathBuf,
    },
    /// An error of the world (a joint vector of the wrong length, …).
    #[error(transparent)]
    Sim(#[from] rhi_sim::SimError),
}

impl From<rhi_core::CoreError> for ViewError {
    fn from(e: rhi_core::CoreError) -> Self {
        Self::Sim(e.into())
    }
}
