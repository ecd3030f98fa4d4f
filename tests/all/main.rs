//! The command's and the library's integration tests, one module per subject, in one test
//! binary: each file used to be its own binary, and linking 14 copies of the whole
//! program (the world, the Foxglove SDK, the figures) cost minutes of the test command.
//! Run one subject with `cargo test --test all <module>::`, e.g.
//! `cargo test --test all claims:: -- --nocapture`.

mod active_inference;
mod calibration;
mod claims;
mod cli_input;
mod cli_live;
mod common;
mod compare;
mod design;
mod figure_labels;
mod illusion_index;
mod invariants;
mod readouts;
mod result_folders;
mod rubber_hand;
mod slow_level;
mod trial_video;
