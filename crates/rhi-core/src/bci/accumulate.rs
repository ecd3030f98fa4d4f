//! Evidence accumulation over strokes (module documentation, equations (7)–(9)).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::CausalInference;
use super::decision::DecisionRule;
use super::model::{
    AtCount, Cues, Estimates, Stimulus, TouchTimes, check_finite, posterior_from_log_odds,
    posterior_from_ratio,
};
use crate::CoreError;

/// ChaCha stream of the probability-matching draws; [`simulate_trial`] draws the cue
/// noise from stream 0 of the same seed, so the two never overlap.
const MATCHING_STREAM: u64 = 1;

/// Where the hands truly are, for the drift's reference and sign.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandLayout {
    /// True position of the real hand (what proprioception reports without noise), cm.
    pub real_hand_cm: f64,
    /// True position of the rubber hand, cm. Only its side matters: drift is positive
    /// toward it (a rubber hand at the real hand's place counts as the positive side).
    pub rubber_hand_cm: f64,
}

impl HandLayout {
    fn toward_rubber(&self) -> f64 {
        if self.rubber_hand_cm >= self.real_hand_cm {
            1.0
        } else {
            -1.0
        }
    }
}

/// The observer's state after a stroke.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StrokeReadout {
    /// Number of strokes seen so far, k ≥ 1.
    pub stroke: usize,
    /// Fused and separate estimates from all k cues and P(C = 1 | all k cues).
    pub estimates: Estimates,
    /// The read-out's report of the real hand, cm (for probability matching: this
    /// stroke's draw).
    pub real_hand_cm: f64,
    /// Drift of the reported real hand, (report − true real hand) · sign, cm; positive
    /// toward the rubber hand.
    pub drift_cm: f64,
    /// The drift's expectation over the matching draw, cm (equal to `drift_cm` for
    /// selection and averaging).
    pub expected_drift_cm: f64,
}

/// Accumulates the evidence of successive strokes for one trial (one fixed causal
/// structure C and fixed hand positions) and reads the real hand out after each stroke.
#[derive(Debug, Clone)]
pub struct Accumulator {
    model: CausalInference,
    readout: DecisionRule,
    layout: HandLayout,
    rng: ChaCha8Rng,
    strokes: usize,
    sum_felt_cm: f64,
    sum_seen_cm: f64,
    /// Σ over touched strokes of the temporal log-likelihood ratio.
    time_log_ratio: f64,
}

impl Accumulator {
    /// A fresh trial. `seed` seeds the probability-matching draws (ChaCha8, stream 1);
    /// selection and averaging never draw.
    pub fn new(
        model: CausalInference,
        readout: DecisionRule,
        layout: HandLayout,
        seed: u64,
    ) -> Result<Self, CoreError> {
        check_finite("layout", &[layout.real_hand_cm, layout.rubber_hand_cm])?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(MATCHING_STREAM);
        Ok(Self {
            model,
            readout,
            layout,
            rng,
            strokes: 0,
            sum_felt_cm: 0.0,
            sum_seen_cm: 0.0,
            time_log_ratio: 0.0,
        })
    }

    /// The observer.
    pub fn model(&self) -> &CausalInference {
        &self.model
    }

    /// The read-out.
    pub fn readout(&self) -> DecisionRule {
        self.readout
    }

    /// Number of strokes seen so far.
    pub fn strokes(&self) -> usize {
        self.strokes
    }

    /// ln p(all k cues | C = 1) − ln p(all k cues | C = 2): the spatial term from the
    /// mean cues (equation (7)) plus the sum of the per-stroke temporal terms
    /// (equation (8)). 0 before the first stroke.
    pub fn log_likelihood_ratio(&self) -> f64 {
        if self.strokes == 0 {
            return 0.0;
        }
        let k = self.strokes as f64;
        let (m1, m2) = (self.sum_felt_cm / k, self.sum_seen_cm / k);
        let space = self.model.space.ln_common(m1, m2, k) - self.model.space.ln_separate(m1, m2, k);
        space + self.time_log_ratio
    }

    /// P(C = 1 | all strokes so far) (equation (9)); the prior p_common before the first.
    pub fn posterior_common(&self) -> f64 {
        posterior_from_ratio(self.model.config().p_common, self.log_likelihood_ratio())
    }

    /// Estimates from all strokes so far; `None` before the first.
    pub fn estimates(&self) -> Option<Estimates> {
        if self.strokes == 0 {
            return None;
        }
        let k = self.strokes as f64;
        Some(self.model.spatial_estimates(
            self.sum_felt_cm / k,
            self.sum_seen_cm / k,
            k,
            self.posterior_common(),
        ))
    }

    /// Takes the cues of one more stroke and reads the real hand out.
    pub fn push(&mut self, cues: &Cues) -> Result<StrokeReadout, CoreError> {
        self.model.check_cues(cues)?;
        if let (Some(time), Some(touch)) = (&self.model.time, &cues.touch) {
            self.time_log_ratio += time.ln_common(touch.felt_s, touch.seen_s, 1.0)
                - time.ln_separate(touch.felt_s, touch.seen_s, 1.0);
        }
        self.strokes += 1;
        self.sum_felt_cm += cues.felt_cm;
        self.sum_seen_cm += cues.seen_cm;
        let k = self.strokes as f64;
        let estimates = self.model.spatial_estimates(
            self.sum_felt_cm / k,
            self.sum_seen_cm / k,
            k,
            self.posterior_common(),
        );
        let report = estimates.sample(self.readout, &mut self.rng);
        let expected = estimates.expected(self.readout);
        let sign = self.layout.toward_rubber();
        Ok(StrokeReadout {
            stroke: self.strokes,
            estimates,
            real_hand_cm: report.real_cm,
            drift_cm: (report.real_cm - self.layout.real_hand_cm) * sign,
            expected_drift_cm: (expected.real_cm - self.layout.real_hand_cm) * sign,
        })
    }
}

/// One simulated trial: draws each stroke's cues from `stimuli` with the model's noise
/// (ChaCha8 seeded with `seed`, stream 0) and accumulates them (matching draws: stream 1
/// of the same seed). The hand layout is that of the first stimulus; all stimuli must
/// share it (the hands do not move within a trial).
pub fn simulate_trial(
    model: &CausalInference,
    readout: DecisionRule,
    stimuli: &[Stimulus],
    seed: u64,
) -> Result<Vec<StrokeReadout>, CoreError> {
    let Some(first) = stimuli.first() else {
        return Ok(Vec::new());
    };
    let layout = HandLayout {
        real_hand_cm: first.real_hand_cm,
        rubber_hand_cm: first.rubber_hand_cm,
    };
    if stimuli
        .iter()
        .any(|s| s.real_hand_cm != layout.real_hand_cm || s.rubber_hand_cm != layout.rubber_hand_cm)
    {
        return Err(CoreError::Inconsistent {
            what: "stimuli",
            reason: "the hand positions must be the same in every stroke of a trial",
        });
    }
    let mut acc = Accumulator::new(model.clone(), readout, layout, seed)?;
    let mut noise = ChaCha8Rng::seed_from_u64(seed);
    stimuli
        .iter()
        .map(|stimulus| {
            let cues = model.sample_cues(stimulus, &mut noise)?;
            acc.push(&cues)
        })
        .collect()
}

/// What a trial's strokes leave of their cues, in standardised form: with the hands at
/// fixed positions the read-out after the last stroke depends on the k cue pairs only
/// through their means (equation (7)) and the summed temporal log-likelihood ratio
/// (equation (8)). The felt cues' mean is real hand + σ₁·`felt_z_mean` and the seen
/// cues' rubber hand + σ₂·`seen_z_mean`, with `felt_z_mean`, `seen_z_mean` ~ N(0, 1/k).
/// Drawn once, a trial can be read at any spatial parameters, distance and prior of a
/// common cause ([`CausalInference::drift_from_evidence`]): common random numbers
/// across the points of a fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrialEvidence {
    /// Strokes k (0: no evidence, the prior's read-out).
    pub strokes: usize,
    /// Mean of the k standard-normal draws of the felt position cues' noise.
    pub felt_z_mean: f64,
    /// Mean of the k standard-normal draws of the seen position cues' noise.
    pub seen_z_mean: f64,
    /// Σ over the strokes of the temporal log-likelihood ratio of their (noisy) onsets.
    pub time_log_ratio: f64,
    /// The uniform draw of probability matching's report after the last stroke (the
    /// fused estimate iff u < P(C = 1 | strokes)).
    pub matching_u: f64,
}

impl CausalInference {
    /// The temporal log-likelihood ratio ln p(τ_t, τ_v | C = 1) − ln p(τ_t, τ_v | C = 2)
    /// of one stroke's (observed) onsets; 0 for a model without a temporal dimension.
    pub fn time_log_ratio(&self, touch: &TouchTimes) -> f64 {
        match &self.time {
            Some(t) => {
                t.ln_common(touch.felt_s, touch.seen_s, 1.0)
                    - t.ln_separate(touch.felt_s, touch.seen_s, 1.0)
            }
            None => 0.0,
        }
    }

    /// [`CausalInference::drift_from_evidence`] of every trial of `evidence` at one
    /// layout and rule: the same values, bit for bit, with what depends only on a trial's
    /// stroke count (the variances and normalisers of the spatial likelihoods) and the
    /// prior's log-odds computed once per stroke count instead of once per trial.
    pub fn drifts_from_evidence(
        &self,
        layout: &HandLayout,
        evidence: &[TrialEvidence],
        rule: DecisionRule,
    ) -> Vec<f64> {
        let s = &self.config().space;
        let p_common = self.config().p_common;
        let prior = p_common.ln() - (1.0 - p_common).ln();
        let mut at: Option<(usize, AtCount)> = None;
        evidence
            .iter()
            .map(|e| {
                if e.strokes == 0 {
                    return 0.0;
                }
                let k = e.strokes as f64;
                let c = match at {
                    Some((n, c)) if n == e.strokes => c,
                    _ => {
                        let c = self.space.at_count(k);
                        at = Some((e.strokes, c));
                        c
                    }
                };
                let m1 = layout.real_hand_cm + s.sigma_felt_cm * e.felt_z_mean;
                let m2 = layout.rubber_hand_cm + s.sigma_seen_cm * e.seen_z_mean;
                let space = self.space.ln_ratio_at(&c, m1, m2);
                let p = posterior_from_log_odds(prior, space + e.time_log_ratio);
                self.reported_drift(layout, (m1, m2), k, p, rule, e.matching_u)
            })
            .collect()
    }

    /// The drift of the real hand (toward the rubber hand, cm) reported by `rule` after
    /// the strokes of `evidence` with the hands at `layout`: the same number an
    /// [`Accumulator`] gives after pushing cues with those means and that temporal
    /// evidence (equations (7)–(9)); 0 without strokes.
    pub fn drift_from_evidence(
        &self,
        layout: &HandLayout,
        evidence: &TrialEvidence,
        rule: DecisionRule,
    ) -> f64 {
        if evidence.strokes == 0 {
            return 0.0;
        }
        let k = evidence.strokes as f64;
        let s = &self.config().space;
        let m1 = layout.real_hand_cm + s.sigma_felt_cm * evidence.felt_z_mean;
        let m2 = layout.rubber_hand_cm + s.sigma_seen_cm * evidence.seen_z_mean;
        let space = self.space.ln_common(m1, m2, k) - self.space.ln_separate(m1, m2, k);
        let p = posterior_from_ratio(self.config().p_common, space + evidence.time_log_ratio);
        self.reported_drift(layout, (m1, m2), k, p, rule, evidence.matching_u)
    }

    /// The real hand's drift toward the rubber hand that `rule` reports from cue means
    /// (m1, m2) after `k` strokes at posterior `p` of a common cause (`matching_u`: the
    /// matching rule's uniform draw).
    fn reported_drift(
        &self,
        layout: &HandLayout,
        (m1, m2): (f64, f64),
        k: f64,
        p: f64,
        rule: DecisionRule,
        matching_u: f64,
    ) -> f64 {
        let estimates = self.spatial_estimates(m1, m2, k, p);
        let real = match rule {
            DecisionRule::Matching => {
                if matching_u < p {
                    estimates.fused
                } else {
                    estimates.separate_real
                }
            }
            r => estimates.expected(r).real_cm,
        };
        (real - layout.real_hand_cm) * layout.toward_rubber()
    }
}
