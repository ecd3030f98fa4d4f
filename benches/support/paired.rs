//! Two kernels timed in alternating batches (the `--paired` mode of the `estimator` and
//! `world` benches): a drift of the machine's speed between minutes, which moves
//! criterion's groups apart, moves both alike, so their per-round ratio is what to read.

use std::time::Instant;

/// What [`alternate`] measured: the number of rounds, the median seconds per item of `a`
/// and of `b`, and the median and quartiles of the per-round ratio a/b.
pub struct Summary {
    pub rounds: usize,
    pub a_median: f64,
    pub b_median: f64,
    pub ratio_median: f64,
    pub ratio_quartiles: [f64; 2],
}

/// Runs one batch of `a` and one of `b` per round (each returns its seconds per item), the
/// order swapped every round, for about `seconds`.
pub fn alternate(seconds: f64, mut a: impl FnMut() -> f64, mut b: impl FnMut() -> f64) -> Summary {
    let (mut a_s, mut b_s, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    let began = Instant::now();
    while began.elapsed().as_secs_f64() < seconds {
        let (x, y) = if ratio.len().is_multiple_of(2) {
            let x = a();
            (x, b())
        } else {
            let y = b();
            (a(), y)
        };
        a_s.push(x);
        b_s.push(y);
        ratio.push(x / y);
    }
    Summary {
        rounds: ratio.len(),
        a_median: quantile(&mut a_s, 0.5),
        b_median: quantile(&mut b_s, 0.5),
        ratio_median: quantile(&mut ratio, 0.5),
        ratio_quartiles: [quantile(&mut ratio, 0.25), quantile(&mut ratio, 0.75)],
    }
}

/// The `q` quantile of `v` (the nearest rank; `v` is sorted in place).
fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The seconds after `--paired` on the command line (`default` when none follow: the
/// next argument is missing or another option, such as the `--bench` that `cargo bench`
/// appends), or `None` without `--paired`: then the bench runs criterion's groups.
pub fn seconds_requested(default: f64) -> Option<f64> {
    let args: Vec<String> = std::env::args().collect();
    let at = args.iter().position(|a| a == "--paired")?;
    Some(
        args.get(at + 1)
            .filter(|s| !s.starts_with("--"))
            .map(|s| s.parse().unwrap_or_else(|e| panic!("--paired {s}: {e}")))
            .unwrap_or(default),
    )
}
