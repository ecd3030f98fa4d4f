//! One trial (SPEC.md §4): the one driver every trial runs on ([`driver`]), the per-step
//! protocol ([`steps`]), what observes the steps (the record, the MCAP log, the action's
//! record, reaching's distances) and what a trial returns.
//!
//! Where to add things:
//! - a per-step observer: implement [`observe::Observer`] and push it in the `Lab` method
//!   that runs the trial (`crate::lab`);
//! - a log topic: its message in `rhi_view::log::messages`, its topic in
//!   `rhi_view::log::topics`, one `write` in [`log`]'s `Observer::step`;
//! - a read-out: `crate::readout`.

pub mod action;
pub(crate) mod driver;
pub mod log;
pub(crate) mod observe;
mod outcome;
pub mod reach;
mod record;
mod row;
pub(crate) mod steps;

pub use action::{ActionRow, ActionStep, end_effector_force};
pub use log::DEFAULT_IMAGE_RATE_HZ;
pub use outcome::{ClosedLoopOutcome, KeepLive, TrialOptions, TrialOutcome};
pub use reach::{ReachGoal, ReachOptions, ReachOutcome};
pub use record::{StepWorld, TrialRecord};
pub use row::TrialRow;
