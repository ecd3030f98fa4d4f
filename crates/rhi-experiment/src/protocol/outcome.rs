//! What a trial returns and what it is asked to keep: its row, its outcome, its options.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use serde::Serialize;

use super::record::TrialRecord;
use super::row::TrialRow;
use rhi_sim::cancel::Cancel;
use rhi_view::log::LiveServer;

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
    /// With [`TrialOptions::live`]: keep the live view serving after the trial. Its log is
    /// finished and renamed into place as always, and the server is left here
    /// ([`KeepLive::take`]) instead of being stopped; a trial that fails stops it.
    pub keep_live: Option<KeepLive>,
}

/// Where a trial with [`TrialOptions::keep_live`] leaves its live view, still serving
/// ([`rhi_view::log::TrialLog::finish_serving`]). Clones share the place.
#[derive(Debug, Clone, Default)]
pub struct KeepLive(Arc<Mutex<Option<LiveServer>>>);

impl KeepLive {
    /// An empty place.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The live view left here by a finished trial, if any (taken out: dropping or
    /// [`LiveServer::stop`] stops it).
    pub fn take(&self) -> Option<LiveServer> {
        self.0.lock().ok().and_then(|mut s| s.take())
    }

    pub(crate) fn put(&self, server: LiveServer) {
        if let Ok(mut slot) = self.0.lock() {
            *slot = Some(server);
        }
    }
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
