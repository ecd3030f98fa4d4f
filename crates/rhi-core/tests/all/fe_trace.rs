//! The per-step record of a run (`Trace`) against the states of the same steps taken one
//! at a time: every series row for row (the slow level's offset and the rubber hand's
//! latent among them), each row's time as the steps taken times Δt, and the shapes of the
//! series (widths, lengths, iteration, the last row, an empty trace).

use crate::fe_support;

use fe_support::{PlanarArmCamera, Q_TRUE};
use rhi_core::fe::{
    Estimator, EstimatorConfig, RubberHandConfig, Sensations, SlowLevel, State, Trace, TraceSeries,
    VisuoTactile,
};

const DT: f64 = 0.02;
const WARM_UP: usize = 4;
const STEPS: usize = 12;
/// Steps without a seen touch at the start of the run: the rubber hand's latent is unset.
const UNSEEN: usize = 3;

fn config(visuo_tactile: VisuoTactile, rubber_hand: bool) -> EstimatorConfig {
    EstimatorConfig {
        visuo_tactile,
        own_arm_vision: true,
        dt_s: DT,
        slow: Some(SlowLevel::default()),
        rubber_hand: rubber_hand.then_some(RubberHandConfig {
            sigma_r: 0.7,
            sigma_o: 1.6,
        }),
        ..EstimatorConfig::paper()
    }
}

/// Step k's sensations: the own hand seen where the true arm is, proprioception off the
/// truth, a synchronous touch seen at a point that moves with k after the first `UNSEEN`.
fn sensations(arm: &PlanarArmCamera, k: usize) -> Sensations {
    let seen = (k >= UNSEEN).then(|| [0.1 + 0.01 * k as f64, -0.05]);
    Sensations {
        joints_rad: Q_TRUE.iter().map(|q| q + 0.02).collect(),
        own_hand: Some(arm.g_v(&Q_TRUE)),
        touch: if seen.is_some() { 1.0 } else { 0.0 },
        seen_touch: seen,
        synchrony_s: seen.map(|_| 0.0),
    }
}

fn rubber_row(state: &State) -> [f64; 2] {
    state.rubber_hand().map_or([f64::NAN; 2], |r| r.estimate)
}

/// Equal as bits (NaN equal to NaN).
fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The shape of a series of `len` rows of `width`: every accessor agrees with `row`.
fn check_shape(series: TraceSeries<'_>, width: usize, len: usize, what: &str) {
    assert_eq!(series.width(), width, "{what}: width");
    assert_eq!(series.len(), len, "{what}: len");
    assert_eq!(series.is_empty(), len == 0, "{what}: is_empty");
    assert_eq!(series.as_slice().len(), len * width, "{what}: as_slice");
    assert_eq!(series.rows().count(), len, "{what}: rows");
    for (k, row) in series.rows().enumerate() {
        assert!(same(row, series.row(k).unwrap()), "{what}: rows() at {k}");
        assert!(
            same(row, &series.as_slice()[k * width..(k + 1) * width]),
            "{what}: as_slice at {k}"
        );
    }
    assert!(series.row(len).is_none(), "{what}: a row past the end");
    match len {
        0 => assert!(series.last().is_none(), "{what}: last of none"),
        _ => assert!(same(series.last().unwrap(), series.row(len - 1).unwrap())),
    }
}

#[test]
fn every_series_of_a_run_is_the_steps_taken_one_at_a_time() {
    let arm = PlanarArmCamera::default();
    let series: Vec<Sensations> = (0..STEPS).map(|k| sensations(&arm, k)).collect();
    let x0: Vec<f64> = Q_TRUE.iter().map(|q| q - 0.1).collect();
    for (visuo_tactile, n_vt) in [
        (VisuoTactile::Likelihood, 1),
        (VisuoTactile::GatedFusion, 2),
    ] {
        let mut stepped = Estimator::new(config(visuo_tactile, true), arm.clone(), &x0).unwrap();
        let mut ran = Estimator::new(config(visuo_tactile, true), arm.clone(), &x0).unwrap();
        // Steps before the run: its rows' times count them.
        let warm = sensations(&arm, 0);
        for _ in 0..WARM_UP {
            stepped.step(&warm).unwrap();
            ran.step(&warm).unwrap();
        }
        let trace = ran.run(&series).unwrap();
        assert_eq!(trace.len(), STEPS);
        assert!(!trace.is_empty());
        assert_eq!(trace.n_joints(), Q_TRUE.len());
        assert_eq!(trace.dt_s(), DT);
        let mut offset_moved = false;
        for (k, s) in series.iter().enumerate() {
            let state = stepped.step(s).unwrap();
            assert_eq!(state.steps(), WARM_UP + k + 1);
            // Time of row k: the steps taken since the estimator was built, times Δt.
            assert_eq!(
                trace.time_s(k),
                state.steps() as f64 * DT,
                "time of row {k}"
            );
            let rows: [(&str, TraceSeries<'_>, &[f64]); 8] = [
                ("belief", trace.belief(), state.belief()),
                ("prior", trace.prior(), state.prior()),
                ("e_x", trace.e_x(), state.e_x()),
                ("e_p", trace.e_p(), state.e_p()),
                ("e_v", trace.e_v(), state.e_v()),
                ("e_vt", trace.e_vt(), state.e_vt()),
                (
                    "offset",
                    trace.proprioceptive_offset(),
                    state.proprioceptive_offset(),
                ),
                ("g_v", trace.g_v(), state.g_v()),
            ];
            for (what, series, expected) in rows {
                assert!(same(series.row(k).unwrap(), expected), "{what} at step {k}");
            }
            assert!(same(
                trace.rubber_hand().row(k).unwrap(),
                &rubber_row(state)
            ));
            assert_eq!(trace.g_t()[k].to_bits(), state.g_t().to_bits());
            assert_eq!(
                trace.free_energy()[k].to_bits(),
                state.free_energy().to_bits()
            );
            offset_moved |= state.proprioceptive_offset().iter().any(|&b| b != 0.0);
            // The latent is unset until the first seen touch, then follows it.
            let r = trace.rubber_hand().row(k).unwrap();
            assert_eq!(r.iter().all(|v| v.is_nan()), k < UNSEEN, "r̂ at step {k}");
        }
        assert!(
            offset_moved,
            "the slow level's offset never moved: the check is empty"
        );
        let n = Q_TRUE.len();
        for (what, series, width) in [
            ("belief", trace.belief(), n),
            ("prior", trace.prior(), n),
            ("e_x", trace.e_x(), n),
            ("e_p", trace.e_p(), n),
            ("e_v", trace.e_v(), 2),
            ("e_vt", trace.e_vt(), n_vt),
            ("offset", trace.proprioceptive_offset(), n),
            ("g_v", trace.g_v(), 2),
            ("rubber hand", trace.rubber_hand(), 2),
        ] {
            check_shape(series, width, STEPS, what);
        }
        assert_eq!(trace.g_t().len(), STEPS);
        assert_eq!(trace.free_energy().len(), STEPS);
    }
}

#[test]
fn a_trace_without_the_latent_records_none_and_an_empty_one_has_no_rows() {
    let arm = PlanarArmCamera::default();
    let mut est = Estimator::new(
        config(VisuoTactile::Likelihood, false),
        arm.clone(),
        &Q_TRUE,
    )
    .unwrap();
    let trace = est
        .run(&[sensations(&arm, 5), sensations(&arm, 6)])
        .unwrap();
    assert_eq!(trace.len(), 2);
    check_shape(trace.rubber_hand(), 2, 0, "rubber hand, latent off");
    // An empty trace from the estimator's current state, then the caller's own steps.
    let mut own: Trace = est.empty_trace(3);
    assert!(own.is_empty());
    assert_eq!(own.len(), 0);
    check_shape(own.belief(), Q_TRUE.len(), 0, "belief, empty");
    assert!(own.g_t().is_empty() && own.free_energy().is_empty());
    let state = est.step(&sensations(&arm, 7)).unwrap().clone();
    own.push(&state);
    assert_eq!(own.len(), 1);
    assert!(!own.is_empty());
    assert!(same(own.belief().last().unwrap(), state.belief()));
    // Its row 0 is the estimator's third step (two in the run above, then this one).
    assert_eq!(own.time_s(0), 3.0 * DT);
    check_shape(
        own.rubber_hand(),
        2,
        0,
        "rubber hand of the caller's trace, latent off",
    );
}
