//! rhi-view's integration tests (the log, its files, the renderer), in one binary: the
//! dependencies are linked once instead of once per file. Each file is a module, so a
//! test's name starts with its file's: `cargo test -p rhi-view --test all files_atomic::`
//! runs one file's tests.

mod files_support;

mod files_atomic;
mod files_lock;
mod log_abort;
mod log_atomic;
mod log_recover;
mod log_roundtrip;
mod log_schemas;
mod render_camera;
mod scene_geometry;
