//! The rubber hand's latent at a stiff coupling (SPEC.md §1, "Stability of the Euler
//! step"): at the paper's b1 and a1 the visuo-tactile coupling of x̂, r̂ and e_vt is too
//! fast for one explicit Euler step of Δt = 0.05 s. The estimator's step is checked against
//! an independent truth, the ODE of SPEC.md §1 written out here and integrated with
//! classical Runge–Kutta (RK4) at Δt/200 over the same sensations (held over each Δt, as
//! the estimator holds them); the same ODE stepped by explicit Euler at Δt shows that the
//! scenes are stiff.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
// Index loops over joints and image coordinates read like the equations they check.
#![allow(clippy::needless_range_loop)]

use crate::fe_support;

use fe_support::{PlanarArmCamera, Q_TRUE};
use rhi_core::fe::{Estimator, EstimatorConfig, RubberHandConfig, Sensations, VisuoTactile};

/// Preset calibrated-localisation's gated-fusion fit (b1, a1), as
/// crates/rhi-experiment/data/presets.toml holds it: the stiffest coupling rhi ships.
const LOCALISATION_GATED_FUSION_B1: f64 = 0.004631;
const LOCALISATION_GATED_FUSION_A1: f64 = 95.822737;

const DT: f64 = 0.05;
/// Strokes every 2 s: touched for the first second, not for the second (8 s).
const STEPS: usize = 160;
const STEPS_PER_PHASE: usize = 20;

/// Step k's sensations: proprioception at the truth, a synchronous touch seen at `o_v`
/// during the first second of every two.
fn scene(k: usize, o_v: [f64; 2]) -> Sensations {
    let touched = (k / STEPS_PER_PHASE).is_multiple_of(2);
    Sensations {
        touch: if touched { 1.0 } else { 0.0 },
        seen_touch: Some(o_v),
        synchrony_s: Some(0.05),
        ..Sensations::proprioceptive(&Q_TRUE)
    }
}

/// The state of SPEC.md §1 with the rubber hand's latent (modality both, no own-arm
/// vision, no slow level): x̂, μ_x, e_x, e_p (3 each), e_vt (1 or 2), r̂, e_r, e_o (2 each).
#[derive(Debug, Clone)]
struct Ode {
    x: [f64; 3],
    mu: [f64; 3],
    ex: [f64; 3],
    ep: [f64; 3],
    evt: [f64; 2],
    r: [f64; 2],
    er: [f64; 2],
    eo: [f64; 2],
}

impl Ode {
    /// The estimator's start: x̂ = μ_x = `belief`, r̂ = μ_r = the first o_v, every error
    /// unit 0.
    fn start(belief: [f64; 3], o_v: [f64; 2]) -> Self {
        Self {
            x: belief,
            mu: belief,
            ex: [0.0; 3],
            ep: [0.0; 3],
            evt: [0.0; 2],
            r: o_v,
            er: [0.0; 2],
            eo: [0.0; 2],
        }
    }

    fn axpy(&self, h: f64, k: &Ode) -> Ode {
        let f3 = |a: [f64; 3], b: [f64; 3]| std::array::from_fn(|i| a[i] + h * b[i]);
        let f2 = |a: [f64; 2], b: [f64; 2]| std::array::from_fn(|i| a[i] + h * b[i]);
        Ode {
            x: f3(self.x, k.x),
            mu: f3(self.mu, k.mu),
            ex: f3(self.ex, k.ex),
            ep: f3(self.ep, k.ep),
            evt: f2(self.evt, k.evt),
            r: f2(self.r, k.r),
            er: f2(self.er, k.er),
            eo: f2(self.eo, k.eo),
        }
    }
}

/// The time derivative of SPEC.md §1's dynamics at `y` with sensations `s`; μ_r = `mu_r`.
fn rates(
    config: &EstimatorConfig,
    arm: &PlanarArmCamera,
    mu_r: [f64; 2],
    s: &Sensations,
    y: &Ode,
) -> Ode {
    let rc = config.rubber_hand.unwrap();
    let (gv, jac) = arm.project(&y.x);
    let o_v = s.seen_touch.unwrap();
    let delta = s.synchrony_s.unwrap();
    let d = [gv[0] - y.r[0], gv[1] - y.r[1]];
    let g_t = s.touch
        * config.a1
        * (-config.b1 * (d[0] * d[0] + d[1] * d[1])).exp()
        * config.a2
        * (-config.b2 * delta * delta).exp();
    let mut k = Ode {
        x: [0.0; 3],
        mu: [0.0; 3],
        ex: [0.0; 3],
        ep: [0.0; 3],
        evt: [0.0; 2],
        r: [0.0; 2],
        er: [0.0; 2],
        eo: [0.0; 2],
    };
    for j in 0..3 {
        let coupling = match config.visuo_tactile {
            // g_t'(x̂)·e_vt with g_t' = g_t·(−2·b1)·(g_v − r̂)ᵀ·g_v'.
            VisuoTactile::Likelihood => {
                -2.0 * config.b1 * g_t * (d[0] * jac[j] + d[1] * jac[3 + j]) * y.evt[0]
            }
            VisuoTactile::GatedFusion => jac[j] * y.evt[0] + jac[3 + j] * y.evt[1],
        };
        k.x[j] = -y.ex[j] + y.ep[j] + coupling;
        k.mu[j] = config.lambda * y.ex[j];
        k.ex[j] = y.x[j] - y.mu[j] - config.sigma_x[j] * y.ex[j];
        k.ep[j] = s.joints_rad[j] - y.x[j] - config.sigma_p[j] * y.ep[j];
    }
    for o in 0..2 {
        let coupling = match config.visuo_tactile {
            VisuoTactile::Likelihood => 2.0 * config.b1 * g_t * d[o] * y.evt[0],
            VisuoTactile::GatedFusion => -y.evt[o],
        };
        k.r[o] = -y.er[o] + y.eo[o] + coupling;
        k.er[o] = y.r[o] - mu_r[o] - rc.sigma_r * y.er[o];
        k.eo[o] = o_v[o] - y.r[o] - rc.sigma_o * y.eo[o];
    }
    match config.visuo_tactile {
        VisuoTactile::Likelihood => k.evt[0] = s.touch - g_t - config.sigma_vt[0] * y.evt[0],
        VisuoTactile::GatedFusion => {
            for o in 0..2 {
                k.evt[o] = g_t * (y.r[o] - gv[o]) - config.sigma_vt[o] * y.evt[o];
            }
        }
    }
    k
}

/// One interval Δt of the ODE with `s` held: RK4 in `substeps` steps, or (`substeps` = 0)
/// one explicit Euler step.
fn advance(
    config: &EstimatorConfig,
    arm: &PlanarArmCamera,
    mu_r: [f64; 2],
    s: &Sensations,
    y: &Ode,
    substeps: usize,
) -> Ode {
    let f = |y: &Ode| rates(config, arm, mu_r, s, y);
    if substeps == 0 {
        return y.axpy(DT, &f(y));
    }
    let h = DT / substeps as f64;
    let mut y = y.clone();
    for _ in 0..substeps {
        let k1 = f(&y);
        let k2 = f(&y.axpy(h / 2.0, &k1));
        let k3 = f(&y.axpy(h / 2.0, &k2));
        let k4 = f(&y.axpy(h, &k3));
        let sum = k1.axpy(2.0, &k2).axpy(2.0, &k3).axpy(1.0, &k4);
        y = y.axpy(h / 6.0, &sum);
    }
    y
}

/// r̂ and g_v(x̂) after each step: of the estimator, of RK4 at Δt/200, of explicit Euler.
struct Runs {
    estimator: Vec<([f64; 2], [f64; 2])>,
    truth: Vec<([f64; 2], [f64; 2])>,
    euler: Vec<([f64; 2], [f64; 2])>,
}

fn runs(config: &EstimatorConfig, o_v: [f64; 2]) -> Runs {
    let arm = PlanarArmCamera::default();
    let mut est = Estimator::new(config.clone(), arm.clone(), &Q_TRUE).unwrap();
    let (mut truth, mut euler) = (Ode::start(Q_TRUE, o_v), Ode::start(Q_TRUE, o_v));
    let mut out = Runs {
        estimator: Vec::new(),
        truth: Vec::new(),
        euler: Vec::new(),
    };
    for k in 0..STEPS {
        let s = scene(k, o_v);
        let state = est.step(&s).unwrap();
        out.estimator
            .push((state.rubber_hand().unwrap().estimate, *state.g_v()));
        truth = advance(config, &arm, o_v, &s, &truth, 200);
        out.truth.push((truth.r, arm.g_v(&truth.x)));
        euler = advance(config, &arm, o_v, &s, &euler, 0);
        out.euler.push((euler.r, arm.g_v(&euler.x)));
    }
    out
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The largest error of r̂ and of g_v(x̂) against the truth at the end of every phase
/// (touched or not), and at every step against the nearest truth within one step of it: a
/// capture of r̂ at a touch onset takes about 0.1 s, and a first-order step may shift its
/// instant by up to a step.
fn errors(run: &[([f64; 2], [f64; 2])], truth: &[([f64; 2], [f64; 2])]) -> (f64, f64) {
    let error = |(r, g): &([f64; 2], [f64; 2]), (rt, gt): &([f64; 2], [f64; 2])| {
        distance(*r, *rt).max(distance(*g, *gt))
    };
    let at_phase_ends = (STEPS_PER_PHASE - 1..run.len())
        .step_by(STEPS_PER_PHASE)
        .map(|k| error(&run[k], &truth[k]))
        .fold(0.0, f64::max);
    let within_a_step = (0..run.len())
        .map(|k| {
            (k.saturating_sub(1)..(k + 2).min(truth.len()))
                .map(|j| error(&run[k], &truth[j]))
                .fold(f64::MAX, f64::min)
        })
        .fold(0.0, f64::max);
    (at_phase_ends, within_a_step)
}

fn stiff_configs() -> Vec<(&'static str, EstimatorConfig)> {
    let rubber_hand = Some(RubberHandConfig::default());
    vec![
        (
            "paper, likelihood",
            EstimatorConfig {
                rubber_hand,
                ..EstimatorConfig::paper()
            },
        ),
        (
            // Preset calibrated-localisation's gated fit: a1 ≈ 96, a fast oscillation of
            // d and e_vt (√(a1·‖G‖) ≈ 10/s).
            "calibrated-localisation, gated fusion",
            EstimatorConfig {
                rubber_hand,
                visuo_tactile: VisuoTactile::GatedFusion,
                a1: LOCALISATION_GATED_FUSION_A1,
                b1: LOCALISATION_GATED_FUSION_B1,
                ..EstimatorConfig::paper()
            },
        ),
    ]
}

/// The estimator at Δt follows the RK4 truth where explicit Euler of the same equations at
/// the same Δt does not. Likelihood at the paper's b1 and a1: within 4e-3 normalised image
/// units (2.6 px) at every phase end, the Euler error of the paper's model itself at this
/// Δt (measured 0.6–3.3e-3; with an offset of 0.14 the touch does not capture r̂ and every
/// step is explicit), and within a third of r̂'s excursion of the truth a step away
/// (measured at most 22 %, at a capture). Gated fusion at a1 ≈ 96: the strokes pump r̂ and
/// g_v(x̂) apart (r̂ moves 0.09–0.45), and the first-order error of the explicit parts
/// grows with them: within a quarter of the excursion (measured 18–21 %). Explicit Euler:
/// at least 5 times further off wherever the touch captures r̂ (measured 10–80 times;
/// gated fusion diverges, errors of 10 and more).
#[test]
fn the_stiff_coupling_follows_the_ode() {
    let hand = PlanarArmCamera::default().g_v(&Q_TRUE);
    for (name, config) in stiff_configs() {
        for offset in [0.03, 0.06, 0.1, 0.14] {
            let o_v = [hand[0] + offset, hand[1] + 0.3 * offset];
            let run = runs(&config, o_v);
            let excursion = run
                .truth
                .iter()
                .map(|(r, _)| distance(*r, o_v))
                .fold(0.0, f64::max);
            let (at_ends, within) = errors(&run.estimator, &run.truth);
            let (_, euler_within) = errors(&run.euler, &run.truth);
            let what = format!(
                "{name}, offset {offset}: excursion {excursion:.4}, estimator {at_ends:.2e} at \
                 phase ends, {within:.2e} within a step; explicit Euler {euler_within:.2e}"
            );
            let tolerance = match config.visuo_tactile {
                VisuoTactile::Likelihood => 4e-3,
                VisuoTactile::GatedFusion => excursion / 4.0,
            };
            assert!(at_ends < tolerance, "{what}");
            assert!(within < excursion / 3.0, "{what}");
            if excursion > 0.02 {
                assert!(euler_within > 5.0 * within, "{what}");
            }
        }
    }
}

/// With the likelihood, the estimates approach each other under the touch and never cross
/// (the truth's gap along the offset stays positive; so does the estimator's), where
/// explicit Euler at Δt swings r̂ past the own hand.
#[test]
fn the_estimates_do_not_cross() {
    let hand = PlanarArmCamera::default().g_v(&Q_TRUE);
    let (_, config) = &stiff_configs()[0];
    for offset in [0.03, 0.06, 0.1] {
        let o_v = [hand[0] + offset, hand[1] + 0.3 * offset];
        let run = runs(config, o_v);
        let gap = |(r, g): &([f64; 2], [f64; 2])| (r[0] - g[0]) / offset;
        let least = |run: &[([f64; 2], [f64; 2])]| run.iter().map(gap).fold(f64::MAX, f64::min);
        let (estimator, truth, euler) =
            (least(&run.estimator), least(&run.truth), least(&run.euler));
        assert!(truth > 0.0, "offset {offset}: the truth crosses ({truth})");
        assert!(
            estimator > 0.0,
            "offset {offset}: {estimator} (truth {truth})"
        );
        assert!(
            euler < 0.0,
            "offset {offset}: explicit Euler does not cross ({euler})"
        );
    }
}

/// Bounded at any stiffness: a coupling far stiffer than the paper's (b1 = 10⁴, a1 = 50,
/// Δt·ρ up to ~10⁵) stays finite and near the seen hand over 8 s of strokes, where the
/// steps cap their sub-steps.
#[test]
fn a_far_stiffer_coupling_stays_bounded() {
    let hand = PlanarArmCamera::default().g_v(&Q_TRUE);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let config = EstimatorConfig {
            rubber_hand: Some(RubberHandConfig::default()),
            visuo_tactile,
            b1: 1e4,
            a1: 50.0,
            ..EstimatorConfig::paper()
        };
        for offset in [0.005, 0.01, 0.02] {
            let o_v = [hand[0] + offset, hand[1]];
            let mut est =
                Estimator::new(config.clone(), PlanarArmCamera::default(), &Q_TRUE).unwrap();
            for k in 0..STEPS {
                let state = est.step(&scene(k, o_v)).unwrap();
                let r = state.rubber_hand().unwrap().estimate;
                // Within the distance of the two hands (and a margin) of either hand.
                let reach = 2.0 * offset + 0.01;
                assert!(
                    distance(r, o_v) < reach && distance(*state.g_v(), hand) < reach,
                    "{visuo_tactile:?}, offset {offset}, step {k}: r̂ {r:?}, g_v {:?}",
                    state.g_v()
                );
            }
        }
    }
}

/// The planar arm whose forward model fails at its `fail_at`-th call (counting from 1):
/// a model error in the middle of a step.
struct FailingArm {
    arm: PlanarArmCamera,
    calls: std::sync::atomic::AtomicUsize,
    fail_at: std::sync::atomic::AtomicUsize,
}

impl FailingArm {
    fn call(&self) -> Result<(), rhi_core::CoreError> {
        use std::sync::atomic::Ordering::SeqCst;
        let n = self.calls.fetch_add(1, SeqCst) + 1;
        if n == self.fail_at.load(SeqCst) {
            return Err(rhi_core::CoreError::Optimisation {
                message: format!("planted failure at call {n}"),
            });
        }
        Ok(())
    }
}

impl rhi_core::ForwardModel for FailingArm {
    fn input_dim(&self) -> usize {
        self.arm.input_dim()
    }
    fn output_dim(&self) -> usize {
        self.arm.output_dim()
    }
    fn value(&self, x: &[f64], value: &mut [f64]) -> Result<(), rhi_core::CoreError> {
        self.call()?;
        self.arm.value(x, value)
    }
    fn value_and_jacobian(
        &self,
        x: &[f64],
        value: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), rhi_core::CoreError> {
        self.call()?;
        self.arm.value_and_jacobian(x, value, jacobian)
    }
}

/// "On error the state is unchanged" (`Estimator::step`), also when the error comes in the
/// middle of a stiff step's sub-steps: the model failing at each of its next calls in turn
/// leaves every field of the state as it was before the step, and the next step goes on
/// from there exactly as an estimator that never failed.
#[test]
fn a_step_that_fails_among_its_substeps_leaves_the_state_as_it_was() {
    use std::sync::atomic::Ordering::SeqCst;
    let hand = PlanarArmCamera::default().g_v(&Q_TRUE);
    let o_v = [hand[0] + 0.02, hand[1]];
    let config = EstimatorConfig {
        rubber_hand: Some(RubberHandConfig::default()),
        b1: 1e4,
        a1: 50.0,
        ..EstimatorConfig::paper()
    };
    let failing = FailingArm {
        arm: PlanarArmCamera::default(),
        calls: 0.into(),
        fail_at: usize::MAX.into(),
    };
    let mut est = Estimator::new(config.clone(), failing, &Q_TRUE).unwrap();
    let mut never = Estimator::new(config, PlanarArmCamera::default(), &Q_TRUE).unwrap();
    for k in 0..5 {
        est.step(&scene(k, o_v)).unwrap();
        never.step(&scene(k, o_v)).unwrap();
    }
    let calls_per_step = {
        let before = est.model().calls.load(SeqCst);
        est.step(&scene(5, o_v)).unwrap();
        never.step(&scene(5, o_v)).unwrap();
        est.model().calls.load(SeqCst) - before
    };
    // A stiff step: several sub-steps, each calling the model.
    assert!(
        calls_per_step > 3,
        "{calls_per_step} model calls in one step"
    );
    for extra in 1..=calls_per_step {
        let before = format!("{:?}", est.state());
        let calls = est.model().calls.load(SeqCst);
        est.model().fail_at.store(calls + extra, SeqCst);
        let err = est.step(&scene(6, o_v)).unwrap_err();
        assert!(err.to_string().contains("planted failure"), "{err}");
        assert_eq!(
            format!("{:?}", est.state()),
            before,
            "failure at call {extra}"
        );
    }
    est.model().fail_at.store(usize::MAX, SeqCst);
    est.step(&scene(6, o_v)).unwrap();
    never.step(&scene(6, o_v)).unwrap();
    assert_eq!(format!("{:?}", est.state()), format!("{:?}", never.state()));
}

/// A coupling that is slow but barely damped: gated fusion at a1 = 3 and 6 with σ_vt = 0.1
/// (Δt·ρ under the sub-step threshold, so one step suffices for its speed, yet the explicit
/// Euler step of its oscillation grows: |1 + Δt·λ|² = 1 − Δt·σ_vt + Δt²·K > 1). The step
/// must notice that the explicit step is unstable there and take the semi-implicit one:
/// within 5e-3 of the RK4 truth at every phase end (measured 2.4e-3 and 4.4e-3), where
/// explicit Euler of the same equations is at least 3 times further off (about 2e-2).
#[test]
fn a_slow_but_barely_damped_coupling_takes_the_stable_step() {
    let hand = PlanarArmCamera::default().g_v(&Q_TRUE);
    for a1 in [3.0, 6.0] {
        let config = EstimatorConfig {
            rubber_hand: Some(RubberHandConfig::default()),
            visuo_tactile: VisuoTactile::GatedFusion,
            a1,
            b1: LOCALISATION_GATED_FUSION_B1,
            sigma_vt: [0.1, 0.1],
            ..EstimatorConfig::paper()
        };
        let o_v = [hand[0] + 0.06, hand[1] + 0.018];
        let run = runs(&config, o_v);
        let (at_ends, _) = errors(&run.estimator, &run.truth);
        let (euler_at_ends, _) = errors(&run.euler, &run.truth);
        let what = format!("a1 {a1}: estimator {at_ends:.2e}, explicit Euler {euler_at_ends:.2e}");
        assert!(at_ends < 5e-3, "{what}");
        assert!(euler_at_ends > 3.0 * at_ends, "{what}");
    }
}
