//! The read-outs of a trial (SPEC.md §4 "Read-outs") tied to what they
//! are defined as: each is recomputed here from the trial's own per-step record and from
//! the trial configuration (times computed in this file from the config's keys, not from
//! the runner's accumulator). Plus the protocol facts the localisation read-out relies on
//! (the stroking stops, the box is covered: proprioception only) and, for the paper's
//! model, two measured facts of its time course (saturation, the ~2 s decay),
//! written as the measurements they are.

use rhi::core::fe::{Modality, VisuoTactile};
use rhi::experiment::ExperimentError;
use rhi::experiment::{
    Condition, ExperimentConfig, Lab, LocalisationConfig, Readout, TrialOptions, TrialOutcome,
};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;
use rhi::sim::perception::{Edge, Sense};

// One lab (one learned g_v, read out at the last step) shared with the other subjects;
// each test below sets the read-out it reads.
use crate::common::{end_lab as lab, end_lab_with as lab_with};

fn condition(distance_cm: f64, seed: u64) -> Condition {
    Condition {
        distance_cm,
        side: Side::Medial,
        modality: Modality::Both,
        synchrony: Synchrony::Synchronous,
        variant: VisuoTactile::Likelihood,
        seed,
        params: Default::default(),
    }
}

fn recorded(lab: &Lab, c: &Condition) -> TrialOutcome {
    let options = TrialOptions {
        record: true,
        ..Default::default()
    };
    lab.run_trial(c, &options).expect("trial")
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// The recorded drift at world time `t_s`: the one step whose time is `t_s` (the steps lie
/// on the estimator's grid, so exactly one is within half a step).
fn drift_at(outcome: &TrialOutcome, dt_s: f64, t_s: f64) -> f64 {
    let world = outcome.record.as_ref().unwrap().world();
    let hits: Vec<f64> = world
        .iter()
        .filter(|w| (w.time_s - t_s).abs() < 0.5 * dt_s)
        .map(|w| w.drift_cm)
        .collect();
    assert_eq!(hits.len(), 1, "steps at {t_s} s: {hits:?}");
    hits[0]
}

/// A short localisation protocol (so the dev-build test stays quick): 3 localisations 1 s
/// apart, the first post one 2 s after the stroking stops.
fn short_localisation(config: &mut ExperimentConfig) {
    config.trial.readout = Readout::Localisation;
    config.trial.localisation = LocalisationConfig {
        count: 3,
        spacing_s: 1.0,
        delay_s: 2.0,
    };
}

#[test]
fn end_is_the_drift_of_the_last_step() {
    let outcome = recorded(lab(), &condition(15.0, 1));
    let record = outcome.record.as_ref().unwrap();
    let trial = &lab().config().trial;
    let dt = lab().config().estimator.dt_s;
    assert_eq!(outcome.row.readout, Readout::End);
    assert_eq!(record.len(), (trial.duration_s / dt).round() as usize);
    let last = record.world().last().unwrap();
    assert!((last.time_s - trial.duration_s).abs() < 1e-9);
    assert_eq!(outcome.row.drift_cm, last.drift_cm);
    assert_eq!(outcome.row.relative_drift, last.drift_cm / 15.0);
}

/// `cycle_mean`: the mean of the recorded drift over the trial's last stroke cycle, i.e.
/// its last `period / dt` steps (or the last `cycle_window_s / dt` steps when set); a
/// stimulation shorter than a period (here 1 s) is averaged whole, never the settle phase.
#[test]
fn cycle_mean_is_the_mean_of_the_recorded_drift_over_the_last_window() {
    for (window, stimulation_s) in [(None, 7.0), (Some(1.0), 7.0), (Some(3.5), 7.0), (None, 1.0)] {
        let lab = lab_with(|c| {
            c.trial.readout = Readout::CycleMean;
            c.trial.cycle_window_s = window;
            c.trial.duration_s = c.trial.settle_s + stimulation_s;
        });
        let config = lab.config();
        let dt = config.estimator.dt_s;
        let w = window
            .unwrap_or(config.world.experimenter.stroke.period_s)
            .min(stimulation_s);
        let n = (w / dt).round() as usize;
        for seed in 1..=2 {
            let outcome = recorded(&lab, &condition(15.0, seed));
            let drift: Vec<f64> = outcome.record.as_ref().unwrap().drift_cm().collect();
            assert_eq!(drift.len(), (config.trial.duration_s / dt).round() as usize);
            let want = mean(&drift[drift.len() - n..]);
            assert_eq!(outcome.row.readout, Readout::CycleMean);
            assert!(
                (outcome.row.drift_cm - want).abs() < 1e-12,
                "window {w} s, seed {seed}: read {} cm, mean of the last {n} steps {want} cm",
                outcome.row.drift_cm
            );
            // Not the instant value: the drift varies within a stroke cycle.
            assert!((outcome.row.drift_cm - drift[drift.len() - 1]).abs() > 1e-3);
        }
    }
}

/// `localisation`: mean of the post-stimulation localisations − mean of the pre ones, at
/// the times the protocol puts them (SPEC.md §4): the pre phase starts after the settle
/// phase, the stimulation after the pre phase, the post phase `delay_s` after the
/// stimulation's end, each phase `count` localisations `spacing_s` apart.
#[test]
fn localisation_is_the_mean_post_minus_the_mean_pre_at_the_protocols_times() {
    let lab = lab_with(short_localisation);
    let trial = &lab.config().trial;
    let l = &trial.localisation;
    let dt = lab.config().estimator.dt_s;
    let stimulation_s = trial.duration_s - trial.settle_s;
    let phase_s = f64::from(l.count) * l.spacing_s;
    let stop_s = trial.settle_s + phase_s + stimulation_s;
    let times = |t0: f64| -> Vec<f64> {
        (0..l.count)
            .map(|i| t0 + f64::from(i) * l.spacing_s)
            .collect()
    };
    let pre_t = times(trial.settle_s);
    let post_t = times(stop_s + l.delay_s);
    let world_s = stop_s + l.delay_s + phase_s;
    for seed in 1..=2 {
        let outcome = recorded(&lab, &condition(15.0, seed));
        let record = outcome.record.as_ref().unwrap();
        assert_eq!(record.len(), (world_s / dt).round() as usize);
        assert!((outcome.row.duration_s - world_s).abs() < 1e-9);
        assert!(post_t.last().unwrap() <= &record.world().last().unwrap().time_s);
        let pre: Vec<f64> = pre_t.iter().map(|&t| drift_at(&outcome, dt, t)).collect();
        let post: Vec<f64> = post_t.iter().map(|&t| drift_at(&outcome, dt, t)).collect();
        let want = mean(&post) - mean(&pre);
        assert_eq!(outcome.row.readout, Readout::Localisation);
        assert!(
            (outcome.row.drift_cm - want).abs() < 1e-12,
            "seed {seed}: read {} cm, from the record {want} cm (pre {pre:?}, post {post:?})",
            outcome.row.drift_cm
        );
    }
}

/// The localisation protocol stops the stroking at the end of the stimulation: a stroke
/// starts every `period_s` from the stimulation's start and none at or after its end, so
/// the world holds exactly #{k ≥ 0 : k·period < stimulation} strokes however long the
/// post phase lasts (7 s at 2 s: strokes at 0, 2, 4, 6 s, i.e. ⌈7/2⌉ = 4); each is seen and
/// felt once, and nothing is felt or seen once the last stroke's brush is back at rest.
#[test]
fn the_stroking_stops_at_the_end_of_the_stimulation() {
    let lab = lab_with(short_localisation);
    let config = lab.config();
    let trial = &config.trial;
    let period = config.world.experimenter.stroke.period_s;
    let stimulation_s = trial.duration_s - trial.settle_s;
    let start_s =
        trial.settle_s + f64::from(trial.localisation.count) * trial.localisation.spacing_s;
    let stop_s = start_s + stimulation_s;
    let strokes = (0..)
        .take_while(|&k| f64::from(k) * period < stimulation_s)
        .count() as u32;
    assert_eq!(strokes, 4);
    for seed in 1..=3 {
        let outcome = recorded(&lab, &condition(15.0, seed));
        assert_eq!(outcome.row.visual_onsets, strokes, "seed {seed}");
        assert_eq!(outcome.row.tactile_onsets, strokes, "seed {seed}");
        let stream = lab.stream(seed, Synchrony::Synchronous).unwrap();
        for e in stream.touch_log().events() {
            if e.edge == Edge::Onset {
                assert!(
                    e.time_s > start_s && e.time_s < stop_s,
                    "seed {seed}: {:?} onset at {} s, outside the stimulation ({start_s}, {stop_s})",
                    e.sense,
                    e.time_s
                );
            }
        }
        // One stroke period after the last stroke starts, the brushes are back at rest.
        let quiet_s = start_s + f64::from(strokes) * period;
        let record = outcome.record.as_ref().unwrap();
        for w in record.world().iter().filter(|w| w.time_s > quiet_s) {
            assert_eq!(w.touch, 0.0, "seed {seed}: touch at {} s", w.time_s);
        }
        assert!(
            stream
                .touch_log()
                .events()
                .iter()
                .filter(|e| e.sense == Sense::Tactile)
                .all(|e| e.time_s < quiet_s)
        );
    }
}

/// Under the localisation read-out the box is covered before and after the stimulation:
/// the estimator uses proprioception only there, so the visuo-tactile error unit is 0 (the
/// estimator zeroes the error units of switched-off terms), whatever the brush does; it is
/// not 0 during the stimulation.
#[test]
fn the_covered_phases_are_proprioception_only() {
    // 6.5 s of stimulation: the stroke that starts at 6 s is still on the skin when the
    // stroking stops and the box is covered.
    let lab = lab_with(|c| {
        short_localisation(c);
        c.trial.duration_s = c.trial.settle_s + 6.5;
    });
    let config = lab.config();
    let trial = &config.trial;
    let dt = config.estimator.dt_s;
    let start_s =
        trial.settle_s + f64::from(trial.localisation.count) * trial.localisation.spacing_s;
    let stop_s = start_s + (trial.duration_s - trial.settle_s);
    let outcome = recorded(&lab, &condition(15.0, 1));
    let record = outcome.record.as_ref().unwrap();
    let e_vt = record.trace().e_vt();
    let mut felt_while_covered = 0;
    let mut max_stimulation = 0.0_f64;
    for (k, w) in record.world().iter().enumerate() {
        let e = e_vt.row(k).unwrap();
        // A step at time t integrates over (t − dt, t]: the stimulation's steps are those
        // with start < t ≤ stop.
        let covered = w.time_s < start_s + 0.5 * dt || w.time_s > stop_s + 0.5 * dt;
        if covered {
            assert!(
                e.iter().all(|&v| v == 0.0),
                "step {k} at {} s (covered): e_vt = {e:?}",
                w.time_s
            );
            if w.touch > 0.0 {
                felt_while_covered += 1;
            }
        } else {
            max_stimulation = e.iter().fold(max_stimulation, |m, &v| m.max(v.abs()));
        }
    }
    assert!(
        max_stimulation > 1e-3,
        "e_vt during the stimulation: {max_stimulation}"
    );
    // The last stroke is still felt after the stop: the covered phase is what keeps it out
    // of the estimate.
    assert!(felt_while_covered > 0);
}

#[test]
fn bad_readout_keys_are_rejected_naming_the_key() {
    let cases: [(&str, &str); 10] = [
        ("[trial]\ncycle_window_s = 0.0\n", "trial.cycle_window_s"),
        ("[trial]\ncycle_window_s = -1.0\n", "trial.cycle_window_s"),
        ("[trial]\ncycle_window_s = nan\n", "trial.cycle_window_s"),
        // Longer than the 7 s stimulation of the default trial.
        ("[trial]\ncycle_window_s = 7.5\n", "trial.cycle_window_s"),
        (
            "[trial.localisation]\ncount = 0\n",
            "trial.localisation.count",
        ),
        (
            "[trial.localisation]\nspacing_s = 0.0\n",
            "trial.localisation.spacing_s",
        ),
        (
            "[trial.localisation]\nspacing_s = inf\n",
            "trial.localisation.spacing_s",
        ),
        (
            "[trial.localisation]\ndelay_s = -0.5\n",
            "trial.localisation.delay_s",
        ),
        (
            "[trial.localisation]\ndelay_s = nan\n",
            "trial.localisation.delay_s",
        ),
        (
            "[trial]\nreadout = \"localisation\"\n[trial.localisation]\ncount = 1000\nspacing_s = 600.0\n",
            "trial.localisation",
        ),
    ];
    for (text, key) in cases {
        match ExperimentConfig::from_toml_str(text, "calibrated", "f.toml") {
            Err(ExperimentError::Config { key: k, .. }) => {
                assert!(k.ends_with(key), "{text:?}: key {k:?}, want {key:?}");
            }
            other => panic!("{text:?}: expected a configuration error, got {other:?}"),
        }
    }
    // An unknown read-out and an unknown localisation key: rejected at the schema.
    for text in [
        "[trial]\nreadout = \"mean\"\n",
        "[trial.localisation]\nnumber = 3\n",
    ] {
        let e = ExperimentConfig::from_toml_str(text, "calibrated", "f.toml").unwrap_err();
        assert!(matches!(e, ExperimentError::Config { .. }), "{text:?}: {e}");
    }
    // The three names parse.
    for (name, r) in [
        ("end", Readout::End),
        ("cycle_mean", Readout::CycleMean),
        ("localisation", Readout::Localisation),
    ] {
        let text = format!("[trial]\nreadout = \"{name}\"\n");
        let config = ExperimentConfig::from_toml_str(&text, "calibrated", "f.toml").unwrap();
        assert_eq!(config.trial.readout, r);
    }
}

// ---- Measured facts of the paper's model ---------------------------------------------
//
// Not SPEC invariants: what the current estimator does (preset `calibrated`, likelihood
// reading, 15 cm, synchronous), pinned so that a change of the model that alters them is
// seen. Each tolerance comes from the measurement quoted beside it (dev build of
// 2026-12-15, the seeds the test uses).

/// The cycle-mean drift saturates within the default 7 s of stimulation: its mean over 8
/// seeds after 60 s of stimulation is within 10 % of that after 7 s.
///
/// Measured (8 seeds, cycle mean over the last 2 s, cm): after 7 s 0.738 (seeds
/// 0.68–0.78), 15 s 0.751, 30 s 0.762, 60 s 0.704 (0.61–0.80), 120 s 0.765. Seed by seed
/// the last cycle's mean scatters by ±10 % (SD ≈ 0.04 cm: stroke timing and noise differ
/// from cycle to cycle), so the fact is stated on the 8-seed mean, whose difference has an
/// SE of ≈ 0.02 cm (≈ 3 %): 10 % is ≈ 3.5 SE, and the measured −4.6 % is inside it.
#[test]
fn measured_fact_the_drift_saturates_within_seven_seconds() {
    let seeds = 8;
    let cycle_mean = |stimulation_s: f64| {
        let lab = lab_with(|c| {
            c.trial.readout = Readout::CycleMean;
            c.trial.duration_s = c.trial.settle_s + stimulation_s;
        });
        let drifts: Vec<f64> = (1..=seeds)
            .map(|seed| {
                lab.run_trial(&condition(15.0, seed), &TrialOptions::default())
                    .unwrap()
                    .row
                    .drift_cm
            })
            .collect();
        eprintln!("cycle mean after {stimulation_s} s of stimulation: {drifts:.4?}");
        mean(&drifts)
    };
    let short = cycle_mean(7.0);
    let long = cycle_mean(60.0);
    eprintln!(
        "8-seed means: 7 s {short:.4} cm, 60 s {long:.4} cm, ratio {:.4}",
        long / short
    );
    assert!(short > 0.5, "{short} cm");
    assert!(
        (long / short - 1.0).abs() < 0.1,
        "7 s {short} cm, 60 s {long} cm"
    );
}

/// Once the stroking stops (box covered: proprioception only) the drift of the paper's
/// model is gone within about 2 s, then rebounds a little and dies out in a damped
/// oscillation (the belief–prior pair of SPEC.md §1 is underdamped with the paper's σ and
/// λ: the settle phase rings the same way, period ≈ 4 s).
///
/// Measured with the default protocol (10 + 10 localisations 2 s apart, 2 s delay), seeds
/// 1–10: the cycle mean of the stimulation's last cycle 0.68–0.85 cm (mean 0.770); the
/// drift at the stop 1.17–1.47 cm, 1 s later 0.29–0.45 cm, 2 s later −0.062…0.084 cm
/// (10-seed mean 0.0066 cm, 0.9 % of the cycle mean). It first falls below 10 % of the
/// cycle mean 1.40–1.65 s after the stop in 9 seeds; seed 6 dips to 11–15 % at 1.7 s and
/// only goes below 10 % at 4.35 s, so per seed the test uses 15 % (first reached at
/// 1.30–1.70 s; bound [1, 2.5) s). The rebound (largest |drift| from 0.5 s after that)
/// is 17–38 % (bounds 5–50 %); the localisation read-out 0.031–0.129 cm, i.e. 4–17 %
/// (bound 20 %); part of it is the pre phase, which still sees the settle phase's ringing
/// (its first localisation, at 5 s, reads −0.55…−0.67 cm).
#[test]
fn measured_fact_the_drift_decays_within_two_seconds_of_the_last_stroke() {
    let lab = lab_with(|c| c.trial.readout = Readout::Localisation);
    let config = lab.config();
    let trial = &config.trial;
    assert_eq!(trial.localisation, LocalisationConfig::default());
    let dt = config.estimator.dt_s;
    let period = config.world.experimenter.stroke.period_s;
    let start_s =
        trial.settle_s + f64::from(trial.localisation.count) * trial.localisation.spacing_s;
    let stop_s = start_s + (trial.duration_s - trial.settle_s);
    let mut failures = Vec::new();
    let (mut cycle_means, mut at_2s) = (Vec::new(), Vec::new());
    for seed in 1..=10 {
        let outcome = recorded(&lab, &condition(15.0, seed));
        let world = outcome.record.as_ref().unwrap().world();
        let last_cycle: Vec<f64> = world
            .iter()
            .filter(|w| w.time_s > stop_s - period + 0.5 * dt && w.time_s < stop_s + 0.5 * dt)
            .map(|w| w.drift_cm)
            .collect();
        assert_eq!(last_cycle.len(), (period / dt).round() as usize);
        let cycle_mean = mean(&last_cycle);
        let at = |d: f64| drift_at(&outcome, dt, stop_s + d);
        // The first step after the stop whose drift is below 10 % (and 15 %) of the cycle
        // mean.
        let fallen = |fraction: f64| {
            world
                .iter()
                .find(|w| w.time_s > stop_s + 0.5 * dt && w.drift_cm.abs() < fraction * cycle_mean)
                .map_or(f64::INFINITY, |w| w.time_s - stop_s)
        };
        let (fallen_s, fallen_15_s) = (fallen(0.1), fallen(0.15));
        let rebound = world
            .iter()
            .filter(|w| w.time_s >= stop_s + fallen_s + 0.5)
            .fold(0.0_f64, |m, w| m.max(w.drift_cm.abs()));
        let read = outcome.row.drift_cm;
        eprintln!(
            "seed {seed}: cycle mean {cycle_mean:.4} cm; drift at the stop {:.4}, +1 s {:.4}, +2 s {:.4}; below 10 % after {fallen_s:.2} s, 15 % after {fallen_15_s:.2} s; largest |drift| from 0.5 s later {rebound:.4} ({:.0} %); read-out {read:.4} cm ({:.0} %)",
            at(0.0),
            at(1.0),
            at(2.0),
            100.0 * rebound / cycle_mean,
            100.0 * read / cycle_mean,
        );
        cycle_means.push(cycle_mean);
        at_2s.push(at(2.0));
        let ok = cycle_mean > 0.5
            && (1.0..2.5).contains(&fallen_15_s)
            && rebound > 0.05 * cycle_mean
            && rebound < 0.5 * cycle_mean
            && read.abs() < 0.2 * cycle_mean;
        if !ok {
            failures.push(seed);
        }
    }
    assert!(
        failures.is_empty(),
        "seeds {failures:?} (see the lines above)"
    );
    let (c, d) = (mean(&cycle_means), mean(&at_2s));
    eprintln!("10-seed means: cycle mean {c:.4} cm, drift 2 s after the stop {d:.4} cm");
    assert!(d.abs() < 0.05 * c, "{d} cm against {c} cm");
}

/// The MCAP log of a trial carries its read-out: the `rhi.trial` metadata names it, and
/// its configuration record holds the whole protocol (read back with the project's
/// reader).
#[test]
fn the_trial_log_carries_the_readout() {
    let lab = lab_with(short_localisation);
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("readouts-{}.mcap", std::process::id()));
    let options = TrialOptions {
        mcap: Some(path.clone()),
        ..Default::default()
    };
    let outcome = lab.run_trial(&condition(15.0, 1), &options).unwrap();
    assert_eq!(outcome.log.as_deref(), Some(path.as_path()));
    let contents = rhi::view::log::read(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(contents.is_complete());
    let trial = contents
        .metadata
        .iter()
        .find(|m| m.name == "rhi.trial")
        .expect("rhi.trial metadata");
    assert_eq!(trial.entries["readout"], "localisation");
    let config: serde_json::Value = serde_json::from_str(&trial.entries["config"]).unwrap();
    assert_eq!(config["trial"]["readout"], "localisation");
    assert_eq!(config["trial"]["localisation"]["count"], 3);
    assert_eq!(config["trial"]["localisation"]["spacing_s"], 1.0);
    assert_eq!(config["trial"]["localisation"]["delay_s"], 2.0);
}

/// The near-distance block of `rhi replicate` is the robot of the
/// comparison at 5, 10 and 15 cm: at 10 and 15 cm its numbers are those of the sweep's
/// synchronous, every-modality trials, for every read-out.
#[test]
fn the_near_distances_are_the_replications_trials() {
    for readout in [Readout::End, Readout::CycleMean, Readout::Localisation] {
        let lab = lab_with(|c| {
            c.trial.readout = readout;
            c.trial.localisation = LocalisationConfig {
                count: 2,
                spacing_s: 1.0,
                delay_s: 2.0,
            };
            c.grid.seeds = 2;
            c.grid.distances_cm = vec![10.0, 15.0];
        });
        let near =
            rhi::experiment::near_distances(&lab, &rhi::experiment::Cancel::never()).unwrap();
        let distances: Vec<f64> = near.iter().map(|r| r.distance_cm).collect();
        assert_eq!(distances, rhi::experiment::NEAR_DISTANCES_CM);
        let replication = rhi::experiment::replicate(&lab, &|| {}).unwrap();
        for row in &replication.comparison {
            assert_eq!(row.readout, readout);
            let n = near.iter().find(|n| n.distance_cm == row.distance_cm);
            if let (Some(n), Some(m)) = (n, row.robot_mean_cm) {
                assert_eq!((n.readout, n.n), (readout, 2));
                assert_eq!(n.drift_mean_cm, m, "{readout:?} at {} cm", n.distance_cm);
                assert_eq!(Some(n.drift_sd_cm), row.robot_sd_cm);
            }
        }
        assert!(replication.summaries.iter().all(|s| s.readout == readout));
    }
}

/// `--readout` on the command line sets `trial.readout`; the row, the printed text and
/// `--print-config` say so.
#[test]
fn the_command_line_takes_the_readout() {
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_rhi"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let printed = run(&["sweep", "--print-config", "--readout", "cycle-mean"]);
    assert!(printed.contains("readout = \"cycle_mean\""), "{printed}");
    assert!(printed.contains("[trial.localisation]\ncount = 10\nspacing_s = 2.0\ndelay_s = 2.0"));
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("readouts-cli-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    let json = run(&["trial", "--readout", "localisation", "--json", "--out", out]);
    let row: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(row["readout"], "localisation");
    let text = run(&["trial", "--readout", "cycle-mean", "--out", out]);
    assert!(text.contains("read-out: cycle_mean"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_rhi"))
        .args(["trial", "--readout", "mean"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}

/// The localisation read-out has a baseline that is not illusion: with proprioception
/// only (no visuo-tactile term at all) it reads about +0.07 cm, because the pre-stimulation
/// localisations start at the end of the 5 s settle phase while the belief still rings
/// from its 0.2 rad start (SPEC.md §5.1 asks for < 0.01 rad per joint, which is still
/// centimetres at the hand), so their mean sits below zero.
///
/// Measured (default protocol, 15 cm, proprioception only, seeds 1–10): the first pre
/// localisation (5 s) −0.55…−0.77 cm; the pre mean −0.048…−0.100 cm (of its last five
/// only −0.033…0.041); the post mean −0.035…0.031 cm (10-seed mean −0.011); the read-out
/// 0.019–0.117 cm, 10-seed mean 0.067 (SD 0.028, SE 0.009). Bounds: first pre < −0.3 cm
/// every seed; 10-seed mean read-out in (0.03, 0.12), ±4 SE; |10-seed mean post| < 0.03.
#[test]
fn measured_fact_the_localisation_baseline_is_the_settle_phases_ringing() {
    let lab = lab_with(|c| c.trial.readout = Readout::Localisation);
    let trial = &lab.config().trial;
    let l = &trial.localisation;
    let dt = lab.config().estimator.dt_s;
    let stop_s =
        trial.settle_s + f64::from(l.count) * l.spacing_s + (trial.duration_s - trial.settle_s);
    let times = |t0: f64| -> Vec<f64> {
        (0..l.count)
            .map(|i| t0 + f64::from(i) * l.spacing_s)
            .collect()
    };
    let (pre_t, post_t) = (times(trial.settle_s), times(stop_s + l.delay_s));
    let (mut reads, mut posts) = (Vec::new(), Vec::new());
    for seed in 1..=10 {
        let c = Condition {
            modality: Modality::Proprioception,
            ..condition(15.0, seed)
        };
        let o = recorded(&lab, &c);
        let pre: Vec<f64> = pre_t.iter().map(|&t| drift_at(&o, dt, t)).collect();
        let post: Vec<f64> = post_t.iter().map(|&t| drift_at(&o, dt, t)).collect();
        eprintln!(
            "seed {seed}: read-out {:.4} cm, pre mean {:.4}, post mean {:.4}, first pre {:.4}",
            o.row.drift_cm,
            mean(&pre),
            mean(&post),
            pre[0]
        );
        assert!(
            pre[0] < -0.3,
            "seed {seed}: first pre localisation {} cm",
            pre[0]
        );
        reads.push(o.row.drift_cm);
        posts.push(mean(&post));
    }
    let (r, p) = (mean(&reads), mean(&posts));
    eprintln!("10-seed means: read-out {r:.4} cm, post {p:.4} cm");
    assert!(r > 0.03 && r < 0.12, "{r} cm");
    assert!(p.abs() < 0.03, "{p} cm");
}
