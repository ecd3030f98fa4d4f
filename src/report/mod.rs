//! Tables and figures of the replication: what `rhi replicate` prints and writes.
//!
//! Nothing here computes the model: it formats what rhi-sim's experiments return.

pub mod figures;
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
    /// The simulation failed while preparing a figure.
    #[error(transparent)]
    Sim(#[from] rhi_sim::SimError),
}
