//! Simulated power for the next human study: which experiment would tell prediction-error
//! fusion from hypothesis selection, and with how many participants.
//!
//! # The rivals and their uncertainty
//!
//! The rivals of [`crate::models`] are fitted to the human data (Table I by default, no
//! cross-validation). Their parameter uncertainty is a **parametric bootstrap**: from each
//! rival's fit, [`DesignOptions::bootstrap`] data sets of the human data's design (its n
//! per distance) are simulated and the rival refitted to each; simulated study s of a
//! design is drawn at bootstrap point s mod B. So the studies carry both the human-like
//! variability of the population and the uncertainty of the fit.
//!
//! # A candidate design ([`Design`])
//!
//! A set of distances, a stimulation length, a set of visuo-tactile delays, a synchrony
//! assignment ([`SynchronyDesign`]), the localisations per phase R and the number of
//! participants N (every combination of [`DesignOptions`]' lists). Its conditions are
//! the distances × delays, stroked synchronously, and (with an asynchronous control) the
//! distances stroked asynchronously.
//!
//! # What the rivals predict there ([`cells`])
//!
//! - **Free energy**: each cell (distance set × length × stroking) has its own drift
//!   surface, from trials of that length and delay replayed on cached world streams of
//!   that protocol; a participant's latent (ln b1, ln a1) is drawn once and shared by all
//!   their conditions.
//! - **Causal inference**: the observer's trials carry the strokes of that protocol's
//!   worlds, so its temporal dimension sees the delay and its evidence grows with the
//!   number of strokes (the length).
//! - **Nulls**: curves of distance only, so they predict no effect of the delay, the length
//!   or the synchrony: constant in all three (their fitted curve in every cell).
//! - **Repeats**: the mechanisms' pointing noise σ_ε = σ_loc·√(2/R) is rescaled from the
//!   human data's R₀ = 10 to the design's R; a null's single SD (all the spread between
//!   participants) is kept.
//!
//! # Power ([`power`])
//!
//! For each design, [`DesignOptions::studies`] studies are simulated from the best fusion
//! rival and as many from the best selection rival (best by AIC on the human data); both
//! rivals are refitted to each study by the summary likelihood of every condition (a normal
//! population per condition: the mean and the SD of its participants), and compared by
//! Vuong's likelihood-ratio test over the participants at level α = 0.05 (read against
//! Student's t with N − 1 degrees of freedom: [`power`]). The power is
//! the share of the 2 × studies in which the test picks the true family, with its
//! binomial Monte-Carlo SE; the table also gives each family's power, the share of wrong
//! picks, the share the true family wins by AIC, and the mean corrected log-likelihood
//! ratio (the expected log Bayes factor in Akaike's approximation).
//!
//! # Cost and the recommendation
//!
//! Participant-hours = (Σ over participants of their conditions × (stimulation + 2R
//! localisations × [`CostModel::seconds_per_localisation`] +
//! [`CostModel::condition_overhead_s`]) + N × [`CostModel::setup_s`]) / 3600. The
//! table is ranked by power per participant-hour; the recommended design is the cheapest
//! whose power reaches [`DesignOptions::target_power`] (none, if none does).
//!
//! # The self-check
//!
//! The recommended design is simulated again, [`DesignOptions::check_studies`] studies
//! from each rival on streams of their own: the observed share of true picks against the
//! stated power, z = difference / √(SE² + SE²) ("consistent" when |z| < 2).

pub mod cells;
mod options;
pub mod power;

pub use cells::{Cell, CellSets, DesignRival, Stroking, strokings};
pub use options::{CostModel, Design, DesignOptions, MAX_DESIGNS, SynchronyDesign};
pub use power::{
    Contest, Contestant, Pick, Rows, binomial_se, contest, critical_t, critical_z, vuong_z,
};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rhi_sim::cancel::Cancel;
use serde::{Deserialize, Serialize};

use crate::models::{
    Family, ModelComparison, ModelOptions, ModelSet, Observations, RecoveryDesign, RivalFit,
    RivalModel, best_of, compare_models, fit_until, simulate_dataset,
};
use crate::{ExperimentError, Lab};

/// One design's line of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignRow {
    /// Rank by power per participant-hour (1: best); 0 until ranked.
    pub rank: usize,
    /// The design's index in the enumeration.
    pub design: usize,
    /// Distances, cm, `;`-separated.
    pub distances_cm: String,
    /// Stimulation length, s.
    pub stimulation_s: f64,
    /// Visuo-tactile delays of the synchronous stroking, s, `;`-separated.
    pub delays_s: String,
    /// The synchrony assignment.
    pub synchrony: SynchronyDesign,
    /// Localisations per phase.
    pub repeats: u32,
    /// Participants.
    pub participants: usize,
    /// Conditions summed over the participants.
    pub participant_conditions: usize,
    /// Participant-hours ([`Design::participant_hours`]).
    pub participant_hours: f64,
    /// The share of studies (both families) in which the test picks the true family.
    pub power: f64,
    /// Its binomial Monte-Carlo SE.
    pub power_se: f64,
    /// The power on studies simulated from the fusion rival.
    pub power_fusion: f64,
    /// The power on studies simulated from the selection rival.
    pub power_selection: f64,
    /// The share of studies in which the test picks the wrong family.
    pub wrong: f64,
    /// The share of studies the true family wins by AIC.
    pub aic_recovery: f64,
    /// Mean corrected log-likelihood ratio, true − other, on fusion's studies.
    pub mean_llr_fusion: f64,
    /// The same on selection's studies.
    pub mean_llr_selection: f64,
    /// Power per participant-hour.
    pub power_per_hour: f64,
    /// Studies per family.
    pub studies: usize,
}

/// The self-check of the recommended design (module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SelfCheck {
    /// The design checked.
    pub design: usize,
    /// Studies per family.
    pub studies: usize,
    /// The power the search stated.
    pub stated_power: f64,
    /// Its SE.
    pub stated_se: f64,
    /// The share of true picks on the check's studies.
    pub observed_power: f64,
    /// Its SE.
    pub observed_se: f64,
    /// On fusion's studies.
    pub observed_fusion: f64,
    /// On selection's studies.
    pub observed_selection: f64,
    /// (observed − stated) / √(SE² + SE²).
    pub z: f64,
    /// |z| < 2.
    pub consistent: bool,
}

/// One rival's predicted drift in one condition of the chosen design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionRow {
    /// The rival.
    pub model: String,
    /// Its family.
    pub family: Family,
    /// The stroking ([`Stroking::name`]).
    pub stroking: String,
    /// Distance, cm.
    pub distance_cm: f64,
    /// The population's mean drift at the fit, cm.
    pub mean_cm: f64,
    /// The population's SD at the fit (between participants, with the pointing noise
    /// at the design's repeats), cm.
    pub sd_cm: f64,
    /// 2.5 % of the mean over the bootstrap draws, cm.
    pub mean_lo_cm: f64,
    /// 97.5 % of the mean over the bootstrap draws, cm.
    pub mean_hi_cm: f64,
}

/// Everything a design study needs before its designs are simulated: the fits, their
/// bootstrap draws, the cells, the candidates.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The rivals fitted to the human data.
    pub comparison: ModelComparison,
    /// Index into `comparison.fits` of the best fusion rival.
    pub fusion: usize,
    /// Index of the best selection rival.
    pub selection: usize,
    /// Per fit, its bootstrap draws.
    pub draws: Vec<Vec<Vec<f64>>>,
    /// The cells of the candidates.
    pub cells: CellSets,
    /// The candidates.
    pub designs: Vec<Design>,
}

/// The whole study's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignResult {
    /// The fusion rival compared.
    pub fusion_model: String,
    /// The selection rival compared.
    pub selection_model: String,
    /// Every design, ranked by power per participant-hour.
    pub rows: Vec<DesignRow>,
    /// The cheapest design reaching the target power, if any.
    pub recommended: Option<usize>,
    /// The design whose predictions are shown: the recommended, else the most powerful.
    pub chosen: Option<usize>,
    /// The self-check of the recommended design.
    pub check: Option<SelfCheck>,
    /// Every rival's predictions over the chosen design.
    pub predictions: Vec<PredictionRow>,
}

/// The stream tag of the self-check of design `index` (apart from the search's).
const CHECK_TAG: u64 = 1 << 38;

/// Fits the rivals to `obs`, draws their bootstrap points and builds the cells of every
/// candidate of `options` on `lab`. `progress(what)` is called with `"surface"` per grid
/// point of the surfaces, `"bootstrap"` per bootstrap refit.
///
/// # Errors
/// Invalid options (before anything is built); errors of the trials and the fits;
/// [`ExperimentError::Config`] naming `design.rivals` unless both a fusion and a selection
/// rival are among them; [`ExperimentError::Cancelled`].
pub fn prepare(
    lab: &Lab,
    obs: &Observations,
    options: &DesignOptions,
    progress: &(dyn Fn(&str) + Sync),
    cancel: &Cancel,
) -> Result<Prepared, ExperimentError> {
    options.validate(lab.config())?;
    let models = model_options(options);
    let set = ModelSet::build(
        lab,
        &obs.distances_cm,
        &models,
        &|| progress("surface"),
        cancel,
    )?;
    let comparison = compare_models(&set, obs, &models, &|| {}, cancel)?;
    let (Some(fusion), Some(selection)) = (
        best_of(&comparison.rows, Family::Fusion),
        best_of(&comparison.rows, Family::Selection),
    ) else {
        return Err(ExperimentError::config(
            "design.rivals",
            options.rivals.join(", "),
            "the design compares fusion with selection: name at least one free-energy rival \
             and one of bci_selection, bci_matching",
        ));
    };
    let draws = bootstrap(&set, &comparison.fits, obs, options, progress, cancel)?;
    let designs = options.designs();
    let cells = CellSets::build(
        lab,
        &designs,
        options,
        &models,
        &|| progress("surface"),
        cancel,
    )?;
    Ok(Prepared {
        comparison,
        fusion,
        selection,
        draws,
        cells,
        designs,
    })
}

/// The comparison's options of a design study: its rivals, no cross-validation.
pub fn model_options(options: &DesignOptions) -> ModelOptions {
    ModelOptions {
        rivals: options.rivals.clone(),
        surface: options.human_surface.clone(),
        fit: options.human_fit,
        cross_validate: false,
        ..ModelOptions::default()
    }
}

/// The parametric bootstrap of every fit (module documentation).
fn bootstrap(
    set: &ModelSet,
    fits: &[RivalFit],
    obs: &Observations,
    options: &DesignOptions,
    progress: &(dyn Fn(&str) + Sync),
    cancel: &Cancel,
) -> Result<Vec<Vec<Vec<f64>>>, ExperimentError> {
    let all = vec![true; obs.distances_cm.len()];
    fits.iter()
        .enumerate()
        .map(|(f, fit)| {
            let model = RivalModel::new(fit.rival, set).ok_or_else(|| {
                ExperimentError::config("design.rivals", fit.rival.name(), "no surface for it")
            })?;
            (0..options.bootstrap)
                .into_par_iter()
                .map(|b| {
                    cancel.check()?;
                    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
                    rng.set_stream((1 << 62) | ((f as u64) << 24) | b as u64);
                    let data =
                        simulate_dataset(&model, &fit.u, RecoveryDesign::Summary, obs, &mut rng);
                    let refit = fit_until(&model, &data, &all, Some(&fit.u), &options.fit, cancel)?;
                    progress("bootstrap");
                    Ok(refit.u)
                })
                .collect::<Result<Vec<_>, ExperimentError>>()
        })
        .collect()
}

/// The contest of `design`: `studies` per family on streams tagged `tag`.
fn run_contest(
    prep: &Prepared,
    design: &Design,
    options: &DesignOptions,
    studies: usize,
    tag: u64,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<Contest, ExperimentError> {
    let fits = &prep.comparison.fits;
    let sets = prep.cells.of(design)?;
    let f = DesignRival::new(fits[prep.fusion].rival, design, sets.clone(), options.fit)?;
    let s = DesignRival::new(fits[prep.selection].rival, design, sets, options.fit)?;
    contest(
        [&f, &s],
        [&prep.draws[prep.fusion], &prep.draws[prep.selection]],
        [&fits[prep.fusion].u, &fits[prep.selection].u],
        studies,
        options.seed,
        tag,
        options.alpha,
        progress,
        cancel,
    )
}

/// The unranked line of candidate `design` (its studies: [`DesignOptions::studies`] per
/// family). `progress` is called once per study.
///
/// # Errors
/// As [`contest`].
pub fn design_row(
    prep: &Prepared,
    design: &Design,
    options: &DesignOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<DesignRow, ExperimentError> {
    let c = run_contest(
        prep,
        design,
        options,
        options.studies,
        design.index as u64,
        progress,
        cancel,
    )?;
    let hours = design.participant_hours(&options.cost);
    Ok(DesignRow {
        rank: 0,
        design: design.index,
        distances_cm: design.distances_text(),
        stimulation_s: design.stimulation_s,
        delays_s: design.delays_text(),
        synchrony: design.synchrony,
        repeats: design.repeats,
        participants: design.participants,
        participant_conditions: design.participant_conditions(),
        participant_hours: hours,
        power: c.power(),
        power_se: c.power_se(),
        power_fusion: c.power_of(0),
        power_selection: c.power_of(1),
        wrong: c.wrong(),
        aic_recovery: c.aic_rate(),
        mean_llr_fusion: c.mean_llr[0],
        mean_llr_selection: c.mean_llr[1],
        power_per_hour: c.power() / hours.max(f64::MIN_POSITIVE),
        studies: options.studies,
    })
}

/// `rows` ranked by power per participant-hour (ties: the lower design index first),
/// ranks set; and the cheapest design whose power reaches `target` (ties: the higher
/// power, then the lower index).
pub fn rank(mut rows: Vec<DesignRow>, target: f64) -> (Vec<DesignRow>, Option<usize>) {
    rows.sort_by(|a, b| {
        b.power_per_hour
            .total_cmp(&a.power_per_hour)
            .then(a.design.cmp(&b.design))
    });
    for (i, r) in rows.iter_mut().enumerate() {
        r.rank = i + 1;
    }
    let recommended = rows
        .iter()
        .filter(|r| r.power >= target)
        .min_by(|a, b| {
            a.participant_hours
                .total_cmp(&b.participant_hours)
                .then(b.power.total_cmp(&a.power))
                .then(a.design.cmp(&b.design))
        })
        .map(|r| r.design);
    (rows, recommended)
}

/// The self-check of `design` (module documentation), against its line `row`.
///
/// # Errors
/// As [`contest`].
pub fn self_check(
    prep: &Prepared,
    design: &Design,
    row: &DesignRow,
    options: &DesignOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<SelfCheck, ExperimentError> {
    let studies = options.check_studies;
    let c = run_contest(
        prep,
        design,
        options,
        studies,
        CHECK_TAG | design.index as u64,
        progress,
        cancel,
    )?;
    let z = (c.power() - row.power) / (c.power_se().powi(2) + row.power_se.powi(2)).sqrt();
    // Both shares 0 or 1 have no spread: their difference is then exact.
    let z = if z.is_nan() { 0.0 } else { z };
    Ok(SelfCheck {
        design: design.index,
        studies,
        stated_power: row.power,
        stated_se: row.power_se,
        observed_power: c.power(),
        observed_se: c.power_se(),
        observed_fusion: c.power_of(0),
        observed_selection: c.power_of(1),
        z,
        consistent: z.abs() < 2.0,
    })
}

/// Every fitted rival's predicted drift over `design` (its mean and SD at the fit, the
/// 95 % range of its mean over the bootstrap draws).
///
/// # Errors
/// A cell of the design not built.
pub fn predictions(
    prep: &Prepared,
    design: &Design,
    options: &DesignOptions,
) -> Result<Vec<PredictionRow>, ExperimentError> {
    let sets = prep.cells.of(design)?;
    let strokings = strokings(design);
    let d = design.distances_cm.len();
    let mut out = Vec::new();
    for (f, fit) in prep.comparison.fits.iter().enumerate() {
        let Ok(model) = DesignRival::new(fit.rival, design, sets.clone(), options.fit) else {
            continue;
        };
        let Some(at_fit) = model.predictive(&fit.u) else {
            continue;
        };
        let draws: Vec<Vec<(f64, f64)>> = prep.draws[f]
            .iter()
            .filter_map(|u| model.predictive(u))
            .collect();
        for (c, stroking) in strokings.iter().enumerate() {
            for (k, &distance_cm) in design.distances_cm.iter().enumerate() {
                let col = c * d + k;
                let mut means: Vec<f64> = draws
                    .iter()
                    .map(|p| p[col].0)
                    .filter(|m| m.is_finite())
                    .collect();
                means.sort_by(f64::total_cmp);
                out.push(PredictionRow {
                    model: fit.rival.name(),
                    family: fit.rival.family(),
                    stroking: stroking.name(),
                    distance_cm,
                    mean_cm: at_fit[col].0,
                    sd_cm: at_fit[col].1,
                    mean_lo_cm: quantile(&means, 0.025),
                    mean_hi_cm: quantile(&means, 0.975),
                });
            }
        }
    }
    Ok(out)
}

/// The `q` quantile of sorted `values` (linear interpolation; NaN if empty).
fn quantile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let x = q * (values.len() - 1) as f64;
    let (i, frac) = (x.floor() as usize, x - x.floor());
    let hi = values[(i + 1).min(values.len() - 1)];
    values[i] + frac * (hi - values[i])
}

/// Ranks `rows` (one per candidate, unranked), then the self-check of the recommended
/// design and every rival's predictions over the chosen design. `progress` is called
/// once per self-check study.
///
/// # Errors
/// As [`self_check`] and [`predictions`].
pub fn finish(
    prep: &Prepared,
    rows: Vec<DesignRow>,
    options: &DesignOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<DesignResult, ExperimentError> {
    let (rows, recommended) = rank(rows, options.target_power);
    let chosen = recommended.or_else(|| {
        rows.iter()
            .max_by(|a, b| a.power.total_cmp(&b.power).then(b.design.cmp(&a.design)))
            .map(|r| r.design)
    });
    let find = |i: usize| prep.designs.iter().find(|d| d.index == i);
    let check =
        match recommended.and_then(|i| Some((find(i)?, rows.iter().find(|r| r.design == i)?))) {
            Some((design, row)) if options.check_studies >= 2 => {
                Some(self_check(prep, design, row, options, progress, cancel)?)
            }
            _ => None,
        };
    let predictions = match chosen.and_then(find) {
        Some(design) => predictions(prep, design, options)?,
        None => Vec::new(),
    };
    let fits = &prep.comparison.fits;
    Ok(DesignResult {
        fusion_model: fits[prep.fusion].rival.name(),
        selection_model: fits[prep.selection].rival.name(),
        rows,
        recommended,
        chosen,
        check,
        predictions,
    })
}

/// The whole study: [`prepare`], every candidate's line, [`finish`]. `progress(what)` is
/// called with `"surface"`, `"bootstrap"`, `"study"` (per simulated study of the search)
/// and `"check"`.
///
/// # Errors
/// As [`prepare`], [`design_row`] and [`finish`].
pub fn design_study(
    lab: &Lab,
    obs: &Observations,
    options: &DesignOptions,
    progress: &(dyn Fn(&str) + Sync),
    cancel: &Cancel,
) -> Result<DesignResult, ExperimentError> {
    let prep = prepare(lab, obs, options, progress, cancel)?;
    let rows = prep
        .designs
        .iter()
        .map(|d| design_row(&prep, d, options, &|| progress("study"), cancel))
        .collect::<Result<Vec<_>, _>>()?;
    finish(&prep, rows, options, &|| progress("check"), cancel)
}
