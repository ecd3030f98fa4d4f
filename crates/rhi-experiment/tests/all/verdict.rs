//! A verdict states its standard error and says "undecided" within 2 SE: the Welch SE
//! against hand computation, the thresholds on both sides, and no verdict without spread.

use rhi_experiment::replicate::{NearDistance, near_difference};
use rhi_experiment::verdict::{DECIDED_SE, Difference, Direction};

#[test]
fn the_welch_standard_error_by_hand() {
    // s_a²/n_a + s_b²/n_b = 0.09/10 + 0.16/8 = 0.009 + 0.02 = 0.029.
    let d = Difference::of_means((1.5, 0.3, 10), (1.2, 0.4, 8));
    assert!((d.diff - 0.3).abs() < 1e-15);
    assert!((d.se - 0.029_f64.sqrt()).abs() < 1e-15);
    assert!((d.z() - 0.3 / 0.029_f64.sqrt()).abs() < 1e-12);
    // z = 1.76: positive, yet undecided.
    assert_eq!(d.direction(), Direction::Undecided);
    let text = d.describe("cm");
    assert_eq!(text, "+0.300 cm ± 0.170 SE (+1.8 SE)");
}

#[test]
fn within_two_standard_errors_is_undecided() {
    assert_eq!(DECIDED_SE, 2.0);
    // The sign alone decides nothing: +0.001 cm at 0.1 SE.
    let tiny = Difference {
        diff: 0.001,
        se: 0.01,
    };
    assert_eq!(tiny.direction(), Direction::Undecided);
    for (z, expected) in [
        (2.0, Direction::Larger),
        (1.999, Direction::Undecided),
        (-1.999, Direction::Undecided),
        (-2.0, Direction::Smaller),
        (-7.0, Direction::Smaller),
    ] {
        let d = Difference {
            diff: z * 0.5,
            se: 0.5,
        };
        assert_eq!(d.direction(), expected, "z = {z}");
    }
}

#[test]
fn one_trial_has_no_standard_error_and_no_verdict() {
    let d = Difference::of_means((1.0, 0.0, 1), (0.5, 0.2, 10));
    assert!(d.se.is_nan());
    assert_eq!(d.direction(), Direction::Undecided);
    assert!(d.describe("cm").contains("no standard error"));
}

#[test]
fn the_near_claim_compares_10_with_15_cm() {
    let row = |distance_cm: f64, mean: f64, sd: f64| NearDistance {
        distance_cm,
        preset: "calibrated".to_owned(),
        readout: Default::default(),
        n: 10,
        drift_mean_cm: mean,
        drift_sd_cm: sd,
    };
    let rows = [
        row(5.0, 9.0, 0.1),
        row(10.0, 0.12, 0.05),
        row(15.0, 0.05, 0.02),
    ];
    let d = near_difference(&rows).unwrap();
    assert!((d.diff - 0.07).abs() < 1e-12);
    assert!((d.se - (0.0025_f64 / 10.0 + 0.0004 / 10.0).sqrt()).abs() < 1e-15);
    assert_eq!(d.direction(), Direction::Larger);
    assert!(near_difference(&rows[..2]).is_none());
}
