//! rhi: the rubber-hand illusion on a simulated robot.
//!
//! This facade re-exports [`rhi_core`] (the Gaussian process, the free-energy estimator,
//! causal inference), [`rhi_sim`] (the simulated UR5 world), [`rhi_view`] (the rendered
//! camera, the trial log and its live view, atomic files) and [`rhi_experiment`] (the
//! protocol: trials, sweeps, calibration, comparison, tables), and holds the [`report`]
//! (text tables and figures) that the `rhi` command writes.

pub use rhi_core as core;
pub use rhi_experiment as experiment;
pub use rhi_sim as sim;
pub use rhi_view as view;

pub mod report;
