//! Many trials at once: a grid of conditions run in parallel with rayon, and the summary
//! per condition.

use crate::ExperimentError;
use crate::Lab;
use crate::config::ActionTrialConfig;
use crate::config::Condition;
use crate::config::Grid;
use crate::params::EstimatorParams;
use crate::protocol::{ActionRow, TrialOptions, TrialRow};
use rayon::prelude::*;
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::HashMap;
use std::hash::Hash;
use std::sync::Arc;

/// Runs one trial per condition, in parallel, and returns the rows in the order of
/// `conditions` (so the table is the same whatever the number of threads). `progress` is
/// called once after each finished trial, from the worker threads.
///
/// The world is simulated once per seed and synchrony ([`Lab::stream`]) and replayed for
/// every distance, side, modality and reading of that seed: each row equals what
/// [`Lab::run_trial`] gives for its condition alone.
///
/// # Errors
/// The first failing trial's error, prefixed by its condition.
pub fn sweep(
    lab: &Lab,
    conditions: &[Condition],
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<TrialRow>, ExperimentError> {
    sweep_with(lab, conditions, &|_, _| progress(), &Cancel::never())
}

/// [`sweep`] that hands each finished row to `on_row` (with its index in `conditions`,
/// from the worker threads, as soon as it is done: a study journal keeps them) and stops
/// when `cancel` is set: every trial polls it before each world tick and estimator step,
/// so the sweep ends within a tick of the flag.
///
/// # Errors
/// [`ExperimentError::Cancelled`] once `cancel` is set (the rows already handed to `on_row` are
/// the finished ones); otherwise as [`sweep`].
pub fn sweep_with(
    lab: &Lab,
    conditions: &[Condition],
    on_row: &(dyn Fn(usize, &TrialRow) + Sync),
    cancel: &Cancel,
) -> Result<Vec<TrialRow>, ExperimentError> {
    let mut rows: Vec<Option<TrialRow>> = vec![None; conditions.len()];
    sweep_into(lab, conditions, &mut rows, on_row, cancel)?;
    // `filter_map` over the vector's own iterator collects in place (an `Option` of a row
    // is the size of a row): the rows are not copied.
    #[allow(clippy::filter_map_identity)]
    Ok(rows.into_iter().filter_map(|r| r).collect())
}

/// [`sweep_with`] that puts the row of `conditions[i]` into `rows[i]` (one slot per
/// condition, e.g. a journal's, whose finished slots a resumed study keeps) instead of
/// collecting them: the rows are held once, where they go.
///
/// # Errors
/// As [`sweep_with`]; [`ExperimentError::Config`] naming `rows` if there is not one slot
/// per condition.
pub fn sweep_into(
    lab: &Lab,
    conditions: &[Condition],
    rows: &mut [Option<TrialRow>],
    on_row: &(dyn Fn(usize, &TrialRow) + Sync),
    cancel: &Cancel,
) -> Result<(), ExperimentError> {
    if rows.len() != conditions.len() {
        return Err(ExperimentError::config(
            "rows",
            rows.len(),
            format!("needs one slot per condition ({})", conditions.len()),
        ));
    }
    let slots = std::sync::Mutex::new(rows);
    sweep_each(
        lab,
        conditions,
        &|i, row| {
            on_row(i, &row);
            // Nothing panics while the lock is held, so it is never poisoned.
            let mut slots = slots
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            slots[i] = Some(row);
        },
        cancel,
    )
}

/// [`sweep_with`] that keeps no row: each finished one goes to `on_row` by value.
///
/// # Errors
/// As [`sweep_with`].
pub fn sweep_each(
    lab: &Lab,
    conditions: &[Condition],
    on_row: &(dyn Fn(usize, TrialRow) + Sync),
    cancel: &Cancel,
) -> Result<(), ExperimentError> {
    sweep_set(lab, &Listed::new(conditions), on_row, cancel)
}

/// The conditions of a sweep, read by index, and how they share world streams: a list
/// ([`Listed`]), a grid that is never listed ([`GridConditions`]) or some of either
/// ([`Subset`]).
pub trait Conditions: Sync {
    /// The condition of index `i` (an index of the study's table, below the number of its
    /// conditions: the indices the groups hold).
    fn condition(&self, i: usize) -> Condition;
    /// How many groups of conditions share a world stream.
    fn group_count(&self) -> usize;
    /// The indices of group `g`'s conditions (equal [`StreamKey`]s), in increasing order;
    /// every condition of the set is in exactly one group.
    fn group(&self, g: usize) -> Cow<'_, [usize]>;
}

/// A list of conditions as a [`Conditions`]: index `i` is `conditions[i]`, the groups
/// those of [`stream_groups`].
#[derive(Debug)]
pub struct Listed<'a> {
    conditions: &'a [Condition],
    groups: Vec<Vec<usize>>,
}

impl<'a> Listed<'a> {
    /// The list and its stream groups.
    #[must_use]
    pub fn new(conditions: &'a [Condition]) -> Self {
        let keys: Vec<StreamKey> = conditions.iter().map(StreamKey::of).collect();
        Self {
            conditions,
            groups: stream_groups(&keys),
        }
    }
}

impl Conditions for Listed<'_> {
    fn condition(&self, i: usize) -> Condition {
        self.conditions[i]
    }
    fn group_count(&self) -> usize {
        self.groups.len()
    }
    fn group(&self, g: usize) -> Cow<'_, [usize]> {
        Cow::Borrowed(&self.groups[g])
    }
}

/// A grid's conditions ([`Grid::conditions`]'s, in its order) computed from their index
/// instead of listed, and its stream groups computed too: memory that does not grow with
/// the number of trials.
#[derive(Debug)]
pub struct GridConditions<'a> {
    grid: &'a Grid,
    param_sets: Vec<EstimatorParams>,
    /// The synchrony list's first occurrences: one stream per distinct level and seed.
    levels: Vec<Synchrony>,
    /// Seeds per combination (the fastest axis).
    seeds: usize,
    len: usize,
}

impl<'a> GridConditions<'a> {
    /// The conditions of `grid`.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] as [`Grid::validate`] (an empty list, more trials than
    /// [`rhi_core::limits::MAX_TRIALS`]).
    pub fn new(grid: &'a Grid) -> Result<Self, ExperimentError> {
        grid.validate()?;
        let param_sets = grid.param_sets();
        let mut levels: Vec<Synchrony> = Vec::new();
        for &s in &grid.synchrony {
            if !levels.contains(&s) {
                levels.push(s);
            }
        }
        // Both at most MAX_TRIALS once validated.
        let too_many = || ExperimentError::Config {
            key: "grid.seeds".to_owned(),
            value: grid.seeds.to_string(),
            reason: "more trials than this machine can index".to_owned(),
        };
        let len = usize::try_from(grid.trial_count()).map_err(|_| too_many())?;
        let seeds = usize::try_from(grid.seeds).map_err(|_| too_many())?;
        Ok(Self {
            grid,
            param_sets,
            levels,
            seeds,
            len,
        })
    }

    /// The number of conditions.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the grid has no condition (never, once validated).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl Conditions for GridConditions<'_> {
    fn condition(&self, i: usize) -> Condition {
        debug_assert!(i < self.len, "condition {i} of a grid of {}", self.len);
        let g = self.grid;
        // Mixed radix, the seed fastest, then the parameter set, variant, synchrony,
        // modality, side, distance.
        let mut rest = i;
        let mut digit = |radix: usize| {
            let d = rest % radix;
            rest /= radix;
            d
        };
        let k = digit(self.seeds);
        let params = self.param_sets[digit(self.param_sets.len())];
        let variant = g.variants[digit(g.variants.len())];
        let synchrony = g.synchrony[digit(g.synchrony.len())];
        let modality = g.modalities[digit(g.modalities.len())];
        let side = g.sides[digit(g.sides.len())];
        let distance_cm = g.distances_cm[digit(g.distances_cm.len())];
        Condition {
            distance_cm,
            side,
            modality,
            synchrony,
            variant,
            seed: g.first_seed.wrapping_add(k as u64),
            params,
        }
    }

    fn group_count(&self) -> usize {
        self.levels.len() * self.seeds
    }

    /// Group `g` is the `g / seeds`-th distinct synchrony level at seed `g % seeds`: the
    /// conditions `k, k + seeds, …` of that level.
    fn group(&self, g: usize) -> Cow<'_, [usize]> {
        let (level, k) = (self.levels[g / self.seeds], g % self.seeds);
        Cow::Owned(
            (k..self.len)
                .step_by(self.seeds)
                .filter(|&i| self.condition(i).synchrony == level)
                .collect(),
        )
    }
}

/// Some of a [`Conditions`]' conditions (those of `indices`, e.g. a resumed study's
/// missing trials), by their index in the whole set.
#[derive(Debug)]
pub struct Subset<'a, C: Conditions + ?Sized> {
    of: &'a C,
    groups: Vec<Vec<usize>>,
}

impl<'a, C: Conditions + ?Sized> Subset<'a, C> {
    /// The conditions of `of` at `indices` (each one of `of`'s, e.g. from
    /// [`crate::results::Journal::missing`]).
    #[must_use]
    pub fn new(of: &'a C, indices: &[usize]) -> Self {
        let keys: Vec<StreamKey> = indices
            .iter()
            .map(|&i| StreamKey::of(&of.condition(i)))
            .collect();
        let groups = stream_groups(&keys)
            .into_iter()
            .map(|group| group.into_iter().map(|j| indices[j]).collect())
            .collect();
        Self { of, groups }
    }
}

impl<C: Conditions + ?Sized> Conditions for Subset<'_, C> {
    fn condition(&self, i: usize) -> Condition {
        self.of.condition(i)
    }
    fn group_count(&self) -> usize {
        self.groups.len()
    }
    fn group(&self, g: usize) -> Cow<'_, [usize]> {
        Cow::Borrowed(&self.groups[g])
    }
}

/// [`sweep_each`] of any [`Conditions`]: each finished row goes to `on_row` with its
/// index, none is kept.
///
/// # Errors
/// As [`sweep_with`].
pub fn sweep_set(
    lab: &Lab,
    conditions: &dyn Conditions,
    on_row: &(dyn Fn(usize, TrialRow) + Sync),
    cancel: &Cancel,
) -> Result<(), ExperimentError> {
    let failed = |c: &Condition, e: ExperimentError| e.in_trial(c);
    let groups = conditions.group_count();
    // Each group's stream serves all its trials at once. When the study's streams fit the
    // lab's cache they are kept (a later study of the same lab reuses them: the
    // replication's near distances, a calibration); when they do not, each would only
    // evict another before any reuse, so none is kept and the memory stays flat.
    let first_stream = if groups > 0 {
        let first = conditions.condition(conditions.group(0)[0]);
        cancel.check()?;
        Some(
            lab.stream_with(first.seed, first.synchrony, cancel)
                .map_err(|e| failed(&first, e))?,
        )
    } else {
        None
    };
    let keep = first_stream.as_ref().is_none_or(|s| {
        (groups as u128) * (s.approx_bytes() as u128) <= lab.stream_cache_limit_bytes() as u128
    });
    (0..groups).into_par_iter().try_for_each(|g| {
        let group = conditions.group(g);
        let first = conditions.condition(group[0]);
        cancel.check()?;
        let stream = match (&first_stream, g) {
            (Some(s), 0) => Ok(Arc::clone(s)),
            _ if keep => lab.stream_with(first.seed, first.synchrony, cancel),
            _ => lab.stream_uncached_with(first.seed, first.synchrony, cancel),
        }
        .map_err(|e| failed(&first, e))?;
        // The trials that differ only in their fake arm share their first steps (the settle
        // phase: Lab::shared_prefix).
        fake_arm_families(conditions, &group)
            .par_iter()
            .try_for_each(|family| {
                let first = conditions.condition(family[0]);
                let prefix = lab
                    .shared_prefix(&stream, &first, cancel)
                    .map_err(|e| failed(&first, e))?;
                family.par_iter().try_for_each(|&i| {
                    let c = conditions.condition(i);
                    let row = lab
                        .run_on_from(&stream, &c, &prefix, cancel)
                        .map_err(|e| failed(&c, e))?;
                    on_row(i, row);
                    Ok::<_, ExperimentError>(())
                })
            })
    })
}

/// The conditions of `group` (indices of `conditions`, one stream's) that differ only in
/// their fake arm (distance and side: the same modality, variant and parameters), one
/// family per combination in order of first appearance, each in the group's order.
fn fake_arm_families(conditions: &dyn Conditions, group: &[usize]) -> Vec<Vec<usize>> {
    let mut families: Vec<(Condition, Vec<usize>)> = Vec::new();
    for &i in group {
        let c = conditions.condition(i);
        let same = |(o, _): &&mut (Condition, Vec<usize>)| {
            o.modality == c.modality && o.variant == c.variant && o.params == c.params
        };
        match families.iter_mut().find(same) {
            Some((_, family)) => family.push(i),
            None => families.push((c, vec![i])),
        }
    }
    families.into_iter().map(|(_, family)| family).collect()
}

/// What determines a condition's world stream besides the lab: its seed and synchrony
/// ([`Lab::stream`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct StreamKey {
    /// The seed of the world.
    pub seed: u64,
    /// The synchrony of the stroking.
    pub synchrony: Synchrony,
}

impl StreamKey {
    /// The key of a condition.
    #[must_use]
    pub fn of(c: &Condition) -> Self {
        Self {
            seed: c.seed,
            synchrony: c.synchrony,
        }
    }
}

/// Indices of the conditions that share a world stream (equal keys, e.g. [`StreamKey`]),
/// one group per key in order of first appearance, each group in the conditions' order.
#[must_use]
pub fn stream_groups<K: Eq + Hash + Clone>(keys: &[K]) -> Vec<Vec<usize>> {
    let mut index: HashMap<K, usize> = HashMap::new();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, key) in keys.iter().enumerate() {
        match index.get(key) {
            Some(&g) => groups[g].push(i),
            None => {
                index.insert(key.clone(), groups.len());
                groups.push(vec![i]);
            }
        }
    }
    groups
}

/// The chunks of a distributed sweep (`rhi.sweep(client=…)`): the conditions' stream
/// groups ([`stream_groups`]) packed, in order, into chunks of at most `chunk_trials`
/// trials; a group larger than that is cut into pieces (each of which simulates its world
/// once more). Returns the row indices of each chunk.
///
/// # Errors
/// [`ExperimentError::Config`] naming `chunk_trials` if it is 0.
pub fn plan_chunks<K: Eq + Hash + Clone>(
    keys: &[K],
    chunk_trials: usize,
) -> Result<Vec<Vec<usize>>, ExperimentError> {
    if chunk_trials == 0 {
        return Err(ExperimentError::Config {
            key: "chunk_trials".to_owned(),
            value: "0".to_owned(),
            reason: "must be at least 1".to_owned(),
        });
    }
    let mut chunks: Vec<Vec<usize>> = Vec::new();
    let mut current: Vec<usize> = Vec::new();
    for group in stream_groups(keys) {
        for piece in group.chunks(chunk_trials) {
            if !current.is_empty() && current.len() + piece.len() > chunk_trials {
                chunks.push(std::mem::take(&mut current));
            }
            current.extend_from_slice(piece);
        }
    }
    if !current.is_empty() {
        chunks.push(current);
    }
    Ok(chunks)
}

/// Runs the closed-loop trial of every condition ([`Lab::run_closed_loop`]) in parallel
/// (rayon), rows in the conditions' order; `on_row(i, row)` after each. Each trial ticks
/// its own live world (the action changes it), so no stream is shared.
///
/// # Errors
/// The first failing trial's error, as [`ExperimentError::Trial`] naming its condition;
/// [`ExperimentError::Cancelled`].
pub fn sweep_closed_loop(
    lab: &Lab,
    conditions: &[Condition],
    action: &ActionTrialConfig,
    on_row: &(dyn Fn(usize, &ActionRow) + Sync),
    cancel: &Cancel,
) -> Result<Vec<ActionRow>, ExperimentError> {
    let options = TrialOptions {
        cancel: cancel.clone(),
        ..TrialOptions::default()
    };
    conditions
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            cancel.check()?;
            let row = lab
                .run_closed_loop(c, action, &options)
                .map_err(|e| e.in_trial(c))?
                .row;
            on_row(i, &row);
            Ok(row)
        })
        .collect()
}

/// Mean and standard deviation of the drift over the seeds of one condition.
///
/// Its columns are what serde writes of it ([`crate::rows`]): the fields in order, the
/// overridden estimator parameters ([`Summary::params`]) as one column each right after
/// `variant`.
///
/// Equality is column by column, with a NaN equal to a NaN (the visual drift without the
/// rubber hand's latent).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// Distance, cm.
    pub distance_cm: f64,
    /// Side of the fake arm.
    pub side: rhi_sim::fake_arm::Side,
    /// Modality.
    pub modality: rhi_core::fe::Modality,
    /// Synchrony.
    pub synchrony: rhi_sim::experimenter::Synchrony,
    /// Visuo-tactile reading.
    pub variant: rhi_core::fe::VisuoTactile,
    /// The estimator parameters the condition overrode.
    #[serde(flatten)]
    pub params: EstimatorParams,
    /// Number of trials (seeds).
    pub n: usize,
    /// Mean drift, cm.
    pub drift_mean_cm: f64,
    /// Sample standard deviation of the drift (n − 1), cm; 0 for one trial.
    pub drift_sd_cm: f64,
    /// Mean relative drift.
    pub relative_mean: f64,
    /// Sample standard deviation of the relative drift.
    pub relative_sd: f64,
    /// How the trials' drift was read ([`crate::Readout`]).
    #[serde(default)]
    pub readout: crate::Readout,
    /// Mean visual drift (the trials' `visual_drift_cm`), cm; NaN without the rubber
    /// hand's latent.
    #[serde(
        default = "crate::rows::nan",
        deserialize_with = "crate::rows::nan_if_null"
    )]
    pub visual_drift_mean_cm: f64,
    /// Sample standard deviation of the visual drift, cm; NaN without the latent.
    #[serde(
        default = "crate::rows::nan",
        deserialize_with = "crate::rows::nan_if_null"
    )]
    pub visual_drift_sd_cm: f64,
}

impl PartialEq for Summary {
    /// Column by column ([`crate::rows::same_row`]), a NaN equal to a NaN.
    fn eq(&self, other: &Self) -> bool {
        crate::rows::same_row(self, other)
    }
}

/// Groups rows by everything but the seed (the read-out included), in order of first
/// appearance.
pub fn summarise(rows: &[TrialRow]) -> Vec<Summary> {
    let mut summary = Summariser::default();
    for r in rows {
        summary.add(r);
    }
    for r in rows {
        summary.deviation(r);
    }
    summary.finish()
}

/// [`summarise`] of rows that are not held: every row given twice, first to
/// [`Summariser::add`] (the sums), then, in the same order, to
/// [`Summariser::deviation`] (the squared deviations from the means). It holds one
/// entry per summary group, and its means and SDs are those of [`mean_sd`] of each
/// group's values, bit for bit (the same sums in the same order).
#[derive(Debug, Default)]
pub struct Summariser {
    groups: Vec<Group>,
    /// Each group by its key (a row with a NaN in its key has a group of its own, as `==`
    /// never matches it, and is not listed).
    index: HashMap<GroupKey, usize>,
}

/// The columns [`summarise`] groups by, as bits: equal exactly when each column is `==`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct GroupKey {
    distance_cm: u64,
    side: rhi_sim::fake_arm::Side,
    modality: rhi_core::fe::Modality,
    synchrony: Synchrony,
    variant: rhi_core::fe::VisuoTactile,
    params: [(bool, u64); rhi_core::fe::Param::ALL.len()],
    readout: crate::Readout,
}

impl GroupKey {
    /// `None` if a value of the key is NaN.
    fn of(r: &TrialRow) -> Option<Self> {
        (!r.distance_cm.is_nan()).then_some(())?;
        Some(Self {
            // +0.0 for −0.0: `==` does not tell them apart.
            distance_cm: (r.distance_cm + 0.0).to_bits(),
            side: r.side,
            modality: r.modality,
            synchrony: r.synchrony,
            variant: r.variant,
            params: r.params.key_bits()?,
            readout: r.readout,
        })
    }
}

#[derive(Debug)]
struct Group {
    summary: Summary,
    drift: Moments,
    visual: Moments,
}

/// Running sums of one group's values: their sum, then the sum of their squared
/// deviations from the mean.
#[derive(Debug)]
struct Moments {
    n: usize,
    sum: f64,
    squares: f64,
}

impl Moments {
    fn new() -> Self {
        // The neutral element `Iterator::sum` starts from, so each sum is the same bits as
        // `values.iter().sum()`.
        let zero: f64 = std::iter::empty::<f64>().sum();
        Self {
            n: 0,
            sum: zero,
            squares: zero,
        }
    }

    fn mean(&self) -> f64 {
        self.sum / self.n as f64
    }

    fn mean_sd(&self) -> (f64, f64) {
        if self.n < 2 {
            return (self.mean(), 0.0);
        }
        (self.mean(), (self.squares / (self.n - 1) as f64).sqrt())
    }
}

impl Summariser {
    /// The group of `r`, by the columns [`summarise`] groups by.
    fn find(&self, r: &TrialRow) -> Option<usize> {
        GroupKey::of(r).and_then(|key| self.index.get(&key).copied())
    }

    /// The first pass: counts and sums `r`'s drifts into its group (a new group for a new
    /// combination).
    pub fn add(&mut self, r: &TrialRow) {
        let g = match self.find(r) {
            Some(g) => g,
            None => {
                self.groups.push(Group {
                    summary: Summary {
                        distance_cm: r.distance_cm,
                        side: r.side,
                        modality: r.modality,
                        synchrony: r.synchrony,
                        variant: r.variant,
                        params: r.params,
                        n: 0,
                        drift_mean_cm: 0.0,
                        drift_sd_cm: 0.0,
                        relative_mean: 0.0,
                        relative_sd: 0.0,
                        readout: r.readout,
                        visual_drift_mean_cm: f64::NAN,
                        visual_drift_sd_cm: f64::NAN,
                    },
                    drift: Moments::new(),
                    visual: Moments::new(),
                });
                let g = self.groups.len() - 1;
                if let Some(key) = GroupKey::of(r) {
                    self.index.insert(key, g);
                }
                g
            }
        };
        let group = &mut self.groups[g];
        for (m, v) in [
            (&mut group.drift, r.drift_cm),
            (&mut group.visual, r.visual_drift_cm),
        ] {
            m.n += 1;
            m.sum += v;
        }
    }

    /// The second pass: the squared deviation of `r`'s drifts from its group's means. A
    /// row [`Summariser::add`] never saw is ignored.
    pub fn deviation(&mut self, r: &TrialRow) {
        let Some(g) = self.find(r) else { return };
        let group = &mut self.groups[g];
        for (m, v) in [
            (&mut group.drift, r.drift_cm),
            (&mut group.visual, r.visual_drift_cm),
        ] {
            m.squares += (v - m.mean()).powi(2);
        }
    }

    /// The summaries, in order of first appearance.
    #[must_use]
    pub fn finish(self) -> Vec<Summary> {
        self.groups
            .into_iter()
            .map(
                |Group {
                     mut summary,
                     drift,
                     visual,
                 }| {
                    let (mean, sd) = drift.mean_sd();
                    // NaN (the latent off) stays NaN: mean and SD of NaNs.
                    (summary.visual_drift_mean_cm, summary.visual_drift_sd_cm) = visual.mean_sd();
                    summary.n = drift.n;
                    summary.drift_mean_cm = mean;
                    summary.drift_sd_cm = sd;
                    summary.relative_mean = mean / summary.distance_cm;
                    summary.relative_sd = sd / summary.distance_cm;
                    summary
                },
            )
            .collect()
    }
}

/// Mean and sample standard deviation (0 for fewer than two values).
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, var.sqrt())
}
