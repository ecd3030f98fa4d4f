//! rhi-view: what leaves a simulation to be seen or kept (SPEC.md §3 "The scene and the
//! rendered head camera", §4 "The trial log").
//!
//! - [`scene`]: everything visible at one time (arms, brushes, board, skin), world frame.
//! - [`render`]: a software rasteriser of the head camera's view of a scene.
//! - [`log`]: the trial's MCAP log written with the Foxglove SDK, its live WebSocket view,
//!   and a reader that recovers truncated logs.
//! - [`files`]: atomic file writes and locks on paths, through which every result is
//!   written.
//!
//! It depends on [`rhi_sim`] (the world) and [`rhi_core`]; the world knows nothing of it.

pub mod error;
pub mod files;
pub mod log;
pub mod render;
pub mod scene;

pub use error::ViewError;
