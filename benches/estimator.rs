//! Criterion bench of one free-energy estimator step (SPEC.md §1): 3 joints, the visual
//! forward model a GP with N training points and 2 outputs (N = 46, the paper's, and a
//! grid 184, 736), every term on (proprioception, own-arm vision, visuo-tactile), for both
//! visuo-tactile readings. Group `estimator_parts` splits the N = 46 step into the GP's
//! mean + Jacobian and the estimator's own work (a step over an affine model).
//!
//! The steps run through a fixed cycle of 64 noisy sensations (joint noise 0.005 rad, 1 px
//! on the seen own hand, as SPEC.md §4's defaults), like a trial: at fixed sensations the
//! state would converge until its error terms are subnormal numbers, whose arithmetic is
//! many times slower than a real run.
//!
//! Before measuring, the bench writes everything a step needs — training data, GP
//! hyperparameters, configuration, the sensation cycle, the state before one step and the
//! state after it — to `<target>/estimator_bench/data.json`, so that
//! `benches/estimator_reference.py` runs exactly the same steps in numpy and checks them
//! against these. `benches/estimator_compare.sh` runs both and prints the ratio; see
//! benches/README.md.
//!
//! Group `estimator_floor` times the floor: the same step written by hand for this case's
//! sizes only (D = 3 joints, O = 2 outputs, N = 46 training points as constants, both
//! readings, every term on), on plain arrays, without allocation, validation or finiteness
//! checks (module `floor`). Before anything is timed its step is checked against rhi's on
//! the recorded case, and again after one more pass through the cycle (so a `--test` pass
//! asserts it too); the relative errors go to `<target>/estimator_bench/floor.json`.
//!
//! `cargo bench -p rhi --bench estimator -- --paired [SECONDS]` times rhi's step and the
//! floor's in alternating batches instead of criterion's groups one after the other (see
//! [`paired`]): on a machine whose speed drifts between minutes, their ratio.

#![allow(clippy::panic)] // a bench has no caller to hand an error to

use criterion::{BenchmarkId, Criterion, criterion_group};
use rhi_core::faer::Mat;
use rhi_core::faer::traits::pulp::{Arch, Simd, WithSimd};
use rhi_core::fe::{Estimator, EstimatorConfig, Modality, Sensations, State, VisuoTactile};
use rhi_core::gp::GaussianProcess;
use rhi_core::{CoreError, ForwardModel};
use serde_json::{Value, json};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[path = "support/paired.rs"]
mod paired;

const D: usize = 3;
const O: usize = 2;
const SIZES: [usize; 3] = [46, 184, 736];
/// Length of the sensation cycle (a power of two: the index is masked).
const CYCLE: usize = 64;
/// The configuration the training data surround and the belief starts near, rad.
const Q0: [f64; D] = [0.3, 0.7, 0.5];
const PIXEL: f64 = 1.0 / 640.0;

/// A splitmix64 stream of uniform numbers in [−1, 1) (deterministic, no RNG crate).
fn uniform_stream(seed: u64) -> impl FnMut() -> f64 {
    let mut state = 0x9E37_79B9_7F4A_7C15_u64 ^ seed.wrapping_mul(0xD1B5_4A32_D192_ED03);
    move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        2.0 * (z >> 11) as f64 / (1u64 << 53) as f64 - 1.0
    }
}

/// N joint configurations within ±0.6 rad of Q0, and smooth image targets in normalised
/// units with ~1 px noise.
fn training_data(n: usize) -> (Mat<f64>, Mat<f64>) {
    let mut uniform = uniform_stream(n as u64);
    let x = Mat::from_fn(n, D, |_, j| Q0[j] + 0.6 * uniform());
    let y = Mat::from_fn(n, O, |i, j| {
        let q = [x[(i, 0)], x[(i, 1)], x[(i, 2)]];
        let clean = if j == 0 {
            0.5 + 0.25 * (q[0] + 0.6 * q[1] - 0.3 * q[2]).sin()
        } else {
            0.4 + 0.15 * (0.8 * q[0] - q[1] + 0.4 * q[2]).cos()
        };
        clean + PIXEL * uniform()
    });
    (x, y)
}

/// Every term active and in conflict: proprioception a little off and noisy, the own hand
/// seen a little off with pixel noise, a synchronous touch 19 px to the side of the hand.
fn sensation_cycle(hand: [f64; O]) -> Vec<Sensations> {
    let mut uniform = uniform_stream(7);
    (0..CYCLE)
        .map(|_| Sensations {
            joints_rad: vec![
                Q0[0] + 0.01 + 0.005 * uniform(),
                Q0[1] - 0.01 + 0.005 * uniform(),
                Q0[2] + 0.005 * uniform(),
            ],
            own_hand: Some([
                hand[0] + 0.005 + PIXEL * uniform(),
                hand[1] - 0.005 + PIXEL * uniform(),
            ]),
            touch: 1.0,
            seen_touch: Some([hand[0] + 0.03, hand[1]]),
            synchrony_s: Some(0.05),
        })
        .collect()
}

fn rows(m: &Mat<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn state_json(s: &State) -> Value {
    json!({
        "belief": s.belief(), "prior": s.prior(), "e_x": s.e_x(), "e_p": s.e_p(),
        "e_v": s.e_v(), "e_vt": s.e_vt(), "g_v": s.g_v(), "g_v_jacobian": s.g_v_jacobian(),
        "g_t": s.g_t(), "g_t_gradient": s.g_t_gradient(), "free_energy": s.free_energy(),
    })
}

fn sensations_json(s: &Sensations) -> Value {
    json!({
        "joints_rad": s.joints_rad, "own_hand": s.own_hand, "touch": s.touch,
        "seen_touch": s.seen_touch, "synchrony_s": s.synchrony_s,
    })
}

fn reading_name(reading: VisuoTactile) -> &'static str {
    match reading {
        VisuoTactile::Likelihood => "likelihood",
        VisuoTactile::GatedFusion => "gated_fusion",
    }
}

fn config(reading: VisuoTactile) -> EstimatorConfig {
    EstimatorConfig {
        modality: Modality::Both,
        own_arm_vision: true,
        visuo_tactile: reading,
        ..EstimatorConfig::paper()
    }
}

/// An estimator after one pass through the cycle, positioned at cycle index 0.
fn warmed_up<M: ForwardModel>(
    config: EstimatorConfig,
    model: M,
    cycle: &[Sensations],
) -> Estimator<M> {
    let start = [Q0[0] + 0.05, Q0[1] + 0.05, Q0[2] + 0.05];
    let mut estimator =
        Estimator::new(config, model, &start).unwrap_or_else(|e| panic!("estimator: {e}"));
    for s in cycle {
        estimator.step(s).unwrap_or_else(|e| panic!("step: {e}"));
    }
    estimator
}

struct Case {
    n: usize,
    reading: VisuoTactile,
    estimator: Estimator<GaussianProcess>,
    cycle: Vec<Sensations>,
    record: Value,
}

fn case(n: usize, reading: VisuoTactile) -> Case {
    let (x, y) = training_data(n);
    let (gp, _) = GaussianProcess::fit_paper(x.as_ref(), y.as_ref())
        .unwrap_or_else(|e| panic!("GP fit failed: {e}"));
    let mut hand = [0.0; O];
    gp.value(&Q0, &mut hand)
        .unwrap_or_else(|e| panic!("GP predict failed: {e}"));
    let cycle = sensation_cycle(hand);
    let config = config(reading);
    let mut estimator = warmed_up(config.clone(), gp.clone(), &cycle);
    let before = state_json(estimator.state());
    let after = state_json(
        estimator
            .step(&cycle[0])
            .unwrap_or_else(|e| panic!("step: {e}")),
    );
    // Back to the recorded state, at cycle index 0, for the measurement.
    let estimator = warmed_up(config.clone(), gp.clone(), &cycle);
    let hyper = gp.hyperparameters();
    let record = json!({
        "n": n,
        "reading": reading_name(reading),
        "x_train": rows(&x),
        "y_train": rows(&y),
        "length_scales": hyper.length_scales,
        "signal_variance": hyper.signal_variance,
        "noise_variance": hyper.noise_variance,
        "jitter": gp.jitter(),
        "config": serde_json::to_value(&config).unwrap_or_else(|e| panic!("{e}")),
        "cycle": cycle.iter().map(sensations_json).collect::<Vec<_>>(),
        "before": before,
        "after": after,
    });
    Case {
        n,
        reading,
        estimator,
        cycle,
        record,
    }
}

/// Where cargo puts build output (criterion writes its results under it, too).
fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target"))
}

/// Steps `estimator` through `cycle` inside criterion's timing loop.
fn bench_steps<M: ForwardModel>(
    b: &mut criterion::Bencher<'_>,
    estimator: &mut Estimator<M>,
    cycle: &[Sensations],
) {
    let mut k = 0;
    b.iter(|| {
        let state = estimator
            .step(black_box(&cycle[k & (CYCLE - 1)]))
            .unwrap_or_else(|e| panic!("step: {e}"));
        k += 1;
        black_box(state.free_energy());
    });
}

fn estimator_step(c: &mut Criterion) {
    let mut cases: Vec<Case> = SIZES
        .iter()
        .flat_map(|&n| {
            [VisuoTactile::Likelihood, VisuoTactile::GatedFusion]
                .into_iter()
                .map(move |reading| case(n, reading))
        })
        .collect();
    let dir = target_dir().join("estimator_bench");
    let records: Vec<&Value> = cases.iter().map(|c| &c.record).collect();
    std::fs::create_dir_all(&dir)
        .and_then(|()| {
            std::fs::write(
                dir.join("data.json"),
                serde_json::to_string(&records).unwrap_or_default(),
            )
        })
        .unwrap_or_else(|e| panic!("writing {}: {e}", dir.display()));

    let mut group = c.benchmark_group("estimator_step");
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(2));
    for case in &mut cases {
        let id = BenchmarkId::new(reading_name(case.reading), case.n);
        let Case {
            estimator, cycle, ..
        } = case;
        group.bench_function(id, |b| bench_steps(b, estimator, cycle));
    }
    group.finish();
}

/// An affine g_v (constant Jacobian): a step with it measures the estimator's own cost.
#[derive(Debug, Clone)]
struct Affine;

impl ForwardModel for Affine {
    fn input_dim(&self) -> usize {
        D
    }
    fn output_dim(&self) -> usize {
        O
    }
    fn value(&self, x: &[f64], value: &mut [f64]) -> Result<(), CoreError> {
        value[0] = 0.5 + 0.3 * x[0] + 0.2 * x[1] - 0.1 * x[2];
        value[1] = 0.4 - 0.1 * x[0] + 0.25 * x[1] + 0.15 * x[2];
        Ok(())
    }
    fn value_and_jacobian(
        &self,
        x: &[f64],
        value: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), CoreError> {
        self.value(x, value)?;
        jacobian.copy_from_slice(&[0.3, 0.2, -0.1, -0.1, 0.25, 0.15]);
        Ok(())
    }
}

/// The GP through its scalar reference path (no runtime dispatch, one pass per sum): the
/// estimator step as it was before the dispatched prediction, for a side-by-side ratio.
#[derive(Debug, Clone)]
struct ReferenceGp(GaussianProcess);

impl ForwardModel for ReferenceGp {
    fn input_dim(&self) -> usize {
        self.0.input_dim()
    }
    fn output_dim(&self) -> usize {
        self.0.output_dim()
    }
    fn value(&self, x: &[f64], value: &mut [f64]) -> Result<(), CoreError> {
        self.0.value(x, value)
    }
    fn value_and_jacobian(
        &self,
        x: &[f64],
        value: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), CoreError> {
        self.0.predict_jacobian_reference(x, value, jacobian)
    }
}

/// The parts of an N = 46 step: the GP's mean and Jacobian alone, and a step over an
/// affine model (the estimator's own arithmetic, touch likelihood included).
fn parts(c: &mut Criterion) {
    let mut group = c.benchmark_group("estimator_parts");
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(2));
    let (x, y) = training_data(46);
    let (gp, _) = GaussianProcess::fit_paper(x.as_ref(), y.as_ref())
        .unwrap_or_else(|e| panic!("GP fit failed: {e}"));
    let (mut value, mut jacobian) = ([0.0; O], [0.0; O * D]);
    group.bench_function("gp_value_and_jacobian/46", |b| {
        b.iter(|| {
            gp.value_and_jacobian(black_box(&Q0), &mut value, &mut jacobian)
                .unwrap_or_else(|e| panic!("{e}"));
            black_box((&value, &jacobian));
        })
    });
    group.bench_function("gp_value_and_jacobian_reference/46", |b| {
        b.iter(|| {
            gp.predict_jacobian_reference(black_box(&Q0), &mut value, &mut jacobian)
                .unwrap_or_else(|e| panic!("{e}"));
            black_box((&value, &jacobian));
        })
    });
    // The whole likelihood step at N = 46 with the GP's scalar reference path.
    let reference = case(46, VisuoTactile::Likelihood);
    let model = ReferenceGp(reference.estimator.model().clone());
    let mut estimator = warmed_up(config(VisuoTactile::Likelihood), model, &reference.cycle);
    group.bench_function("step_reference_gp/likelihood/46", |b| {
        bench_steps(b, &mut estimator, &reference.cycle)
    });
    let mut hand = [0.0; O];
    Affine
        .value(&Q0, &mut hand)
        .unwrap_or_else(|e| panic!("{e}"));
    let cycle = sensation_cycle(hand);
    let mut estimator = warmed_up(config(VisuoTactile::Likelihood), Affine, &cycle);
    group.bench_function("step_affine_model", |b| {
        bench_steps(b, &mut estimator, &cycle)
    });
    group.finish();
}

/// The floor: one estimator step of this bench's case written by hand for its sizes, what
/// rhi's generic step is measured against. D = 3 joints, O = 2 outputs and N training
/// points are constants (arrays on the stack, no allocation, no loop over a runtime size),
/// every term is on (proprioception, own-arm vision, visuo-tactile; no slow level, no
/// rubber hand), nothing is validated or checked for finiteness. The arithmetic is rhi's:
/// the same equations in the same order, the kernel's exp by the same polynomial
/// (`exp_nonpositive` below, a copy of rhi's), the GP's sums over the training points on
/// four partial sums, the scalar exps of the touch likelihood by `f64::exp`. The step runs
/// under `pulp::Arch::dispatch`, as rhi's GP prediction does, so both are compiled for the
/// same vector extensions (AVX2 + FMA where the CPU has them; no fused multiply-adds, Rust
/// does not contract `a * b + c`).
// Several fixed-size arrays indexed by the same joint, output or training point: index
// loops are the kernel's plain form.
#[allow(clippy::needless_range_loop)]
mod floor {
    use super::{D, O};

    /// Partial sums of the sums over training points (one AVX2 register of f64).
    const LANES: usize = 4;

    /// exp(x) for x ≤ 0 as rhi's kernel computes it (`gp::kernel::exp_nonpositive`, which is
    /// not public): x = n·ln 2 + r, |r| ≤ ½ ln 2, exp(r) by its Taylor polynomial of degree
    /// 13, 2ⁿ from the exponent bits; 0 below −708. A loop of it vectorises.
    #[inline(always)]
    fn exp_nonpositive(x: f64) -> f64 {
        const LN2_HI: f64 = 0.693_147_180_369_123_8;
        const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
        const SHIFTER: f64 = 6_755_399_441_055_744.0;
        // 1/13!, 1/12!, …, 1/2!, 1, 1 (Horner's order).
        const TAYLOR: [f64; 14] = [
            1.0 / 6_227_020_800.0,
            1.0 / 479_001_600.0,
            1.0 / 39_916_800.0,
            1.0 / 3_628_800.0,
            1.0 / 362_880.0,
            1.0 / 40_320.0,
            1.0 / 5_040.0,
            1.0 / 720.0,
            1.0 / 120.0,
            1.0 / 24.0,
            1.0 / 6.0,
            0.5,
            1.0,
            1.0,
        ];
        let xc = x.max(-708.0);
        let t = xc * std::f64::consts::LOG2_E + SHIFTER;
        let n = t - SHIFTER;
        let r = (xc - n * LN2_HI) - n * LN2_LO;
        let mut p = TAYLOR[0];
        for c in &TAYLOR[1..] {
            p = p * r + c;
        }
        let ni = t.to_bits().wrapping_sub(SHIFTER.to_bits());
        let scale = f64::from_bits(ni.wrapping_add(1023) << 52);
        if x < -708.0 { 0.0 } else { p * scale }
    }

    /// The fitted GP of the case: training inputs dimension-major, α·σ_f² per output, the
    /// constant means and 1/l².
    #[derive(Debug, Clone)]
    pub struct Gp<const N: usize> {
        pub x: [[f64; N]; D],
        pub alpha_sf2: [[f64; N]; O],
        pub mean: [f64; O],
        pub inv_l2: [f64; D],
    }

    /// The configuration's values the step uses.
    #[derive(Debug, Clone, Copy)]
    pub struct Config {
        pub dt: f64,
        pub lambda: f64,
        pub a1: f64,
        pub b1: f64,
        pub a2: f64,
        pub b2: f64,
        pub sigma_x: [f64; D],
        pub sigma_p: [f64; D],
        pub sigma_v: [f64; O],
        pub sigma_vt: [f64; O],
    }

    /// One step's sensations, every one present.
    #[derive(Debug, Clone, Copy)]
    pub struct Sensations {
        pub s_p: [f64; D],
        pub s_v: [f64; O],
        pub s_t: f64,
        pub o_v: [f64; O],
        pub delta: f64,
    }

    /// The state; `e_vt[1]` is unused (0) by the likelihood reading. `jac[o][d]` = ∂g_o/∂x_d.
    #[derive(Debug, Clone, Copy)]
    pub struct State {
        pub belief: [f64; D],
        pub prior: [f64; D],
        pub e_x: [f64; D],
        pub e_p: [f64; D],
        pub e_v: [f64; O],
        pub e_vt: [f64; O],
        pub g_v: [f64; O],
        pub jac: [[f64; D]; O],
        pub g_t: f64,
        pub g_t_gradient: [f64; D],
        pub free_energy: f64,
    }

    impl<const N: usize> Gp<N> {
        /// g(x) = m + Σ_i k_i α_i and ∂g_o/∂x_d = −Σ_i k_i α_io (x_d − X_id)/l_d², one
        /// pass over the training points for all O·(D + 1) sums.
        #[inline(always)]
        fn mean_jacobian(&self, x: &[f64; D]) -> ([f64; O], [[f64; D]; O]) {
            let mut diff = [[0.0; N]; D];
            let mut e = [0.0; N];
            for k in 0..D {
                for i in 0..N {
                    let r = x[k] - self.x[k][i];
                    diff[k][i] = r;
                    e[i] += r * r * self.inv_l2[k];
                }
            }
            for v in &mut e {
                *v = exp_nonpositive(-0.5 * *v);
            }
            // acc[o][0]: Σ e α_o; acc[o][1 + k]: Σ e α_o (x_k − X_k), LANES partial sums each.
            let mut acc = [[[0.0; LANES]; D + 1]; O];
            let blocks = N / LANES;
            for b in 0..blocks {
                for (o, acc_o) in acc.iter_mut().enumerate() {
                    for l in 0..LANES {
                        let i = b * LANES + l;
                        let w = e[i] * self.alpha_sf2[o][i];
                        acc_o[0][l] += w;
                        for k in 0..D {
                            acc_o[1 + k][l] += w * diff[k][i];
                        }
                    }
                }
            }
            let mut g = self.mean;
            let mut jac = [[0.0; D]; O];
            for o in 0..O {
                let mut tail = [0.0; D + 1];
                for i in LANES * blocks..N {
                    let w = e[i] * self.alpha_sf2[o][i];
                    tail[0] += w;
                    for k in 0..D {
                        tail[1 + k] += w * diff[k][i];
                    }
                }
                let sum = |s: usize| {
                    let a = &acc[o][s];
                    (a[0] + a[1]) + (a[2] + a[3]) + tail[s]
                };
                g[o] += sum(0);
                for k in 0..D {
                    jac[o][k] = sum(1 + k) * -self.inv_l2[k];
                }
            }
            (g, jac)
        }

        /// g_t = s_t·a1·a2·exp(−b2 δ²)·exp(−b1‖g_v − o_v‖²) and
        /// g_t' = g_t·(−2 b1)·(g_v − o_v)ᵀ g_v'.
        #[inline(always)]
        fn touch(
            c: &Config,
            s: &Sensations,
            g_v: &[f64; O],
            jac: &[[f64; D]; O],
        ) -> (f64, [f64; D]) {
            let scale = s.s_t * c.a1 * c.a2 * (-c.b2 * s.delta * s.delta).exp();
            let d: [f64; O] = std::array::from_fn(|o| g_v[o] - s.o_v[o]);
            let g_t = scale * (-c.b1 * (d[0] * d[0] + d[1] * d[1])).exp();
            let k = -2.0 * c.b1 * g_t;
            let gradient = std::array::from_fn(|j| k * (d[0] * jac[0][j] + d[1] * jac[1][j]));
            (g_t, gradient)
        }

        /// One explicit Euler step of SPEC.md §1 (gated fusion if `GATED`, else the
        /// likelihood reading), then g_v, g_v', g_t, g_t' and −F at the new belief.
        #[inline(always)]
        pub fn step<const GATED: bool>(&self, c: &Config, cur: &State, s: &Sensations) -> State {
            let dt = c.dt;
            let (g_t, gradient) = Self::touch(c, s, &cur.g_v, &cur.jac);
            let mut next = *cur;
            for d in 0..D {
                let mut rate = -cur.e_x[d] + cur.e_p[d];
                rate += cur.jac[0][d] * cur.e_v[0] + cur.jac[1][d] * cur.e_v[1];
                rate += if GATED {
                    cur.jac[0][d] * cur.e_vt[0] + cur.jac[1][d] * cur.e_vt[1]
                } else {
                    gradient[d] * cur.e_vt[0]
                };
                next.belief[d] = cur.belief[d] + dt * rate;
                next.prior[d] = cur.prior[d] + dt * c.lambda * cur.e_x[d];
                next.e_x[d] =
                    cur.e_x[d] + dt * (cur.belief[d] - cur.prior[d] - c.sigma_x[d] * cur.e_x[d]);
                next.e_p[d] =
                    cur.e_p[d] + dt * (s.s_p[d] - cur.belief[d] - c.sigma_p[d] * cur.e_p[d]);
            }
            for o in 0..O {
                next.e_v[o] = cur.e_v[o] + dt * (s.s_v[o] - cur.g_v[o] - c.sigma_v[o] * cur.e_v[o]);
            }
            if GATED {
                for o in 0..O {
                    let drive = g_t * (s.o_v[o] - cur.g_v[o]);
                    next.e_vt[o] = cur.e_vt[o] + dt * (drive - c.sigma_vt[o] * cur.e_vt[o]);
                }
            } else {
                next.e_vt[0] = cur.e_vt[0] + dt * (s.s_t - g_t - c.sigma_vt[0] * cur.e_vt[0]);
            }
            (next.g_v, next.jac) = self.mean_jacobian(&next.belief);
            (next.g_t, next.g_t_gradient) = Self::touch(c, s, &next.g_v, &next.jac);
            let mut fe = 0.0;
            for d in 0..D {
                fe += (next.belief[d] - next.prior[d]).powi(2) / (2.0 * c.sigma_x[d]);
                fe += (s.s_p[d] - next.belief[d]).powi(2) / (2.0 * c.sigma_p[d]);
            }
            fe += (s.s_v[0] - next.g_v[0]).powi(2) / (2.0 * c.sigma_v[0])
                + (s.s_v[1] - next.g_v[1]).powi(2) / (2.0 * c.sigma_v[1]);
            fe += if GATED {
                next.g_t
                    * ((s.o_v[0] - next.g_v[0]).powi(2) / (2.0 * c.sigma_vt[0])
                        + (s.o_v[1] - next.g_v[1]).powi(2) / (2.0 * c.sigma_vt[1]))
            } else {
                (s.s_t - next.g_t).powi(2) / (2.0 * c.sigma_vt[0])
            };
            next.free_energy = fe;
            next
        }
    }

    impl State {
        /// Every value, in the order of the bench's JSON record, with `n_vt` error units e_vt.
        pub fn flat(&self, n_vt: usize) -> Vec<f64> {
            let mut v = Vec::with_capacity(32);
            for part in [&self.belief, &self.prior, &self.e_x, &self.e_p] {
                v.extend_from_slice(part);
            }
            v.extend_from_slice(&self.e_v);
            v.extend_from_slice(&self.e_vt[..n_vt]);
            v.extend_from_slice(&self.g_v);
            v.extend(self.jac.iter().flatten());
            v.push(self.g_t);
            v.extend_from_slice(&self.g_t_gradient);
            v.push(self.free_energy);
            v
        }
    }
}

/// Training points of the floor kernel: the paper's N.
const FLOOR_N: usize = 46;

fn array<const K: usize>(values: &[f64]) -> [f64; K] {
    values
        .try_into()
        .unwrap_or_else(|_| panic!("expected {K} values, got {}", values.len()))
}

fn floor_gp<const N: usize>(gp: &GaussianProcess) -> floor::Gp<N> {
    let (x, alpha) = (gp.training_inputs(), gp.alpha());
    let hyper = gp.hyperparameters();
    let sf2 = hyper.signal_variance;
    floor::Gp {
        x: std::array::from_fn(|k| std::array::from_fn(|i| x[(i, k)])),
        alpha_sf2: std::array::from_fn(|o| std::array::from_fn(|i| alpha[(i, o)] * sf2)),
        mean: array(gp.mean_constants()),
        inv_l2: std::array::from_fn(|k| 1.0 / (hyper.length_scales[k] * hyper.length_scales[k])),
    }
}

fn floor_config(c: &EstimatorConfig) -> floor::Config {
    floor::Config {
        dt: c.dt_s,
        lambda: c.lambda,
        a1: c.a1,
        b1: c.b1,
        a2: c.a2,
        b2: c.b2,
        sigma_x: array(&c.sigma_x),
        sigma_p: array(&c.sigma_p),
        sigma_v: c.sigma_v,
        sigma_vt: c.sigma_vt,
    }
}

fn floor_sensations(s: &Sensations) -> floor::Sensations {
    let missing = "the floor needs every sensation present";
    floor::Sensations {
        s_p: array(&s.joints_rad),
        s_v: s.own_hand.unwrap_or_else(|| panic!("{missing}: own_hand")),
        s_t: s.touch,
        o_v: s
            .seen_touch
            .unwrap_or_else(|| panic!("{missing}: seen_touch")),
        delta: s
            .synchrony_s
            .unwrap_or_else(|| panic!("{missing}: synchrony_s")),
    }
}

fn floor_state(s: &State) -> floor::State {
    let mut e_vt = [0.0; O];
    e_vt[..s.e_vt().len()].copy_from_slice(s.e_vt());
    let jac = s.g_v_jacobian();
    floor::State {
        belief: array(s.belief()),
        prior: array(s.prior()),
        e_x: array(s.e_x()),
        e_p: array(s.e_p()),
        e_v: *s.e_v(),
        e_vt,
        g_v: *s.g_v(),
        jac: std::array::from_fn(|o| array(&jac[o * D..(o + 1) * D])),
        g_t: s.g_t(),
        g_t_gradient: array(s.g_t_gradient()),
        free_energy: s.free_energy(),
    }
}

/// rhi's state in the order of [`floor::State::flat`].
fn rhi_flat(s: &State) -> Vec<f64> {
    let mut v = Vec::new();
    for part in [
        s.belief(),
        s.prior(),
        s.e_x(),
        s.e_p(),
        s.e_v(),
        s.e_vt(),
        s.g_v(),
    ] {
        v.extend_from_slice(part);
    }
    v.extend_from_slice(s.g_v_jacobian());
    v.push(s.g_t());
    v.extend_from_slice(s.g_t_gradient());
    v.push(s.free_energy());
    v
}

/// max |a − b| / max(|b|, 1e-12), as `benches/estimator_reference.py` compares.
fn max_rel_err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "state lengths differ");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / y.abs().max(1e-12))
        .fold(0.0, f64::max)
}

/// What the floor's step must agree with rhi's to, relative (the numpy reference's bound).
const FLOOR_RTOL: f64 = 1e-9;

/// One floor step, dispatched to the CPU's widest vector extension.
struct FloorStep<'a, const N: usize, const GATED: bool> {
    gp: &'a floor::Gp<N>,
    config: &'a floor::Config,
    state: &'a floor::State,
    s: &'a floor::Sensations,
}

impl<const N: usize, const GATED: bool> WithSimd for FloorStep<'_, N, GATED> {
    type Output = floor::State;
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> floor::State {
        self.gp.step::<GATED>(self.config, self.state, self.s)
    }
}

/// rhi's estimator and the floor at N = [`FLOOR_N`] for one reading, at the same recorded
/// state and cycle index 0, after the floor's step was checked against rhi's on the
/// recorded case (the first step, and the state after one more pass through the cycle).
struct FloorPair<const GATED: bool> {
    estimator: Estimator<GaussianProcess>,
    cycle: Vec<Sensations>,
    floor: FloorData<GATED>,
    start: floor::State,
    check: Value,
}

/// What the floor's step reads: its GP, configuration and sensation cycle.
struct FloorData<const GATED: bool> {
    gp: floor::Gp<FLOOR_N>,
    config: floor::Config,
    sensations: Vec<floor::Sensations>,
}

impl<const GATED: bool> FloorData<GATED> {
    /// The floor's step from `state` on the sensations at cycle index `k`.
    #[inline(always)]
    fn step(&self, arch: Arch, state: &floor::State, k: usize) -> floor::State {
        arch.dispatch(FloorStep::<FLOOR_N, GATED> {
            gp: &self.gp,
            config: &self.config,
            state,
            s: black_box(&self.sensations[k & (CYCLE - 1)]),
        })
    }
}

impl<const GATED: bool> FloorPair<GATED> {
    fn reading() -> VisuoTactile {
        if GATED {
            VisuoTactile::GatedFusion
        } else {
            VisuoTactile::Likelihood
        }
    }

    fn new(arch: Arch) -> Self {
        let reading = Self::reading();
        let Case {
            mut estimator,
            cycle,
            ..
        } = case(FLOOR_N, reading);
        let gp = floor_gp::<FLOOR_N>(estimator.model());
        let config = floor_config(estimator.config());
        let sensations: Vec<floor::Sensations> = cycle.iter().map(floor_sensations).collect();
        let start = floor_state(estimator.state());
        let n_vt = reading.error_units();
        let mut pair = Self {
            estimator: warmed_up(
                estimator.config().clone(),
                estimator.model().clone(),
                &cycle,
            ),
            cycle,
            floor: FloorData {
                gp,
                config,
                sensations,
            },
            start,
            check: Value::Null,
        };
        let mut state = pair.floor.step(arch, &pair.start, 0);
        let rhi = estimator
            .step(&pair.cycle[0])
            .unwrap_or_else(|e| panic!("step: {e}"));
        let first_step = max_rel_err(&state.flat(n_vt), &rhi_flat(rhi));
        for k in 1..=CYCLE {
            let s = &pair.cycle[k & (CYCLE - 1)];
            estimator.step(s).unwrap_or_else(|e| panic!("step: {e}"));
            state = pair.floor.step(arch, &state, k);
        }
        let after_cycle = max_rel_err(&state.flat(n_vt), &rhi_flat(estimator.state()));
        assert!(
            first_step <= FLOOR_RTOL && after_cycle <= FLOOR_RTOL,
            "{} N={FLOOR_N}: the floor's step differs from rhi's: relative {first_step:.1e} \
             (first step), {after_cycle:.1e} (after {CYCLE} more)",
            reading_name(reading),
        );
        pair.check = json!({
            "reading": reading_name(reading),
            "n": FLOOR_N,
            "max_rel_err": first_step,
            "max_rel_err_after_cycle": after_cycle,
        });
        pair
    }
}

/// The floor at N = [`FLOOR_N`] for one reading, checked ([`FloorPair::new`]), then timed
/// as `estimator_floor/<reading>/<N>` on the same cycle from the same state.
fn floor_case<const GATED: bool>(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    arch: Arch,
) -> Value {
    let pair = FloorPair::<GATED>::new(arch);
    // As `bench_steps`: one trajectory from the recorded state through the cycle, carried
    // on across criterion's samples.
    let (mut state, mut k) = (pair.start, 0);
    let id = BenchmarkId::new(reading_name(FloorPair::<GATED>::reading()), FLOOR_N);
    group.bench_function(id, |b| {
        b.iter(|| {
            state = pair.floor.step(arch, &state, k);
            k += 1;
            black_box(state.free_energy);
        });
    });
    pair.check
}

/// Steps in one timed batch of the paired run (four passes through the cycle).
const PAIRED_BATCH: usize = 4 * CYCLE;

/// rhi's step and the floor's timed in alternating batches of [`PAIRED_BATCH`] steps, the
/// order swapped every round, for about `seconds`: a drift of the machine's speed between
/// minutes, which moves criterion's groups apart, moves both alike. Prints per reading the
/// median time per step of each, and the median and quartiles of the rounds' ratios.
fn paired<const GATED: bool>(arch: Arch, seconds: f64) {
    let FloorPair {
        mut estimator,
        cycle,
        floor,
        start,
        ..
    } = FloorPair::<GATED>::new(arch);
    let (mut state, mut k_floor, mut k_rhi) = (start, 0, 0);
    let rhi_batch = || {
        let start = Instant::now();
        for _ in 0..PAIRED_BATCH {
            let s = estimator
                .step(black_box(&cycle[k_rhi & (CYCLE - 1)]))
                .unwrap_or_else(|e| panic!("step: {e}"));
            black_box(s.free_energy());
            k_rhi += 1;
        }
        start.elapsed().as_secs_f64() / PAIRED_BATCH as f64
    };
    let floor_batch = || {
        let start = Instant::now();
        for _ in 0..PAIRED_BATCH {
            state = floor.step(arch, &state, k_floor);
            black_box(state.free_energy);
            k_floor += 1;
        }
        start.elapsed().as_secs_f64() / PAIRED_BATCH as f64
    };
    let r = paired::alternate(seconds, rhi_batch, floor_batch);
    println!(
        "{:<13} N={FLOOR_N}: {} rounds of {PAIRED_BATCH} steps each; median per step: rhi {:.1} ns, \
         floor {:.1} ns; rhi/floor per round: median {:.3}, quartiles {:.3}-{:.3}",
        reading_name(FloorPair::<GATED>::reading()),
        r.rounds,
        1e9 * r.a_median,
        1e9 * r.b_median,
        r.ratio_median,
        r.ratio_quartiles[0],
        r.ratio_quartiles[1],
    );
}

/// The floor kernel beside `estimator_step`, for both readings at N = [`FLOOR_N`]; its
/// agreement with rhi goes to `<target>/estimator_bench/floor.json`.
fn estimator_floor(c: &mut Criterion) {
    let arch = Arch::new();
    let mut group = c.benchmark_group("estimator_floor");
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(2));
    let checks = [
        floor_case::<false>(&mut group, arch),
        floor_case::<true>(&mut group, arch),
    ];
    group.finish();
    let dir = target_dir().join("estimator_bench");
    std::fs::create_dir_all(&dir)
        .and_then(|()| {
            std::fs::write(
                dir.join("floor.json"),
                Value::from(checks.to_vec()).to_string(),
            )
        })
        .unwrap_or_else(|e| panic!("writing {}: {e}", dir.display()));
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotters backend needs system fonts, absent on CI machines.
    config = Criterion::default().without_plots();
    targets = estimator_step, estimator_floor, parts
}

/// criterion's benches, or with `--paired [SECONDS]` (default 10, split between the two
/// readings) rhi's step against the floor in alternating batches ([`paired`]).
fn main() {
    if let Some(seconds) = paired::seconds_requested(10.0) {
        let arch = Arch::new();
        paired::<false>(arch, seconds / 2.0);
        paired::<true>(arch, seconds / 2.0);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
