//! The one error type of rhi-experiment.

use rhi_core::CoreError;
use rhi_sim::SimError;
use rhi_view::ViewError;
use std::path::PathBuf;

/// Everything that can go wrong in an experiment. Every variant names what was wrong and
/// where; the errors of the world ([`SimError`]), of the files and logs ([`ViewError`])
/// and of the mathematics ([`CoreError`]) convert into it with `?`, their configuration,
/// file and cancellation errors into this type's own variants, so that a caller matches
/// [`ExperimentError::Config`] or [`ExperimentError::Cancelled`] whichever layer raised it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// A configuration value is out of range or inconsistent.
    #[error("config `{key}` = {value}: {reason}")]
    Config {
        /// The key, dotted, e.g. `trial.duration_s` (with the file and line for a study file).
        key: String,
        /// The offending value, printed.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A trial of a sweep failed; names its condition.
    #[error("trial ({condition}): {source}")]
    Trial {
        /// The condition, in words.
        condition: String,
        /// What failed.
        #[source]
        source: Box<ExperimentError>,
    },
    /// The work was cancelled ([`rhi_sim::cancel::Cancel`]: Ctrl-C, a `KeyboardInterrupt`)
    /// before it finished; what had finished is kept where the caller keeps it.
    #[error("cancelled (interrupted before it finished)")]
    Cancelled,
    /// An error of the world (the URDF, the physics, a joint vector).
    #[error(transparent)]
    Sim(SimError),
    /// An error of a log or a result file (a lock held, a failed commit, a bad MCAP).
    #[error(transparent)]
    View(ViewError),
    /// An error of the mathematics (the GP, the estimator, causal inference).
    #[error(transparent)]
    Core(CoreError),
}

impl ExperimentError {
    /// A [`ExperimentError::Config`].
    pub fn config(key: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Self::Config {
            key: key.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// An error of the trial of `condition` (a [`crate::Condition`], in words), or the
    /// cancellation as it is.
    #[must_use]
    pub fn in_trial(self, condition: &impl std::fmt::Display) -> Self {
        match self {
            Self::Cancelled => self,
            e => Self::Trial {
                condition: condition.to_string(),
                source: Box::new(e),
            },
        }
    }
}

impl From<SimError> for ExperimentError {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Config { key, value, reason } => Self::Config { key, value, reason },
            SimError::Io { path, source } => Self::Io { path, source },
            SimError::Cancelled | SimError::Core(CoreError::Cancelled) => Self::Cancelled,
            SimError::Core(e) => Self::Core(e),
            e => Self::Sim(e),
        }
    }
}

impl From<ViewError> for ExperimentError {
    fn from(e: ViewError) -> Self {
        match e {
            ViewError::Config { key, value, reason } => Self::Config { key, value, reason },
            ViewError::Io { path, source } => Self::Io { path, source },
            ViewError::Sim(e) => e.into(),
            e => Self::View(e),
        }
    }
}

impl From<CoreError> for ExperimentError {
    fn from(e: CoreError) -> Self {
        match e {
            CoreError::Cancelled => Self::Cancelled,
            e => Self::Core(e),
        }
    }
}
