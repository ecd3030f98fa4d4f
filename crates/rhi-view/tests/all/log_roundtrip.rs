//! A trial log read back with the mcap crate's own reader.

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

use nalgebra::Point3;
use rhi_sim::camera::{Camera, CameraConfig};
use rhi_view::log::views::RobotDescription;
use rhi_view::log::{
    Belief, Drift, ErrorUnits, FreeEnergy, HandPixel, Joints, LogCompression, LogOptions, Prior,
    SkinProximity, TouchEvent, TouchKind, TouchLikelihood, TrialLog, VisualPrediction, topics,
};

fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("rhi-sim-{}-{name}.mcap", std::process::id()))
}

/// Joint angles at step k, with decimals that do not round-trip trivially.
fn angles(k: usize) -> Vec<f64> {
    let t = k as f64 * 0.05;
    vec![0.1 + 0.3 * t.sin(), -1.2 + 0.01 * t, 1.5 - 1.0 / 3.0 * t]
}

/// Writes `steps` samples at 20 Hz on every topic, plus two touch events per second.
fn write_trial(log: &mut TrialLog, camera: &Camera, steps: usize) {
    for k in 0..steps {
        let t = k as f64 * 0.05;
        log.write(
            topics::JOINTS_TRUE,
            t,
            &Joints {
                angles_rad: angles(k),
            },
        )
        .unwrap();
        let measured: Vec<f64> = angles(k).iter().map(|a| a + 0.005).collect();
        log.write(
            topics::JOINTS_MEASURED,
            t,
            &Joints {
                angles_rad: measured,
            },
        )
        .unwrap();
        let hand = Point3::new(0.1 * t, -0.45, 0.0);
        let seen = camera.project(&hand).pixel_uv;
        log.write(
            topics::HAND_OWN_PX,
            t,
            &HandPixel::new(camera, &hand, Some(seen)),
        )
        .unwrap();
        let behind = Point3::new(0.0, 1.0, 0.9); // behind the default camera
        log.write(
            topics::HAND_FAKE_PX,
            t,
            &HandPixel::new(camera, &behind, None),
        )
        .unwrap();
        let proximity: Vec<f64> = (0..117).map(|i| (i as f64 + t) / 200.0).collect();
        log.write(
            topics::SKIN_PROXIMITY,
            t,
            &SkinProximity {
                proximity,
                touch: 0.0,
            },
        )
        .unwrap();
        if k % 10 == 3 {
            let event = TouchEvent {
                kind: if k % 20 == 3 {
                    TouchKind::VisualOnset
                } else {
                    TouchKind::TactileOnset
                },
                time_s: t - 0.01,
                stroke: Some((k / 20) as u32),
            };
            log.write(topics::TOUCH_EVENTS, t, &event).unwrap();
        }
        let belief = Belief {
            x_hat_rad: angles(k),
            end_effector_m: Some([0.1, -0.45, t]),
        };
        log.write(topics::ESTIMATOR_BELIEF, t, &belief).unwrap();
        log.write(
            topics::ESTIMATOR_PRIOR,
            t,
            &Prior {
                mu_x_rad: angles(k),
            },
        )
        .unwrap();
        let errors = ErrorUnits {
            e_x: vec![t; 3],
            e_p: vec![-t; 3],
            e_v: vec![],
            e_vt: vec![0.5 * t],
        };
        log.write(topics::ESTIMATOR_ERRORS, t, &errors).unwrap();
        let g_v = VisualPrediction {
            normalised: [0.5, t],
            pixel_uv: [320.0, 640.0 * t],
        };
        log.write(topics::ESTIMATOR_G_V, t, &g_v).unwrap();
        let g_t = TouchLikelihood {
            g_t: t / 10.0,
            s_t: 1.0,
            synchrony_s: (k > 3).then_some(0.07),
        };
        log.write(topics::ESTIMATOR_G_T, t, &g_t).unwrap();
        log.write(topics::ESTIMATOR_FREE_ENERGY, t, &FreeEnergy { f: -t * t })
            .unwrap();
        let mut chain = angles(k);
        chain.extend([0.0, 0.5, -0.5]);
        log.write(topics::JOINTS_CHAIN, t, &Joints { angles_rad: chain })
            .unwrap();
        let drift = Drift {
            drift_cm: t,
            visual_drift_cm: (k % 2 == 0).then_some(-t),
        };
        log.write(topics::TRIAL_DRIFT, t, &drift).unwrap();
        if k == 0 {
            let urdf = RobotDescription {
                data: "<robot name=\"r\"/>".to_owned(),
            };
            log.write(topics::ROBOT_DESCRIPTION, t, &urdf).unwrap();
        }
    }
}

fn close(a: f64, b: f64) -> bool {
    // serde_json's default float parser may be one ulp off; 1e-15 relative covers it.
    (a - b).abs() <= 1e-15 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn a_written_log_reads_back_with_topics_schemas_counts_order_and_values() {
    for compression in [
        LogCompression::Zstd,
        LogCompression::Lz4,
        LogCompression::None,
    ] {
        let path = temp_path(&format!("roundtrip-{compression:?}"));
        let camera = Camera::new(CameraConfig::default()).unwrap();
        let steps = 40; // 2 s at 20 Hz
        let mut log = TrialLog::create_with(
            &path,
            LogOptions {
                compression,
                chunk_size_bytes: 8 * 1024,
                ..Default::default()
            },
        )
        .unwrap();
        let mut meta = BTreeMap::new();
        meta.insert("seed".to_owned(), "17".to_owned());
        log.write_metadata("trial", meta).unwrap();
        write_trial(&mut log, &camera, steps);
        assert_eq!(log.messages_written(), 13 * 40 + 4 + 1);
        assert_eq!(log.finish().unwrap(), path);

        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("a finished file has a summary");
        let stats = summary.stats.as_ref().unwrap();
        assert_eq!(stats.message_count, 13 * 40 + 4 + 1);
        assert_eq!(stats.channel_count, 15);
        assert_eq!(
            stats.schema_count, 12,
            "Joints is shared by three topics, HandPixel by two"
        );
        assert_eq!(stats.message_start_time, 0);
        assert_eq!(stats.message_end_time, 1_950_000_000);
        assert!(
            summary.chunk_indexes.len() > 1,
            "small chunks: {}",
            summary.chunk_indexes.len()
        );
        assert_eq!(summary.metadata_indexes.len(), 1);
        let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
        assert_eq!(meta.name, "trial");
        assert_eq!(meta.metadata["seed"], "17");

        for channel in summary.channels.values() {
            let info = topics::ALL
                .iter()
                .find(|i| i.name == channel.topic)
                .unwrap();
            assert_eq!(channel.message_encoding, "json");
            let schema = channel.schema.as_ref().unwrap();
            assert_eq!(schema.name, info.schema_name);
            assert_eq!(schema.encoding, "jsonschema");
            assert_eq!(&schema.data[..], (info.schema)().as_bytes());
        }

        let mut per_topic: HashMap<String, Vec<(u64, u32, serde_json::Value)>> = HashMap::new();
        for message in mcap::MessageStream::new(&bytes).unwrap() {
            let message = message.unwrap();
            assert_eq!(message.log_time, message.publish_time);
            let value: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
            per_topic
                .entry(message.channel.topic.clone())
                .or_default()
                .push((message.log_time, message.sequence, value));
        }
        let mut names: Vec<&str> = per_topic.keys().map(String::as_str).collect();
        names.sort_unstable();
        let mut expected: Vec<&str> = topics::ALL.iter().map(|i| i.name).collect();
        expected.sort_unstable();
        assert_eq!(names, expected);

        for (topic, messages) in &per_topic {
            let n = match topic.as_str() {
                "/touch/events" => 4,
                "/robot_description" => 1,
                _ => steps,
            };
            assert_eq!(messages.len(), n, "{topic}");
            for (i, (log_time, sequence, _)) in messages.iter().enumerate() {
                assert_eq!(
                    *sequence as usize,
                    i + 1,
                    "{topic}: sequence numbers count from 1 (the Foxglove SDK's writer)"
                );
                if topic != "/touch/events" {
                    // Written at k·0.05 s: log time k·50 ms exactly, in order.
                    assert_eq!(*log_time, i as u64 * 50_000_000, "{topic}");
                }
            }
        }

        let joints = &per_topic["/joints/true"];
        for (k, (_, _, v)) in joints.iter().enumerate() {
            let back: Joints = serde_json::from_value(v.clone()).unwrap();
            for (a, b) in back.angles_rad.iter().zip(angles(k)) {
                assert!(close(*a, b), "{a} vs {b}");
            }
        }
        let (_, _, own) = &per_topic["/hand/own_px"][7];
        let own: HandPixel = serde_json::from_value(own.clone()).unwrap();
        assert!(own.visible);
        let hand = Point3::new(0.1 * 0.35, -0.45, 0.0);
        let px = camera.project(&hand).pixel_uv;
        assert!(close(own.pixel_uv.unwrap()[0], px[0]) && close(own.pixel_uv.unwrap()[1], px[1]));
        assert!(close(own.normalised.unwrap()[0], px[0] / 640.0));
        let (_, _, fake) = &per_topic["/hand/fake_px"][0];
        assert_eq!(fake["visible"], false);
        assert_eq!(fake["visibility"], "behind_camera");
        assert!(fake["pixel_uv"].is_null() && fake["true_pixel_uv"].is_null());

        let events: Vec<TouchEvent> = per_topic["/touch/events"]
            .iter()
            .map(|(_, _, v)| serde_json::from_value(v.clone()).unwrap())
            .collect();
        let kinds: Vec<TouchKind> = events.iter().map(|e| e.kind).collect();
        use TouchKind::{TactileOnset, VisualOnset};
        assert_eq!(
            kinds,
            [VisualOnset, TactileOnset, VisualOnset, TactileOnset]
        );
        assert!(close(events[1].time_s, 0.65 - 0.01));
        assert_eq!(events[2].stroke, Some(1));
        assert_eq!(per_topic["/touch/events"][0].2["kind"], "visual_onset");

        let (_, _, skin) = &per_topic["/skin/proximity"][2];
        let skin: SkinProximity = serde_json::from_value(skin.clone()).unwrap();
        assert_eq!(skin.proximity.len(), 117);
        assert!(close(skin.proximity[116], (116.0 + 0.1) / 200.0));
        let g_t = &per_topic["/estimator/g_t"];
        assert!(g_t[0].2["synchrony_s"].is_null());
        assert_eq!(g_t[4].2["synchrony_s"], 0.07);
        let f: FreeEnergy =
            serde_json::from_value(per_topic["/estimator/free_energy"][10].2.clone()).unwrap();
        assert!(close(f.f, -0.25));
        std::fs::remove_file(&path).unwrap();
    }
}

#[test]
fn bad_times_and_bad_options_are_typed_errors() {
    let path = temp_path("bad-time");
    let mut log = TrialLog::create(&path).unwrap();
    for t in [-0.05, f64::NAN, f64::INFINITY] {
        let err = log
            .write(topics::ESTIMATOR_FREE_ENERGY, t, &FreeEnergy { f: 0.0 })
            .unwrap_err();
        assert!(matches!(err, rhi_view::ViewError::Log { .. }), "{err}");
    }
    log.write(topics::ESTIMATOR_FREE_ENERGY, 0.0, &FreeEnergy { f: 0.0 })
        .unwrap();
    assert_eq!(log.messages_written(), 1);
    drop(log);
    std::fs::remove_file(&path).unwrap();

    let bad = |options| match TrialLog::create_with(temp_path("bad-options"), options) {
        Err(rhi_view::ViewError::Config { key, .. }) => key,
        other => panic!("{other:?}"),
    };
    assert_eq!(
        bad(LogOptions {
            chunk_size_bytes: 0,
            ..Default::default()
        }),
        "log.chunk_size_bytes"
    );
    assert_eq!(
        bad(LogOptions {
            flush_interval_s: -1.0,
            ..Default::default()
        }),
        "log.flush_interval_s"
    );

    let missing_dir = std::env::temp_dir()
        .join("rhi-sim-no-such-dir")
        .join("x.mcap");
    assert!(matches!(
        TrialLog::create(&missing_dir),
        Err(rhi_view::ViewError::Io { .. })
    ));
}
