//! On the full simulated world: the rubber hand's estimate (SPEC.md
//! §1, "The rubber hand's estimate"), an extension of the paper, off by default. "With the
//! common-location latent on, synchronous stroking moves both estimates toward each other
//! and asynchronous stroking moves neither." Thresholds are the issue's (a sign, a shrinking
//! distance) and SPEC.md §5.3's ratio for "neither" (asynchronous below 20 % of
//! synchronous), never an earlier output of this code.
//!
//! Preset `calibrated` with `[estimator.rubber_hand]` at its defaults, 15 cm, modality
//! both, read-out `end`, seeds 1–5, both visuo-tactile readings.

use rhi::core::fe::{Modality, RubberHandConfig, VisuoTactile};
use rhi::experiment::{Condition, ExperimentConfig, Lab, TrialRow, sweep};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;
use std::sync::OnceLock;

const SEEDS: u64 = 5;

/// The default lab (preset `calibrated`, the latent off).
fn lab_off() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| Lab::new(ExperimentConfig::default()).unwrap())
}

/// The same lab (same g_v, same streams) with the rubber hand's latent on.
fn lab_on() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| {
        let mut config = lab_off().config().clone();
        config.estimator.rubber_hand = Some(RubberHandConfig::default());
        lab_off().with_config(config).unwrap()
    })
}

fn rows(lab: &Lab, synchrony: Synchrony, variant: VisuoTactile) -> Vec<TrialRow> {
    let conditions: Vec<Condition> = (1..=SEEDS)
        .map(|seed| Condition {
            distance_cm: 15.0,
            side: Side::Medial,
            modality: Modality::Both,
            synchrony,
            variant,
            seed,
            params: Default::default(),
        })
        .collect();
    sweep(lab, &conditions, &|| {}).unwrap()
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = values.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// Synchronous stroking at 15 cm: in every trial the own-hand estimate moves toward the
/// fake hand (a positive drift) and the rubber hand's estimate toward the real hand (a
/// positive visual drift), so the distance between the two estimates along the line
/// between the hands, 15 − drift − visual drift, is below the true 15 cm.
#[test]
fn synchronous_stroking_moves_both_estimates_toward_each_other() {
    for variant in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        for r in rows(lab_on(), Synchrony::Synchronous, variant) {
            let what = format!("{variant:?} seed {}", r.seed);
            assert!(r.drift_cm > 0.0, "{what}: own hand {} cm", r.drift_cm);
            assert!(
                r.visual_drift_cm > 0.0,
                "{what}: rubber hand {} cm",
                r.visual_drift_cm
            );
            let gap = r.distance_cm - r.drift_cm - r.visual_drift_cm;
            assert!(gap < r.distance_cm, "{what}: {gap} cm apart");
        }
    }
}

/// Asynchronous stroking moves neither: the mean visual drift and the mean own-hand drift
/// (latent on) over the seeds are below 20 % of the synchronous ones (SPEC.md §5.3's
/// ratio), and the own hand's asynchronous drift with the latent on is within
/// `OWN_HAND_BOUND_CM` of the same trials with it off.
#[test]
fn asynchronous_stroking_moves_neither_estimate() {
    // The coupling's weight h_t = exp(−b2·δ²) is below e^−6.25 for δ ≥ 0.5 s.
    // Measured over seeds 1–5: at most 1.3e-6 cm; the bound leaves a factor of ~80.
    const OWN_HAND_BOUND_CM: f64 = 1e-4;
    for variant in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let sync = rows(lab_on(), Synchrony::Synchronous, variant);
        let on = rows(lab_on(), Synchrony::Asynchronous, variant);
        let off = rows(lab_off(), Synchrony::Asynchronous, variant);
        let visual_sync = mean(sync.iter().map(|r| r.visual_drift_cm));
        let visual_async = mean(on.iter().map(|r| r.visual_drift_cm));
        let own_sync = mean(sync.iter().map(|r| r.drift_cm));
        let own_async = mean(on.iter().map(|r| r.drift_cm));
        eprintln!(
            "{variant:?}: visual sync {visual_sync:.4} async {visual_async:.4}; own sync \
             {own_sync:.4} async {own_async:.4}"
        );
        assert!(
            visual_async.abs() < 0.2 * visual_sync,
            "{variant:?}: visual drift async {visual_async} vs sync {visual_sync} cm"
        );
        assert!(
            own_async.abs() < 0.2 * own_sync,
            "{variant:?}: own-hand drift async {own_async} vs sync {own_sync} cm"
        );
        for (a, b) in on.iter().zip(&off) {
            assert_eq!(a.seed, b.seed);
            assert!(b.visual_drift_cm.is_nan(), "off: no visual drift");
            let diff = (a.drift_cm - b.drift_cm).abs();
            eprintln!("{variant:?} seed {}: on − off {diff:.2e} cm", a.seed);
            assert!(
                diff < OWN_HAND_BOUND_CM,
                "{variant:?} seed {}: {} (on) vs {} (off) cm",
                a.seed,
                a.drift_cm,
                b.drift_cm
            );
        }
    }
}

/// Off by default: every preset's estimator has no rubber hand's latent, and a default
/// trial's visual drift is NaN (absent from printed tables).
#[test]
fn the_latent_is_off_by_default() {
    assert!(ExperimentConfig::default().estimator.rubber_hand.is_none());
    for preset in ["paper", "calibrated", "slow"] {
        let config = ExperimentConfig::with_preset(preset).unwrap();
        assert!(config.estimator.rubber_hand.is_none(), "{preset}");
    }
    let r = &rows(lab_off(), Synchrony::Synchronous, VisuoTactile::Likelihood)[0];
    assert!(r.visual_drift_cm.is_nan());
}

/// `[estimator.rubber_hand]` switches it on with its defaults; its keys are checked and
/// its errors name the key.
#[test]
fn the_toml_table_switches_it_on_and_errors_name_the_key() {
    let on = ExperimentConfig::from_toml_str("[estimator.rubber_hand]\n", "calibrated", "t.toml")
        .unwrap();
    assert_eq!(on.estimator.rubber_hand, Some(RubberHandConfig::default()));
    let set = ExperimentConfig::from_toml_str(
        "[estimator.rubber_hand]\nsigma_r = 0.5\nsigma_o = 3.0\n",
        "calibrated",
        "t.toml",
    )
    .unwrap();
    assert_eq!(
        set.estimator.rubber_hand,
        Some(RubberHandConfig {
            sigma_r: 0.5,
            sigma_o: 3.0
        })
    );
    for (text, key) in [
        (
            "[estimator.rubber_hand]\nsigma_r = -1.0\n",
            "rubber_hand.sigma_r",
        ),
        (
            "[estimator.rubber_hand]\nsigma_o = 0.0\n",
            "rubber_hand.sigma_o",
        ),
        (
            "[estimator.rubber_hand]\nsigma_o = 50.0\n",
            "rubber_hand.sigma_o",
        ),
        ("[estimator.rubber_hand]\nsigma_x = 1.0\n", "sigma_x"),
        ("[estimator.rubber_hand]\nsigma_r = \"one\"\n", "line 2"),
    ] {
        let err = ExperimentConfig::from_toml_str(text, "calibrated", "t.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(key) && err.contains("t.toml"),
            "{text:?}: {err}"
        );
    }
}

/// `--rubber-hand-latent` on the command line switches it on; `rhi trial` then prints the
/// visual drift and its JSON row carries it; without the flag the row's is null.
#[test]
fn the_command_line_flag_switches_it_on() {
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
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("rubber-hand-cli-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    let json = run(&["trial", "--rubber-hand-latent", "--json", "--out", out]);
    let row: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(row["visual_drift_cm"].as_f64().unwrap() > 0.0, "{json}");
    let text = run(&["trial", "--rubber-hand-latent", "--out", out]);
    assert!(text.contains("visual drift"), "{text}");
    let json = run(&["trial", "--json", "--out", out]);
    let row: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(row["visual_drift_cm"].is_null(), "{json}");
    let text = run(&["trial", "--out", out]);
    assert!(!text.contains("visual drift"), "{text}");
    let printed = run(&["sweep", "--print-config", "--rubber-hand-latent"]);
    assert!(
        printed.contains("[estimator.rubber_hand]\nsigma_r = 1.0\nsigma_o = 2.0"),
        "{printed}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
