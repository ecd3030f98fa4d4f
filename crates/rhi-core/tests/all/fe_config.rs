//! The estimator's configuration: the values printed in the paper (SPEC.md §1) and the
//! rejection of invalid values.

use rhi_core::CoreError;
use rhi_core::fe::{EstimatorConfig, Modality, VisuoTactile};

#[test]
fn the_paper_s_estimator_has_the_printed_values() {
    let c = EstimatorConfig::paper();
    assert_eq!(c.dt_s, 0.05);
    assert_eq!(c.n_joints, 3);
    assert_eq!(c.sigma_x, [1.0, 1.0, 1.0]);
    assert_eq!(c.sigma_p, [1.0, 1.0, 1.0]);
    assert_eq!(c.sigma_vt, [2.0, 2.0]);
    assert_eq!(c.lambda, 1.0);
    assert_eq!((c.a1, c.a2, c.b2), (1.0, 1.0, 25.0));
    // b1 = σ_t/d_max² = 0.001/0.0016² (the paper).
    assert!((c.b1 - 0.001 / (0.0016 * 0.0016)).abs() < 1e-9);
    assert_eq!(c.modality, Modality::Both);
    assert_eq!(c.visuo_tactile, VisuoTactile::Likelihood);
    assert!(!c.own_arm_vision);
    c.validate().unwrap();
}

#[test]
fn the_default_is_the_paper_s_estimator() {
    // This crate holds no fitted values: the presets are rhi-experiment's data.
    assert_eq!(EstimatorConfig::default(), EstimatorConfig::paper());
}

#[test]
fn invalid_parameters_are_rejected() {
    let base = EstimatorConfig::paper;
    let invalid = |c: EstimatorConfig, name: &str| match c.validate() {
        Err(CoreError::InvalidParameter { name: got, .. }) => assert_eq!(got, name),
        other => panic!("{name}: {other:?}"),
    };
    invalid(
        EstimatorConfig {
            dt_s: 0.0,
            ..base()
        },
        "dt_s",
    );
    invalid(
        EstimatorConfig {
            dt_s: f64::NAN,
            ..base()
        },
        "dt_s",
    );
    invalid(
        EstimatorConfig {
            sigma_x: vec![1.0, 0.0, 1.0],
            ..base()
        },
        "sigma_x",
    );
    invalid(
        EstimatorConfig {
            sigma_p: vec![1.0, 1.0, -1.0],
            ..base()
        },
        "sigma_p",
    );
    invalid(
        EstimatorConfig {
            sigma_v: [1.0, f64::INFINITY],
            ..base()
        },
        "sigma_v",
    );
    invalid(
        EstimatorConfig {
            sigma_vt: [0.0, 2.0],
            ..base()
        },
        "sigma_vt",
    );
    invalid(
        EstimatorConfig {
            lambda: -0.1,
            ..base()
        },
        "lambda",
    );
    invalid(
        EstimatorConfig {
            a1: f64::NAN,
            ..base()
        },
        "a1",
    );
    invalid(EstimatorConfig { b1: -1.0, ..base() }, "b1");
    invalid(EstimatorConfig { a2: -1.0, ..base() }, "a2");
    invalid(
        EstimatorConfig {
            b2: f64::NEG_INFINITY,
            ..base()
        },
        "b2",
    );
    invalid(
        EstimatorConfig {
            n_joints: 0,
            sigma_x: vec![],
            sigma_p: vec![],
            ..base()
        },
        "n_joints",
    );
    match (EstimatorConfig {
        sigma_x: vec![1.0; 2],
        ..base()
    })
    .validate()
    {
        Err(CoreError::ShapeMismatch {
            what: "sigma_x", ..
        }) => {}
        other => panic!("{other:?}"),
    }
    // λ = 0 (a fixed prior) is allowed.
    EstimatorConfig {
        lambda: 0.0,
        ..base()
    }
    .validate()
    .unwrap();
}

/// Euler on ė = −σ·e multiplies e by 1 − dt·σ each step: stable only for dt·σ < 2.
#[test]
fn unstable_steps_are_rejected() {
    let base = EstimatorConfig::paper;
    // At dt = 0.05: σ_vt = 39.9 gives dt·σ = 1.995 < 2, σ_vt = 40 exactly 2. (σ_vt is in
    // no loop with the belief, so only its own decay bounds it; a larger dt would make the
    // belief's loops unstable first: `fe_stability.rs`.)
    base().validate().unwrap();
    EstimatorConfig {
        sigma_vt: [39.9; 2],
        ..base()
    }
    .validate()
    .unwrap();
    match (EstimatorConfig {
        sigma_vt: [40.0; 2],
        ..base()
    })
    .validate()
    {
        Err(CoreError::UnstableStep { name, sigma, dt_s }) => {
            assert_eq!((name, sigma, dt_s), ("sigma_vt", 40.0, 0.05));
        }
        other => panic!("{other:?}"),
    }
    for (config, which) in [
        (
            EstimatorConfig {
                sigma_x: vec![1.0, 41.0, 1.0],
                ..base()
            },
            "sigma_x",
        ),
        (
            EstimatorConfig {
                sigma_p: vec![40.0, 1.0, 1.0],
                ..base()
            },
            "sigma_p",
        ),
        (
            EstimatorConfig {
                sigma_v: [1.0, 40.0],
                ..base()
            },
            "sigma_v",
        ),
        (
            EstimatorConfig {
                sigma_vt: [2.0, 45.0],
                ..base()
            },
            "sigma_vt",
        ),
    ] {
        match config.validate() {
            Err(CoreError::UnstableStep { name, .. }) => assert_eq!(name, which),
            other => panic!("{which}: {other:?}"),
        }
    }
}

#[test]
fn the_estimator_validates_its_config() {
    #[derive(Debug)]
    struct Flat;
    impl rhi_core::ForwardModel for Flat {
        fn input_dim(&self) -> usize {
            3
        }
        fn output_dim(&self) -> usize {
            2
        }
        fn value(&self, _: &[f64], value: &mut [f64]) -> Result<(), CoreError> {
            value.fill(0.0);
            Ok(())
        }
        fn value_and_jacobian(
            &self,
            _: &[f64],
            value: &mut [f64],
            jacobian: &mut [f64],
        ) -> Result<(), CoreError> {
            value.fill(0.0);
            jacobian.fill(0.0);
            Ok(())
        }
    }
    let config = EstimatorConfig {
        dt_s: 2.5,
        ..EstimatorConfig::paper()
    };
    match rhi_core::fe::Estimator::new(config, Flat, &[0.0; 3]) {
        Err(CoreError::UnstableStep { .. }) => {}
        other => panic!("{other:?}"),
    }
}
