//! Active inference (SPEC.md "Action (active inference)"): the closed-loop trial
//! with the action off is the perceptual trial, row for row; with the action on, what the
//! true arm does under synchronous and asynchronous stroking, and the clamped arm's force.
//! Thresholds are the issue's; the bounds are measured over seeds and stated where they
//! are asserted.

use rhi::core::fe::{Modality, VisuoTactile};
use rhi::experiment::{ActionRow, ActionTrialConfig};
use rhi::experiment::{Cancel, Condition, ExperimentConfig, Lab, TrialOptions};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;
use std::sync::OnceLock;

fn lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| Lab::new(ExperimentConfig::default()).expect("default lab"))
}

fn condition(distance_cm: f64, synchrony: Synchrony, modality: Modality, seed: u64) -> Condition {
    Condition {
        distance_cm,
        side: Side::Medial,
        modality,
        synchrony,
        variant: VisuoTactile::Likelihood,
        seed,
        params: Default::default(),
    }
}

fn closed(c: &Condition, action: &ActionTrialConfig) -> ActionRow {
    lab()
        .run_closed_loop(c, action, &TrialOptions::default())
        .map(|o| o.row)
        .unwrap()
}

#[test]
fn action_off_gives_every_row_of_the_replication_unchanged() {
    let lab = lab();
    let conditions = lab.config().grid.conditions();
    assert!(conditions.len() >= 420, "{}", conditions.len());
    let off = ActionTrialConfig::default();
    for c in &conditions {
        let old = lab.run_trial(c, &TrialOptions::default()).unwrap().row;
        let new = lab
            .run_closed_loop(c, &off, &TrialOptions::default())
            .map(|o| o.row)
            .unwrap();
        // Debug prints every f64 exactly (NaN included, which == would not compare).
        assert_eq!(format!("{old:?}"), format!("{:?}", new.row), "{c:?}");
        assert_eq!(new.true_displacement_cm, 0.0);
        assert!(new.force_toward_fake_n.is_nan());
    }
}

const SEEDS: u64 = 10;

struct Measured {
    displacement_cm: Vec<f64>,
    peak_cm: Vec<f64>,
    force_n: Vec<f64>,
    max_command: f64,
}

fn measure(distance_cm: f64, synchrony: Synchrony, modality: Modality) -> Measured {
    let (free, clamped) = (ActionTrialConfig::on(false), ActionTrialConfig::on(true));
    let mut m = Measured {
        displacement_cm: Vec::new(),
        peak_cm: Vec::new(),
        force_n: Vec::new(),
        max_command: 0.0,
    };
    for seed in 0..SEEDS {
        let c = condition(distance_cm, synchrony, modality, seed);
        let a = closed(&c, &free);
        let f = closed(&c, &clamped);
        m.displacement_cm.push(a.true_displacement_cm);
        m.peak_cm.push(a.peak_true_displacement_cm);
        m.force_n.push(f.force_toward_fake_n);
        m.max_command = m
            .max_command
            .max(a.max_command_rad_s)
            .max(f.max_command_rad_s);
        // Clamped, the arm does not move.
        assert_eq!(f.true_displacement_cm, 0.0);
    }
    m
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Active drift and force, seeds 0–9, the default gain (2), preset `calibrated`, the
/// likelihood reading, medial side. Measured when written (mean, range over seeds):
/// - true end-effector displacement toward the fake arm, stimulation start to trial end:
///   synchronous 15 cm 1.020 cm (0.904 to 1.137), 40 cm 0.190 cm (0.093 to 0.249),
///   asynchronous 15 cm 0.010 cm (−0.081 to 0.081; largest |.| at any moment 0.118),
///   proprioception only 0.010 cm (−0.081 to 0.081; at any moment 0.118): the same
///   trials' settling (the belief still rings from its 0.2 rad start at 5 s) and noise;
/// - clamped, the force toward the fake arm: synchronous 15 cm 1.358 N (1.172 to
///   1.519), 40 cm 0.288 N (0.130 to 0.367), asynchronous 0.057 N (−0.093 to 0.135),
///   proprioception only 0.056 N (−0.093 to 0.135);
/// - the largest command |a| in any of these trials: 0.0052 rad/s.
///
/// The issue hoped for "about zero" force under asynchronous stroking. Per seed it is up
/// to 0.135 N, but that is the force without any touch at all (the settle's residue), so
/// what asynchronous stroking adds is about nothing (|added| < 0.001 N on every seed):
/// that is what is asserted, against 10 % of the synchronous force.
#[test]
fn synchronous_stroking_moves_and_pushes_the_true_arm_toward_the_fake_one() {
    let sync15 = measure(15.0, Synchrony::Synchronous, Modality::Both);
    let sync40 = measure(40.0, Synchrony::Synchronous, Modality::Both);
    let async15 = measure(15.0, Synchrony::Asynchronous, Modality::Both);
    let alone = measure(15.0, Synchrony::Synchronous, Modality::Proprioception);
    let vt_sync15 = measure(15.0, Synchrony::Synchronous, Modality::VisuoTactile);
    let vt_async15 = measure(15.0, Synchrony::Asynchronous, Modality::VisuoTactile);
    for (label, m) in [
        ("sync 15", &sync15),
        ("sync 40", &sync40),
        ("async 15", &async15),
        ("proprioception only", &alone),
        ("visuo-tactile only, sync 15", &vt_sync15),
        ("visuo-tactile only, async 15", &vt_async15),
    ] {
        eprintln!(
            "{label}: displacement {:.4} cm (min {:.4}, max |.| {:.4}, peak |.| {:.4}); \
             clamped force {:.4} N (min {:.4}, max {:.4}); max |a| {:.5} rad/s",
            mean(&m.displacement_cm),
            m.displacement_cm
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            max_abs(&m.displacement_cm),
            max_abs(&m.peak_cm),
            mean(&m.force_n),
            m.force_n.iter().copied().fold(f64::INFINITY, f64::min),
            m.force_n.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            m.max_command
        );
    }
    // The motion of proprioceptive noise (and settling) alone: the largest |displacement|
    // of any moment of the stimulation over the seeds.
    let noise_cm = max_abs(&alone.peak_cm);
    for seed in 0..SEEDS as usize {
        // Synchronous at 15 cm: toward the fake arm, beyond the noise, on every seed ...
        assert!(sync15.displacement_cm[seed] > 2.0 * noise_cm, "seed {seed}");
        // ... more than at 40 cm, which is toward it too.
        assert!(
            sync40.displacement_cm[seed] < sync15.displacement_cm[seed],
            "seed {seed}"
        );
        assert!(sync40.displacement_cm[seed] > 0.0, "seed {seed}");
        // Asynchronous: within the motion of proprioception alone, at every moment (the
        // bound: the largest |displacement| of the proprioception-only trials over the
        // seeds, with 10 % slack), with both modalities and with the visuo-tactile one
        // alone.
        assert!(async15.peak_cm[seed].abs() <= noise_cm * 1.1, "seed {seed}");
        assert!(
            vt_async15.peak_cm[seed].abs() <= noise_cm * 1.1,
            "seed {seed}"
        );
        // Clamped: toward the fake arm under synchronous stroking ...
        assert!(sync15.force_n[seed] > 0.0 && sync40.force_n[seed] > 0.0);
        assert!(sync40.force_n[seed] < sync15.force_n[seed]);
        // ... and asynchronous stroking adds about nothing to the force without touch:
        // within 10 % of the synchronous force at 15 cm.
        let added = async15.force_n[seed] - alone.force_n[seed];
        assert!(
            added.abs() < 0.1 * sync15.force_n[seed],
            "seed {seed}: {added}"
        );
    }
    // The action stayed far inside the URDF's velocity limits (π rad/s).
    assert!(sync15.max_command < 0.1);
}

/// The force read-out inverts τ = Jᵀ F: a known force through a Jacobian of full rank
/// (3 × 3) and one with a redundant joint (3 × 4) comes back.
#[test]
fn the_end_effector_force_inverts_the_jacobian_transpose() {
    use rhi::experiment::end_effector_force;
    let force = [1.5, -0.7, 2.25];
    for n in [3usize, 4] {
        let jac: Vec<f64> = (0..3 * n)
            .map(|i| {
                ((i * 7 + 3) % 11) as f64 / 5.0 - 1.0 + if i % (n + 1) == 0 { 2.0 } else { 0.0 }
            })
            .collect();
        let tau: Vec<f64> = (0..n)
            .map(|d| (0..3).map(|r| jac[r * n + d] * force[r]).sum())
            .collect();
        let got = end_effector_force(&jac, &tau);
        for r in 0..3 {
            assert!((got[r] - force[r]).abs() < 1e-9, "n {n}: {got:?}");
        }
    }
}

/// `[action]` in a study file: its keys, unknown keys refused, the gain checked against the
/// stability bound with the key named, and a configuration without it serialised (and
/// hashed) as before.
#[test]
fn the_action_table_of_a_study_file() {
    let parsed = ExperimentConfig::from_toml_str(
        "[action]\nenabled = true\nclamped = true\ngain = 3.0\n",
        "calibrated",
        "test",
    )
    .unwrap();
    assert!(parsed.action.enabled && parsed.action.clamped);
    assert_eq!(parsed.action.gain, 3.0);
    let unknown = ExperimentConfig::from_toml_str("[action]\nspeed = 1.0\n", "calibrated", "test");
    assert!(unknown.is_err());
    let unstable = ExperimentConfig::from_toml_str("[action]\ngain = 50.0\n", "calibrated", "test")
        .and_then(|c| c.validate().map(|()| c));
    match unstable {
        // The file's origin, then the key.
        Err(rhi::experiment::ExperimentError::Config { key, .. }) => {
            assert_eq!(key, "test: action.gain")
        }
        other => panic!("{other:?}"),
    }
    let short = ExperimentConfig::from_toml_str(
        "[action]\nmax_velocity_rad_s = [1.0, 1.0]\n",
        "calibrated",
        "test",
    )
    .and_then(|c| c.validate().map(|()| c));
    match short {
        Err(rhi::experiment::ExperimentError::Config { key, .. }) => {
            assert_eq!(key, "test: action.max_velocity_rad_s")
        }
        other => panic!("{other:?}"),
    }
    // Off, the table is not serialised: the configuration's JSON (and hash) has no
    // `action` key.
    let json = serde_json::to_string(&ExperimentConfig::default()).unwrap();
    assert!(!json.contains("\"action\""), "{json}");
}

/// Reaching (the invariant, SPEC.md "Reaching"): a goal 10 cm from the true
/// end-effector in the world (horizontal, toward the default fake arm's side), projected
/// into the head camera's image, is the attractor of the belief in image space; the own
/// hand is visible; the belief starts 0.2 rad off on every estimated joint; the default
/// action gain (2) and goal gain (1/s). "Reached": the true end-effector (the simulated
/// arm's forward kinematics) within 1 cm of the goal's world point at some tick before
/// 5 s.
///
/// A negative result, measured when written (seeds 0–2, `cargo test --test
/// active_inference -- --nocapture reaching`): not reached. The distance goes 10 → 8.4 cm
/// (its minimum, near 2 s) → 14.5 cm at 5 s; the final image error is 49 px, the belief's
/// error 0.077 rad. The action, ȧ ∝ −e_p, accelerates the arm toward the belief: with the
/// belief 0.2 rad off it first drives the arm the wrong way, and the loop (a second-order
/// system without damping of its own) rings with a period of tens of seconds; over 60 s
/// the distance never falls below 4.4 cm (measured when written). The first-order belief
/// is left as it is, not tuned to pass: the second-order belief reaches (the next test).
///
/// Kept running as a strict expected failure (pytest's `xfail(strict=True)`): the test
/// passes while the invariant fails in the way documented, and fails (does not panic) the
/// day the goal is reached, so that this mark is then removed.
#[test]
#[should_panic(expected = "reaching invariant not met")]
fn reaching_a_visual_goal_from_a_wrong_belief() {
    use rhi::experiment::ReachOptions;
    let action = ActionTrialConfig::default();
    for seed in 0..3 {
        let options = ReachOptions {
            seed,
            ..ReachOptions::default()
        };
        let o = lab()
            .run_reaching(&options, &action, &Cancel::never())
            .unwrap();
        eprintln!(
            "seed {seed}: start {:.2} cm, final {:.2} cm, min {:.2} cm, reached at {:?} s, \
             final pixel error {:.2} px, final belief error {:.4} rad, max |a| {:.4} rad/s",
            o.start_distance_cm,
            o.final_distance_cm,
            o.min_distance_cm,
            o.reached_at_s,
            o.final_pixel_error_px,
            o.final_belief_error_rad,
            o.max_command_rad_s
        );
        assert!((o.start_distance_cm - 10.0).abs() < 1e-9);
        assert!(
            o.reached_at_s.is_some_and(|t| t < 5.0),
            "reaching invariant not met, seed {seed}: {o:?}"
        );
    }
}

/// Reaching with the second-order belief (SPEC.md "The second-order belief"): the
/// belief (x̂, x̂′) started at the encoders, the goal acting on x̂′, the action with its own
/// proprioceptive variance σ_a,p = 0.1 (Oliver et al.'s `var_a_encoders`) and the velocity
/// term; a joint goal 10 cm from the start, on both sides (the offset and its mirror), seeds
/// 10–19 (the SPEC's table is measured on seeds 0–9, examples/reaching.rs). The invariant:
/// the true end-effector within 1 cm of the goal's world point before 5 s, and within 1 cm
/// at every tick of the 5 s after.
#[test]
fn reaching_a_joint_goal_with_the_second_order_belief_from_the_encoders() {
    use rhi::core::fe::SecondOrderConfig;
    use rhi::experiment::{ReachGoal, ReachOptions};
    let action = ActionTrialConfig {
        sigma_p: Some(vec![0.1; 3]),
        second_order: Some(SecondOrderConfig::default()),
        ..ActionTrialConfig::default()
    };
    let home = lab()
        .world(lab().stream_config(0, Synchrony::Synchronous))
        .unwrap()
        .home_x();
    for side in [1.0, -1.0] {
        for seed in 10..20 {
            let goal: Vec<f64> = home
                .iter()
                .zip([0.1, -0.1, 0.1])
                .map(|(h, d)| h + side * d)
                .collect();
            let options = ReachOptions {
                seed,
                goal: Some(ReachGoal::Joints(goal)),
                duration_s: 10.0,
                belief_from_encoders: true,
                record: true,
                ..ReachOptions::default()
            };
            let o = lab()
                .run_reaching(&options, &action, &Cancel::never())
                .unwrap();
            let t0 = o.reached_at_s.filter(|&t| t < 5.0);
            let t0 = t0.unwrap_or_else(|| panic!("side {side}, seed {seed}: not reached: {o:?}"));
            let record = o.record.as_deref().unwrap();
            for step in record
                .iter()
                .filter(|s| s.time_s >= t0 && s.time_s <= t0 + 5.0)
            {
                let d = 100.0
                    * (0..3)
                        .map(|i| (step.end_effector_m[i] - o.goal_m[i]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                assert!(
                    d <= 1.0,
                    "side {side}, seed {seed}: {d:.3} cm at {} s (reached at {t0} s)",
                    step.time_s
                );
            }
            // The start was 10 cm away, and the belief's velocity stayed within ±5 °/s, so
            // the command did too (the action follows x̂′).
            assert!(o.start_distance_cm > 5.0, "{o:?}");
            assert!(o.max_command_rad_s < 0.1, "{o:?}");
        }
    }
}

/// A study file's second-order keys reach the trial: `[action.second_order]` with its
/// variances, and a step that would overshoot refused naming the key (in a study file and
/// given to a closed loop directly); `saturation` and `max_velocity_rad_s` together
/// refused.
#[test]
fn the_second_order_keys_of_a_study_file() {
    use rhi::core::fe::SecondOrderConfig;
    let parsed = ExperimentConfig::from_toml_str(
        "[action]\nsigma_p = [0.1, 0.1, 0.1]\nsaturation = \"icub-configs\"\n\
         [action.second_order]\nsigma_dynamics = 0.1\nsigma_velocity = 0.2\n",
        "calibrated",
        "test",
    )
    .unwrap();
    parsed.validate().unwrap();
    let second = parsed.action.second_order.as_ref().unwrap();
    assert_eq!(second.sigma_dynamics, 0.1);
    assert_eq!(
        parsed.action.saturation,
        rhi::experiment::Saturation::IcubConfigs
    );
    let overshoot = ExperimentConfig::from_toml_str(
        "[action.second_order]\nsigma_dynamics = 0.02\n",
        "calibrated",
        "test",
    )
    .and_then(|c| c.validate().map(|()| c));
    match overshoot {
        Err(rhi::experiment::ExperimentError::Config { key, .. }) => {
            assert!(key.ends_with("action.second_order.sigma_dynamics"), "{key}")
        }
        other => panic!("{other:?}"),
    }
    // A closed loop given the table directly (as from Python) checks it too: at κ_a = 5 the
    // velocity term would overshoot (Δt·κ_a/σ_a,ṡ = 1.25).
    let fast = ActionTrialConfig {
        enabled: true,
        gain: 5.0,
        second_order: Some(SecondOrderConfig::default()),
        ..ActionTrialConfig::default()
    };
    let c = condition(15.0, Synchrony::Synchronous, Modality::Both, 1);
    match lab().run_closed_loop(&c, &fast, &TrialOptions::default()) {
        Err(rhi::experiment::ExperimentError::Config { key, .. }) => {
            assert_eq!(key, "action.sigma_velocity")
        }
        other => panic!("{:?}", other.map(|o| o.row)),
    }
    let both = ExperimentConfig::from_toml_str(
        "[action]\nsaturation = \"icub-configs\"\nmax_velocity_rad_s = [1.0, 1.0, 1.0]\n",
        "calibrated",
        "test",
    )
    .and_then(|c| c.validate().map(|()| c));
    match both {
        Err(rhi::experiment::ExperimentError::Config { key, .. }) => {
            assert!(key.ends_with("action.saturation"), "{key}")
        }
        other => panic!("{other:?}"),
    }
}

/// Misdetections of the own hand: with `noise.own_hand_miss_rate = 0.1` about a tenth of
/// the frames that see the hand lose it (binomial, within 4 SD over 600 ticks), the rest
/// of the stream is the default's (the other random streams are untouched), and a rate
/// outside [0, 1) is refused naming the key.
#[test]
fn a_miss_rate_drops_that_share_of_the_own_hands_frames() {
    let mut config = lab().stream_config(3, Synchrony::Synchronous);
    let mut plain = lab().world(config.clone()).unwrap();
    config.noise.own_hand_miss_rate = 0.1;
    let mut missing = lab().world(config.clone()).unwrap();
    let (mut seen, mut missed) = (0usize, 0usize);
    for _ in 0..600 {
        let a = plain.tick().unwrap();
        let b = missing.tick().unwrap();
        assert_eq!(a.sensations.joints_rad, b.sensations.joints_rad);
        if let Some(hand) = a.sensations.own_hand {
            seen += 1;
            match b.sensations.own_hand {
                Some(other) => assert_eq!(hand, other),
                None => missed += 1,
            }
        }
    }
    let n = seen as f64;
    let sd = (n * 0.1 * 0.9).sqrt();
    assert!(seen > 500, "{seen}");
    assert!(
        (missed as f64 - 0.1 * n).abs() < 4.0 * sd,
        "{missed} of {seen} missed"
    );
    for bad in [1.0, -0.1, f64::NAN] {
        config.noise.own_hand_miss_rate = bad;
        match lab().world(config.clone()) {
            Err(e) => assert!(e.to_string().contains("noise.own_hand_miss_rate"), "{e}"),
            Ok(_) => panic!("miss rate {bad} accepted"),
        }
    }
}

/// The reaching trial's record: the goal's world point is 10 cm from the start, the goal's
/// pixel is the camera's projection of it, the record's first true end-effector is the
/// start, the commands stay within the URDF's velocity limits, and the belief's end-effector
/// is the forward kinematics of the recorded belief.
#[test]
fn the_reaching_record_is_consistent_with_the_kinematics_and_the_camera() {
    use rhi::experiment::ReachOptions;
    let options = ReachOptions {
        duration_s: 1.0,
        record: true,
        ..ReachOptions::default()
    };
    let o = lab()
        .run_reaching(&options, &ActionTrialConfig::default(), &Cancel::never())
        .unwrap();
    let record = o.record.as_ref().unwrap();
    assert_eq!(record.len(), 20);
    let world = lab()
        .world(lab().stream_config(0, Synchrony::Synchronous))
        .unwrap();
    let arm = world.arm();
    let p = nalgebra::Point3::from(o.goal_m);
    let px = world.camera().project(&p).pixel_uv;
    assert!((px[0] - o.goal_px[0]).abs() < 1e-9 && (px[1] - o.goal_px[1]).abs() < 1e-9);
    let home = arm.end_effector_x(&world.home_x()).unwrap();
    let start: f64 = (0..3)
        .map(|i| (o.goal_m[i] - home[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!((start - 0.10).abs() < 1e-12, "{start}");
    for step in record {
        let b = arm.end_effector_x(&step.belief_rad).unwrap();
        for i in 0..3 {
            assert!((b[i] - step.believed_end_effector_m[i]).abs() < 1e-12);
        }
        // The true end-effector also reflects the unestimated joints (held by a zero
        // velocity command, they move a little; measured when written: ≤ 2.5 µm over the
        // first second): within 10 µm of the estimated joints' forward kinematics.
        let t = arm.end_effector_x(&step.joints_rad).unwrap();
        let gap: f64 = (0..3)
            .map(|i| (t[i] - step.end_effector_m[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(gap < 1e-5, "{gap}");
        assert!(
            step.command_rad_s
                .iter()
                .all(|a| a.abs() <= std::f64::consts::PI)
        );
    }
}

/// The goal's keys of `[action]`: typed errors naming the key.
#[test]
fn the_goal_keys_of_the_action_table() {
    let key_of = |toml: &str| match ExperimentConfig::from_toml_str(toml, "calibrated", "test")
        .and_then(|c| c.validate().map(|()| c))
    {
        Err(rhi::experiment::ExperimentError::Config { key, .. }) => key,
        other => panic!("{toml}: {other:?}"),
    };
    assert_eq!(
        key_of("[action]\ngoal_gain = -1.0\n"),
        "test: action.goal_gain"
    );
    assert_eq!(
        key_of("[action]\ngoal_gain = 20.0\n"),
        "test: action.goal_gain"
    );
    assert_eq!(
        key_of("[action]\ngoal_joint_rad = [0.1, 0.2]\n"),
        "test: action.goal_joint_rad"
    );
    assert_eq!(
        key_of("[action]\ngoal_px = [300.0, 200.0]\ngoal_joint_rad = [0.1, 0.2, 0.3]\n"),
        "test: action.goal_px"
    );
    let ok = ExperimentConfig::from_toml_str(
        "[action]\ngoal_px = [300.0, 200.0]\ngoal_gain = 2.0\n",
        "calibrated",
        "test",
    )
    .unwrap();
    ok.validate().unwrap();
    assert_eq!(ok.action.goal_px, Some([300.0, 200.0]));
    // A goal is for reaching: the rubber-hand closed loop refuses it, naming the key.
    let c = condition(15.0, Synchrony::Synchronous, Modality::Both, 0);
    match lab()
        .run_closed_loop(&c, &ok.action, &TrialOptions::default())
        .map(|o| o.row)
    {
        Err(rhi::experiment::ExperimentError::Config { key, .. }) => {
            assert_eq!(key, "action.goal_px")
        }
        other => panic!("{other:?}"),
    }
}

/// The closed-loop trial's per-step action record: the row is the same with and without
/// it, and under the clamp the recorded torques give the row's force (their mean over the
/// stimulation through the Jacobian).
#[test]
fn the_closed_loop_record_changes_nothing_and_holds_the_torques() {
    let c = condition(15.0, Synchrony::Synchronous, Modality::Both, 1);
    for clamped in [false, true] {
        let action = ActionTrialConfig::on(clamped);
        let plain = lab()
            .run_closed_loop(&c, &action, &TrialOptions::default())
            .map(|o| o.row)
            .unwrap();
        let recorded = lab()
            .run_closed_loop(
                &c,
                &action,
                &TrialOptions {
                    record: true,
                    ..TrialOptions::default()
                },
            )
            .unwrap();
        assert_eq!(format!("{plain:?}"), format!("{:?}", recorded.row));
        let record = recorded.record.unwrap();
        assert_eq!(record.len(), lab().n_ticks());
        let acting: Vec<_> = record
            .iter()
            .filter(|s| s.command_rad_s.iter().any(|a| *a != 0.0))
            .collect();
        assert!(!acting.is_empty());
        if clamped {
            assert!(
                acting
                    .iter()
                    .any(|s| s.torques_nm.iter().any(|t| *t != 0.0))
            );
            // Clamped, the true end-effector stays where it was.
            let first = record[0].end_effector_m;
            assert!(record.iter().all(|s| s.end_effector_m == first));
        }
    }
}

/// The closed-loop sweep (what `rhi sweep` runs with `[action] enabled = true`): its rows
/// are the single trials', in the conditions' order, and its table is the trial table's
/// columns, value for value, followed by the action's.
#[test]
fn the_closed_loop_sweep_extends_the_trial_table() {
    use rhi::experiment::output::csv_bytes;
    use rhi::experiment::sweep_closed_loop;
    let conditions = [
        condition(15.0, Synchrony::Synchronous, Modality::Both, 0),
        condition(40.0, Synchrony::Asynchronous, Modality::Both, 1),
    ];
    let action = ActionTrialConfig::on(false);
    let rows =
        sweep_closed_loop(lab(), &conditions, &action, &|_, _| {}, &Cancel::never()).unwrap();
    for (c, row) in conditions.iter().zip(&rows) {
        assert_eq!(format!("{row:?}"), format!("{:?}", closed(c, &action)));
    }
    let path = std::path::Path::new("trials.csv");
    let table = String::from_utf8(csv_bytes(&rows, path).unwrap()).unwrap();
    let trial_rows: Vec<_> = rows.iter().map(|r| r.row.clone()).collect();
    let trials = String::from_utf8(csv_bytes(&trial_rows, path).unwrap()).unwrap();
    let action_columns = [
        "action",
        "clamped",
        "true_displacement_cm",
        "peak_true_displacement_cm",
        "force_toward_fake_n",
        "max_command_rad_s",
    ];
    for (line, trial_line) in table.lines().zip(trials.lines()) {
        let cells: Vec<&str> = line.split(',').collect();
        let trial_cells: Vec<&str> = trial_line.split(',').collect();
        assert_eq!(cells.len(), trial_cells.len() + action_columns.len());
        assert_eq!(&cells[..trial_cells.len()], trial_cells.as_slice());
    }
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    assert_eq!(
        &header[header.len() - action_columns.len()..],
        action_columns
    );
}

/// The closed-loop trial's MCAP log (commands, torques, the true end-effector's
/// path): logging changes no number of the row; every step's true end-effector is the
/// forward kinematics of the logged true joints; the logged displacement is the horizontal
/// projection of the logged path on the fake arm's direction since the stimulation's start;
/// every command is within the URDF's velocity limit; clamped, the logged path stands still
/// and the mean of the logged forces is the row's force.
#[test]
fn the_closed_loop_log_holds_the_action_path_and_force() {
    use rhi::view::log::{read, topics};
    let dir = std::env::temp_dir().join(format!("rhi-action-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let c = condition(15.0, Synchrony::Synchronous, Modality::Both, 1);
    let live = lab().live_world(&c).unwrap();
    let arm = live.world().arm().clone();
    let direction = live.view().arm().direction();
    let limits: Vec<f64> = arm.robot().chain_joints().map(|j| j.velocity).collect();
    for clamped in [false, true] {
        let action = ActionTrialConfig::on(clamped);
        let path = dir.join(format!("clamped-{clamped}.mcap"));
        let outcome = lab()
            .run_closed_loop(
                &c,
                &action,
                &TrialOptions {
                    mcap: Some(path.clone()),
                    image_rate_hz: Some(0.0),
                    ..TrialOptions::default()
                },
            )
            .unwrap();
        let written = outcome.log.clone().unwrap();
        assert_eq!(written, path);
        // ActionRow's equality takes a NaN (the free arm's force) as equal to a NaN.
        assert_eq!(outcome.row, closed(&c, &action), "clamped {clamped}");
        let log = read(&path).unwrap();
        let of = |topic: &str| -> Vec<&serde_json::Value> {
            log.messages
                .iter()
                .filter(|m| m.topic == topic)
                .map(|m| &m.data)
                .collect()
        };
        for info in topics::ALL.iter().chain(topics::ACTION) {
            assert!(!of(info.name).is_empty(), "{} missing", info.name);
        }
        let chain = of("/joints/chain");
        let ee = of("/action/end_effector");
        assert_eq!(chain.len(), ee.len());
        let vec3 = |v: &serde_json::Value| -> [f64; 3] {
            let a: Vec<f64> = serde_json::from_value(v.clone()).unwrap();
            [a[0], a[1], a[2]]
        };
        let mut start: Option<[f64; 3]> = None;
        let (mut forces, mut first) = (Vec::new(), None::<[f64; 3]>);
        for (q, e) in chain.iter().zip(&ee) {
            let q: Vec<f64> = serde_json::from_value(q["angles_rad"].clone()).unwrap();
            let p = vec3(&e["position_m"]);
            let fk = arm.end_effector(&q).unwrap();
            for (a, b) in p.iter().zip([fk.x, fk.y, fk.z]) {
                assert!((a - b).abs() < 1e-6, "{p:?} against FK {fk:?}");
            }
            if let Some(d) = e["displacement_toward_fake_cm"].as_f64() {
                let s = *start.get_or_insert(p);
                let expected =
                    100.0 * ((p[0] - s[0]) * direction[0] + (p[1] - s[1]) * direction[1]);
                assert!((d - expected).abs() < 1e-9, "{d} against {expected}");
                let first = *first.get_or_insert(p);
                if clamped {
                    for (a, b) in p.iter().zip(first) {
                        assert!((a - b).abs() < 1e-4, "the clamped arm moved: {p:?}");
                    }
                }
            }
            if let Some(f) = e["force_toward_fake_n"].as_f64() {
                forces.push(f);
            }
        }
        assert!(start.is_some(), "no displacement was logged");
        for m in of("/action/command") {
            let a: Vec<f64> = serde_json::from_value(m["command_rad_s"].clone()).unwrap();
            for (d, &i) in arm.estimated_indices().iter().enumerate() {
                assert!(a[d].abs() <= limits[i], "{a:?}");
            }
        }
        assert_eq!(
            of("/action/command").len(),
            of("/action/torques").len(),
            "one torque message per command"
        );
        if clamped {
            let mean = forces.iter().sum::<f64>() / forces.len() as f64;
            assert!(
                (mean - outcome.row.force_toward_fake_n).abs() < 1e-9,
                "{mean} against {}",
                outcome.row.force_toward_fake_n
            );
            assert!(mean > 0.0, "the force points toward the fake arm");
        } else {
            assert!(forces.is_empty(), "a free arm logs no force");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The noise figure of reaching draws every trial: one point per trial in (a), one per
/// reached trial in (b) (counted in the SVG), and writes the PNG beside it.
#[test]
fn the_reach_noise_figure_draws_every_trial() {
    use rhi::report::action::{ReachNoisePoint, reach_noise_figure};
    let dir = std::env::temp_dir().join(format!("rhi-reach-noise-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let points: Vec<ReachNoisePoint> = (0..7)
        .map(|k| ReachNoisePoint {
            noise_deg: [0.3, 5.0, 20.0, 40.0][k % 4],
            final_cm: 0.2 + k as f64,
            reached_s: (k % 3 != 0).then_some(1.5 + 0.1 * k as f64),
        })
        .collect();
    let files = reach_noise_figure(&dir.join("noise"), &points, 1.0).unwrap();
    let svg = files
        .iter()
        .find(|f| f.extension().is_some_and(|e| e == "svg"))
        .unwrap();
    let png = files
        .iter()
        .find(|f| f.extension().is_some_and(|e| e == "png"))
        .unwrap();
    let text = std::fs::read_to_string(svg).unwrap();
    let reached = points.iter().filter(|p| p.reached_s.is_some()).count();
    assert_eq!(text.matches("<circle").count(), points.len() + reached);
    assert!(std::fs::metadata(png).unwrap().len() > 1000);
    std::fs::remove_dir_all(&dir).unwrap();
}
