//! What a trial returns and what it is asked to keep: its row, its outcome, its options.

use std::path::PathBuf;

use serde::Serialize;

use super::record::TrialRecord;
use super::row::TrialRow;
use rhi_sim::cancel::Cancel;

/// What a trial returns.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialOutcome {
    /// The result row.
    pub row: TrialRow,
    /// Every step (the estimator's trace and the world's side of each step), when
    /// recording was asked for.
    pub record: Option<TrialRecord>,
    /// The true estimated joints at the end, rad.
    pub x_true_rad: Vec<f64>,
    /// The final belief, rad.
    pub belief_rad: Vec<f64>,
    /// The MCAP file written, if any.
    pub log: Option<PathBuf>,
}

/// What to keep of a trial besides its row, and how to stop it.
#[derive(Debug, Clone, Default)]
pub struct TrialOptions {
    /// Keep every step ([`TrialOutcome::record`]).
    pub record: bool,
    /// Write every time series to this MCAP file.
    pub mcap: Option<PathBuf>,
    /// Polled before every world tick and estimator step: once set, the trial ends with
    /// [`ExperimentError::Cancelled`] (its log, if any, is finished and readable).
    pub cancel: Cancel,
    /// With [`TrialOptions::mcap`]: serve the log live as well (the Foxglove WebSocket
    /// protocol on 127.0.0.1, paced at trial time; [`rhi_view::log::LiveOptions`]).
    pub live: Option<rhi_view::log::LiveOptions>,
    /// With [`TrialOptions::mcap`]: the rate of the rendered head camera (`/camera/image`)
    /// and of `/scene`, Hz of trial time; `None` for the default
    /// ([`super::log::DEFAULT_IMAGE_RATE_HZ`], 10 Hz), 0 for none.
    pub image_rate_hz: Option<f64>,
}

/// A closed-loop trial's outcome ([`crate::Lab::run_closed_loop`]): its row, if asked for
/// the per-step action record, and the log written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClosedLoopOutcome {
    /// The row.
    pub row: super::action::ActionRow,
    /// One [`super::action::ActionStep`] per tick, with [`TrialOptions::record`].
    pub record: Option<Vec<super::action::ActionStep>>,
    /// The MCAP file written, if any.
    pub log: Option<PathBuf>,
}
