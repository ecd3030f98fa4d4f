//! The free-energy body estimator (SPEC.md §1).
//!
//! The robot infers its own joint angles x̂ by descending the free energy of its
//! prediction errors: proprioception s_p, optionally the sight of its own hand s_v, and
//! the visuo-tactile term built from the felt touch s_t, the seen touch o_v and their
//! synchrony δ. Predictive-coding form with error units (Bogacz's tutorial), integrated
//! with explicit Euler (the rubber hand's stiff coupling semi-implicitly).
//!
//! - [`EstimatorConfig`]: every parameter, the paper's values by default; [`SlowLevel`],
//!   the optional slow proprioceptive recalibration (an extension of the paper);
//! - [`LinearLoop`], [`euler_map_spectral_radius`]: the estimator's own stability test,
//!   run by [`EstimatorConfig::validate`] (SPEC.md §1, "Stability of the Euler step");
//! - [`Param`]: the registry of the scalar parameters that can be swept and fitted;
//! - [`Sensations`]: what one step receives;
//! - [`Estimator`]: [`Estimator::step`] and [`Estimator::run`], over any [`ForwardModel`];
//! - [`State`], [`Trace`]: the state after a step, the record of a run;
//! - [`Action`], [`ActionConfig`]: active inference, a joint-velocity command that ascends
//!   the same free energy (SPEC.md "Action (active inference)");
//! - [`Goal`], [`GoalTarget`]: reaching, an attractor of the belief in image or joint
//!   space (SPEC.md "Reaching").
//!
//! [`ForwardModel`]: crate::ForwardModel

mod action;
mod config;
mod estimator;
mod generalised;
mod goal;
mod params;
mod sensations;
mod stability;
mod trace;
mod validate;

pub use action::{
    Action, ActionConfig, ActionSenses, DEFAULT_ACTION_SIGMA_VELOCITY, UR5_MAX_VELOCITY_RAD_S,
    VelocityTerm, loop_spectral_radius, loop_spectral_radius_own_precision,
};
pub use config::{EstimatorConfig, Modality, PAPER_B1, RubberHandConfig, SlowLevel, VisuoTactile};
pub use estimator::{Estimator, RubberHandState, State};
pub use generalised::{ICUB_CONFIG_LIMIT_RAD_S, SecondOrderConfig, VelocityBelief};
pub use goal::{Goal, GoalTarget};
pub use params::Param;
pub use sensations::Sensations;
pub use stability::{LinearLoop, euler_map_spectral_radius};
pub use trace::{Trace, TraceSeries};
