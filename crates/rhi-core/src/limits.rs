//! Every resource limit of rhi, in one place.
//!
//! A request whose size is known before any work starts (a GP's training set, the trials
//! of a study, the ticks of a world run) is checked against these bounds first and
//! refused with an error that states the size and the limit, instead of letting the
//! allocator abort the process (and the Python interpreter with it). The bounds are far
//! above anything the paper's experiments need; a study that needs more can split its
//! work (several study files, seeds in chunks).
//!
//! | limit | value | what it bounds | refused with |
//! | --- | --- | --- | --- |
//! | [`MAX_GP_MATRIX_BYTES`] | 4 GiB | the GP's N×N covariance / Cholesky factor (f64) | [`CoreError::TooLarge`] (`rhi.ResourceError`) |
//! | [`MAX_GP_TRAINING_POINTS`] | 23 170 | N, the GP's training points (follows from the above); also `learn.samples` | `CoreError::TooLarge`; `SimError::Config` for `learn.samples` |
//! | [`MAX_TRIALS`] | 1 000 000 | the trials of one study (`[grid]`, `[compare]`, `rhi.sweep`) | `SimError::Config` naming the key (`rhi.ConfigError`, exit 2) |
//! | [`MAX_RESULT_BYTES`] | 2 GiB | a result built in memory whose length is a request (`World.run(n)`, `CausalInference.simulate_trial(strokes=…)`) | `CoreError::TooLarge` |
//! | [`MAX_PHYSICS_STEPS_PER_TICK`] | 1 000 000 | physics steps per sensor period (`world.sensor_rate_hz`, `world.physics.dt_s`) | `SimError::Config` (`sensor_rate_hz`) |
//! | [`MAX_TRIAL_TICKS`] | 1 000 000 | sensor ticks of one trial (`trial.duration_s` × `world.sensor_rate_hz`; a reaching trial's `duration_s`) | `SimError::Config` (`trial.duration_s`) |
//! | [`MAX_ARGUMENT_BYTES`] | 2 GiB | one array argument from Python, as the f64 values rhi copies it to (its logical size: a broadcast view counts every element it shows) | `rhi.ResourceError` naming the argument |
//! | [`MAX_REPEATS`] | 1 000 000 | the repeats of a timing call (`BodyEstimator.time_run`, `Lab.time_trial`) | `rhi.ConfigError` naming `repeats` |
//! | [`GP_BATCH_BLOCK_BYTES`] | 64 MiB | the scratch of a batched GP variance prediction (queries are processed in blocks) | — (not an error) |
//!
//! The stream cache of a lab has its own bound, `rhi_experiment::cache::DEFAULT_STREAM_CACHE_BYTES`
//! (256 MiB): past it, streams are evicted, nothing is refused.

use crate::CoreError;

/// The largest N×N matrix of f64 a Gaussian process may hold: 4 GiB. Fitting keeps one
/// such matrix (K, factorised in place); fitting the hyperparameters needs a second (K⁻¹)
/// for the gradient, so the peak is twice this.
pub const MAX_GP_MATRIX_BYTES: u64 = 4 << 30;

/// The most training points a Gaussian process may have: the largest N with
/// N²·8 bytes ≤ [`MAX_GP_MATRIX_BYTES`], i.e. ⌊√(2³²/8)⌋ = 23 170. The paper's g_v has 46.
pub const MAX_GP_TRAINING_POINTS: usize = 23_170;

/// The most trials one study may ask for (the product of a grid's lists and its seeds):
/// one million, about 100 days of one core at the paper's trial length. Above it, the
/// condition list alone would take gigabytes before the first trial ran.
pub const MAX_TRIALS: u64 = 1_000_000;

/// The largest result held in memory whose length is given by the caller (the ticks of
/// `World::run`, the strokes of a simulated causal-inference trial): 2 GiB.
pub const MAX_RESULT_BYTES: u64 = 2 << 30;

/// The most physics steps one sensor period may take (`1 / (sensor_rate_hz · dt_s)`):
/// one million (the default world takes 10). Beyond it a single tick runs for minutes.
pub const MAX_PHYSICS_STEPS_PER_TICK: u64 = 1_000_000;

/// The most sensor ticks one trial may have (`trial.duration_s · world.sensor_rate_hz`,
/// and for `rhi compare` its longest trial): one million (the paper's trial has 240); a
/// recorded trial keeps every tick in memory.
pub const MAX_TRIAL_TICKS: u64 = 1_000_000;

/// The largest array argument rhi copies from Python: 2 GiB of f64 (268 435 456 values),
/// counted on the array's logical shape before anything is copied, so that a broadcast
/// view of 10⁹ rows (a few bytes in numpy) is refused instead of becoming a 24 GB copy.
pub const MAX_ARGUMENT_BYTES: u64 = 2 << 30;

/// The most repeats of a timing call (`time_run`, `time_trial`): one million.
pub const MAX_REPEATS: u64 = 1_000_000;

/// The scratch of one block of a batched GP variance prediction: 64 MiB (N × block
/// columns of f64).
pub const GP_BATCH_BLOCK_BYTES: u64 = 64 << 20;

/// A size in bytes, in words: `4.0 GiB`, `80.0 GB`-style binary units.
pub fn bytes_str(bytes: u128) -> String {
    const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

/// Checks a GP's number of training points against [`MAX_GP_TRAINING_POINTS`].
///
/// # Errors
/// [`CoreError::TooLarge`] stating N, the bytes its N×N matrix would take and the limit.
pub fn check_gp_training_points(n: usize) -> Result<(), CoreError> {
    if n <= MAX_GP_TRAINING_POINTS {
        return Ok(());
    }
    let bytes = (n as u128) * (n as u128) * 8;
    Err(CoreError::TooLarge {
        what: "GaussianProcess training set",
        size: format!(
            "{n} points (an {n}×{n} covariance matrix of {})",
            bytes_str(bytes)
        ),
        limit: format!(
            "{MAX_GP_TRAINING_POINTS} points ({} per matrix, rhi_core::limits::MAX_GP_MATRIX_BYTES)",
            bytes_str(u128::from(MAX_GP_MATRIX_BYTES))
        ),
    })
}

/// Checks a result of `count` items of `item_bytes` bytes each against
/// [`MAX_RESULT_BYTES`]; `what` names the request.
///
/// # Errors
/// [`CoreError::TooLarge`] stating the count, the bytes and the limit.
pub fn check_result(what: &'static str, count: u64, item_bytes: u64) -> Result<(), CoreError> {
    let bytes = u128::from(count) * u128::from(item_bytes.max(1));
    if bytes <= u128::from(MAX_RESULT_BYTES) {
        return Ok(());
    }
    Err(CoreError::TooLarge {
        what,
        size: format!("{count} items of {item_bytes} B ({})", bytes_str(bytes)),
        limit: format!(
            "{} (rhi_core::limits::MAX_RESULT_BYTES: at most {} items)",
            bytes_str(u128::from(MAX_RESULT_BYTES)),
            MAX_RESULT_BYTES / item_bytes.max(1)
        ),
    })
}

/// The number of query columns of one block of a batched variance prediction with `n`
/// training points (at least 1).
pub fn gp_batch_block(n: usize) -> usize {
    let per_column = (n as u64).max(1) * 8;
    usize::try_from((GP_BATCH_BLOCK_BYTES / per_column).max(1)).unwrap_or(usize::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_training_point_limit_is_the_largest_n_whose_matrix_fits() {
        let n = MAX_GP_TRAINING_POINTS as u64;
        assert!(n * n * 8 <= MAX_GP_MATRIX_BYTES);
        assert!((n + 1) * (n + 1) * 8 > MAX_GP_MATRIX_BYTES);
    }

    #[test]
    fn sizes_are_printed_in_binary_units() {
        assert_eq!(bytes_str(512), "512 B");
        assert_eq!(bytes_str(4 << 30), "4.0 GiB");
        assert_eq!(bytes_str(80_000_000_000), "74.5 GiB");
    }
}
