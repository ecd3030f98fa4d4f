//! The rivals of the model comparison and what each predicts: the distribution of one
//! participant's drift at every distance, for the summary likelihood (its mean and SD)
//! and for per-participant data (the likelihood of a participant's drifts), and simulated
//! participants for recovery studies and predictive checks.
//!
//! Every rival is fitted in an unconstrained parametrisation `u` (logarithms of scales,
//! the logit of a probability); [`RivalModel::natural`] reports the parameters in their
//! own units.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rhi_core::bci::{
    BciConfig, CausalInference, DecisionRule, HandLayout, TouchTimes, TrialEvidence,
};
use rhi_core::fe::VisuoTactile;
use rhi_core::stats::curves::Curve;
use rhi_core::stats::{Hyper, LatentDrift, Population, ProductRule, ln_mean_exp, normal_ln_pdf};
use serde::{Deserialize, Serialize};

use super::surface::DriftSurface;

/// A rival account of the drift.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rival {
    /// A null curve of drift against distance with one SD.
    Null(Curve),
    /// The free-energy estimator's population with this visuo-tactile reading.
    FreeEnergy(VisuoTactile),
    /// The causal-inference observer with this decision rule.
    CausalInference(DecisionRule),
}

/// What kind of account a rival is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// A curve with no mechanism.
    Null,
    /// Prediction-error fusion (the free-energy estimator).
    Fusion,
    /// Causal inference read out by model averaging (a weighted mixture of the
    /// hypotheses' estimates).
    Averaging,
    /// Hypothesis selection: causal inference read out by selection or by probability
    /// matching (one hypothesis's estimate per trial).
    Selection,
}

impl Family {
    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Family::Null => "null",
            Family::Fusion => "fusion",
            Family::Averaging => "averaging",
            Family::Selection => "selection",
        }
    }
}

impl Rival {
    /// Its name in tables: `null_constant`, `null_linear`, `null_bump`, `fe_likelihood`,
    /// `fe_gated_fusion`, `bci_selection`, `bci_averaging`, `bci_matching`.
    pub fn name(self) -> String {
        match self {
            Rival::Null(c) => format!("null_{}", crate::serde_name(&c)),
            Rival::FreeEnergy(v) => format!("fe_{}", crate::serde_name(&v)),
            Rival::CausalInference(r) => format!("bci_{}", r.name()),
        }
    }

    /// Its family.
    pub fn family(self) -> Family {
        match self {
            Rival::Null(_) => Family::Null,
            Rival::FreeEnergy(_) => Family::Fusion,
            Rival::CausalInference(DecisionRule::Averaging) => Family::Averaging,
            Rival::CausalInference(_) => Family::Selection,
        }
    }

    /// The number of free parameters, k.
    pub fn k(self) -> usize {
        match self {
            Rival::Null(c) => c.params().len() + 1,
            // μ (2), τ (2), σ_ε.
            Rival::FreeEnergy(_) => 5,
            // p_common, σ felt, σ seen, σ_ε.
            Rival::CausalInference(_) => 4,
        }
    }

    /// The rival named `name` ([`Rival::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::all().into_iter().find(|r| r.name() == name)
    }

    /// Every rival, in the order of the tables.
    pub fn all() -> Vec<Rival> {
        let mut all: Vec<Rival> = Curve::ALL.iter().map(|&c| Rival::Null(c)).collect();
        all.push(Rival::FreeEnergy(VisuoTactile::Likelihood));
        all.push(Rival::FreeEnergy(VisuoTactile::GatedFusion));
        all.extend(DecisionRule::ALL.iter().map(|&r| Rival::CausalInference(r)));
        all
    }
}

/// The causal-inference observer's simulated trials: one [`TrialEvidence`] per trial,
/// drawn once (common random numbers for every parameter point), read at any distance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BciTrials {
    /// The observer's fixed parameters (its temporal dimension, its prior over positions;
    /// p_common, σ felt and σ seen are fitted).
    pub base: BciConfig,
    /// The trials.
    pub trials: Vec<TrialEvidence>,
}

impl BciTrials {
    /// `count` trials of the observer `base`: trial j has the strokes of `strokes[j mod
    /// len]` (the touch onsets of a simulated world, each stroke both seen and felt), its
    /// cue noise drawn from ChaCha8 seeded with `seed`, stream j.
    ///
    /// # Errors
    /// [`rhi_core::CoreError`] for an invalid `base`.
    pub fn simulate(
        base: BciConfig,
        strokes: &[Vec<TouchTimes>],
        count: usize,
        seed: u64,
    ) -> Result<Self, rhi_core::CoreError> {
        let model = CausalInference::new(base)?;
        let time = base.time;
        let trials = (0..count)
            .map(|j| {
                let touches = strokes.get(j % strokes.len().max(1)).map_or(&[][..], |s| s);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(j as u64);
                let mut z = || -> f64 { StandardNormal.sample(&mut rng) };
                let (mut felt, mut seen, mut llr) = (0.0, 0.0, 0.0);
                for t in touches {
                    felt += z();
                    seen += z();
                    if let Some(tp) = &time {
                        let observed = TouchTimes {
                            seen_s: t.seen_s + tp.sigma_seen_s * z(),
                            felt_s: t.felt_s + tp.sigma_felt_s * z(),
                        };
                        llr += model.time_log_ratio(&observed);
                    }
                }
                let k = touches.len().max(1) as f64;
                TrialEvidence {
                    strokes: touches.len(),
                    felt_z_mean: felt / k,
                    seen_z_mean: seen / k,
                    time_log_ratio: llr,
                    matching_u: rng.random(),
                }
            })
            .collect();
        Ok(Self { base, trials })
    }
}

/// Everything the rivals need: the distances, the free-energy surfaces, the observer's
/// trials, the quadrature rule and the protocol's repeats.
#[derive(Debug, Clone)]
pub struct ModelSet {
    /// The distances, cm (the data's, in order).
    pub distances_cm: Vec<f64>,
    /// One surface per free-energy reading.
    pub surfaces: Vec<DriftSurface>,
    /// The causal-inference observer's trials.
    pub bci: BciTrials,
    /// The population's quadrature rule (two dimensions: ln b1, ln a1).
    pub rule: ProductRule,
    /// Localisations per phase (before and after the stimulation): the drift's
    /// measurement noise is σ_loc·√(2/R).
    pub repeats: u32,
}

/// A rival with its model set: what it predicts at a parameter point `u`.
#[derive(Debug, Clone, Copy)]
pub struct RivalModel<'a> {
    /// The rival.
    pub rival: Rival,
    set: &'a ModelSet,
}

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl<'a> RivalModel<'a> {
    /// `rival` on `set`; `None` for a free-energy reading the set has no surface of.
    pub fn new(rival: Rival, set: &'a ModelSet) -> Option<Self> {
        if let Rival::FreeEnergy(v) = rival
            && !set.surfaces.iter().any(|s| s.reading == v)
        {
            return None;
        }
        Some(Self { rival, set })
    }

    /// The model set.
    pub fn set(&self) -> &'a ModelSet {
        self.set
    }

    fn surface(&self) -> Option<&'a DriftSurface> {
        match self.rival {
            Rival::FreeEnergy(v) => self.set.surfaces.iter().find(|s| s.reading == v),
            _ => None,
        }
    }

    fn hyper(u: &[f64]) -> Hyper {
        Hyper {
            mean: vec![u[0], u[1]],
            sd: vec![u[2], u[3]],
            noise_sd: u[4].exp(),
        }
    }

    /// The observer at `u` (p_common, σ felt, σ seen from u[0..3]); `None` if invalid.
    fn observer(&self, u: &[f64]) -> Option<CausalInference> {
        let mut c = self.set.bci.base;
        c.p_common = logistic(u[0]);
        c.space.sigma_felt_cm = u[1].exp();
        c.space.sigma_seen_cm = u[2].exp();
        CausalInference::new(c).ok()
    }

    /// The observer's trial drifts at distance index `k`.
    fn bci_drifts(&self, observer: &CausalInference, rule: DecisionRule, k: usize) -> Vec<f64> {
        let layout = HandLayout {
            real_hand_cm: 0.0,
            rubber_hand_cm: self.set.distances_cm[k],
        };
        // One call for all trials: the same values as drift_from_evidence per trial.
        observer.drifts_from_evidence(&layout, &self.set.bci.trials, rule)
    }

    /// The SD of the drift's measurement noise at `u` (the nulls: their one SD).
    pub fn noise_sd(&self, u: &[f64]) -> f64 {
        u[u.len() - 1].exp()
    }

    /// The parameters in their own units, with names.
    pub fn natural(&self, u: &[f64]) -> Vec<(String, f64)> {
        let loc = |sd: f64| sd / (2.0 / f64::from(self.set.repeats.max(1))).sqrt();
        let named = |pairs: &[(&str, f64)]| {
            pairs
                .iter()
                .map(|(n, v)| ((*n).to_owned(), *v))
                .collect::<Vec<_>>()
        };
        match self.rival {
            Rival::Null(c) => {
                let mut out: Vec<(String, f64)> = c
                    .params()
                    .iter()
                    .zip(self.curve_params(c, u))
                    .map(|(n, v)| ((*n).to_owned(), v))
                    .collect();
                out.push(("sd_cm".to_owned(), self.noise_sd(u)));
                out
            }
            Rival::FreeEnergy(_) => named(&[
                ("b1_median", u[0].exp()),
                ("a1_median", u[1].exp()),
                ("tau_ln_b1", u[2].abs()),
                ("tau_ln_a1", u[3].abs()),
                ("sigma_drift_cm", self.noise_sd(u)),
                ("sigma_loc_cm", loc(self.noise_sd(u))),
            ]),
            Rival::CausalInference(_) => named(&[
                ("p_common", logistic(u[0])),
                ("sigma_felt_cm", u[1].exp()),
                ("sigma_seen_cm", u[2].exp()),
                ("sigma_drift_cm", self.noise_sd(u)),
                ("sigma_loc_cm", loc(self.noise_sd(u))),
            ]),
        }
    }

    fn curve_params(&self, c: Curve, u: &[f64]) -> Vec<f64> {
        match c {
            Curve::Constant => vec![u[0]],
            Curve::Linear => vec![u[0], u[1]],
            Curve::Bump => vec![u[0], u[1].exp()],
        }
    }

    /// Mean and SD of one participant's drift at every distance at `u`; `None` where the
    /// parameters are invalid.
    pub fn predictive(&self, u: &[f64]) -> Option<Vec<(f64, f64)>> {
        if u.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let sd = self.noise_sd(u);
        if !(sd > 0.0 && sd.is_finite()) {
            return None;
        }
        match self.rival {
            Rival::Null(c) => {
                let p = self.curve_params(c, u);
                Some(
                    self.set
                        .distances_cm
                        .iter()
                        .map(|&d| (c.mean(&p, d), sd))
                        .collect(),
                )
            }
            Rival::FreeEnergy(_) => {
                let surface = self.surface()?;
                Some(Population::new(surface, &self.set.rule).predictive(&Self::hyper(u)))
            }
            Rival::CausalInference(rule) => {
                let observer = self.observer(u)?;
                Some(
                    (0..self.set.distances_cm.len())
                        .map(|k| {
                            let drifts = self.bci_drifts(&observer, rule, k);
                            let n = drifts.len() as f64;
                            let m = drifts.iter().sum::<f64>() / n;
                            let v = drifts.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
                            (m, (v + sd * sd).sqrt())
                        })
                        .collect(),
                )
            }
        }
    }

    /// The log-likelihood of each participant's drifts (rows of `y`, one entry per
    /// distance, `None` = missing) at `u`, summed; −∞ for invalid parameters.
    pub fn participants_ln_likelihood(&self, u: &[f64], y: &[Vec<Option<f64>>]) -> f64 {
        if u.iter().any(|v| !v.is_finite()) {
            return f64::NEG_INFINITY;
        }
        let sd = self.noise_sd(u);
        match self.rival {
            Rival::Null(c) => {
                let p = self.curve_params(c, u);
                let means: Vec<f64> = self
                    .set
                    .distances_cm
                    .iter()
                    .map(|&d| c.mean(&p, d))
                    .collect();
                y.iter()
                    .flat_map(|row| row.iter().zip(&means))
                    .filter_map(|(v, m)| v.map(|v| normal_ln_pdf(v, *m, sd)))
                    .sum()
            }
            Rival::FreeEnergy(_) => {
                let Some(surface) = self.surface() else {
                    return f64::NEG_INFINITY;
                };
                let population = Population::new(surface, &self.set.rule);
                let h = Self::hyper(u);
                population.participants_ln_likelihood(&h, y)
            }
            Rival::CausalInference(rule) => {
                let Some(observer) = self.observer(u) else {
                    return f64::NEG_INFINITY;
                };
                (0..self.set.distances_cm.len())
                    .map(|k| {
                        let drifts = self.bci_drifts(&observer, rule, k);
                        y.iter()
                            .filter_map(|row| row[k])
                            .map(|v| {
                                let terms: Vec<f64> =
                                    drifts.iter().map(|x| normal_ln_pdf(v, *x, sd)).collect();
                                ln_mean_exp(&terms)
                            })
                            .sum::<f64>()
                    })
                    .sum()
            }
        }
    }

    /// `participants` simulated participants at `u`, each with a drift at every distance
    /// (the free-energy population: one latent draw per participant, shared by its
    /// distances; causal inference: an independent trial per distance; nulls: independent
    /// normals).
    pub fn simulate(&self, u: &[f64], participants: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let sd = self.noise_sd(u);
        let n_d = self.set.distances_cm.len();
        let z = |rng: &mut ChaCha8Rng| -> f64 { StandardNormal.sample(rng) };
        match self.rival {
            Rival::Null(c) => {
                let p = self.curve_params(c, u);
                (0..participants)
                    .map(|_| {
                        self.set
                            .distances_cm
                            .iter()
                            .map(|&d| c.mean(&p, d) + sd * z(rng))
                            .collect()
                    })
                    .collect()
            }
            Rival::FreeEnergy(_) => match self.surface() {
                Some(surface) => {
                    let population = Population::new(surface, &self.set.rule);
                    let h = Self::hyper(u);
                    (0..participants)
                        .map(|_| population.simulate(&h, rng))
                        .collect()
                }
                None => vec![vec![f64::NAN; n_d]; participants],
            },
            Rival::CausalInference(rule) => match self.observer(u) {
                Some(observer) => {
                    let drifts: Vec<Vec<f64>> = (0..n_d)
                        .map(|k| self.bci_drifts(&observer, rule, k))
                        .collect();
                    let trials = self.set.bci.trials.len();
                    (0..participants)
                        .map(|_| {
                            (0..n_d)
                                .map(|k| drifts[k][rng.random_range(0..trials)] + sd * z(rng))
                                .collect()
                        })
                        .collect()
                }
                None => vec![vec![f64::NAN; n_d]; participants],
            },
        }
    }

    /// Whether any quadrature node of weight above 10⁻³ lies outside the free-energy
    /// surface's grid at `u` (false for the other rivals).
    pub fn leaves_grid(&self, u: &[f64]) -> bool {
        let Some(surface) = self.surface() else {
            return false;
        };
        let h = Self::hyper(u);
        self.set
            .rule
            .scaled(&h.mean, &h.sd)
            .any(|(theta, w)| w > 1e-3 && !surface.contains(theta[0], theta[1]))
    }

    /// The number of conditions (distances).
    pub fn conditions(&self) -> usize {
        self.surface()
            .map_or(self.set.distances_cm.len(), |s| s.conditions())
    }
}
