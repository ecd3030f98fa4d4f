//! Cancelling long work: a [`Cancel`] flag that a caller sets (Ctrl-C in the CLI, a
//! `KeyboardInterrupt` in Python) and that long loops poll between steps.
//!
//! Polling is one relaxed atomic load; the loops of rhi poll it once per world tick and
//! once per trial, so work stops within a tick (well under a millisecond of simulated
//! physics) of the flag being set.

use crate::SimError;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A shared stop flag: clones share it; [`Cancel::cancel`] sets it for all of them.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A flag that is not set.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// A flag that nobody will set (for callers that do not cancel).
    #[must_use]
    pub fn never() -> Self {
        Self::default()
    }

    /// Asks every holder of this flag to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether stopping was asked for.
    #[must_use]
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// `Err(SimError::Cancelled)` once stopping was asked for.
    ///
    /// # Errors
    /// [`SimError::Cancelled`] if the flag is set.
    pub fn check(&self) -> Result<(), SimError> {
        if self.is_cancelled() {
            Err(SimError::Cancelled)
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_flag() {
        let a = Cancel::new();
        let b = a.clone();
        assert!(a.check().is_ok());
        b.cancel();
        assert!(a.is_cancelled());
        assert!(matches!(a.check(), Err(SimError::Cancelled)));
        assert!(!Cancel::never().is_cancelled());
    }
}
