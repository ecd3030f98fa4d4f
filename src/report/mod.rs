//! Tables and figures of the replication: what `rhi replicate` prints and writes.
//!
//! Nothing here computes the model: it formats what rhi-experiment returns.

pub mod action;
pub mod design;
pub mod figures;
pub mod replication;
pub mod scene;
pub mod tables;
pub mod video;

use std::path::PathBuf;

/// What can go wrong while writing the report.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A figure could not be drawn or written.
    #[error("figure {path}: {reason}")]
    Figure {
        /// The file being written.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// A video could not be made or written.
    #[error("video {path}: {reason}")]
    Video {
        /// The file being written.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// The simulation (or a file, or a log) failed while preparing a figure.
    #[error(transparent)]
    Experiment(#[from] rhi_experiment::ExperimentError),
}

impl From<rhi_sim::SimError> for ReportError {
    fn from(e: rhi_sim::SimError) -> Self {
        Self::Experiment(e.into())
    }
}

impl From<rhi_view::ViewError> for ReportError {
    fn from(e: rhi_view::ViewError) -> Self {
        Self::Experiment(e.into())
    }
}
