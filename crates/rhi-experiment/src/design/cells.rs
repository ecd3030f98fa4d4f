//! What the rivals predict in a candidate design's conditions, and the fitted rival as a
//! contestant of simulated studies of that design.
//!
//! A *cell* is a protocol of trials: a set of distances, a stimulation length and a
//! stroking (the synchronous stroking at one visuo-tactile delay, or the asynchronous
//! control). Each cell has its own [`ModelSet`], built on a lab of that protocol: the
//! free-energy surfaces of its trials (replayed on cached world streams of that protocol)
//! and the causal-inference observer's trials with the strokes, and so the delays and the
//! stroke count, of those worlds. Participants and repeats change nothing simulated, so
//! every cell is built once and shared by every design that has it.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rhi_core::stats::{
    LatentDrift, MinimiseOptions, SampleSummary, minimise, normal_ln_pdf, summary_ln_likelihood,
};
use rhi_sim::cancel::Cancel;
use serde::{Deserialize, Serialize};

use super::options::{Design, DesignOptions};
use super::power::{Contestant, Rows};
use crate::models::{FitOptions, ModelOptions, ModelSet, Rival, RivalModel};
use crate::{ExperimentError, Lab};

/// How a cell's brushes stroke.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Stroking {
    /// Synchronous stroking whose real brush lands `U[delay_s, delay_s + w]` after the
    /// seen one (w the configuration's synchronous delay width).
    Delay {
        /// The delay, s.
        delay_s: f64,
    },
    /// The asynchronous control: the real brush lands within the configuration's
    /// `world.experimenter.async_delay_s` after the seen one.
    Asynchronous,
}

impl Stroking {
    /// Its name in tables: `delay 0.3 s` or `asynchronous`.
    pub fn name(&self) -> String {
        match self {
            Stroking::Delay { delay_s } => format!("delay {delay_s} s"),
            Stroking::Asynchronous => "asynchronous".to_owned(),
        }
    }
}

/// One cell and its model set.
#[derive(Debug, Clone)]
pub struct Cell {
    /// Index into the options' distance sets.
    pub distance_set: usize,
    /// Index into the options' stimulation lengths.
    pub stimulation: usize,
    /// The stroking.
    pub stroking: Stroking,
    /// What the rivals need in it.
    pub set: ModelSet,
}

/// Every cell of the candidate designs.
#[derive(Debug, Clone)]
pub struct CellSets {
    /// The cells, in order of first use by the designs.
    pub cells: Vec<Cell>,
}

/// The lab of a cell: `lab` with the trial `stimulation_s` long and the stroking's delays.
///
/// # Errors
/// The configuration's own errors (e.g. a read-out window longer than the stimulation).
pub fn cell_lab(lab: &Lab, stimulation_s: f64, stroking: Stroking) -> Result<Lab, ExperimentError> {
    let mut config = lab.config().clone();
    config.trial.duration_s = config.trial.settle_s + stimulation_s;
    let e = &mut config.world.experimenter;
    match stroking {
        Stroking::Delay { delay_s } => {
            let width = e.sync_delay_s[1] - e.sync_delay_s[0];
            e.sync_delay_s = [delay_s, delay_s + width];
        }
        Stroking::Asynchronous => e.sync_delay_s = e.async_delay_s,
    }
    lab.with_config(config)
}

/// The strokings of a design: its delays in order, then the asynchronous control if it
/// has one.
pub fn strokings(design: &Design) -> Vec<Stroking> {
    let mut out: Vec<Stroking> = design
        .delays_s
        .iter()
        .map(|&delay_s| Stroking::Delay { delay_s })
        .collect();
    if design.synchrony.has_async() {
        out.push(Stroking::Asynchronous);
    }
    out
}

impl CellSets {
    /// Builds every cell the `designs` need on `lab`, for the rivals of `models` (the
    /// comparison's options: quadrature, repeats and the observer's fixed parameters),
    /// with the design's surfaces and observer trials. `progress` is called once per
    /// surface grid point.
    ///
    /// # Errors
    /// As [`ModelSet::build`]; the configuration errors of a cell's lab.
    pub fn build(
        lab: &Lab,
        designs: &[Design],
        options: &DesignOptions,
        models: &ModelOptions,
        progress: &(dyn Fn() + Sync),
        cancel: &Cancel,
    ) -> Result<Self, ExperimentError> {
        let cell_options = ModelOptions {
            surface: options.surface.clone(),
            bci_trials: options.bci_trials,
            cross_validate: false,
            ..models.clone()
        };
        let mut cells: Vec<Cell> = Vec::new();
        for d in designs {
            for stroking in strokings(d) {
                if cells.iter().any(|c| {
                    c.distance_set == d.distance_set
                        && c.stimulation == d.stimulation
                        && c.stroking == stroking
                }) {
                    continue;
                }
                cancel.check()?;
                let cell = cell_lab(lab, d.stimulation_s, stroking)?;
                let set = ModelSet::build(&cell, &d.distances_cm, &cell_options, progress, cancel)?;
                cells.push(Cell {
                    distance_set: d.distance_set,
                    stimulation: d.stimulation,
                    stroking,
                    set,
                });
            }
        }
        Ok(Self { cells })
    }

    /// The surface grid points all cells of `designs` need (for a progress bar).
    pub fn points(designs: &[Design], options: &DesignOptions, readings: usize) -> usize {
        let mut seen: Vec<(usize, usize, Stroking)> = Vec::new();
        for d in designs {
            for s in strokings(d) {
                let key = (d.distance_set, d.stimulation, s);
                if !seen.contains(&key) {
                    seen.push(key);
                }
            }
        }
        seen.len() * options.surface.points * options.surface.points * readings
    }

    /// The model sets of `design`'s cells, in the order of [`strokings`].
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `design` if a cell was not built.
    pub fn of(&self, design: &Design) -> Result<Vec<&ModelSet>, ExperimentError> {
        strokings(design)
            .into_iter()
            .map(|s| {
                self.cells
                    .iter()
                    .find(|c| {
                        c.distance_set == design.distance_set
                            && c.stimulation == design.stimulation
                            && c.stroking == s
                    })
                    .map(|c| &c.set)
                    .ok_or_else(|| {
                        ExperimentError::config(
                            "design",
                            design.index,
                            format!("no cell was built for its {}", s.name()),
                        )
                    })
            })
            .collect()
    }
}

/// A fitted rival in a design: what it predicts in each of the design's conditions
/// (column `c·D + k`: cell c in the order of [`strokings`], distance k), its simulated
/// studies and its refits.
///
/// The free-energy and causal-inference rivals' last parameter is the SD of the drift's
/// pointing noise at the comparison's repeats R₀; at the design's R it is scaled by
/// √(R₀/R). A null's one SD is the whole spread between participants and is kept.
#[derive(Debug, Clone)]
pub struct DesignRival<'a> {
    /// The rival.
    pub rival: Rival,
    design: &'a Design,
    sets: Vec<&'a ModelSet>,
    sync_cells: usize,
    ln_noise_shift: f64,
    fit: FitOptions,
}

impl<'a> DesignRival<'a> {
    /// `rival` in `design` on its cells' `sets` ([`CellSets::of`]), refitted with `fit`
    /// (its iterations and restarts).
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `design.rivals` for a free-energy reading the
    /// sets have no surface of.
    pub fn new(
        rival: Rival,
        design: &'a Design,
        sets: Vec<&'a ModelSet>,
        fit: FitOptions,
    ) -> Result<Self, ExperimentError> {
        if sets.iter().any(|s| RivalModel::new(rival, s).is_none()) {
            return Err(ExperimentError::config(
                "design.rivals",
                rival.name(),
                "no surface for it in the design's cells",
            ));
        }
        let fitted_repeats = sets.first().map_or(10, |s| s.repeats);
        let ln_noise_shift = match rival {
            Rival::Null(_) => 0.0,
            _ => 0.5 * (f64::from(fitted_repeats.max(1)) / f64::from(design.repeats.max(1))).ln(),
        };
        Ok(Self {
            rival,
            design,
            sync_cells: design.delays_s.len(),
            sets,
            ln_noise_shift,
            fit,
        })
    }

    /// The columns: cells × distances.
    pub fn columns(&self) -> usize {
        self.sets.len() * self.design.distances_cm.len()
    }

    fn adjusted(&self, u: &[f64]) -> Vec<f64> {
        let mut v = u.to_vec();
        if let Some(last) = v.last_mut() {
            *last += self.ln_noise_shift;
        }
        v
    }

    /// Mean and SD of one participant's drift in every column at `u` (the comparison's
    /// parametrisation); `None` where the parameters are invalid.
    pub fn predictive(&self, u: &[f64]) -> Option<Vec<(f64, f64)>> {
        let v = self.adjusted(u);
        let mut out = Vec::with_capacity(self.columns());
        for set in &self.sets {
            out.extend(RivalModel::new(self.rival, set)?.predictive(&v)?);
        }
        Some(out)
    }

    /// Whether participant `i` has the columns of cell `c`.
    fn observes(&self, i: usize, c: usize) -> bool {
        let (sync, asynchronous) = self.design.does(i);
        if c < self.sync_cells {
            sync
        } else {
            asynchronous
        }
    }
}

impl Contestant for DesignRival<'_> {
    fn k(&self) -> usize {
        self.rival.k()
    }

    /// The design's participants at `u`: the free-energy population draws each
    /// participant's latent parameters once, shared by all its conditions; the observer
    /// and the nulls draw each condition independently.
    fn simulate(&self, u: &[f64], rng: &mut ChaCha8Rng) -> Rows {
        let n = self.design.participants;
        let d = self.design.distances_cm.len();
        let v = self.adjusted(u);
        let mut rows: Rows = vec![vec![None; self.columns()]; n];
        match self.rival {
            Rival::FreeEnergy(reading) => {
                let surfaces: Vec<_> = self
                    .sets
                    .iter()
                    .filter_map(|s| s.surfaces.iter().find(|x| x.reading == reading))
                    .collect();
                let noise = v[4].exp();
                for (i, row) in rows.iter_mut().enumerate() {
                    let theta: Vec<f64> = (0..2)
                        .map(|j| {
                            let z: f64 = StandardNormal.sample(rng);
                            v[j] + v[j + 2].abs() * z
                        })
                        .collect();
                    for (c, surface) in surfaces.iter().enumerate() {
                        for k in 0..d {
                            let (f, var) = surface.moments(k, &theta);
                            let z1: f64 = StandardNormal.sample(rng);
                            let z2: f64 = StandardNormal.sample(rng);
                            if self.observes(i, c) {
                                row[c * d + k] = Some(f + var.max(0.0).sqrt() * z1 + noise * z2);
                            }
                        }
                    }
                }
            }
            _ => {
                for (c, set) in self.sets.iter().enumerate() {
                    let Some(model) = RivalModel::new(self.rival, set) else {
                        continue;
                    };
                    let people = model.simulate(&v, n, rng);
                    for (i, (row, person)) in rows.iter_mut().zip(people).enumerate() {
                        if self.observes(i, c) {
                            for (k, value) in person.into_iter().enumerate().take(d) {
                                row[c * d + k] = Some(value);
                            }
                        }
                    }
                }
            }
        }
        rows
    }

    /// The summary likelihood of every column (its participants' mean and SD under a
    /// normal population of the rival's mean and SD there), maximised by Nelder–Mead from
    /// `start`.
    fn fit(
        &self,
        rows: &Rows,
        start: &[f64],
        cancel: &Cancel,
    ) -> Result<Vec<f64>, ExperimentError> {
        let summaries = summaries(rows, self.columns());
        let cost = |u: &[f64]| {
            if cancel.is_cancelled() {
                return f64::INFINITY;
            }
            match self.predictive(u) {
                None => f64::INFINITY,
                Some(pred) => {
                    let ll: f64 = pred
                        .iter()
                        .zip(&summaries)
                        .filter_map(|((m, s), o)| {
                            o.as_ref().map(|o| summary_ln_likelihood(*m, *s, o))
                        })
                        .sum();
                    if ll.is_nan() { f64::INFINITY } else { -ll }
                }
            }
        };
        let step = crate::models::fit_steps(self.rival, start.len());
        let m = minimise(
            &cost,
            start,
            &step,
            &MinimiseOptions {
                max_iterations: self.fit.max_iterations,
                restarts: self.fit.restarts,
                ..MinimiseOptions::default()
            },
        )?;
        cancel.check()?;
        Ok(m.x)
    }

    /// Each participant's log-likelihood under the normal of the rival's mean and SD in
    /// each column the participant has.
    fn participant_ln_liks(&self, rows: &Rows, u: &[f64]) -> Vec<f64> {
        match self.predictive(u) {
            None => vec![f64::NEG_INFINITY; rows.len()],
            Some(pred) => rows
                .iter()
                .map(|row| {
                    row.iter()
                        .zip(&pred)
                        .filter_map(|(y, (m, s))| y.map(|y| normal_ln_pdf(y, *m, *s)))
                        .sum()
                })
                .collect(),
        }
    }
}

/// Per column: the sample mean, SD and n of its observed values (`None` below two).
pub fn summaries(rows: &Rows, columns: usize) -> Vec<Option<SampleSummary>> {
    (0..columns)
        .map(|c| {
            let values: Vec<f64> = rows
                .iter()
                .filter_map(|r| r.get(c).copied().flatten())
                .collect();
            (values.len() >= 2).then(|| SampleSummary::of(&values))
        })
        .collect()
}
