//! The three decision rules of the causal-inference observer (Wozny, Beierholm & Shams 2010
//! named them; Körding et al. 2007 used model averaging): how the estimates under the
//! two causal structures become one reported position per hand.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use super::CausalInference;
use super::model::{Cues, Estimates};
use crate::CoreError;
use crate::bci::model::check_finite;

/// How the observer turns P(C = 1 | cues) and the two estimates into one report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DecisionRule {
    /// Model selection: the fused estimate if P(C = 1 | cues) > 0.5, else the separate
    /// one (hypothesis selection; the threshold is strict, as in scikit-neuromsi).
    Selection,
    /// Model averaging: P·ŝ_{C=1} + (1 − P)·ŝ_{C=2} (Körding et al. 2007's estimate,
    /// the posterior mean of the source under squared-error loss).
    Averaging,
    /// Probability matching: the fused estimate with probability P, else the separate
    /// one, drawn afresh for each report. Its expectation equals the averaging value.
    Matching,
}

impl DecisionRule {
    /// All decision rules, in a fixed order (selection, averaging, matching).
    pub const ALL: [DecisionRule; 3] = [
        DecisionRule::Selection,
        DecisionRule::Averaging,
        DecisionRule::Matching,
    ];

    /// The lowercase name used in configs, tables and the CLI.
    pub fn name(self) -> &'static str {
        match self {
            DecisionRule::Selection => "selection",
            DecisionRule::Averaging => "averaging",
            DecisionRule::Matching => "matching",
        }
    }
}

/// The reported positions of both hands, cm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandEstimates {
    /// Reported position of the real hand, cm.
    pub real_cm: f64,
    /// Reported position of the rubber hand, cm.
    pub rubber_cm: f64,
}

impl Estimates {
    fn mix(&self, w_common: f64) -> HandEstimates {
        HandEstimates {
            real_cm: w_common * self.fused + (1.0 - w_common) * self.separate_real,
            rubber_cm: w_common * self.fused + (1.0 - w_common) * self.separate_rubber,
        }
    }

    /// The read-out's expected report: selection and averaging are deterministic; for
    /// probability matching the expectation over the draw, P·ŝ_{C=1} + (1 − P)·ŝ_{C=2}.
    pub fn expected(&self, readout: DecisionRule) -> HandEstimates {
        let p = self.p_common_posterior;
        match readout {
            DecisionRule::Selection => self.mix(if p > 0.5 { 1.0 } else { 0.0 }),
            DecisionRule::Averaging | DecisionRule::Matching => self.mix(p),
        }
    }

    /// Probability matching with a given uniform draw u ∈ [0, 1]: the fused estimate
    /// iff u < P(C = 1 | cues). (scikit-neuromsi draws `match = 1 − U[0, 1)` and fuses
    /// iff `pc > match`; passing its `match` as u gives its decisions exactly.)
    pub fn matched(&self, u: f64) -> Result<HandEstimates, CoreError> {
        check_finite("u", &[u])?;
        if !(0.0..=1.0).contains(&u) {
            return Err(CoreError::InvalidParameter {
                name: "u",
                value: u,
                reason: "a uniform draw must lie in [0, 1]",
            });
        }
        Ok(self.mix(if u < self.p_common_posterior {
            1.0
        } else {
            0.0
        }))
    }

    /// The read-out's report, drawing u ~ U[0, 1) from `rng` for probability matching
    /// (selection and averaging do not touch `rng`).
    pub fn sample<R: Rng + ?Sized>(&self, readout: DecisionRule, rng: &mut R) -> HandEstimates {
        match readout {
            DecisionRule::Selection | DecisionRule::Averaging => self.expected(readout),
            DecisionRule::Matching => {
                let u: f64 = rng.random();
                self.mix(if u < self.p_common_posterior {
                    1.0
                } else {
                    0.0
                })
            }
        }
    }
}

impl CausalInference {
    /// The read-out's report for one observation; probability matching draws from `rng`.
    pub fn readout<R: Rng + ?Sized>(
        &self,
        readout: DecisionRule,
        cues: &Cues,
        rng: &mut R,
    ) -> Result<HandEstimates, CoreError> {
        Ok(self.estimates(cues)?.sample(readout, rng))
    }

    /// The read-out's expected report for one observation (probability matching: its
    /// expectation over the draw).
    pub fn expected_readout(
        &self,
        readout: DecisionRule,
        cues: &Cues,
    ) -> Result<HandEstimates, CoreError> {
        Ok(self.estimates(cues)?.expected(readout))
    }
}
