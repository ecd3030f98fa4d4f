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

#![allow(clippy::panic)] // a bench has no caller to hand an error to

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rhi_core::faer::Mat;
use rhi_core::fe::{Estimator, EstimatorConfig, Modality, Sensations, State, VisuoTactile};
use rhi_core::gp::GaussianProcess;
use rhi_core::{CoreError, ForwardModel};
use serde_json::{Value, json};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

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

criterion_group! {
    name = benches;
    // No plots: criterion's plotters backend needs system fonts, absent on CI machines.
    config = Criterion::default().without_plots();
    targets = estimator_step, parts
}
criterion_main!(benches);
