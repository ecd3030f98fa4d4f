//! Evidence accumulation over strokes: the accumulator's posterior against a brute-force
//! integration over the raw per-stroke cues, monotone movement under repeated cues, and
//! the all-or-none drift of model selection against the graded drift of averaging.

use rhi_core::CoreError;
use rhi_core::bci::{
    Accumulator, BciConfig, CausalInference, Cues, DecisionRule, HandLayout, SpaceParams, Stimulus,
    TimeParams, TouchTimes, simulate_trial,
};

fn normal_pdf(x: f64, mean: f64, sd: f64) -> f64 {
    let z = (x - mean) / sd;
    (-0.5 * z * z).exp() / (sd * (2.0 * std::f64::consts::PI).sqrt())
}

fn grid(lo: f64, hi: f64, h: f64) -> Vec<f64> {
    let n = ((hi - lo) / h).ceil() as usize + 1;
    (0..n).map(|i| lo + i as f64 * h).collect()
}

fn layout(d: f64) -> HandLayout {
    HandLayout {
        real_hand_cm: 0.0,
        rubber_hand_cm: d,
    }
}

/// P(C = 1 | strokes) and E[s | strokes, C = 1] by integrating the generative model over
/// the sources, with the raw per-stroke cues (no sufficient statistics): C = 1 one
/// spatial source for all strokes and one event time per stroke; C = 2 two spatial
/// sources (a full 2-D grid) and two event times per stroke.
fn brute_force(config: &BciConfig, strokes: &[Cues]) -> (f64, f64) {
    let s = &config.space;
    let t = config.time.unwrap();
    let h_space = s.sigma_seen_cm.min(s.sigma_felt_cm) / 16.0;
    let span = 14.0 * s.prior_sd_cm;
    let gs = grid(s.prior_mean_cm - span, s.prior_mean_cm + span, h_space);
    let felt_factor = |src: f64| {
        strokes
            .iter()
            .map(|c| normal_pdf(c.felt_cm, src, s.sigma_felt_cm))
            .product::<f64>()
    };
    let seen_factor = |src: f64| {
        strokes
            .iter()
            .map(|c| normal_pdf(c.seen_cm, src, s.sigma_seen_cm))
            .product::<f64>()
    };
    let (mut space1, mut mean1) = (0.0, 0.0);
    for &x in &gs {
        let f = felt_factor(x)
            * seen_factor(x)
            * normal_pdf(x, s.prior_mean_cm, s.prior_sd_cm)
            * h_space;
        space1 += f;
        mean1 += x * f;
    }
    let felt: Vec<f64> = gs
        .iter()
        .map(|&x| felt_factor(x) * normal_pdf(x, s.prior_mean_cm, s.prior_sd_cm))
        .collect();
    let seen: Vec<f64> = gs
        .iter()
        .map(|&x| seen_factor(x) * normal_pdf(x, s.prior_mean_cm, s.prior_sd_cm))
        .collect();
    let mut space2 = 0.0;
    for &a in &felt {
        for &b in &seen {
            space2 += a * b * h_space * h_space;
        }
    }
    let h_time = t.sigma_seen_s.min(t.sigma_felt_s) / 16.0;
    let tspan = 14.0 * t.prior_sd_s;
    let gt = grid(t.prior_mean_s - tspan, t.prior_mean_s + tspan, h_time);
    let (mut time1, mut time2) = (1.0, 1.0);
    for c in strokes {
        let touch = c.touch.unwrap();
        let mut one = 0.0;
        let (mut seen_int, mut felt_int) = (0.0, 0.0);
        for &tau in &gt {
            let prior = normal_pdf(tau, t.prior_mean_s, t.prior_sd_s);
            let ps = normal_pdf(touch.seen_s, tau, t.sigma_seen_s);
            let pf = normal_pdf(touch.felt_s, tau, t.sigma_felt_s);
            one += ps * pf * prior * h_time;
            seen_int += ps * prior * h_time;
            felt_int += pf * prior * h_time;
        }
        time1 *= one;
        time2 *= seen_int * felt_int;
    }
    let (l1, l2) = (space1 * time1, space2 * time2);
    let pc = config.p_common;
    (l1 * pc / (l1 * pc + l2 * (1.0 - pc)), mean1 / space1)
}

fn small_config() -> BciConfig {
    // Narrow prior so that the 2-D spatial grid stays small.
    BciConfig {
        space: SpaceParams {
            sigma_felt_cm: 6.0,
            sigma_seen_cm: 1.5,
            prior_mean_cm: 2.0,
            prior_sd_cm: 10.0,
        },
        time: Some(TimeParams {
            sigma_seen_s: 0.1,
            sigma_felt_s: 0.15,
            prior_mean_s: 0.0,
            prior_sd_s: 0.6,
        }),
        p_common: 0.4,
    }
}

#[test]
fn accumulated_posterior_matches_brute_force_over_raw_strokes() {
    let config = small_config();
    let model = CausalInference::new(config).unwrap();
    let strokes = [
        (1.0, 9.0, 0.0, 0.04),
        (-3.0, 10.5, 0.1, 0.12),
        (5.0, 8.0, -0.2, 0.3),
        (2.0, 9.7, 0.05, 0.0),
    ]
    .map(|(felt, seen, ts, tf)| Cues {
        felt_cm: felt,
        seen_cm: seen,
        touch: Some(TouchTimes {
            seen_s: ts,
            felt_s: tf,
        }),
    });
    let mut acc = Accumulator::new(model.clone(), DecisionRule::Averaging, layout(9.0), 1).unwrap();
    assert_eq!(acc.posterior_common(), config.p_common);
    for k in 1..=strokes.len() {
        let r = acc.push(&strokes[k - 1]).unwrap();
        let (p, fused) = brute_force(&config, &strokes[..k]);
        assert_eq!(r.stroke, k);
        assert!(
            (r.estimates.p_common_posterior - p).abs() < 1e-6,
            "k = {k}: {} vs brute force {p}",
            r.estimates.p_common_posterior
        );
        assert!(
            (r.estimates.fused - fused).abs() < 1e-6,
            "k = {k}: fused {} vs {fused}",
            r.estimates.fused
        );
        if k == 1 {
            // One stroke is the one-observation closed form.
            let e = model.estimates(&strokes[0]).unwrap();
            assert!((e.p_common_posterior - r.estimates.p_common_posterior).abs() < 1e-15);
            assert!((e.fused - r.estimates.fused).abs() < 1e-12);
        }
    }
}

fn push_same(config: BciConfig, d: f64, delta_s: f64, n: usize) -> Vec<f64> {
    let model = CausalInference::new(config).unwrap();
    let mut acc = Accumulator::new(model, DecisionRule::Selection, layout(d), 0).unwrap();
    let c = Cues {
        felt_cm: 0.0,
        seen_cm: d,
        touch: Some(TouchTimes {
            seen_s: 0.0,
            felt_s: delta_s,
        }),
    };
    (0..n)
        .map(|_| acc.push(&c).unwrap().estimates.p_common_posterior)
        .collect()
}

#[test]
fn repeated_cues_move_the_posterior_monotonically() {
    let config = BciConfig::default();
    // Toward 1: hands together or close, synchronous touch.
    for d in [0.0, 10.0, 20.0] {
        let p = push_same(config, d, 0.05, 40);
        assert!(
            p.windows(2).all(|w| w[1] > w[0] || w[1] == 1.0),
            "d = {d}: {p:?}"
        );
        assert!(p[39] > 0.999, "d = {d}: {}", p[39]);
    }
    // Toward 0: hands far apart, or asynchronous touch.
    for (d, delta) in [(40.0, 0.05), (50.0, 0.05), (10.0, 0.75), (40.0, 0.75)] {
        let p = push_same(config, d, delta, 40);
        assert!(
            p.windows(2).all(|w| w[1] < w[0] || w[1] == 0.0),
            "d = {d}, δ = {delta}: {p:?}"
        );
        assert!(p[39] < 1e-3, "d = {d}: {}", p[39]);
    }
}

/// Where the read-out sits between the separate (0) and the fused (1) estimate.
fn fraction_fused(r: &rhi_core::bci::StrokeReadout) -> f64 {
    (r.real_hand_cm - r.estimates.separate_real) / (r.estimates.fused - r.estimates.separate_real)
}

#[test]
fn selection_is_all_or_none_averaging_graded() {
    let model = CausalInference::new(BciConfig::default()).unwrap();
    let d = 27.0;
    let stimuli: Vec<Stimulus> = (0..12)
        .map(|j| Stimulus {
            real_hand_cm: 0.0,
            rubber_hand_cm: d,
            touch: Some(TouchTimes {
                seen_s: 0.0,
                felt_s: 0.01 * j as f64 % 0.1,
            }),
        })
        .collect();
    let mut intermediate_avg = 0usize;
    let mut both_modes = (0usize, 0usize);
    for seed in 0..200 {
        let sel = simulate_trial(&model, DecisionRule::Selection, &stimuli, seed).unwrap();
        let avg = simulate_trial(&model, DecisionRule::Averaging, &stimuli, seed).unwrap();
        let mat = simulate_trial(&model, DecisionRule::Matching, &stimuli, seed).unwrap();
        for ((s, a), m) in sel.iter().zip(&avg).zip(&mat) {
            // The same seed gives the same cues to every read-out.
            assert_eq!(s.estimates, a.estimates);
            assert_eq!(s.estimates, m.estimates);
            let p = s.estimates.p_common_posterior;
            let fs = fraction_fused(s);
            assert!(fs == 0.0 || fs == 1.0, "selection at P = {p}: {fs}");
            assert_eq!(fs == 1.0, p > 0.5);
            assert_eq!(s.drift_cm, s.expected_drift_cm);
            assert!((fraction_fused(a) - p).abs() < 1e-9);
            if p > 0.1 && p < 0.9 {
                intermediate_avg += 1;
            }
            let fm = fraction_fused(m);
            assert!(fm == 0.0 || fm == 1.0);
            assert!((m.expected_drift_cm - a.drift_cm).abs() < 1e-9);
        }
        // Per-trial drift after the last stroke: selection gives one of two values.
        let last = sel.last().unwrap();
        if last.estimates.p_common_posterior > 0.5 {
            both_modes.0 += 1;
            assert!((last.drift_cm - last.estimates.fused).abs() < 1e-12);
        } else {
            both_modes.1 += 1;
            assert!((last.drift_cm - last.estimates.separate_real).abs() < 1e-12);
        }
    }
    // Near the crossover distance both modes occur, and averaging is often graded.
    assert!(both_modes.0 > 20 && both_modes.1 > 20, "{both_modes:?}");
    assert!(intermediate_avg > 100, "{intermediate_avg}");
}

#[test]
fn drift_is_positive_toward_the_rubber_hand_on_either_side() {
    let model = CausalInference::new(BciConfig::default()).unwrap();
    let stimuli = |d: f64| -> Vec<Stimulus> {
        (0..6)
            .map(|_| Stimulus {
                real_hand_cm: 0.0,
                rubber_hand_cm: d,
                touch: Some(TouchTimes {
                    seen_s: 0.0,
                    felt_s: 0.05,
                }),
            })
            .collect()
    };
    let right = simulate_trial(&model, DecisionRule::Averaging, &stimuli(15.0), 5).unwrap();
    assert!(right.iter().all(|r| r.drift_cm > 0.0));
    // Mirrored world with mirrored noise: the prior is centred on the real hand, so the
    // mirror image has the same drift. The noise draws are the same, their sign is not,
    // so compare with the cues mirrored by hand.
    let mut acc =
        Accumulator::new(model.clone(), DecisionRule::Averaging, layout(-15.0), 5).unwrap();
    let mut noise = {
        use rand::SeedableRng;
        rand_chacha::ChaCha8Rng::seed_from_u64(5)
    };
    for (j, stim) in stimuli(15.0).iter().enumerate() {
        let c = model.sample_cues(stim, &mut noise).unwrap();
        let mirrored = Cues {
            felt_cm: -c.felt_cm,
            seen_cm: -c.seen_cm,
            touch: c.touch,
        };
        let r = acc.push(&mirrored).unwrap();
        assert!(
            (r.drift_cm - right[j].drift_cm).abs() < 1e-12,
            "{} vs {}",
            r.drift_cm,
            right[j].drift_cm
        );
    }
}

#[test]
fn trials_are_deterministic_and_validated() {
    let model = CausalInference::new(BciConfig::default()).unwrap();
    let stim = Stimulus {
        real_hand_cm: 0.0,
        rubber_hand_cm: 20.0,
        touch: Some(TouchTimes {
            seen_s: 0.0,
            felt_s: 0.03,
        }),
    };
    let a = simulate_trial(&model, DecisionRule::Matching, &[stim; 8], 42).unwrap();
    let b = simulate_trial(&model, DecisionRule::Matching, &[stim; 8], 42).unwrap();
    let c = simulate_trial(&model, DecisionRule::Matching, &[stim; 8], 43).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(
        simulate_trial(&model, DecisionRule::Matching, &[], 1)
            .unwrap()
            .is_empty()
    );
    let moved = Stimulus {
        rubber_hand_cm: 25.0,
        ..stim
    };
    assert!(matches!(
        simulate_trial(&model, DecisionRule::Selection, &[stim, moved], 1),
        Err(CoreError::Inconsistent { .. })
    ));
    let mut acc = Accumulator::new(model, DecisionRule::Selection, layout(20.0), 0).unwrap();
    let bad = Cues {
        felt_cm: f64::NAN,
        seen_cm: 20.0,
        touch: None,
    };
    assert!(matches!(
        acc.push(&bad),
        Err(CoreError::NonFinite { index: 0, .. })
    ));
    assert_eq!(acc.strokes(), 0, "a rejected stroke leaves the state alone");
}

/// The read-out from a trial's sufficient statistics equals the accumulator's after
/// pushing the raw cues, for every rule, at several spatial parameters and distances.
#[test]
fn drift_from_evidence_equals_the_accumulator() {
    use rhi_core::bci::TrialEvidence;
    let felt_z = [0.3, -1.2, 0.8, 0.05];
    let seen_z = [-0.4, 0.9, 0.2, -1.1];
    let onsets = [(0.02, 0.07), (0.0, 0.09), (0.05, 0.03), (0.01, 0.11)];
    for (sigma_felt, sigma_seen, p_common, d) in [
        (15.0, 1.0, 0.5, 15.0),
        (5.0, 2.0, 0.8, 25.0),
        (30.0, 0.5, 0.2, 40.0),
    ] {
        let model = CausalInference::new(BciConfig {
            space: SpaceParams {
                sigma_felt_cm: sigma_felt,
                sigma_seen_cm: sigma_seen,
                ..SpaceParams::default()
            },
            time: Some(TimeParams::default()),
            p_common,
        })
        .unwrap();
        let cues: Vec<Cues> = (0..4)
            .map(|j| Cues {
                felt_cm: sigma_felt * felt_z[j],
                seen_cm: d + sigma_seen * seen_z[j],
                touch: Some(TouchTimes {
                    seen_s: onsets[j].0,
                    felt_s: onsets[j].1,
                }),
            })
            .collect();
        let evidence = TrialEvidence {
            strokes: 4,
            felt_z_mean: felt_z.iter().sum::<f64>() / 4.0,
            seen_z_mean: seen_z.iter().sum::<f64>() / 4.0,
            time_log_ratio: cues
                .iter()
                .map(|c| model.time_log_ratio(&c.touch.unwrap()))
                .sum(),
            matching_u: 0.37,
        };
        for rule in [DecisionRule::Selection, DecisionRule::Averaging] {
            let mut acc = Accumulator::new(model.clone(), rule, layout(d), 1).unwrap();
            let last = cues.iter().map(|c| acc.push(c).unwrap()).last().unwrap();
            let got = model.drift_from_evidence(&layout(d), &evidence, rule);
            assert!(
                (got - last.drift_cm).abs() < 1e-9,
                "{rule:?}: {got} vs {}",
                last.drift_cm
            );
        }
        // Matching with u: fused iff u < P.
        let mut acc =
            Accumulator::new(model.clone(), DecisionRule::Averaging, layout(d), 1).unwrap();
        let last = cues.iter().map(|c| acc.push(c).unwrap()).last().unwrap();
        let e = last.estimates;
        let want = if 0.37 < e.p_common_posterior {
            e.fused
        } else {
            e.separate_real
        };
        let got = model.drift_from_evidence(&layout(d), &evidence, DecisionRule::Matching);
        assert!((got - want).abs() < 1e-9);
    }
}

/// The batch read-out equals the per-trial one bit for bit, for every rule, over trials
/// of mixed stroke counts (the per-count constants are recomputed when the count changes)
/// and trials without strokes.
#[test]
fn drifts_from_evidence_is_drift_from_evidence_bit_for_bit() {
    use rhi_core::bci::TrialEvidence;
    let model = CausalInference::new(BciConfig {
        space: SpaceParams {
            sigma_felt_cm: 6.0,
            sigma_seen_cm: 1.5,
            ..SpaceParams::default()
        },
        time: Some(TimeParams::default()),
        p_common: 0.63,
    })
    .unwrap();
    let evidence: Vec<TrialEvidence> = (0..60)
        .map(|j| {
            let x = f64::from(j);
            TrialEvidence {
                strokes: [3, 3, 4, 0, 6, 6, 6, 3][j as usize % 8],
                felt_z_mean: (0.7 * x).sin(),
                seen_z_mean: (1.3 * x).cos(),
                time_log_ratio: 0.4 * (0.11 * x).sin() - 0.1,
                matching_u: (x * 0.618).fract(),
            }
        })
        .collect();
    for d in [5.0, 15.0, 40.0] {
        for rule in DecisionRule::ALL {
            let batch = model.drifts_from_evidence(&layout(d), &evidence, rule);
            for (e, b) in evidence.iter().zip(&batch) {
                let one = model.drift_from_evidence(&layout(d), e, rule);
                assert_eq!(
                    one.to_bits(),
                    b.to_bits(),
                    "{rule:?} at {d} cm: {one} vs {b}"
                );
            }
        }
    }
}
