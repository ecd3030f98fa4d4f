//! The candidate designs of a design study: the grid of [`DesignOptions`], its checks,
//! the designs it enumerates ([`Design`]) and their cost ([`CostModel`]).

use serde::{Deserialize, Serialize};

use crate::models::{FitOptions, Rival, SurfaceOptions};
use crate::{ExperimentConfig, ExperimentError};

/// How the synchronous and the asynchronous stroking are assigned to participants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SynchronyDesign {
    /// Synchronous stroking only (the paper's analysed conditions).
    SyncOnly,
    /// Every participant is stroked synchronously at every distance and delay, and
    /// asynchronously (the experimenter's asynchronous delays) at every distance.
    Within,
    /// The first ⌈N/2⌉ participants are stroked synchronously (every distance and delay),
    /// the other ⌊N/2⌋ asynchronously (every distance).
    Between,
}

impl SynchronyDesign {
    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            SynchronyDesign::SyncOnly => "sync_only",
            SynchronyDesign::Within => "within",
            SynchronyDesign::Between => "between",
        }
    }

    /// Whether the design has asynchronous conditions.
    pub fn has_async(self) -> bool {
        !matches!(self, SynchronyDesign::SyncOnly)
    }
}

/// What a participant's time costs. Every field says its default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CostModel {
    /// Seconds per localisation (the participant points, the hand is measured). Default 5.
    pub seconds_per_localisation: f64,
    /// Seconds per condition besides the stimulation and the localisations (placing the
    /// hands, the rubber hand at its distance, instructions). Default 60.
    pub condition_overhead_s: f64,
    /// Seconds of set-up per participant (consent, briefing, the questionnaire). Default
    /// 900 (15 min).
    pub setup_s: f64,
}

impl Default for CostModel {
    fn default() -> Self {
        Self {
            seconds_per_localisation: 5.0,
            condition_overhead_s: 60.0,
            setup_s: 900.0,
        }
    }
}

impl CostModel {
    /// The seconds of one condition: the stimulation, `repeats` localisations before and
    /// `repeats` after, the overhead.
    pub fn condition_s(&self, stimulation_s: f64, repeats: u32) -> f64 {
        stimulation_s
            + 2.0 * f64::from(repeats) * self.seconds_per_localisation
            + self.condition_overhead_s
    }
}

/// The grid of candidate designs and how each is judged. Every field says its default.
///
/// A candidate design is one choice of each: a set of distances, a stimulation length, a
/// set of visuo-tactile delays, a synchrony assignment, the localisations per phase and
/// the number of participants (every combination of the lists is a candidate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DesignOptions {
    /// The sets of distances between the real and the rubber hand, cm. Default
    /// `[[15, 20, 25, 30, 35, 40], [5, 7.5, 10, 12, 20, 40]]`: Table I's six, and a set
    /// reaching into 5–12 cm, where no human was tested.
    pub distance_sets_cm: Vec<Vec<f64>>,
    /// The lengths of the stimulation, s (the trial is `trial.settle_s` longer). Default
    /// `[10, 60]`.
    pub stimulation_s: Vec<f64>,
    /// The sets of visuo-tactile delays of the synchronous stroking, s: the real brush
    /// lands `U[delay, delay + w]` after the seen one, w the width of the configuration's
    /// `world.experimenter.sync_delay_s` (0.1 s). Each must be below the stroke period.
    /// Default `[[0], [0, 0.3, 0.6]]`.
    pub delays_s: Vec<Vec<f64>>,
    /// The synchrony assignments. Default `[sync_only, within, between]`.
    pub synchrony: Vec<SynchronyDesign>,
    /// Localisations per phase (before and after the stimulation). Default `[10]`.
    pub repeats: Vec<u32>,
    /// Numbers of participants, each at least 2 (4 for a between-subject design).
    /// Default `[10, 20, 40, 80, 160]`.
    pub participants: Vec<usize>,
    /// Simulated studies per design and generating family. Default 100.
    pub studies: usize,
    /// Simulated studies per generating family of the self-check of the recommended
    /// design (0: no self-check). Default 200.
    pub check_studies: usize,
    /// Seed of the simulated studies. Default 0.
    pub seed: u64,
    /// Level of the likelihood-ratio test. Default 0.05.
    pub alpha: f64,
    /// The power a recommended design must reach. Default 0.8.
    pub target_power: f64,
    /// Parametric-bootstrap draws of each rival's parameters (refits to data sets of Table
    /// I's design simulated from its fit); study s is simulated at draw s mod this.
    /// Default 40.
    pub bootstrap: usize,
    /// The rivals fitted to the human data (their predictions are written); the power
    /// compares the best fusion and the best selection rival of them. Default all eight.
    pub rivals: Vec<String>,
    /// The free-energy surfaces of the fit to the human data. Default the comparison's
    /// (21 points per axis, 4 seeds).
    pub human_surface: SurfaceOptions,
    /// The optimiser of the fits to the human data. Default the comparison's (600
    /// iterations, 2 restarts, screening of 120).
    pub human_fit: FitOptions,
    /// The free-energy surfaces of the design's conditions. Default 11 points per axis
    /// over the comparison's span (÷256 … ×256), 2 seeds from seed 1.
    pub surface: SurfaceOptions,
    /// Simulated trials of the causal-inference observer per condition. Default 60.
    pub bci_trials: usize,
    /// The refits of each simulated study (started at the generating point for the true
    /// rival, at the fit to the human data for the other). Default 120 iterations, no
    /// restart, no screening.
    pub fit: FitOptions,
    /// The cost of a participant's time.
    pub cost: CostModel,
}

impl Default for DesignOptions {
    fn default() -> Self {
        Self {
            distance_sets_cm: vec![
                vec![15.0, 20.0, 25.0, 30.0, 35.0, 40.0],
                vec![5.0, 7.5, 10.0, 12.0, 20.0, 40.0],
            ],
            stimulation_s: vec![10.0, 60.0],
            delays_s: vec![vec![0.0], vec![0.0, 0.3, 0.6]],
            synchrony: vec![
                SynchronyDesign::SyncOnly,
                SynchronyDesign::Within,
                SynchronyDesign::Between,
            ],
            repeats: vec![10],
            participants: vec![10, 20, 40, 80, 160],
            studies: 100,
            check_studies: 200,
            seed: 0,
            alpha: 0.05,
            target_power: 0.8,
            bootstrap: 40,
            rivals: Rival::all().iter().map(|r| r.name()).collect(),
            human_surface: SurfaceOptions::default(),
            human_fit: FitOptions::default(),
            surface: SurfaceOptions {
                seeds: 2,
                points: 11,
                ..SurfaceOptions::default()
            },
            bci_trials: 60,
            fit: FitOptions {
                max_iterations: 120,
                restarts: 0,
                screen_iterations: 0,
            },
            cost: CostModel::default(),
        }
    }
}

/// The most candidate designs a study enumerates.
pub const MAX_DESIGNS: usize = 100_000;

/// One candidate design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// Its index in the enumeration (distance set, stimulation, delay set, synchrony,
    /// repeats, participants; the last varying fastest).
    pub index: usize,
    /// Index into [`DesignOptions::distance_sets_cm`].
    pub distance_set: usize,
    /// Index into [`DesignOptions::stimulation_s`].
    pub stimulation: usize,
    /// Index into [`DesignOptions::delays_s`].
    pub delay_set: usize,
    /// The distances, cm.
    pub distances_cm: Vec<f64>,
    /// The stimulation length, s.
    pub stimulation_s: f64,
    /// The delays of the synchronous stroking, s.
    pub delays_s: Vec<f64>,
    /// The synchrony assignment.
    pub synchrony: SynchronyDesign,
    /// Localisations per phase.
    pub repeats: u32,
    /// Participants.
    pub participants: usize,
}

impl Design {
    /// The synchronous conditions (distances × delays).
    pub fn sync_conditions(&self) -> usize {
        self.distances_cm.len() * self.delays_s.len()
    }

    /// The asynchronous conditions (one per distance, or none).
    pub fn async_conditions(&self) -> usize {
        if self.synchrony.has_async() {
            self.distances_cm.len()
        } else {
            0
        }
    }

    /// Participants stroked synchronously and asynchronously.
    pub fn groups(&self) -> (usize, usize) {
        match self.synchrony {
            SynchronyDesign::SyncOnly => (self.participants, 0),
            SynchronyDesign::Within => (self.participants, self.participants),
            SynchronyDesign::Between => {
                let sync = self.participants.div_ceil(2);
                (sync, self.participants - sync)
            }
        }
    }

    /// Whether participant `i` (0-based) is stroked synchronously / asynchronously.
    pub fn does(&self, i: usize) -> (bool, bool) {
        match self.synchrony {
            SynchronyDesign::SyncOnly => (true, false),
            SynchronyDesign::Within => (true, true),
            SynchronyDesign::Between => {
                let sync = i < self.participants.div_ceil(2);
                (sync, !sync)
            }
        }
    }

    /// Conditions summed over the participants.
    pub fn participant_conditions(&self) -> usize {
        let (s, a) = self.groups();
        s * self.sync_conditions() + a * self.async_conditions()
    }

    /// Participant-hours: Σ over participants of (their conditions × the seconds of a
    /// condition + the set-up), / 3600.
    pub fn participant_hours(&self, cost: &CostModel) -> f64 {
        let per = cost.condition_s(self.stimulation_s, self.repeats);
        (self.participant_conditions() as f64 * per + self.participants as f64 * cost.setup_s)
            / 3600.0
    }

    /// The distances as text, `15;20;25`.
    pub fn distances_text(&self) -> String {
        join(&self.distances_cm)
    }

    /// The delays as text, `0;0.3`.
    pub fn delays_text(&self) -> String {
        join(&self.delays_s)
    }
}

fn join(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| format!("{v}"))
        .collect::<Vec<_>>()
        .join(";")
}

impl DesignOptions {
    /// The number of candidate designs, `None` beyond [`MAX_DESIGNS`] (or an overflow).
    pub fn count(&self) -> Option<usize> {
        [
            self.distance_sets_cm.len(),
            self.stimulation_s.len(),
            self.delays_s.len(),
            self.synchrony.len(),
            self.repeats.len(),
            self.participants.len(),
        ]
        .iter()
        .try_fold(1usize, |acc, &n| acc.checked_mul(n))
        .filter(|&n| n <= MAX_DESIGNS)
    }

    /// Checks the options against the configuration the study runs (its stroke period
    /// bounds the delays), before anything is allocated.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `design.<key>`.
    pub fn validate(&self, config: &ExperimentConfig) -> Result<(), ExperimentError> {
        let bad = |key: &str, value: String, reason: String| {
            ExperimentError::config(format!("design.{key}"), value, reason)
        };
        let empty = |key: &str| {
            bad(
                key,
                "[]".to_owned(),
                "an empty design: give at least one value".to_owned(),
            )
        };
        if self.distance_sets_cm.is_empty() {
            return Err(empty("distance_sets_cm"));
        }
        for set in &self.distance_sets_cm {
            if set.is_empty() {
                return Err(bad(
                    "distance_sets_cm",
                    "[]".to_owned(),
                    "an empty set of distances: every set needs at least one".to_owned(),
                ));
            }
            for &d in set {
                crate::config::check_distance_cm("design.distance_sets_cm", d)?;
            }
            let mut sorted = set.clone();
            sorted.sort_by(f64::total_cmp);
            if sorted.windows(2).any(|w| w[0] == w[1]) {
                return Err(bad(
                    "distance_sets_cm",
                    format!("{set:?}"),
                    "a distance appears twice in one set".to_owned(),
                ));
            }
        }
        if self.stimulation_s.is_empty() {
            return Err(empty("stimulation_s"));
        }
        let max_stimulation = 3600.0 - config.trial.settle_s;
        for &s in &self.stimulation_s {
            if !(s.is_finite() && (1.0..=max_stimulation.min(1800.0)).contains(&s)) {
                return Err(bad(
                    "stimulation_s",
                    s.to_string(),
                    format!("must be in [1, {}] s", max_stimulation.min(1800.0)),
                ));
            }
        }
        if self.delays_s.is_empty() {
            return Err(empty("delays_s"));
        }
        let period = config.world.experimenter.stroke.period_s;
        for set in &self.delays_s {
            if set.is_empty() {
                return Err(bad(
                    "delays_s",
                    "[]".to_owned(),
                    "an empty set of delays: every set needs at least one (0: synchronous)"
                        .to_owned(),
                ));
            }
            for &d in set {
                if !(d.is_finite() && (0.0..period).contains(&d)) {
                    return Err(bad(
                        "delays_s",
                        d.to_string(),
                        format!(
                            "a delay must be in [0, {period}) s: beyond the stroke period \
                             (world.experimenter.stroke.period_s) the real brush would land \
                             with the next seen stroke"
                        ),
                    ));
                }
            }
        }
        if self.synchrony.is_empty() {
            return Err(empty("synchrony"));
        }
        if self.repeats.is_empty() {
            return Err(empty("repeats"));
        }
        if let Some(&r) = self.repeats.iter().find(|r| !(1..=1000).contains(*r)) {
            return Err(bad(
                "repeats",
                r.to_string(),
                "must be in 1 … 1000 localisations per phase".to_owned(),
            ));
        }
        if self.participants.is_empty() {
            return Err(empty("participants"));
        }
        if let Some(&n) = self
            .participants
            .iter()
            .find(|n| !(2..=100_000).contains(*n))
        {
            return Err(bad(
                "participants",
                n.to_string(),
                "a study needs 2 … 100000 participants".to_owned(),
            ));
        }
        if self.synchrony.contains(&SynchronyDesign::Between)
            && let Some(&n) = self.participants.iter().find(|n| **n < 4)
        {
            return Err(bad(
                "participants",
                n.to_string(),
                "a between-subject design needs at least 4 participants (two per group)".to_owned(),
            ));
        }
        if self.count().is_none() {
            return Err(bad(
                "participants",
                "…".to_owned(),
                format!("the grid has more than {MAX_DESIGNS} candidate designs"),
            ));
        }
        if !(2..=100_000).contains(&self.studies) {
            return Err(bad(
                "studies",
                self.studies.to_string(),
                "must be in 2 … 100000".to_owned(),
            ));
        }
        if self.check_studies > 100_000 {
            return Err(bad(
                "check_studies",
                self.check_studies.to_string(),
                "must be in 0 … 100000".to_owned(),
            ));
        }
        if !(self.alpha > 0.0 && self.alpha < 0.5) {
            return Err(bad(
                "alpha",
                self.alpha.to_string(),
                "must be in (0, 0.5)".to_owned(),
            ));
        }
        if !(self.target_power > 0.0 && self.target_power < 1.0) {
            return Err(bad(
                "target_power",
                self.target_power.to_string(),
                "must be in (0, 1)".to_owned(),
            ));
        }
        if !(1..=10_000).contains(&self.bootstrap) {
            return Err(bad(
                "bootstrap",
                self.bootstrap.to_string(),
                "must be in 1 … 10000".to_owned(),
            ));
        }
        if !(10..=100_000).contains(&self.bci_trials) {
            return Err(bad(
                "bci_trials",
                self.bci_trials.to_string(),
                "must be in 10 … 100000".to_owned(),
            ));
        }
        if self.fit.max_iterations == 0 {
            return Err(bad(
                "fit.max_iterations",
                "0".to_owned(),
                "must be at least 1".to_owned(),
            ));
        }
        for (key, v) in [
            (
                "cost.seconds_per_localisation",
                self.cost.seconds_per_localisation,
            ),
            ("cost.condition_overhead_s", self.cost.condition_overhead_s),
            ("cost.setup_s", self.cost.setup_s),
        ] {
            if !(v.is_finite() && (0.0..=86_400.0).contains(&v)) {
                return Err(bad(
                    key,
                    v.to_string(),
                    "must be in [0, 86400] s".to_owned(),
                ));
            }
        }
        self.surface
            .validate()
            .map_err(|e| rename_key(e, "models.surface", "design.surface"))?;
        self.human_surface
            .validate()
            .map_err(|e| rename_key(e, "models.surface", "design.human_surface"))?;
        if self.human_fit.max_iterations == 0 {
            return Err(bad(
                "human_fit.max_iterations",
                "0".to_owned(),
                "must be at least 1".to_owned(),
            ));
        }
        crate::models::ModelOptions {
            rivals: self.rivals.clone(),
            ..crate::models::ModelOptions::default()
        }
        .parsed_rivals()
        .map_err(|e| rename_key(e, "models.rivals", "design.rivals"))?;
        Ok(())
    }

    /// Every candidate design, in the order of [`Design::index`].
    pub fn designs(&self) -> Vec<Design> {
        let mut out = Vec::new();
        for (ds, distances) in self.distance_sets_cm.iter().enumerate() {
            for (si, &stimulation_s) in self.stimulation_s.iter().enumerate() {
                for (di, delays) in self.delays_s.iter().enumerate() {
                    for &synchrony in &self.synchrony {
                        for &repeats in &self.repeats {
                            for &participants in &self.participants {
                                out.push(Design {
                                    index: out.len(),
                                    distance_set: ds,
                                    stimulation: si,
                                    delay_set: di,
                                    distances_cm: distances.clone(),
                                    stimulation_s,
                                    delays_s: delays.clone(),
                                    synchrony,
                                    repeats,
                                    participants,
                                });
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

/// `e` with its key's prefix `from` replaced by `to`.
fn rename_key(e: ExperimentError, from: &str, to: &str) -> ExperimentError {
    match e {
        ExperimentError::Config { key, value, reason } => ExperimentError::Config {
            key: key.replacen(from, to, 1),
            value,
            reason,
        },
        other => other,
    }
}

impl DesignOptions {
    /// Options from the text of a TOML file (`origin` names it in errors): the keys of
    /// [`DesignOptions`] at the top level, every one optional. Unknown keys and wrong types
    /// are refused naming the dotted key (`design.…`).
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `origin: design.<key>`.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ExperimentError> {
        let de = toml::Deserializer::parse(text).map_err(|e| {
            ExperimentError::config(format!("{origin}: design"), "", e.message().to_owned())
        })?;
        serde_path_to_error::deserialize::<_, Self>(de).map_err(|e| {
            let path = e.path().to_string();
            let key = if path == "." {
                "design".to_owned()
            } else {
                format!("design.{path}")
            };
            ExperimentError::config(
                format!("{origin}: {key}"),
                "",
                e.into_inner().message().to_owned(),
            )
        })
    }

    /// Options from a TOML file ([`DesignOptions::from_toml_str`]).
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the file; as [`DesignOptions::from_toml_str`].
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self, ExperimentError> {
        let text = crate::config::read_text(path)?;
        Self::from_toml_str(&text, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(options: &DesignOptions) -> String {
        match options.validate(&ExperimentConfig::default()) {
            Err(ExperimentError::Config { key, .. }) => key,
            other => format!("not a config error: {other:?}"),
        }
    }

    #[test]
    fn the_defaults_are_valid_and_give_over_a_hundred_designs() {
        let o = DesignOptions::default();
        o.validate(&ExperimentConfig::default()).unwrap();
        assert_eq!(o.count(), Some(2 * 2 * 2 * 3 * 5));
        assert_eq!(o.designs().len(), 120);
        assert!(o.designs().iter().enumerate().all(|(i, d)| d.index == i));
    }

    #[test]
    fn bad_input_is_a_typed_error_naming_its_key() {
        type Change = Box<dyn Fn(&mut DesignOptions)>;
        let cases: Vec<(&str, Change)> = vec![
            (
                "design.distance_sets_cm",
                Box::new(|o| o.distance_sets_cm.clear()),
            ),
            (
                "design.distance_sets_cm",
                Box::new(|o| o.distance_sets_cm = vec![vec![]]),
            ),
            (
                "design.distance_sets_cm",
                Box::new(|o| o.distance_sets_cm = vec![vec![-3.0]]),
            ),
            (
                "design.distance_sets_cm",
                Box::new(|o| o.distance_sets_cm = vec![vec![5.0, 5.0]]),
            ),
            (
                "design.stimulation_s",
                Box::new(|o| o.stimulation_s.clear()),
            ),
            (
                "design.stimulation_s",
                Box::new(|o| o.stimulation_s = vec![f64::NAN]),
            ),
            ("design.delays_s", Box::new(|o| o.delays_s.clear())),
            ("design.delays_s", Box::new(|o| o.delays_s = vec![vec![]])),
            // The default stroke period is 2 s.
            (
                "design.delays_s",
                Box::new(|o| o.delays_s = vec![vec![0.0, 2.5]]),
            ),
            (
                "design.delays_s",
                Box::new(|o| o.delays_s = vec![vec![-0.1]]),
            ),
            ("design.synchrony", Box::new(|o| o.synchrony.clear())),
            ("design.repeats", Box::new(|o| o.repeats = vec![0])),
            ("design.participants", Box::new(|o| o.participants.clear())),
            (
                "design.participants",
                Box::new(|o| o.participants = vec![10, 1]),
            ),
            (
                "design.participants",
                Box::new(|o| o.participants = vec![3]),
            ),
            ("design.studies", Box::new(|o| o.studies = 1)),
            ("design.alpha", Box::new(|o| o.alpha = 0.0)),
            ("design.target_power", Box::new(|o| o.target_power = 1.0)),
            ("design.bootstrap", Box::new(|o| o.bootstrap = 0)),
            ("design.bci_trials", Box::new(|o| o.bci_trials = 1)),
            ("design.cost.setup_s", Box::new(|o| o.cost.setup_s = -1.0)),
            ("design.surface.points", Box::new(|o| o.surface.points = 2)),
            (
                "design.human_surface.seeds",
                Box::new(|o| o.human_surface.seeds = 0),
            ),
            (
                "design.rivals",
                Box::new(|o| o.rivals = vec!["nope".to_owned()]),
            ),
        ];
        for (key, change) in cases {
            let mut o = DesignOptions::default();
            change(&mut o);
            assert_eq!(key_of(&o), key);
        }
        // Three participants are enough without a between-subject design.
        let o = DesignOptions {
            participants: vec![3],
            synchrony: vec![SynchronyDesign::SyncOnly, SynchronyDesign::Within],
            ..DesignOptions::default()
        };
        o.validate(&ExperimentConfig::default()).unwrap();
    }

    #[test]
    fn a_grid_too_large_is_refused_before_it_is_enumerated() {
        let o = DesignOptions {
            participants: (2..2000).collect(),
            repeats: (1..200).collect(),
            ..DesignOptions::default()
        };
        assert_eq!(o.count(), None);
        assert_eq!(key_of(&o), "design.participants");
    }

    #[test]
    fn the_cost_is_the_hand_computation() {
        let cost = CostModel::default();
        let d = Design {
            index: 0,
            distance_set: 0,
            stimulation: 0,
            delay_set: 0,
            distances_cm: vec![5.0, 10.0, 20.0],
            stimulation_s: 60.0,
            delays_s: vec![0.0, 0.3],
            synchrony: SynchronyDesign::Within,
            repeats: 10,
            participants: 20,
        };
        // A condition: 60 s + 2 × 10 × 5 s + 60 s = 220 s. Within: 6 sync + 3 async = 9
        // conditions per participant; 20 × (9 × 220 + 900) s = 57 600 s = 16 h.
        assert_eq!(cost.condition_s(60.0, 10), 220.0);
        assert_eq!(d.participant_conditions(), 180);
        assert!((d.participant_hours(&cost) - 16.0).abs() < 1e-12);
        // Between: 10 participants × 6 sync + 10 × 3 async = 90 conditions;
        // (90 × 220 + 20 × 900) / 3600 = 10.5 h.
        let b = Design {
            synchrony: SynchronyDesign::Between,
            ..d.clone()
        };
        assert_eq!(b.participant_conditions(), 90);
        assert!((b.participant_hours(&cost) - 10.5).abs() < 1e-12);
        // An odd N: the synchronous group takes the extra participant.
        let odd = Design {
            participants: 5,
            ..b.clone()
        };
        assert_eq!(odd.groups(), (3, 2));
        assert_eq!(odd.does(2), (true, false));
        assert_eq!(odd.does(3), (false, true));
        // Synchronous only: 6 conditions each, no asynchronous one.
        let s = Design {
            synchrony: SynchronyDesign::SyncOnly,
            ..d
        };
        assert_eq!(s.participant_conditions(), 120);
        assert!(
            (s.participant_hours(&cost) - (120.0 * 220.0 + 20.0 * 900.0) / 3600.0).abs() < 1e-12
        );
    }

    #[test]
    fn a_design_file_names_its_bad_key() {
        let e = DesignOptions::from_toml_str("participants = [10]\nstudys = 3\n", "f.toml")
            .unwrap_err();
        assert!(
            matches!(&e, ExperimentError::Config { key, .. } if key.starts_with("f.toml: design")),
            "{e}"
        );
        let e = DesignOptions::from_toml_str("[cost]\nsetup_s = \"long\"\n", "f.toml").unwrap_err();
        assert!(
            matches!(&e, ExperimentError::Config { key, .. } if key == "f.toml: design.cost.setup_s"),
            "{e}"
        );
        let o = DesignOptions::from_toml_str("participants = [4, 8]\n", "f.toml").unwrap();
        assert_eq!(o.participants, vec![4, 8]);
        assert_eq!(o.studies, DesignOptions::default().studies);
    }
}
