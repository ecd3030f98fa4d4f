//! Reads cue/parameter rows as CSV on stdin and prints rhi_core::bci's values as CSV on
//! stdout, for the peer comparison with scikit-neuromsi (python/tests/test_bci_reference.py).
//!
//! `bci_grid eval` (the default): one observation per row. Columns (header names):
//! `sigma_felt, sigma_seen, prior_mean, prior_sd, p_common, felt, seen` (space), optional
//! `u` (the uniform draw for probability matching) and optional
//! `sigma_seen_s, sigma_felt_s, prior_mean_s, prior_sd_s, seen_s, felt_s` (time). Output:
//! `posterior, log_lik_common, log_lik_separate, fused, separate_real, separate_rubber`,
//! then `{selection,averaging,matching_expected,matching}_{real,rubber}` (matching with
//! the row's u; NaN without one).
//!
//! `bci_grid simulate`: per row, n single-stroke observations drawn with the model's
//! noise from the true positions `real, rubber` (ChaCha8 seeded with `seed`), the space
//! parameters as above. Output: the means over the n draws of the posterior, the fused
//! and separate estimates and each read-out's report (matching sampled).
//!
//! Numbers are printed in the shortest round-trip exponent form (`{:e}`).

use std::collections::HashMap;
use std::error::Error;
use std::io::{Read, Write};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rhi_core::bci::{
    BciConfig, CausalInference, Cues, DecisionRule, SpaceParams, Stimulus, TimeParams, TouchTimes,
};

struct Row<'a> {
    fields: HashMap<&'a str, &'a str>,
    line: usize,
}

impl Row<'_> {
    fn opt(&self, name: &str) -> Result<Option<f64>, Box<dyn Error>> {
        match self.fields.get(name).map(|s| s.trim()) {
            None | Some("") => Ok(None),
            Some(s) => Ok(Some(s.parse::<f64>().map_err(|e| {
                format!("line {}: column `{name}` = `{s}`: {e}", self.line)
            })?)),
        }
    }

    fn get(&self, name: &str) -> Result<f64, Box<dyn Error>> {
        self.opt(name)?
            .ok_or_else(|| format!("line {}: column `{name}` is missing", self.line).into())
    }

    fn config(&self) -> Result<BciConfig, Box<dyn Error>> {
        let time = match self.opt("sigma_seen_s")? {
            None => None,
            Some(sigma_seen_s) => Some(TimeParams {
                sigma_seen_s,
                sigma_felt_s: self.get("sigma_felt_s")?,
                prior_mean_s: self.get("prior_mean_s")?,
                prior_sd_s: self.get("prior_sd_s")?,
            }),
        };
        Ok(BciConfig {
            space: SpaceParams {
                sigma_felt_cm: self.get("sigma_felt")?,
                sigma_seen_cm: self.get("sigma_seen")?,
                prior_mean_cm: self.get("prior_mean")?,
                prior_sd_cm: self.get("prior_sd")?,
            },
            time,
            p_common: self.get("p_common")?,
        })
    }
}

const EVAL_HEADER: &str = "posterior,log_lik_common,log_lik_separate,fused,separate_real,separate_rubber,\
selection_real,selection_rubber,averaging_real,averaging_rubber,\
matching_expected_real,matching_expected_rubber,matching_real,matching_rubber";

fn eval(row: &Row<'_>) -> Result<String, Box<dyn Error>> {
    let model = CausalInference::new(row.config()?)?;
    let touch = match row.opt("seen_s")? {
        None => None,
        Some(seen_s) => Some(TouchTimes {
            seen_s,
            felt_s: row.get("felt_s")?,
        }),
    };
    let cues = Cues {
        felt_cm: row.get("felt")?,
        seen_cm: row.get("seen")?,
        touch,
    };
    let ll = model.log_likelihoods(&cues)?;
    let e = model.estimates(&cues)?;
    let sel = e.expected(DecisionRule::Selection);
    let avg = e.expected(DecisionRule::Averaging);
    let mexp = e.expected(DecisionRule::Matching);
    let (m_real, m_rubber) = match row.opt("u")? {
        Some(u) => {
            let m = e.matched(u)?;
            (m.real_cm, m.rubber_cm)
        }
        None => (f64::NAN, f64::NAN),
    };
    let values = [
        e.p_common_posterior,
        ll.common,
        ll.separate,
        e.fused,
        e.separate_real,
        e.separate_rubber,
        sel.real_cm,
        sel.rubber_cm,
        avg.real_cm,
        avg.rubber_cm,
        mexp.real_cm,
        mexp.rubber_cm,
        m_real,
        m_rubber,
    ];
    Ok(join(&values))
}

const SIMULATE_HEADER: &str = "mean_posterior,mean_fused,mean_separate_real,mean_separate_rubber,\
selection_real,selection_rubber,averaging_real,averaging_rubber,matching_real,matching_rubber";

fn simulate(row: &Row<'_>) -> Result<String, Box<dyn Error>> {
    let mut config = row.config()?;
    config.time = None;
    let model = CausalInference::new(config)?;
    let n = row.get("n")?;
    if !(n >= 1.0 && n.fract() == 0.0) {
        return Err(format!("line {}: n = {n} must be a positive integer", row.line).into());
    }
    let n = n as usize;
    let seed = row.get("seed")?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed as u64);
    let stimulus = Stimulus {
        real_hand_cm: row.get("real")?,
        rubber_hand_cm: row.get("rubber")?,
        touch: None,
    };
    let mut sums = [0.0; 10];
    for _ in 0..n {
        let cues = model.sample_cues(&stimulus, &mut rng)?;
        let e = model.estimates(&cues)?;
        let mut values = vec![
            e.p_common_posterior,
            e.fused,
            e.separate_real,
            e.separate_rubber,
        ];
        for readout in DecisionRule::ALL {
            let r = e.sample(readout, &mut rng);
            values.push(r.real_cm);
            values.push(r.rubber_cm);
        }
        for (s, v) in sums.iter_mut().zip(values) {
            *s += v;
        }
    }
    let means: Vec<f64> = sums.iter().map(|s| s / n as f64).collect();
    Ok(join(&means))
}

/// Evaluates one input row into one output line.
type RowFn = fn(&Row<'_>) -> Result<String, Box<dyn Error>>;

fn join(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| format!("{v:e}"))
        .collect::<Vec<_>>()
        .join(",")
}

fn main() -> Result<(), Box<dyn Error>> {
    let mode = std::env::args().nth(1).unwrap_or_else(|| "eval".to_owned());
    let (header, run): (&str, RowFn) = match mode.as_str() {
        "eval" => (EVAL_HEADER, eval),
        "simulate" => (SIMULATE_HEADER, simulate),
        other => return Err(format!("unknown mode `{other}`; use `eval` or `simulate`").into()),
    };
    let mut input = String::new();
    std::io::stdin().read_to_string(&mut input)?;
    let mut lines = input
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, head)) = lines.next() else {
        return Err("empty input: expected a CSV header line".into());
    };
    let names: Vec<&str> = head.split(',').map(str::trim).collect();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    writeln!(out, "{header}")?;
    for (i, line) in lines {
        let values: Vec<&str> = line.split(',').collect();
        if values.len() != names.len() {
            return Err(format!(
                "line {}: {} fields, header has {}",
                i + 1,
                values.len(),
                names.len()
            )
            .into());
        }
        let row = Row {
            fields: names.iter().copied().zip(values).collect(),
            line: i + 1,
        };
        writeln!(out, "{}", run(&row)?)?;
    }
    Ok(())
}
