//! rhi-core's integration tests (the estimator, the GP, causal inference, the statistics),
//! in one binary: the dependencies are linked once instead of once per file. Each file is a
//! module, so a test's name starts with its file's: `cargo test -p rhi-core --test all
//! bci_accumulate::` runs one file's tests.

mod fe_support;
mod gp_support;

mod bci_accumulate;
mod bci_closed_form;
mod documented_defaults;
mod fe_action;
mod fe_config;
mod fe_equilibrium;
mod fe_estimator;
mod fe_goal;
mod fe_rubber_hand;
mod fe_rubber_hand_stiff;
mod fe_slow;
mod fe_stability;
mod fe_trace;
mod gp_derivatives;
mod gp_errors;
mod gp_fit;
mod gp_hyper;
mod gp_limits;
mod gp_simd;
mod stats_core;
