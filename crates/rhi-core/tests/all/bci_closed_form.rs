//! The closed forms of rhi_core::bci against independent truths: brute-force
//! integration of the generative model over grids of source positions and times, the
//! precision-weighted fusion formula written out by hand, and the limits of p_common.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rhi_core::CoreError;
use rhi_core::bci::{
    BciConfig, CausalInference, Cues, DecisionRule, Estimates, SpaceParams, TimeParams, TouchTimes,
};

fn normal_pdf(x: f64, mean: f64, sd: f64) -> f64 {
    let z = (x - mean) / sd;
    (-0.5 * z * z).exp() / (sd * (2.0 * std::f64::consts::PI).sqrt())
}

/// A uniform grid covering every Gaussian factor with centres `centres` and SDs `sds`
/// to 14 SDs of the widest, with a step of an eighth of the narrowest (the trapezoid
/// rule on a Gaussian then errs by far less than 1e-12).
fn grid(centres: &[f64], sds: &[f64]) -> (Vec<f64>, f64) {
    let wide = sds.iter().cloned().fold(0.0, f64::max);
    let narrow = sds.iter().cloned().fold(f64::INFINITY, f64::min);
    let lo = centres.iter().cloned().fold(f64::INFINITY, f64::min) - 14.0 * wide;
    let hi = centres.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + 14.0 * wide;
    let h = narrow / 8.0;
    let n = ((hi - lo) / h).ceil() as usize + 1;
    ((0..n).map(|i| lo + i as f64 * h).collect(), h)
}

/// One dimension by brute force: (p(x1,x2|C=1), p(x1,x2|C=2), E[s|x,C=1], E[s1|x,C=2],
/// E[s2|x,C=2]) by summing the joint density over grids of source values; C = 2 over a
/// full two-dimensional grid (s1, s2).
fn brute_force_dimension(
    x1: f64,
    x2: f64,
    s1: f64,
    s2: f64,
    mu: f64,
    sp: f64,
) -> (f64, f64, f64, f64, f64) {
    let (g, h) = grid(&[x1, x2, mu], &[s1, s2, sp]);
    let mut l1 = 0.0;
    let mut m1 = 0.0;
    for &s in &g {
        let f = normal_pdf(x1, s, s1) * normal_pdf(x2, s, s2) * normal_pdf(s, mu, sp);
        l1 += f * h;
        m1 += s * f * h;
    }
    let (ga, ha) = grid(&[x1, mu], &[s1, sp]);
    let (gb, hb) = grid(&[x2, mu], &[s2, sp]);
    let fb: Vec<f64> = gb
        .iter()
        .map(|&b| normal_pdf(x2, b, s2) * normal_pdf(b, mu, sp))
        .collect();
    let (mut l2, mut ma, mut mb) = (0.0, 0.0, 0.0);
    for &a in &ga {
        let fa = normal_pdf(x1, a, s1) * normal_pdf(a, mu, sp);
        for (&b, &fbv) in gb.iter().zip(&fb) {
            let f = fa * fbv * ha * hb;
            l2 += f;
            ma += a * f;
            mb += b * f;
        }
    }
    (l1, l2, m1 / l1, ma / l2, mb / l2)
}

fn space_only(sigma_felt: f64, sigma_seen: f64, mean: f64, sd: f64, p_common: f64) -> BciConfig {
    BciConfig {
        space: SpaceParams {
            sigma_felt_cm: sigma_felt,
            sigma_seen_cm: sigma_seen,
            prior_mean_cm: mean,
            prior_sd_cm: sd,
        },
        time: None,
        p_common,
    }
}

fn cues(felt: f64, seen: f64) -> Cues {
    Cues {
        felt_cm: felt,
        seen_cm: seen,
        touch: None,
    }
}

/// (σ₁, σ₂, μ_p, σ_p, p_common, x₁, x₂)
const CASES: [(f64, f64, f64, f64, f64, f64, f64); 8] = [
    (15.0, 1.0, 0.0, 30.0, 0.5, 0.0, 20.0),
    (15.0, 1.0, 0.0, 30.0, 0.5, 3.0, 35.0),
    (2.0, 10.0, 0.0, 20.0, 0.5, -15.0, 15.0),
    (2.0, 10.0, 0.0, 20.0, 0.3, -4.0, 1.0),
    (3.0, 1.0, 5.0, 10.0, 0.8, 1.0, 9.0),
    (1.0, 1.0, 0.0, 5.0, 0.5, 0.0, 0.0),
    (6.0, 2.0, -3.0, 25.0, 0.1, 12.0, 11.0),
    (4.0, 4.0, 0.0, 40.0, 0.9, -20.0, 2.0),
];

#[test]
fn posterior_and_estimates_match_brute_force_integration() {
    for &(s1, s2, mu, sp, pc, x1, x2) in &CASES {
        let model = CausalInference::new(space_only(s1, s2, mu, sp, pc)).unwrap();
        let (l1, l2, fused, sep1, sep2) = brute_force_dimension(x1, x2, s1, s2, mu, sp);
        let posterior_grid = l1 * pc / (l1 * pc + l2 * (1.0 - pc));
        let c = cues(x1, x2);
        let ll = model.log_likelihoods(&c).unwrap();
        let p = model.posterior_common(&c).unwrap();
        let e = model.estimates(&c).unwrap();
        let case = format!("case σ₁={s1} σ₂={s2} μ={mu} σp={sp} pc={pc} x=({x1},{x2})");
        assert!(
            (ll.common - l1.ln()).abs() < 1e-9,
            "{case}: ln L1 {} vs {}",
            ll.common,
            l1.ln()
        );
        assert!(
            (ll.separate - l2.ln()).abs() < 1e-9,
            "{case}: ln L2 {} vs {}",
            ll.separate,
            l2.ln()
        );
        assert!(
            (p - posterior_grid).abs() < 1e-6,
            "{case}: P {p} vs grid {posterior_grid}"
        );
        assert!((e.p_common_posterior - p).abs() == 0.0);
        assert!(
            (e.fused - fused).abs() < 1e-6,
            "{case}: fused {} vs {fused}",
            e.fused
        );
        assert!(
            (e.separate_real - sep1).abs() < 1e-6,
            "{case}: sep real {} vs {sep1}",
            e.separate_real
        );
        assert!(
            (e.separate_rubber - sep2).abs() < 1e-6,
            "{case}: sep rubber {} vs {sep2}",
            e.separate_rubber
        );
    }
}

#[test]
fn space_and_time_posterior_matches_brute_force_integration() {
    // Given C the dimensions are independent (the generative model), so the joint
    // integral over (s, τ) for C = 1 and over (s1, s2, τ1, τ2) for C = 2 is the product of
    // the per-dimension integrals, each done by brute force.
    let time = TimeParams {
        sigma_seen_s: 0.08,
        sigma_felt_s: 0.12,
        prior_mean_s: 0.1,
        prior_sd_s: 0.7,
    };
    for &(s1, s2, mu, sp, pc, x1, x2) in &CASES {
        for &(seen_s, felt_s) in &[(0.0, 0.05), (0.2, 0.9), (-0.3, -0.25)] {
            let mut config = space_only(s1, s2, mu, sp, pc);
            config.time = Some(time);
            let model = CausalInference::new(config).unwrap();
            let (ls1, ls2, ..) = brute_force_dimension(x1, x2, s1, s2, mu, sp);
            let (lt1, lt2, ..) = brute_force_dimension(
                felt_s,
                seen_s,
                time.sigma_felt_s,
                time.sigma_seen_s,
                time.prior_mean_s,
                time.prior_sd_s,
            );
            let (l1, l2) = (ls1 * lt1, ls2 * lt2);
            let expected = l1 * pc / (l1 * pc + l2 * (1.0 - pc));
            let c = Cues {
                felt_cm: x1,
                seen_cm: x2,
                touch: Some(TouchTimes { seen_s, felt_s }),
            };
            let p = model.posterior_common(&c).unwrap();
            assert!((p - expected).abs() < 1e-6, "P {p} vs grid {expected}");
            let ll = model.log_likelihoods(&c).unwrap();
            assert!((ll.common - l1.ln()).abs() < 1e-9);
            assert!((ll.separate - l2.ln()).abs() < 1e-9);
        }
    }
}

#[test]
fn p_common_to_zero_gives_the_separate_estimates() {
    for &(s1, s2, mu, sp, _, x1, x2) in &CASES {
        // Written out by hand: the posterior mean of each source from its own cue and
        // the prior.
        let sep_real = (x1 / (s1 * s1) + mu / (sp * sp)) / (1.0 / (s1 * s1) + 1.0 / (sp * sp));
        let sep_rubber = (x2 / (s2 * s2) + mu / (sp * sp)) / (1.0 / (s2 * s2) + 1.0 / (sp * sp));
        for pc in [0.0, 1e-14] {
            let model = CausalInference::new(space_only(s1, s2, mu, sp, pc)).unwrap();
            let c = cues(x1, x2);
            let p = model.posterior_common(&c).unwrap();
            assert!(p < 1e-10, "P = {p} at p_common = {pc}");
            if pc == 0.0 {
                assert_eq!(p, 0.0);
            }
            for readout in DecisionRule::ALL {
                let r = model.expected_readout(readout, &c).unwrap();
                let tol = 1e-9 * (1.0 + x1.abs() + x2.abs() + mu.abs());
                assert!(
                    (r.real_cm - sep_real).abs() < tol,
                    "{readout:?}: {} vs {sep_real}",
                    r.real_cm
                );
                assert!(
                    (r.rubber_cm - sep_rubber).abs() < tol,
                    "{readout:?}: {} vs {sep_rubber}",
                    r.rubber_cm
                );
            }
        }
    }
}

#[test]
fn p_common_to_one_gives_precision_weighted_fusion() {
    for &(s1, s2, mu, sp, _, x1, x2) in &CASES {
        let (v1, v2, vp) = (s1 * s1, s2 * s2, sp * sp);
        let fusion = (x1 / v1 + x2 / v2 + mu / vp) / (1.0 / v1 + 1.0 / v2 + 1.0 / vp);
        for pc in [1.0, 1.0 - 1e-14] {
            let model = CausalInference::new(space_only(s1, s2, mu, sp, pc)).unwrap();
            let c = cues(x1, x2);
            let p = model.posterior_common(&c).unwrap();
            assert!(p > 1.0 - 1e-10, "P = {p} at p_common = {pc}");
            if pc == 1.0 {
                assert_eq!(p, 1.0);
            }
            let tol = 1e-9 * (1.0 + x1.abs() + x2.abs() + mu.abs());
            assert!((model.estimates(&c).unwrap().fused - fusion).abs() < tol);
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            for readout in DecisionRule::ALL {
                let r = model.readout(readout, &c, &mut rng).unwrap();
                assert!(
                    (r.real_cm - fusion).abs() < tol,
                    "{readout:?}: {} vs {fusion}",
                    r.real_cm
                );
                assert!((r.rubber_cm - fusion).abs() < tol);
            }
        }
    }
}

#[test]
fn equal_cues_posterior_rises_with_p_common() {
    for &(s1, s2, mu, sp, ..) in &CASES {
        for x in [mu, mu + 7.0, mu - 30.0] {
            let mut previous = -1.0;
            for i in 0..=20 {
                let pc = i as f64 / 20.0;
                let model = CausalInference::new(space_only(s1, s2, mu, sp, pc)).unwrap();
                let p = model.posterior_common(&cues(x, x)).unwrap();
                assert!(p > previous, "P({pc}) = {p} not above {previous}");
                previous = p;
            }
            assert_eq!(previous, 1.0);
        }
    }
}

#[test]
fn readouts_follow_their_definitions() {
    let model = CausalInference::new(space_only(15.0, 1.0, 0.0, 30.0, 0.5)).unwrap();
    // Cues on either side of P = 0.5.
    for (x1, x2) in [(0.0, 10.0), (0.0, 35.0), (0.0, 26.0), (-5.0, 28.0)] {
        let c = cues(x1, x2);
        let e = model.estimates(&c).unwrap();
        let p = e.p_common_posterior;
        let sel = e.expected(DecisionRule::Selection);
        let want = if p > 0.5 { e.fused } else { e.separate_real };
        assert_eq!(sel.real_cm, want);
        let avg = e.expected(DecisionRule::Averaging);
        assert!((avg.real_cm - (p * e.fused + (1.0 - p) * e.separate_real)).abs() < 1e-12);
        assert!((avg.rubber_cm - (p * e.fused + (1.0 - p) * e.separate_rubber)).abs() < 1e-12);
        assert_eq!(e.expected(DecisionRule::Matching), avg);
        assert_eq!(
            e.matched(0.0).unwrap().real_cm,
            if p > 0.0 { e.fused } else { e.separate_real }
        );
        assert_eq!(e.matched(1.0).unwrap().real_cm, e.separate_real);
        // Matching's frequency of fusing is P: 20000 seeded draws, within 5 binomial SDs.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 20_000;
        let fused = (0..n)
            .filter(|_| {
                model
                    .readout(DecisionRule::Matching, &c, &mut rng)
                    .unwrap()
                    .real_cm
                    == e.fused
            })
            .count() as f64;
        let sd = (p * (1.0 - p) / n as f64).sqrt();
        assert!(
            (fused / n as f64 - p).abs() < 5.0 * sd + 1e-12,
            "freq {} vs P {p}",
            fused / n as f64
        );
    }
}

#[test]
fn selection_threshold_is_strict() {
    // "common cause taken when its posterior exceeds 0.5" (model selection; scikit-neuromsi's
    // `pc > 0.5`): at exactly 0.5 the separate estimate is reported.
    let at = |p: f64| Estimates {
        fused: 10.0,
        separate_real: 0.0,
        separate_rubber: 20.0,
        p_common_posterior: p,
    };
    assert_eq!(at(0.5).expected(DecisionRule::Selection).real_cm, 0.0);
    assert_eq!(at(0.5).expected(DecisionRule::Selection).rubber_cm, 20.0);
    assert_eq!(
        at(0.5 + 1e-12).expected(DecisionRule::Selection).real_cm,
        10.0
    );
    assert_eq!(at(0.5).matched(0.5).unwrap().real_cm, 0.0);
    assert_eq!(at(0.5).matched(0.4999).unwrap().real_cm, 10.0);
}

#[test]
fn defaults_have_the_documented_spatial_extent() {
    // SpaceParams' documentation: with the defaults, many synchronous strokes (0.05 s
    // asynchrony, noiseless cues) favour a common cause below d* ≈ 29 cm and reject it
    // above; asynchronous strokes (0.75 s) reject it even at 10 cm.
    let model = CausalInference::new(BciConfig::default()).unwrap();
    let posterior = |d: f64, delta: f64, k: usize| {
        let mut acc = rhi_core::bci::Accumulator::new(
            model.clone(),
            DecisionRule::Averaging,
            rhi_core::bci::HandLayout {
                real_hand_cm: 0.0,
                rubber_hand_cm: d,
            },
            0,
        )
        .unwrap();
        let c = Cues {
            felt_cm: 0.0,
            seen_cm: d,
            touch: Some(TouchTimes {
                seen_s: 0.0,
                felt_s: delta,
            }),
        };
        (0..k).for_each(|_| {
            acc.push(&c).unwrap();
        });
        acc.posterior_common()
    };
    assert!(posterior(25.0, 0.05, 40) > 0.9);
    assert!(posterior(33.0, 0.05, 40) < 0.1);
    assert!(posterior(10.0, 0.75, 3) < 0.01);
    let c_t = {
        let t = TimeParams::default();
        let m = CausalInference::new(BciConfig {
            space: SpaceParams {
                sigma_felt_cm: t.sigma_felt_s,
                sigma_seen_cm: t.sigma_seen_s,
                prior_mean_cm: t.prior_mean_s,
                prior_sd_cm: t.prior_sd_s,
            },
            time: None,
            p_common: 0.5,
        })
        .unwrap();
        m.log_likelihoods(&cues(0.05, 0.0)).unwrap().ratio()
    };
    let s = SpaceParams::default();
    let d_star = (2.0 * c_t * (s.sigma_felt_cm.powi(2) + s.sigma_seen_cm.powi(2))).sqrt();
    assert!((d_star - 29.0).abs() < 1.0, "d* = {d_star}");
}

#[test]
fn invalid_parameters_and_cues_are_rejected() {
    let bad_sd = [0.0, -1.0, f64::NAN, f64::INFINITY];
    for v in bad_sd {
        let mut c = BciConfig::default();
        c.space.sigma_felt_cm = v;
        match CausalInference::new(c) {
            Err(CoreError::InvalidParameter { name, .. }) => {
                assert_eq!(name, "space.sigma_felt_cm")
            }
            other => panic!("{v}: {other:?}"),
        }
        let mut c = BciConfig::default();
        if let Some(t) = c.time.as_mut() {
            t.prior_sd_s = v;
        }
        match CausalInference::new(c) {
            Err(CoreError::InvalidParameter { name, .. }) => assert_eq!(name, "time.prior_sd_s"),
            other => panic!("{v}: {other:?}"),
        }
    }
    for v in [-0.1, 1.5, f64::NAN] {
        let c = BciConfig {
            p_common: v,
            ..Default::default()
        };
        assert!(matches!(
            CausalInference::new(c),
            Err(CoreError::InvalidParameter {
                name: "p_common",
                ..
            })
        ));
    }
    let mut c = BciConfig::default();
    c.space.prior_mean_cm = f64::NAN;
    assert!(CausalInference::new(c).is_err());

    let model = CausalInference::new(BciConfig::default()).unwrap();
    match model.posterior_common(&cues(0.0, f64::NAN)) {
        Err(CoreError::NonFinite { index: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
    let c = Cues {
        felt_cm: 0.0,
        seen_cm: 1.0,
        touch: Some(TouchTimes {
            seen_s: 0.0,
            felt_s: f64::INFINITY,
        }),
    };
    assert!(matches!(
        model.estimates(&c),
        Err(CoreError::NonFinite { index: 3, .. })
    ));
    let spatial = CausalInference::new(space_only(15.0, 1.0, 0.0, 30.0, 0.5)).unwrap();
    let c = Cues {
        felt_cm: 0.0,
        seen_cm: 1.0,
        touch: Some(TouchTimes {
            seen_s: 0.0,
            felt_s: 0.0,
        }),
    };
    assert!(matches!(
        spatial.posterior_common(&c),
        Err(CoreError::Inconsistent { .. })
    ));
    let e = model.estimates(&cues(0.0, 1.0)).unwrap();
    assert!(e.matched(1.5).is_err());
    assert!(e.matched(f64::NAN).is_err());
}
