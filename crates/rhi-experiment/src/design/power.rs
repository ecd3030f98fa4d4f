//! The power of a design: simulated studies from each of two rivals, both refitted to
//! each, compared by Vuong's likelihood-ratio test of non-nested models.
//!
//! For a study of N participants, dᵢ = ℓᵢ(true rival) − ℓᵢ(other rival) is participant
//! i's log-likelihood ratio at the two refits, LR = Σ dᵢ − (k_true − k_other) the ratio
//! with Akaike's correction for the parameters, s² = Σ (dᵢ − d̄)² / (N − 1), and
//! z = LR / (√N · s): Vuong's (1989) statistic for non-nested models, with the sample SD,
//! read against Student's t with N − 1 degrees of freedom rather than the normal (a
//! paired t-test of the per-participant log-likelihood ratios: the normal's critical value
//! rejects far too often at the N of a small study). At level α the test picks the true
//! rival when z > t₁₋α/₂(N − 1), the other when z < −t₁₋α/₂(N − 1), and neither in
//! between (or when s = 0: two rivals with the same predictions are never told apart). The
//! power is the share of studies in which the true rival is picked, with its binomial
//! Monte-Carlo SE.
//!
//! Every study has its own ChaCha8 stream of (seed, a tag naming the design, the
//! generating rival, the study), so counts do not depend on the number of threads.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rhi_sim::cancel::Cancel;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

use crate::ExperimentError;

/// A simulated study: one row per participant, one entry per condition (`None`: not
/// measured).
pub type Rows = Vec<Vec<Option<f64>>>;

/// A model that takes part in a contest: it simulates studies, is refitted to them and
/// scores each participant.
pub trait Contestant: Sync {
    /// Its free parameters.
    fn k(&self) -> usize;
    /// A study simulated at the parameter point `u`.
    fn simulate(&self, u: &[f64], rng: &mut ChaCha8Rng) -> Rows;
    /// Its maximum-likelihood point on `rows`, searched from `start`.
    ///
    /// # Errors
    /// Optimiser failures; [`ExperimentError::Cancelled`].
    fn fit(&self, rows: &Rows, start: &[f64], cancel: &Cancel)
    -> Result<Vec<f64>, ExperimentError>;
    /// Each participant's log-likelihood at `u`.
    fn participant_ln_liks(&self, rows: &Rows, u: &[f64]) -> Vec<f64>;
}

/// Vuong's z of the per-participant log-likelihood ratios `d` with the parameter
/// correction `k_diff` = k_true − k_other and the sample SD (module documentation);
/// `None` if it is undefined (fewer than two participants, no spread, a non-finite term).
pub fn vuong_z(d: &[f64], k_diff: f64) -> Option<f64> {
    let n = d.len() as f64;
    if d.len() < 2 || d.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let mean = d.iter().sum::<f64>() / n;
    let omega2 = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    // The spread of a sum of equal terms is rounding: treat it as none.
    let scale = d.iter().map(|x| x.abs()).fold(0.0, f64::max).max(1e-300);
    let spread = omega2.sqrt();
    if spread.is_nan() || spread <= 1e-9 * scale {
        return None;
    }
    Some((n * mean - k_diff) / (n.sqrt() * omega2.sqrt()))
}

/// The two-sided critical value z₁₋α/₂ of the standard normal.
pub fn critical_z(alpha: f64) -> f64 {
    Normal::new(0.0, 1.0).map_or(1.959_963_984_540_054, |n| n.inverse_cdf(1.0 - alpha / 2.0))
}

/// The two-sided critical value t₁₋α/₂ of Student's t with `df` degrees of freedom (the
/// normal's beyond 10⁶ degrees of freedom, or for an invalid `df`).
pub fn critical_t(alpha: f64, df: f64) -> f64 {
    if !(1.0..=1e6).contains(&df) {
        return critical_z(alpha);
    }
    StudentsT::new(0.0, 1.0, df)
        .map_or_else(|_| critical_z(alpha), |t| t.inverse_cdf(1.0 - alpha / 2.0))
}

/// What a test decided on one study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pick {
    /// The generating rival.
    True,
    /// The other rival.
    Other,
    /// Neither (|z| below the critical value, or z undefined).
    Undecided,
}

/// The outcome of one simulated study.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StudyOutcome {
    /// Vuong's test at α.
    pub pick: Pick,
    /// Whether the true rival has the smaller AIC.
    pub aic_true: bool,
    /// The corrected log-likelihood ratio, true − other (−ΔAIC/2).
    pub llr: f64,
}

/// The counts of a contest, per generating rival (index 0 and 1 of the pair).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contest {
    /// Studies per generating rival.
    pub studies: usize,
    /// Studies in which the test picked the generating rival.
    pub true_picks: [usize; 2],
    /// Studies in which it picked the other rival.
    pub other_picks: [usize; 2],
    /// Studies in which the generating rival had the smaller AIC.
    pub aic_wins: [usize; 2],
    /// Mean corrected log-likelihood ratio (true − other).
    pub mean_llr: [f64; 2],
}

impl Contest {
    /// The power: the share of all studies (both generating rivals) in which the test
    /// picked the true one.
    pub fn power(&self) -> f64 {
        (self.true_picks[0] + self.true_picks[1]) as f64 / (2 * self.studies).max(1) as f64
    }

    /// The binomial Monte-Carlo SE of [`Contest::power`].
    pub fn power_se(&self) -> f64 {
        binomial_se(self.power(), 2 * self.studies)
    }

    /// The power when rival `g` generated the data.
    pub fn power_of(&self, g: usize) -> f64 {
        self.true_picks[g] as f64 / self.studies.max(1) as f64
    }

    /// The share of all studies in which the test picked the wrong rival.
    pub fn wrong(&self) -> f64 {
        (self.other_picks[0] + self.other_picks[1]) as f64 / (2 * self.studies).max(1) as f64
    }

    /// The share of all studies the true rival won by AIC.
    pub fn aic_rate(&self) -> f64 {
        (self.aic_wins[0] + self.aic_wins[1]) as f64 / (2 * self.studies).max(1) as f64
    }
}

/// √(p(1 − p)/n).
pub fn binomial_se(p: f64, n: usize) -> f64 {
    (p * (1.0 - p) / n.max(1) as f64).sqrt()
}

/// The stream of study `s` from generating rival `g` of the contest tagged `tag`.
fn stream(tag: u64, g: usize, s: usize) -> u64 {
    (tag << 24) | ((g as u64) << 23) | (s as u64 & 0x7f_ffff)
}

/// One study: simulated from `pair[g]` at `u`, both refitted (the true one from `u`, the
/// other from `start_other`), compared.
fn one_study(
    pair: [&dyn Contestant; 2],
    g: usize,
    u: &[f64],
    start_other: &[f64],
    alpha: f64,
    rng: &mut ChaCha8Rng,
    cancel: &Cancel,
) -> Result<StudyOutcome, ExperimentError> {
    let o = 1 - g;
    let rows = pair[g].simulate(u, rng);
    let fit_true = pair[g].fit(&rows, u, cancel)?;
    let fit_other = pair[o].fit(&rows, start_other, cancel)?;
    let lt = pair[g].participant_ln_liks(&rows, &fit_true);
    let lo = pair[o].participant_ln_liks(&rows, &fit_other);
    let d: Vec<f64> = lt.iter().zip(&lo).map(|(a, b)| a - b).collect();
    let k_diff = pair[g].k() as f64 - pair[o].k() as f64;
    let llr = d.iter().sum::<f64>() - k_diff;
    let z_crit = critical_t(alpha, d.len() as f64 - 1.0);
    let pick = match vuong_z(&d, k_diff) {
        Some(z) if z > z_crit => Pick::True,
        Some(z) if z < -z_crit => Pick::Other,
        _ => Pick::Undecided,
    };
    Ok(StudyOutcome {
        pick,
        aic_true: llr.is_finite() && llr > 0.0,
        llr,
    })
}

/// Runs `studies` simulated studies from each rival of `pair`: study s of rival g is
/// simulated at `draws[g][s mod len]` (its parameter uncertainty), refitted from there,
/// and the other rival refitted from `starts[1 − g]`. `progress` is called once per
/// study.
///
/// # Errors
/// [`ExperimentError::Config`] naming `design.bootstrap` for an empty list of draws;
/// optimiser failures; [`ExperimentError::Cancelled`].
#[allow(clippy::too_many_arguments)] // one contest, its pieces named
pub fn contest(
    pair: [&dyn Contestant; 2],
    draws: [&[Vec<f64>]; 2],
    starts: [&[f64]; 2],
    studies: usize,
    seed: u64,
    tag: u64,
    alpha: f64,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<Contest, ExperimentError> {
    if draws.iter().any(|d| d.is_empty()) {
        return Err(ExperimentError::config(
            "design.bootstrap",
            0,
            "no parameter draws to simulate from",
        ));
    }
    let jobs: Vec<(usize, usize)> = (0..2)
        .flat_map(|g| (0..studies).map(move |s| (g, s)))
        .collect();
    let outcomes: Vec<(usize, StudyOutcome)> = jobs
        .par_iter()
        .map(|&(g, s)| {
            cancel.check()?;
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(stream(tag, g, s));
            let u = &draws[g][s % draws[g].len()];
            let out = one_study(pair, g, u, starts[1 - g], alpha, &mut rng, cancel)?;
            progress();
            Ok((g, out))
        })
        .collect::<Result<_, ExperimentError>>()?;
    let mut c = Contest {
        studies,
        true_picks: [0; 2],
        other_picks: [0; 2],
        aic_wins: [0; 2],
        mean_llr: [0.0; 2],
    };
    for (g, o) in &outcomes {
        match o.pick {
            Pick::True => c.true_picks[*g] += 1,
            Pick::Other => c.other_picks[*g] += 1,
            Pick::Undecided => {}
        }
        if o.aic_true {
            c.aic_wins[*g] += 1;
        }
        c.mean_llr[*g] += o.llr / studies.max(1) as f64;
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, StandardNormal};

    /// A normal of known mean and SD, nothing fitted: the toy whose likelihood ratio has a
    /// known distribution.
    struct Known {
        mean: f64,
        sd: f64,
        n: usize,
    }

    impl Contestant for Known {
        fn k(&self) -> usize {
            0
        }
        fn simulate(&self, _u: &[f64], rng: &mut ChaCha8Rng) -> Rows {
            (0..self.n)
                .map(|_| {
                    let z: f64 = StandardNormal.sample(rng);
                    vec![Some(self.mean + self.sd * z)]
                })
                .collect()
        }
        fn fit(&self, _: &Rows, start: &[f64], _: &Cancel) -> Result<Vec<f64>, ExperimentError> {
            Ok(start.to_vec())
        }
        fn participant_ln_liks(&self, rows: &Rows, _u: &[f64]) -> Vec<f64> {
            rows.iter()
                .map(|r| {
                    rhi_core::stats::normal_ln_pdf(r[0].unwrap_or(f64::NAN), self.mean, self.sd)
                })
                .collect()
        }
    }

    fn power(delta: f64, n: usize, studies: usize) -> Contest {
        let a = Known {
            mean: 0.0,
            sd: 1.0,
            n,
        };
        let b = Known {
            mean: delta,
            sd: 1.0,
            n,
        };
        let draws = vec![vec![0.0]];
        contest(
            [&a, &b],
            [&draws, &draws],
            [&[0.0], &[0.0]],
            studies,
            7,
            1,
            0.05,
            &|| {},
            &Cancel::never(),
        )
        .unwrap()
    }

    fn phi(x: f64) -> f64 {
        Normal::new(0.0, 1.0).unwrap().cdf(x)
    }

    #[test]
    fn the_critical_values_are_the_tables() {
        assert!((critical_z(0.05) - 1.959_964).abs() < 1e-6);
        assert!((critical_z(0.01) - 2.575_829).abs() < 1e-6);
        // Student's t, two-sided 5 %: 12.706 (1 df), 2.262 (9), 2.010 (49).
        assert!((critical_t(0.05, 1.0) - 12.706_2).abs() < 1e-3);
        assert!((critical_t(0.05, 9.0) - 2.262_2).abs() < 1e-3);
        assert!((critical_t(0.05, 49.0) - 2.009_6).abs() < 1e-3);
    }

    #[test]
    fn at_small_n_the_wrong_pick_stays_below_alpha_over_two() {
        // N = 4: the normal's 1.96 would pick the wrong rival far more often than 2.5 %.
        let c = power(0.5, 4, 2000);
        assert!(
            c.wrong() < 0.025 + 3.0 * binomial_se(0.025, 4000),
            "{}",
            c.wrong()
        );
    }

    /// Two known normals δ apart (σ = 1): dᵢ is linear in yᵢ, so the statistic is exactly
    /// a one-sample t statistic of noncentrality √N δ/2; its power, in the normal
    /// approximation of the noncentral t, is Φ((ncp − t_c)/√(1 + t_c²/(2(N − 1)))) (plus
    /// the lower tail), t_c = t₀.₉₇₅(N − 1). As N grows this is the z-test's Φ(ncp − 1.96).
    #[test]
    fn the_power_of_two_known_normals_is_the_closed_form_t_test() {
        for (delta, n) in [(0.5, 50), (0.4, 100), (0.8, 20), (1.2, 8)] {
            let c = power(delta, n, 2000);
            let ncp = (n as f64).sqrt() * delta / 2.0;
            let tc = critical_t(0.05, n as f64 - 1.0);
            let scale = (1.0 + tc * tc / (2.0 * (n as f64 - 1.0))).sqrt();
            let closed = phi((ncp - tc) / scale) + phi((-ncp - tc) / scale);
            let tol = 3.0 * c.power_se() + 0.02;
            assert!(
                (c.power() - closed).abs() < tol,
                "δ = {delta}, N = {n}: simulated {} ± {}, closed form {closed}",
                c.power(),
                c.power_se()
            );
        }
    }

    #[test]
    fn identical_rivals_are_never_told_apart() {
        let c = power(0.0, 40, 200);
        assert_eq!(c.true_picks, [0, 0]);
        assert_eq!(c.other_picks, [0, 0]);
    }

    #[test]
    fn power_grows_with_the_participants() {
        let p: Vec<f64> = [10, 40, 160]
            .iter()
            .map(|&n| power(0.3, n, 400).power())
            .collect();
        assert!(p[0] < p[1] && p[1] < p[2], "{p:?}");
    }

    #[test]
    fn a_false_pick_stays_below_alpha() {
        // Under either rival the wrong pick is the lower tail: at most α/2 (plus MC error).
        let c = power(0.5, 30, 1000);
        assert!(
            c.wrong() < 0.025 + 3.0 * binomial_se(0.025, 2000),
            "{}",
            c.wrong()
        );
    }

    #[test]
    fn counts_do_not_depend_on_the_thread_count() {
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| power(0.4, 30, 300));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| power(0.4, 30, 300));
        assert_eq!(one, two);
    }
}
