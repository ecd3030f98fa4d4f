//! The one error type of rhi-sim.

use std::path::PathBuf;

/// Everything that can go wrong in rhi-sim. Every variant names what was wrong and where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A URDF file is invalid or does not describe the expected robot.
    #[error("{path}: {element}: {reason}")]
    Urdf {
        /// The URDF file (or `<string>` for in-memory text).
        path: PathBuf,
        /// The offending element, e.g. `joint "elbow_joint"` or `robot`.
        element: String,
        /// What is wrong.
        reason: String,
    },
    /// A configuration value is out of range or inconsistent.
    #[error("config `{key}` = {value}: {reason}")]
    Config {
        /// The key, dotted, e.g. `camera.width_px`.
        key: String,
        /// The offending value, printed.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// An error of the mathematics (GP, estimator).
    #[error(transparent)]
    Core(#[from] rhi_core::CoreError),
    /// A robot link or joint was asked for by a name the loaded robot does not have.
    #[error("robot \"{robot}\": no {kind} named \"{name}\"")]
    UnknownFrame {
        /// The robot's name.
        robot: String,
        /// `link` or `joint`.
        kind: &'static str,
        /// The name asked for.
        name: String,
    },
    /// A joint vector has the wrong length.
    #[error("{what}: expected {expected} joint values, got {got}")]
    JointCount {
        /// What the vector is, e.g. `motor targets`.
        what: &'static str,
        /// The number of joints expected.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// Building the rapier simulation of the robot failed.
    #[error("physics of robot \"{robot}\": {reason}")]
    Physics {
        /// The robot's name.
        robot: String,
        /// What failed.
        reason: String,
    },
    /// The work was cancelled ([`crate::cancel::Cancel`]: Ctrl-C, a `KeyboardInterrupt`)
    /// before it finished; what had finished is kept where the caller keeps it.
    #[error("cancelled (interrupted before it finished)")]
    Cancelled,
}
