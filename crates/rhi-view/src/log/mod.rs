//! MCAP logging of trials (SPEC.md §3), written with the official
//! Foxglove SDK (`foxglove` crate): the time series of a trial as JSON messages with JSON
//! Schemas, one topic each, plus what Foxglove draws (the arm's frames, its URDF, the scene
//! and the rendered head camera) in Foxglove's published protobuf schemas. Openable by
//! Foxglove (layout `assets/foxglove-layout.json`) and by the official `mcap` readers.
//!
//! - [`TrialLog`] writes one file: [`TrialLog::create`], [`TrialLog::write`] (JSON) and
//!   [`TrialLog::write_foxglove`] (a [`foxglove::schemas`] message) per message,
//!   [`TrialLog::finish`]. Each log has its own [`foxglove::Context`] (never the SDK's
//!   global one), whose MCAP writer writes a temporary `.NAME.tmp-<pid>-<n>` beside the
//!   final path; it is renamed into place when the log is finished, and the path is locked
//!   (`.NAME.lock`) while it is written: the final path is never a half-written file, and
//!   two logs cannot write one path. Dropping it unfinished (an error, a panic) still
//!   finishes the file. Every [`LogOptions::flush_interval_s`] of trial time the SDK's
//!   writer closes its chunk and flushes the temporary ([`foxglove::McapWriterHandle::flush`]),
//!   so a killed writer's temporary holds every message written up to the last flush.
//! - The live view ([`LogOptions::live`], [`LiveOptions`]): the SDK's WebSocket server
//!   (Foxglove WebSocket protocol, subprotocol `foxglove.sdk.v1`) on 127.0.0.1 on the
//!   same context, so it serves exactly the log's channels; writes are paced so that trial
//!   time runs at `speed` × the wall clock. With [`LiveOptions::wait_for_client`] the
//!   server waits for its first client before the file is created
//!   ([`TrialLog::create_stoppable`]). Finishing the log stops the server;
//!   [`TrialLog::finish_serving`] finishes it and keeps serving ([`LiveServer`]).
//! - [`read()`] reads every complete message back, also from a file cut short (the
//!   temporary of a killed writer), and says whether it was complete ([`LogEnd`]); JSON
//!   messages are decoded, the protobuf ones returned as bytes.
//! - [`topics`] names every topic of a trial, bound to its message type; [`messages`]
//!   holds the JSON message structs and their JSON Schemas; [`views`] builds the
//!   Foxglove messages (frames, calibration, scene, image) from the simulation.
//!
//! Write errors: the SDK logs a message to its sinks without returning an error (a sink's
//! failure is reported through `tracing`), so a failed write surfaces at the next flush
//! or at [`TrialLog::finish`], which return [`crate::ViewError::Log`].
//!
//! | topic | message | content |
//! |---|---|---|
//! | `/joints/true` | [`Joints`] | true joint angles of the estimated joints, rad |
//! | `/joints/measured` | [`Joints`] | s_p, rad |
//! | `/joints/chain` | [`Joints`] | true angles of every chain joint, rad |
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
//! | `/trial/drift` | [`Drift`] | drift toward the fake arm, cm |
//! | `/action/command` | [`ActionCommand`] | closed loop: the action's a, rad/s, while it acts |
//! | `/action/torques` | [`JointTorques`] | closed loop: requested torques, N·m, while it acts |
//! | `/action/end_effector` | [`EndEffectorPath`] | closed loop: true end-effector, displacement and force toward the fake arm |
//! | `/robot_description` | [`views::RobotDescription`] (`std_msgs/String`) | the URDF with visuals, once |
//! | `/tf` | `foxglove.FrameTransforms` | true arm, estimated arm (`estimate/…`), camera |
//! | `/scene` | `foxglove.SceneUpdate` | fake arm, brushes, board, skin cells, seen touch |
//! | `/camera/image` | `foxglove.RawImage` | rendered head camera, rgb8 |
//! | `/camera/calibration` | `foxglove.CameraCalibration` | the pinhole's intrinsics, once |

pub mod messages;
mod reader;
pub mod topics;
pub mod views;
mod writer;

pub use messages::{
    ActionCommand, Belief, Drift, EndEffectorPath, ErrorUnits, FreeEnergy, HandPixel, JointTorques,
    Joints, LogMessage, Prior, SkinProximity, TouchEvent, TouchKind, TouchLikelihood,
    VisualPrediction,
};
pub use reader::{LogContents, LogEnd, LoggedMessage, LoggedMetadata, read};
pub use topics::{Topic, TopicInfo};
pub use writer::{
    LATCHED_TOPICS, LIVE_BACKLOG_MESSAGES, LIVE_SHUTDOWN_TIMEOUT, LiveOptions, LiveServer,
    LogCompression, LogOptions, MESSAGE_ENCODING, SCHEMA_ENCODING, TrialLog,
};
