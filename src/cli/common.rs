//! What every subcommand shares: the configuration options, errors, progress bars.

use indicatif::{ProgressBar, ProgressStyle};
use rhi::experiment::ExperimentError;
use rhi::experiment::results::JournalRows;
use rhi::experiment::{
    Cancel, Condition, Conditions, ExperimentConfig, Lab, Listed, Readout, ResultDir, Subset,
    TrialRow, config_hash, sweep_set,
};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

/// An error of a subcommand: its message and exit code.
#[derive(Debug)]
pub struct CliError {
    pub message: String,
    pub code: u8,
}

impl CliError {
    pub fn config(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: super::EXIT_CONFIG,
        }
    }
    pub fn run(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: super::EXIT_RUN,
        }
    }
}

impl From<ExperimentError> for CliError {
    fn from(e: ExperimentError) -> Self {
        match e {
            ExperimentError::Cancelled => Self {
                message: "interrupted".to_owned(),
                code: super::EXIT_INTERRUPTED,
            },
            ExperimentError::Config { .. }
            | ExperimentError::Sim(rhi::sim::SimError::Urdf { .. }) => Self::config(e.to_string()),
            other => Self::run(other.to_string()),
        }
    }
}

/// An error reading an input file the user named (`--config`, `--human`,
/// `--participants`): bad input, exit 2, also when the file is missing or unreadable.
pub fn input_error(e: ExperimentError) -> CliError {
    match e {
        ExperimentError::Io { path, source } => {
            CliError::config(format!("{}: cannot read it: {source}", path.display()))
        }
        e => e.into(),
    }
}

impl From<rhi::sim::SimError> for CliError {
    fn from(e: rhi::sim::SimError) -> Self {
        ExperimentError::from(e).into()
    }
}

impl From<rhi::view::ViewError> for CliError {
    fn from(e: rhi::view::ViewError) -> Self {
        ExperimentError::from(e).into()
    }
}

impl From<rhi::report::ReportError> for CliError {
    fn from(e: rhi::report::ReportError) -> Self {
        Self::run(e.to_string())
    }
}

/// The options that choose the configuration.
#[derive(Debug, Clone, clap::Args)]
pub struct ConfigArgs {
    /// Estimator preset: `calibrated`, `calibrated-cycle-mean`, `calibrated-localisation`,
    /// `paper` or `slow` (default: `calibrated-cycle-mean`, whose fit does not hang on the
    /// instant a trial ends; `paper` for `rhi calibrate`, which starts from the paper's
    /// values). `calibrated*` hold `rhi calibrate`'s fit under their
    /// read-out (`end`, `cycle-mean`, `localisation`) and set it as the default
    /// `--readout`. `slow` is the slow level, an extension of the paper (SPEC.md §1), with
    /// b1 and a1 fitted for it.
    #[arg(long)]
    pub preset: Option<String>,
    /// A TOML file overriding any parameter (its keys are those of `rhi sweep --print-config`).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// How a trial's drift is read (`trial.readout`; SPEC.md §4 "Read-outs"): `end` (the
    /// last step), `cycle-mean` (mean over the stimulation's last stroke cycle, or
    /// `trial.cycle_window_s`) or `localisation` (the human protocol: mean of the
    /// localisations after the stimulation − mean of those before, with the stroking
    /// stopped and the fake arm covered; `[trial.localisation]` sets count, spacing and
    /// delay). Default: the preset's (`cycle-mean` for the default preset, `end` for `calibrated` and
    /// `paper`). Its name as in a study file
    /// (`cycle_mean`) or with a dash (`cycle-mean`).
    #[arg(long, value_parser = clap::builder::ValueParser::new(str::parse::<Readout>), value_name = "end|cycle-mean|localisation")]
    pub readout: Option<Readout>,
    /// First seed of the trials (`grid.first_seed`): the seed of a trial's world stream,
    /// as `seed` in Python's `run_trial`. Learning g_v keeps its own seed, `learn.seed`
    /// (set it in the TOML file).
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Switch on the slow level (SPEC.md §1, "The slow level": a proprioceptive offset
    /// learned slowly, an extension of the paper) over the preset and the file, with its
    /// default κ and σ_b unless the file's `[estimator.slow]` sets them. It keeps the
    /// preset's b1 and a1: `--preset slow` has those fitted for it.
    #[arg(long)]
    pub slow_level: bool,
    /// Switch on the rubber hand's estimate (SPEC.md §1, "The rubber hand's estimate": a
    /// second latent r̂ for the seen hand's image location, coupled to the own hand
    /// through the visuo-tactile term; an extension of the paper) over the preset and the
    /// file, with its default σ_r and σ_o unless the file's `[estimator.rubber_hand]` sets
    /// them. Trials then report a visual drift (`visual_drift_cm`).
    #[arg(long)]
    pub rubber_hand_latent: bool,
}

impl ConfigArgs {
    /// The configuration these options describe.
    pub fn load(&self) -> Result<ExperimentConfig, CliError> {
        self.load_with_default(rhi::experiment::presets::DEFAULT_PRESET)
    }

    /// The configuration, with `default_preset` where no `--preset` is given.
    pub fn load_with_default(&self, default_preset: &str) -> Result<ExperimentConfig, CliError> {
        let preset = self.preset.as_deref().unwrap_or(default_preset);
        let mut config = match &self.config {
            Some(path) => ExperimentConfig::from_toml_file(path, preset).map_err(input_error)?,
            None => ExperimentConfig::with_preset(preset)
                .map_err(|e| CliError::config(format!("--preset: {e}")))?,
        };
        if let Some(readout) = self.readout {
            config.trial.readout = readout;
        }
        // One seed, one meaning (CLI, TOML, Python): the trials' seed only; g_v's
        // learning is the lab's, seeded by `learn.seed`.
        if let Some(seed) = self.seed {
            config.grid.first_seed = seed;
        }
        if self.slow_level {
            config.estimator.slow.get_or_insert_with(Default::default);
        }
        if self.rubber_hand_latent {
            config
                .estimator
                .rubber_hand
                .get_or_insert_with(Default::default);
        }
        config.validate()?;
        Ok(config)
    }
}

/// Builds the lab of `config` (the world and g_v) and prints what building the world warned
/// about (the URDF loader's substitutions) on stderr.
///
/// Learning g_v polls the stop flag between factorisations, which take seconds each for
/// thousands of `learn.samples`; the learning runs on its own thread, so that the first
/// Ctrl-C ends the command at once (an interrupted learning keeps nothing).
pub fn new_lab(config: ExperimentConfig) -> Result<rhi::experiment::Lab, CliError> {
    let (sender, receiver) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = sender.send(rhi::experiment::Lab::new_with(config, cancel()));
    });
    let lab = loop {
        match receiver.recv_timeout(Duration::from_millis(20)) {
            Ok(lab) => break lab?,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                if cancel().is_cancelled() {
                    return Err(ExperimentError::Cancelled.into());
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                return Err(CliError::run(
                    "learning g_v ended without a result (an internal error); please report it",
                ));
            }
        }
    };
    for warning in lab.warnings() {
        eprintln!("rhi: warning: {warning}");
    }
    Ok(lab)
}

/// A spinner for a step of unknown length (hidden when stderr is not a terminal).
pub fn spinner(message: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    bar.set_message(message.to_owned());
    bar.enable_steady_tick(Duration::from_millis(120));
    bar
}

/// A progress bar over `n` trials.
pub fn trials_bar(n: usize, message: &str) -> ProgressBar {
    let bar = ProgressBar::new(n as u64);
    if let Ok(style) =
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} trials ({per_sec}, eta {eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(message.to_owned());
    bar
}

/// The stop flag of this process: set by the first Ctrl-C (SIGINT) or SIGTERM
/// ([`install_interrupt_handler`]); every long loop of a command polls it.
pub fn cancel() -> &'static Cancel {
    static CANCEL: OnceLock<Cancel> = OnceLock::new();
    CANCEL.get_or_init(Cancel::new)
}

/// Installs the handler of Ctrl-C and SIGTERM: the first sets [`cancel`] (the running
/// command stops within a world tick, keeps what finished and exits with 130); a second
/// exits at once with 130.
pub fn install_interrupt_handler() {
    let result = ctrlc::set_handler(|| {
        let cancel = cancel();
        if cancel.is_cancelled() {
            eprintln!("\nrhi: interrupted again; exiting now");
            std::process::exit(i32::from(super::EXIT_INTERRUPTED));
        }
        eprintln!("\nrhi: interrupted; stopping (Ctrl-C again to exit at once)");
        cancel.cancel();
    });
    if let Err(e) = result {
        eprintln!("rhi: warning: cannot catch Ctrl-C ({e}); an interrupt ends rhi at once");
    }
}

/// Opens `out` as the result folder of a run of `command` over `config` with `trials`
/// trials ([`ResultDir::open`]): locked, with a manifest that says `complete: false` until
/// [`ResultDir::finish`]; with `resume`, the folder's earlier run of the same command and
/// configuration is continued.
pub fn result_dir<C: serde::Serialize>(
    out: &Path,
    command: &str,
    config: &C,
    trials: usize,
    resume: bool,
) -> Result<ResultDir, CliError> {
    let hash = config_hash(config)?;
    Ok(ResultDir::open(out, command, &hash, trials, resume)?)
}

/// Runs `conditions` on `lab` as the trials of the result folder `dir`
/// ([`run_journaled_set`]) and returns the full table in the conditions' order.
pub fn run_journaled(
    lab: &Lab,
    dir: &mut ResultDir,
    conditions: &[Condition],
    bar: &ProgressBar,
) -> Result<Vec<TrialRow>, CliError> {
    let rows = run_journaled_set(lab, dir, &Listed::new(conditions), conditions.len(), bar)?;
    Ok((0..rows.len())
        .map(|i| rows.get(i))
        .collect::<Result<_, _>>()?)
}

/// Runs the `units` trials of `conditions` on `lab` as the trials of the result folder
/// `dir`: the journal's finished trials (of a resumed run) are kept, the others run (in
/// parallel, each appended to the journal as it finishes, `bar` advanced), and the rows
/// are read back from the journal in the conditions' order: none is held in memory. Stops
/// on Ctrl-C with exit code 130 and a message saying how many trials were kept and how to
/// resume.
pub fn run_journaled_set(
    lab: &Lab,
    dir: &mut ResultDir,
    conditions: &dyn Conditions,
    units: usize,
    bar: &ProgressBar,
) -> Result<JournalRows<TrialRow>, CliError> {
    let journal = dir.trial_journal(conditions, units)?;
    let kept = journal.finished().unwrap_or(0);
    if kept > 0 {
        eprintln!(
            "rhi: resuming: {kept} of {units} trials already finished in {}",
            dir.path().display()
        );
    }
    bar.inc(kept as u64);
    // A fresh study runs its conditions as they are; a resumed one the missing ones.
    let missing = if kept > 0 {
        journal.missing().unwrap_or_default()
    } else {
        Vec::new()
    };
    let subset = Subset::new(conditions, &missing);
    let run: &dyn Conditions = if kept > 0 { &subset } else { conditions };
    let append_error: std::sync::Mutex<Option<ExperimentError>> = std::sync::Mutex::new(None);
    let finished = std::sync::atomic::AtomicUsize::new(kept);
    let result = sweep_set(
        lab,
        run,
        &|i, row| {
            if let Err(e) = journal.append(i, &row) {
                if let Ok(mut slot) = append_error.lock() {
                    slot.get_or_insert(e);
                }
                cancel().cancel();
            }
            finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            bar.inc(1);
        },
        cancel(),
    );
    if let Some(e) = append_error.lock().ok().and_then(|mut s| s.take()) {
        return Err(e.into());
    }
    match result {
        Ok(()) => {}
        Err(ExperimentError::Cancelled) => {
            bar.abandon();
            return Err(CliError {
                message: format!(
                    "interrupted: {} of {units} trials finished and kept in {} (the tables are \
                     not written); run the same command with --resume to finish",
                    finished.load(std::sync::atomic::Ordering::Relaxed),
                    journal.path().display(),
                ),
                code: super::EXIT_INTERRUPTED,
            });
        }
        Err(e) => return Err(e.into()),
    }
    Ok(journal.into_rows()?)
}

/// Creates the output folder.
pub fn out_dir(path: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(path).map_err(|e| {
        CliError::run(format!(
            "cannot create output folder {}: {e}",
            path.display()
        ))
    })
}

/// One line saying how the drift was read, for the printed tables
/// ([`rhi::experiment::readout::Timing::describe`]).
pub fn readout_line(config: &ExperimentConfig) -> String {
    config
        .trial
        .timing()
        .describe(config.world.experimenter.stroke.period_s)
}
