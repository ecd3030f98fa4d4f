//! The statistics of the model comparison against closed forms: Gauss–Hermite moments of
//! the normal, the summary likelihood's SD density integrating to 1 and its sufficiency,
//! AIC/BIC by hand, the interpolant on polynomials, Nelder–Mead on Rosenbrock.

use rhi_core::stats::likelihood::{mean_ln_likelihood, sd_ln_likelihood};
use rhi_core::stats::{
    Grid2, MinimiseOptions, NormalRule, ProductRule, SampleSummary, aic, akaike_weights, bic,
    ln_mean_exp, minimise, normal_ln_pdf, summary_ln_likelihood,
};

fn double_factorial(k: i64) -> f64 {
    (1..=k).rev().step_by(2).map(|v| v as f64).product()
}

#[test]
fn gauss_hermite_integrates_normal_moments_exactly() {
    for n in [1, 2, 3, 5, 7, 12, 20] {
        let rule = NormalRule::new(n).unwrap();
        assert_eq!(rule.len(), n);
        let total: f64 = rule.weights.iter().sum();
        assert!((total - 1.0).abs() < 1e-14, "n = {n}: weights sum {total}");
        // E[Z^p] = (p − 1)!! for even p, 0 for odd p, exact for p ≤ 2n − 1.
        for p in 0..(2 * n) {
            let got = rule.expect(0.0, 1.0, |z| z.powi(p as i32));
            let want = if p % 2 == 1 {
                0.0
            } else {
                double_factorial(p as i64 - 1)
            };
            // Relative to the size of the terms summed (an odd moment cancels them).
            let tol = 1e-9 * double_factorial(p as i64).max(1.0);
            assert!(
                (got - want).abs() < tol,
                "n = {n}, p = {p}: {got} vs {want}"
            );
        }
    }
    // E[exp(tX)] for X ~ N(m, s²) = exp(t m + t² s²/2): converges fast.
    let rule = NormalRule::new(12).unwrap();
    let (m, s, t) = (0.3, 0.8, 1.1);
    let got = rule.expect(m, s, |x| (t * x).exp());
    let want = (t * m + t * t * s * s / 2.0).exp();
    assert!((got / want - 1.0).abs() < 1e-10, "{got} vs {want}");
    // The 3-point rule in closed form: nodes 0, ±√3, weights 2/3, 1/6.
    let r3 = NormalRule::new(3).unwrap();
    assert!((r3.nodes[2] - 3f64.sqrt()).abs() < 1e-14);
    assert!((r3.weights[1] - 2.0 / 3.0).abs() < 1e-14);
    assert!(NormalRule::new(0).is_err());
    assert!(NormalRule::new(65).is_err());
}

#[test]
fn product_rule_gives_the_moments_of_a_diagonal_normal() {
    let rule = ProductRule::new(5, 2).unwrap();
    assert_eq!(rule.points.len(), 25);
    let (mean, sd) = ([1.0, -2.0], [0.5, 2.0]);
    let e = |f: &dyn Fn(&[f64]) -> f64| -> f64 {
        rule.scaled(&mean, &sd).map(|(x, w)| w * f(&x)).sum()
    };
    // E[X0 X1] = m0 m1 (independent), E[X1²] = s1² + m1², E[X0² X1²] = (s0²+m0²)(s1²+m1²).
    assert!((e(&|x| x[0] * x[1]) - (-2.0)).abs() < 1e-12);
    assert!((e(&|x| x[1] * x[1]) - 8.0).abs() < 1e-12);
    assert!((e(&|x| x[0] * x[0] * x[1] * x[1]) - 1.25 * 8.0).abs() < 1e-11);
}

#[test]
fn the_sd_term_is_a_density_of_the_sd() {
    // ∫₀^∞ exp(sd_ln_likelihood(s; S)) dS = 1 for any n ≥ 2 and s (the χ² density of
    // (n−1)S²/s² with its Jacobian): trapezoid on a fine grid.
    for (n, s) in [(2u32, 1.0), (5, 0.7), (18, 2.3), (20, 1.9)] {
        let h = 1e-4 * s;
        let mut total = 0.0;
        for i in 1..200_000 {
            let sd = i as f64 * h;
            let obs = SampleSummary { mean: 0.0, sd, n };
            total += sd_ln_likelihood(s, &obs).exp() * h;
        }
        assert!((total - 1.0).abs() < 1e-4, "n = {n}, s = {s}: {total}");
    }
    // n = 1: the SD carries no information.
    let one = SampleSummary {
        mean: 1.0,
        sd: f64::NAN,
        n: 1,
    };
    assert_eq!(sd_ln_likelihood(2.0, &one), 0.0);
}

#[test]
fn summary_likelihood_is_the_raw_likelihood_up_to_a_constant() {
    // For values y₁…yₙ, Σ ln N(yᵢ; m, s²) − summary_ln_likelihood(m, s; M, S) does not
    // depend on (m, s) (M and S are sufficient for a normal sample).
    let y = [1.2, -0.4, 2.5, 0.9, 3.1, -1.7, 0.2];
    let obs = SampleSummary::of(&y);
    let diff = |m: f64, s: f64| {
        let raw: f64 = y.iter().map(|v| normal_ln_pdf(*v, m, s)).sum();
        raw - summary_ln_likelihood(m, s, &obs)
    };
    let d0 = diff(0.0, 1.0);
    for (m, s) in [(1.0, 2.0), (-3.0, 0.5), (0.7, 1.7)] {
        assert!((diff(m, s) - d0).abs() < 1e-10, "m = {m}, s = {s}");
    }
    // The mean's term is ln N(M; m, s²/n) by hand.
    let (m, s) = (0.5, 1.5);
    let n = y.len() as f64;
    let se = s / n.sqrt();
    let hand = -0.5 * (2.0 * std::f64::consts::PI * se * se).ln()
        - (obs.mean - m).powi(2) / (2.0 * se * se);
    assert!((mean_ln_likelihood(m, s, &obs) - hand).abs() < 1e-12);
    assert_eq!(normal_ln_pdf(0.0, 0.0, 0.0), f64::NEG_INFINITY);
}

#[test]
fn information_criteria_by_hand() {
    // lnL = −12.5, k = 3, n = 109: AIC = 6 + 25 = 31; BIC = 3 ln 109 + 25.
    assert_eq!(aic(-12.5, 3), 31.0);
    assert!((bic(-12.5, 3, 109) - (3.0 * 109f64.ln() + 25.0)).abs() < 1e-12);
    let w = akaike_weights(&[10.0, 12.0, f64::INFINITY]);
    let e = (-1.0f64).exp();
    assert!((w[0] - 1.0 / (1.0 + e)).abs() < 1e-12);
    assert!((w[1] - e / (1.0 + e)).abs() < 1e-12);
    assert_eq!(w[2], 0.0);
    assert!((ln_mean_exp(&[1000.0, 1000.0]) - 1000.0).abs() < 1e-12);
    assert!((ln_mean_exp(&[0.0, 2f64.ln()]) - 1.5f64.ln()).abs() < 1e-12);
}

#[test]
fn interpolant_is_exact_for_quadratics_inside_and_linear_everywhere() {
    let xs: Vec<f64> = (0..7).map(|i| -1.0 + 0.5 * i as f64).collect();
    let ys: Vec<f64> = (0..6).map(|j| 2.0 + 0.3 * j as f64).collect();
    let grid = |f: &dyn Fn(f64, f64) -> f64| {
        let values = xs
            .iter()
            .flat_map(|x| ys.iter().map(move |y| (x, y)))
            .map(|(x, y)| f(*x, *y))
            .collect();
        Grid2::new((-1.0, 0.5, 7), (2.0, 0.3, 6), values).unwrap()
    };
    let quad = |x: f64, y: f64| 1.0 + 2.0 * x - y + 0.7 * x * x - 0.4 * x * y + 1.3 * y * y;
    let lin = |x: f64, y: f64| 0.5 - 3.0 * x + 2.0 * y;
    let gq = grid(&quad);
    let gl = grid(&lin);
    // Interior cells (one cell away from every edge): quadratics exactly.
    for (x, y) in [(-0.3, 2.45), (0.1, 2.8), (0.74, 2.61)] {
        assert!((gq.eval(x, y) - quad(x, y)).abs() < 1e-12, "({x}, {y})");
    }
    // Linear functions up to the edges; clamped outside.
    for (x, y) in [(-1.0, 2.0), (-0.9, 2.1), (1.95, 3.45), (2.0, 3.5)] {
        assert!((gl.eval(x, y) - lin(x, y)).abs() < 1e-12, "({x}, {y})");
    }
    assert!((gl.eval(5.0, 10.0) - lin(2.0, 3.5)).abs() < 1e-12);
    assert!(Grid2::new((0.0, 1.0, 1), (0.0, 1.0, 2), vec![0.0; 2]).is_err());
    assert!(Grid2::new((0.0, 1.0, 2), (0.0, 1.0, 2), vec![0.0; 3]).is_err());
}

#[test]
fn nelder_mead_finds_rosenbrocks_minimum() {
    let f = |p: &[f64]| (1.0 - p[0]).powi(2) + 100.0 * (p[1] - p[0] * p[0]).powi(2);
    let m = minimise(&f, &[-1.2, 1.0], &[0.5, 0.5], &MinimiseOptions::default()).unwrap();
    assert!(
        (m.x[0] - 1.0).abs() < 1e-3 && (m.x[1] - 1.0).abs() < 2e-3,
        "{:?}",
        m.x
    );
    assert!(m.value < 1e-6);
    assert!(minimise(&f, &[0.0, 0.0], &[1.0], &MinimiseOptions::default()).is_err());
}
