//! Writes a small sample trial log, the file `python/tests/test_mcap_reader.py` reads.
//!
//! ```text
//! cargo run -q -p rhi-sim --example write_sample_log -- sample.mcap
//! ```
//!
//! Contract with the Python test: 20 samples at 20 Hz (t = 0, 0.05, …, 0.95 s) on each of
//! the 11 sampled topics, and 4 messages on `/touch/events` (visual onset, tactile onset,
//! visual end, tactile end), 224 messages in all; one metadata record `sample`.

use std::collections::BTreeMap;
use std::process::ExitCode;

use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rhi_sim::camera::{Camera, CameraConfig};
use rhi_view::ViewError;
use rhi_view::log::{
    Belief, ErrorUnits, FreeEnergy, HandPixel, Joints, Prior, SkinProximity, TouchEvent, TouchKind,
    TouchLikelihood, TrialLog, VisualPrediction, topics,
};

const STEPS: u32 = 20;
const DT_S: f64 = 0.05;

fn write(path: &str) -> Result<(), ViewError> {
    let camera = Camera::new(CameraConfig::default())?;
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut log = TrialLog::create(path)?;
    log.write_metadata(
        "sample",
        BTreeMap::from([
            ("steps".to_owned(), STEPS.to_string()),
            ("dt_s".to_owned(), DT_S.to_string()),
        ]),
    )?;
    let events = [
        (0.30, TouchKind::VisualOnset),
        (0.35, TouchKind::TactileOnset),
        (0.80, TouchKind::VisualEnd),
        (0.85, TouchKind::TactileEnd),
    ];
    for k in 0..STEPS {
        let t = f64::from(k) * DT_S;
        let q = vec![0.1 * t, -1.2 + 0.05 * t, 1.5 - 0.1 * t];
        log.write(
            topics::JOINTS_TRUE,
            t,
            &Joints {
                angles_rad: q.clone(),
            },
        )?;
        let measured = q.iter().map(|a| a + 0.005 * (t * 7.0).sin()).collect();
        log.write(
            topics::JOINTS_MEASURED,
            t,
            &Joints {
                angles_rad: measured,
            },
        )?;

        // The own hand sweeps across the table; the fake one lies 0.2 m further along x.
        let own = Point3::new(-0.2 + 0.2 * t, -0.45, 0.02);
        let fake = own + nalgebra::Vector3::new(0.2, 0.0, 0.0);
        let own_msg = HandPixel::new(&camera, &own, camera.observe(&own, 1.0, &mut rng));
        log.write(topics::HAND_OWN_PX, t, &own_msg)?;
        let fake_msg = HandPixel::new(&camera, &fake, camera.observe(&fake, 1.0, &mut rng));
        log.write(topics::HAND_FAKE_PX, t, &fake_msg)?;

        let touching = (0.35..0.85).contains(&t);
        let proximity = (0..117)
            .map(|i| {
                if touching && i == 58 {
                    0.95
                } else {
                    0.01 + 1e-4 * f64::from(i)
                }
            })
            .collect();
        let touch = if touching { 1.0 } else { 0.0 };
        log.write(
            topics::SKIN_PROXIMITY,
            t,
            &SkinProximity { proximity, touch },
        )?;
        for (event_t, kind) in events {
            if (event_t - t).abs() < 1e-9 {
                let event = TouchEvent {
                    kind,
                    time_s: event_t,
                    stroke: Some(0),
                };
                log.write(topics::TOUCH_EVENTS, t, &event)?;
            }
        }

        let x_hat: Vec<f64> = q.iter().map(|a| a + 0.2 * (-t).exp()).collect();
        let belief = Belief {
            x_hat_rad: x_hat.clone(),
            end_effector_m: Some([own.x, own.y, own.z]),
        };
        log.write(topics::ESTIMATOR_BELIEF, t, &belief)?;
        log.write(topics::ESTIMATOR_PRIOR, t, &Prior { mu_x_rad: x_hat })?;
        let e = 0.2 * (-t).exp();
        let errors = ErrorUnits {
            e_x: vec![e; 3],
            e_p: vec![-e; 3],
            e_v: vec![],
            e_vt: vec![0.0],
        };
        log.write(topics::ESTIMATOR_ERRORS, t, &errors)?;
        let pixel_uv = camera.project(&own).pixel_uv;
        let g_v = VisualPrediction {
            normalised: camera.pixel_to_normalised(pixel_uv),
            pixel_uv,
        };
        log.write(topics::ESTIMATOR_G_V, t, &g_v)?;
        let g_t = TouchLikelihood {
            g_t: if touching { 0.3 } else { 0.0 },
            s_t: touch,
            synchrony_s: (t >= 0.35).then_some(0.05),
        };
        log.write(topics::ESTIMATOR_G_T, t, &g_t)?;
        log.write(
            topics::ESTIMATOR_FREE_ENERGY,
            t,
            &FreeEnergy { f: -1.5 * e * e },
        )?;
    }
    log.finish()?;
    Ok(())
}

fn main() -> ExitCode {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: write_sample_log PATH");
        return ExitCode::from(2);
    };
    match write(&path) {
        Ok(()) => {
            println!("{path}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("write_sample_log: {e}");
            ExitCode::FAILURE
        }
    }
}
