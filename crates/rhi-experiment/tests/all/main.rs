//! rhi-experiment's integration tests (trials, sweeps, fits, loaders, verdicts), in one
//! binary: the dependencies are linked once instead of once per file. Each file is a
//! module, so a test's name starts with its file's: `cargo test -p rhi-experiment --test
//! all bootstrap::` runs one file's tests.

mod bootstrap;
mod calibrate_search;
mod grid_by_index;
mod grid_params;
mod limits;
mod models;
mod presets;
mod profile;
mod protocol_facts;
mod region;
mod results_dir;
mod shared_prefix;
mod stream_cache;
mod timecourse;
mod trial_driver;
mod urdf_once;
mod validation;
mod verdict;
