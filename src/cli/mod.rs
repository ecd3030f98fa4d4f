//! Argument parsing and the subcommands of `rhi`.

mod calibrate;
mod common;
mod compare;
mod design;
mod models;
mod reach;
mod replicate;
mod sweep;
mod timecourse;
mod trial;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// rhi — the rubber-hand illusion on a simulated robot (Hinz, Lanillos, Mueller & Cheng 2018).
#[derive(Debug, Parser)]
#[command(name = "rhi", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The paper's replication: learn g_v, run the robot sweep, compare with Table I, write
    /// tables and figures.
    Replicate(replicate::Args),
    /// One trial; writes its MCAP log.
    Trial(trial::Args),
    /// Fit the visuo-tactile parameters to the human drift of Table I.
    Calibrate(calibrate::Args),
    /// Any grid of conditions from a TOML file.
    Sweep(sweep::Args),
    /// Fusion vs hypothesis selection: the free-energy estimator and Bayesian causal
    /// inference on the same simulated trials.
    Compare(compare::Args),
    /// The fitted rivals (free energy, causal inference, nulls) on one likelihood of the
    /// human data: AIC, BIC, cross-validation, the verdict, predictive checks, recovery.
    Models(models::Args),
    /// Simulated power of candidate human studies to tell fusion from selection (the fitted
    /// rivals, their parametric bootstrap, Vuong's likelihood-ratio test): designs ranked by
    /// power per participant-hour, the cheapest reaching 80 %, its self-check.
    Design(design::Args),
    /// Drift against the length of the stimulation (2 s … 5 min), per read-out and
    /// synchrony, beside the paper's claim that it rises over minutes.
    Timecourse(timecourse::Args),
}

/// Exit codes: 0 success, 1 a failure while running, 2 bad usage or configuration
/// (clap uses 2 for bad arguments too), 130 interrupted.
pub(crate) const EXIT_RUN: u8 = 1;
pub(crate) const EXIT_CONFIG: u8 = 2;
/// Interrupted (Ctrl-C or SIGTERM): 128 + SIGINT, as shells report it.
pub(crate) const EXIT_INTERRUPTED: u8 = 130;

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    common::install_interrupt_handler();
    ignore_file_size_signal();
    let result = match cli.command {
        Command::Replicate(a) => replicate::run(a),
        Command::Trial(a) => trial::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Models(a) => models::run(a),
        Command::Design(a) => design::run(a),
        Command::Timecourse(a) => timecourse::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rhi: error: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}

/// A write past the file size limit (`ulimit -f`) fails with `EFBIG` ("File too large"),
/// reported as the error of the file being written, instead of killing rhi with SIGXFSZ
/// and no message. Python's interpreter does the same at start-up.
#[cfg(unix)]
#[allow(unsafe_code)]
fn ignore_file_size_signal() {
    // SAFETY: setting a signal's disposition to SIG_IGN at start-up, before any thread
    // of rhi exists, touches no memory of the program; libc::signal is the system call.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

#[cfg(not(unix))]
fn ignore_file_size_signal() {}
