//! MCAP logging of trials (SPEC.md §3, issue 4): every time series of a trial as JSON
//! messages with JSON Schemas, one topic each, openable by Foxglove and by the official
//! `mcap` Python reader.
//!
//! - [`TrialLog`] writes one file: [`TrialLog::create`], [`TrialLog::write`] per message,
//!   [`TrialLog::finish`]. Dropping it unfinished (an error, a panic) still finishes the
//!   file with every message written before. It writes a temporary
//!   `.NAME.tmp-<pid>-<n>` beside the final path and renames it into place when finished,
//!   and locks the path (`.NAME.lock`) while it writes: the final path is never a
//!   half-written file, and two logs cannot write one path.
//! - [`read()`] reads every complete message back, also from a file cut short (the
//!   temporary of a killed writer), and says whether it was complete ([`LogEnd`]).
//! - [`topics`] names every topic of a trial, bound to its message type.
//! - [`messages`] holds the message structs and their JSON Schemas.
//!
//! | topic | message | content |
//! |---|---|---|
//! | `/joints/true` | [`Joints`] | true joint angles, rad |
//! | `/joints/measured` | [`Joints`] | s_p, rad |
//! | `/hand/own_px` | [`HandPixel`] | own end-effector in the image (s_v), px |
//! | `/hand/fake_px` | [`HandPixel`] | fake arm's touch point (o_v), px |
//! | `/skin/proximity` | [`SkinProximity`] | 117 proximity values, s_t |
//! | `/touch/events` | [`TouchEvent`] | visual/tactile onsets and ends |
//! | `/estimator/belief` | [`Belief`] | x̂, rad |
//! | `/estimator/prior` | [`Prior`] | μ_x, rad |
//! | `/estimator/errors` | [`ErrorUnits`] | e_x, e_p, e_v, e_vt |
//! | `/estimator/g_v` | [`VisualPrediction`] | g_v(x̂), normalised and px |
//! | `/estimator/g_t` | [`TouchLikelihood`] | g_t(x̂), s_t, δ |
//! | `/estimator/free_energy` | [`FreeEnergy`] | F |

pub mod messages;
mod reader;
pub mod topics;
pub mod views;
mod writer;

pub use messages::{
    Belief, Drift, ErrorUnits, FreeEnergy, HandPixel, Joints, LogMessage, Prior, SkinProximity,
    TouchEvent, TouchKind, TouchLikelihood, VisualPrediction,
};
pub use reader::{LogContents, LogEnd, LoggedMessage, LoggedMetadata, read};
pub use topics::{Topic, TopicInfo};
pub use writer::{
    LiveOptions, LogCompression, LogOptions, MESSAGE_ENCODING, SCHEMA_ENCODING, TrialLog,
};
