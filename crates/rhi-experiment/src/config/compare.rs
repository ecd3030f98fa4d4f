//! The `[compare]` table of a study file: the grid of `rhi compare` and the
//! causal-inference observer, and the accounts it compares (see [`crate::compare`]).

use crate::ExperimentError;
use crate::config::grid::ROBOT_DISTANCES_CM;
use rhi_core::bci::{BciConfig, CausalInference, DecisionRule};
use rhi_core::fe::VisuoTactile;
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::Side;
use serde::{Deserialize, Serialize};

/// The comparison's grid and the causal-inference observer (`[compare]` in a TOML file).
/// Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompareConfig {
    /// Distances between the real and the rubber hand, cm. Default the robot's 10, 15,
    /// …, 40 (SPEC.md §4).
    pub distances_cm: Vec<f64>,
    /// Synchrony of the stroking. Default synchronous and asynchronous.
    pub synchrony: Vec<Synchrony>,
    /// Side of the fake arm. Default medial.
    pub side: Side,
    /// Trials (seeds) per distance and synchrony. Default 30. At most
    /// [`rhi_core::limits::MAX_TRIALS`] trials in all.
    pub seeds: u64,
    /// First seed. Default 1.
    pub first_seed: u64,
    /// Stimulation times at which the drift is read out, s after the start of the
    /// stimulation (the trial lasts `trial.settle_s` + the largest). Default 6, 20, 60:
    /// the robot's 7 s of stimulation (SPEC.md §4) and up to the minute or so of a
    /// human experiment.
    pub stimulation_s: Vec<f64>,
    /// Window of the free-energy drift's read-out, s: its mean over the `fe_window_s`
    /// before the read-out time (module documentation); 0 = the instant value. Default
    /// 2 s, one stroke period (SPEC.md §3).
    pub fe_window_s: f64,
    /// The free-energy readings compared. Default both (`likelihood`, `gated_fusion`).
    pub variants: Vec<VisuoTactile>,
    /// The causal-inference read-outs compared. Default all three (`selection`,
    /// `averaging`, `matching`).
    pub readouts: Vec<DecisionRule>,
    /// The causal-inference observer. Default [`BciConfig::default`] (space and time,
    /// p_common 0.5).
    pub bci: BciConfig,
}

impl Default for CompareConfig {
    fn default() -> Self {
        Self {
            distances_cm: ROBOT_DISTANCES_CM.to_vec(),
            synchrony: vec![Synchrony::Synchronous, Synchrony::Asynchronous],
            side: Side::Medial,
            seeds: 30,
            first_seed: 1,
            stimulation_s: vec![7.0, 20.0, 60.0],
            fe_window_s: 2.0,
            variants: vec![VisuoTactile::Likelihood, VisuoTactile::GatedFusion],
            readouts: DecisionRule::ALL.to_vec(),
            bci: BciConfig::default(),
        }
    }
}

impl CompareConfig {
    /// Checks the lists and the observer.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming the key (`compare.…`).
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |key: &str, value: String, reason: &str| ExperimentError::Config {
            key: format!("compare.{key}"),
            value,
            reason: reason.to_owned(),
        };
        if self.distances_cm.is_empty() {
            return Err(bad(
                "distances_cm",
                "[]".into(),
                "needs at least one distance",
            ));
        }
        if let Some(d) = self
            .distances_cm
            .iter()
            .find(|d| !(d.is_finite() && **d > 0.0 && **d <= 200.0))
        {
            return Err(bad("distances_cm", d.to_string(), "must be in (0, 200] cm"));
        }
        crate::config::grid::check_no_duplicates("compare.distances_cm", &self.distances_cm)?;
        if self.synchrony.is_empty() {
            return Err(bad("synchrony", "[]".into(), "needs at least one"));
        }
        if self.seeds == 0 {
            return Err(bad("seeds", "0".into(), "needs at least one trial"));
        }
        let trials = (self.distances_cm.len() as u128)
            .saturating_mul(self.synchrony.len() as u128)
            .saturating_mul(u128::from(self.seeds));
        crate::config::grid::check_trial_count("compare.seeds", self.seeds, trials)?;
        if self.stimulation_s.is_empty() {
            return Err(bad("stimulation_s", "[]".into(), "needs at least one time"));
        }
        if let Some(t) = self
            .stimulation_s
            .iter()
            .find(|t| !(t.is_finite() && **t > 0.0 && **t <= 3000.0))
        {
            return Err(bad(
                "stimulation_s",
                t.to_string(),
                "must be in (0, 3000] s",
            ));
        }
        if !(self.fe_window_s.is_finite() && (0.0..=60.0).contains(&self.fe_window_s)) {
            return Err(bad(
                "fe_window_s",
                self.fe_window_s.to_string(),
                "must be in [0, 60] s",
            ));
        }
        if self.variants.is_empty() && self.readouts.is_empty() {
            return Err(bad(
                "variants",
                "[]".into(),
                "with no readouts either, there is nothing to compare",
            ));
        }
        CausalInference::new(self.bci).map_err(|e| bad("bci", String::new(), &e.to_string()))?;
        Ok(())
    }

    /// The stimulation times, sorted, without repeats.
    pub(crate) fn times(&self) -> Vec<f64> {
        let mut t = self.stimulation_s.clone();
        t.sort_by(f64::total_cmp);
        t.dedup();
        t
    }

    /// The accounts compared, in the order of the tables.
    pub fn accounts(&self) -> Vec<Account> {
        let mut a: Vec<Account> = self
            .variants
            .iter()
            .map(|&v| Account::FreeEnergy(v))
            .collect();
        a.extend(self.readouts.iter().map(|&r| Account::CausalInference(r)));
        a
    }
}

/// One of the compared accounts of the drift.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Account {
    /// The free-energy estimator with this visuo-tactile reading (prediction-error
    /// fusion).
    FreeEnergy(VisuoTactile),
    /// The causal-inference observer with this read-out.
    CausalInference(DecisionRule),
}

impl Account {
    /// The name in tables: `fe_likelihood`, `fe_gated_fusion`, `bci_selection`,
    /// `bci_averaging`, `bci_matching`.
    pub fn name(self) -> String {
        match self {
            Account::FreeEnergy(v) => format!("fe_{}", crate::serde_name(&v)),
            Account::CausalInference(r) => format!("bci_{}", r.name()),
        }
    }

    /// A label for figures and printed tables.
    pub fn label(self) -> String {
        match self {
            Account::FreeEnergy(VisuoTactile::Likelihood) => "FE likelihood".to_owned(),
            Account::FreeEnergy(VisuoTactile::GatedFusion) => "FE gated fusion".to_owned(),
            Account::CausalInference(r) => format!("BCI {}", r.name()),
        }
    }
}

impl Serialize for Account {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}
