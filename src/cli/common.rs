//! What every subcommand shares: the configuration options, errors, progress bars.

use indicatif::{ProgressBar, ProgressStyle};
use rhi::experiment::ExperimentConfig;
use rhi::sim::SimError;
use std::path::{Path, PathBuf};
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

impl From<SimError> for CliError {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Config { .. } | SimError::Urdf { .. } => Self::config(e.to_string()),
            other => Self::run(other.to_string()),
        }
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
    /// Estimator preset: `calibrated` or `paper` (default: `calibrated`; `paper` for
    /// `rhi calibrate`, which starts from the paper's values).
    #[arg(long)]
    pub preset: Option<String>,
    /// A TOML file overriding any parameter (its keys are those of `rhi sweep --print-config`).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// First seed of the trials (`grid.first_seed`): the seed of a trial's world stream,
    /// as `seed` in Python's `run_trial`. Learning g_v keeps its own seed, `learn.seed`
    /// (set it in the TOML file).
    #[arg(long)]
    pub seed: Option<u64>,
}

impl ConfigArgs {
    /// The configuration these options describe.
    pub fn load(&self) -> Result<ExperimentConfig, CliError> {
        self.load_with_default("calibrated")
    }

    /// The configuration, with `default_preset` where no `--preset` is given.
    pub fn load_with_default(&self, default_preset: &str) -> Result<ExperimentConfig, CliError> {
        let preset = self.preset.as_deref().unwrap_or(default_preset);
        let mut config = match &self.config {
            Some(path) => ExperimentConfig::from_toml_file(path, preset)?,
            None => ExperimentConfig::with_preset(preset)
                .map_err(|e| CliError::config(format!("--preset: {e}")))?,
        };
        // One seed, one meaning (CLI, TOML, Python): the trials' seed only; g_v's
        // learning is the lab's, seeded by `learn.seed`.
        if let Some(seed) = self.seed {
            config.grid.first_seed = seed;
        }
        config.validate()?;
        Ok(config)
    }
}

/// Builds the lab of `config` (the world and g_v) and prints what building the world warned
/// about (the URDF loader's substitutions) on stderr.
pub fn new_lab(config: ExperimentConfig) -> Result<rhi::experiment::Lab, CliError> {
    let lab = rhi::experiment::Lab::new(config)?;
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

/// Creates the output folder.
pub fn out_dir(path: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(path).map_err(|e| {
        CliError::run(format!(
            "cannot create output folder {}: {e}",
            path.display()
        ))
    })
}
