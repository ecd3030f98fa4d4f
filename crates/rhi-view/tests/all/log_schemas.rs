//! Every JSON Schema, derived from its message type, describes exactly what serde writes.
//! (The Python test validates the same messages with the `jsonschema` package.)

use std::collections::BTreeSet;

use serde_json::Value;

use rhi_sim::camera::Visibility;
use rhi_view::log::views::RobotDescription;
use rhi_view::log::{
    ActionCommand, Belief, Drift, EndEffectorPath, ErrorUnits, FreeEnergy, HandPixel, JointTorques,
    Joints, LogMessage, Prior, SkinProximity, TouchEvent, TouchKind, TouchLikelihood,
    VisualPrediction, topics,
};

/// Sample messages of a type: every optional field once filled and once null.
fn samples<M: LogMessage>(messages: &[M]) -> (&'static str, String, Vec<Value>) {
    let values = messages
        .iter()
        .map(|m| serde_json::to_value(m).unwrap())
        .collect();
    (M::SCHEMA_NAME, M::schema(), values)
}

fn all_samples() -> Vec<(&'static str, String, Vec<Value>)> {
    vec![
        samples(&[Joints {
            angles_rad: vec![0.1, -1.2, 1.5],
        }]),
        samples(&[ActionCommand {
            command_rad_s: vec![0.001, -0.002, 0.0],
        }]),
        samples(&[JointTorques {
            torques_nm: vec![1.5, -20.0, 3.25],
        }]),
        samples(&[
            EndEffectorPath {
                position_m: [0.8, 0.1, 0.12],
                displacement_toward_fake_cm: Some(0.9),
                force_toward_fake_n: Some(1.3),
            },
            EndEffectorPath {
                position_m: [0.8, 0.1, 0.12],
                displacement_toward_fake_cm: None,
                force_toward_fake_n: None,
            },
        ]),
        samples(&[
            HandPixel {
                visible: true,
                visibility: Visibility::Visible,
                pixel_uv: Some([320.5, 100.25]),
                normalised: Some([0.5, 0.15]),
                true_pixel_uv: Some([320.0, 100.0]),
                position_m: Some([0.1, -0.4, 0.0]),
            },
            HandPixel {
                visible: false,
                visibility: Visibility::BehindCamera,
                pixel_uv: None,
                normalised: None,
                true_pixel_uv: None,
                position_m: None,
            },
        ]),
        samples(&[SkinProximity {
            proximity: vec![0.01; 117],
            touch: 1.0,
        }]),
        samples(&[
            TouchEvent {
                kind: TouchKind::VisualOnset,
                time_s: 5.1,
                stroke: Some(0),
            },
            TouchEvent {
                kind: TouchKind::TactileEnd,
                time_s: 6.0,
                stroke: None,
            },
        ]),
        samples(&[
            Belief {
                x_hat_rad: vec![0.0; 3],
                end_effector_m: Some([0.3, -0.5, 0.02]),
            },
            Belief {
                x_hat_rad: vec![0.0; 3],
                end_effector_m: None,
            },
        ]),
        samples(&[Prior {
            mu_x_rad: vec![0.2, 0.2, 0.2],
        }]),
        samples(&[
            ErrorUnits {
                e_x: vec![0.1; 3],
                e_p: vec![0.2; 3],
                e_v: vec![],
                e_vt: vec![0.3],
            },
            ErrorUnits {
                e_x: vec![0.1; 3],
                e_p: vec![0.2; 3],
                e_v: vec![1.0, 2.0],
                e_vt: vec![0.3, 0.4],
            },
        ]),
        samples(&[VisualPrediction {
            normalised: [0.5, 0.4],
            pixel_uv: [320.0, 256.0],
        }]),
        samples(&[
            TouchLikelihood {
                g_t: 0.3,
                s_t: 1.0,
                synchrony_s: Some(0.05),
            },
            TouchLikelihood {
                g_t: 0.0,
                s_t: 0.0,
                synchrony_s: None,
            },
        ]),
        samples(&[FreeEnergy { f: -1.5 }]),
        samples(&[
            Drift {
                drift_cm: 1.5,
                visual_drift_cm: Some(-0.5),
            },
            Drift {
                drift_cm: 0.0,
                visual_drift_cm: None,
            },
        ]),
        samples(&[RobotDescription {
            data: "<robot name=\"ur5\"/>".to_owned(),
        }]),
    ]
}

fn type_names(schema: &Value) -> Vec<&str> {
    match &schema["type"] {
        Value::String(s) => vec![s.as_str()],
        Value::Array(a) => a.iter().map(|t| t.as_str().unwrap()).collect(),
        other => panic!("no type in {schema}: {other}"),
    }
}

/// Checks `value` against the subset of JSON Schema the schemas use: `type`, `enum`,
/// `const`, `oneOf` (exactly one alternative matches), `minimum`, `maximum`, `minItems`,
/// `maxItems`, `items`, `properties`, `required`, `additionalProperties`.
fn check(schema: &Value, value: &Value, at: &str) {
    if let Some(alternatives) = schema.get("oneOf") {
        let matching = alternatives
            .as_array()
            .unwrap()
            .iter()
            .filter(|a| {
                let (a, v) = ((*a).clone(), value.clone());
                std::panic::catch_unwind(move || check(&a, &v, "")).is_ok()
            })
            .count();
        assert_eq!(
            matching, 1,
            "{at}: {value} matches {matching} of {alternatives}"
        );
        return;
    }
    if let Some(expected) = schema.get("const") {
        assert_eq!(value, expected, "{at}");
    }
    let types = type_names(schema);
    let ok = match value {
        Value::Null => types.contains(&"null"),
        Value::Bool(_) => types.contains(&"boolean"),
        Value::Number(n) => {
            types.contains(&"number") || (types.contains(&"integer") && (n.is_u64() || n.is_i64()))
        }
        Value::String(_) => types.contains(&"string"),
        Value::Array(_) => types.contains(&"array"),
        Value::Object(_) => types.contains(&"object"),
    };
    assert!(ok, "{at}: {value} is not of type {types:?}");
    if let Some(allowed) = schema.get("enum") {
        assert!(
            allowed.as_array().unwrap().contains(value),
            "{at}: {value} not in {allowed}"
        );
    }
    if let (Some(x), Some(min)) = (value.as_f64(), schema.get("minimum")) {
        assert!(x >= min.as_f64().unwrap(), "{at}: {x} < {min}");
    }
    if let (Some(x), Some(max)) = (value.as_f64(), schema.get("maximum")) {
        assert!(x <= max.as_f64().unwrap(), "{at}: {x} > {max}");
    }
    if let Value::Array(items) = value {
        if let Some(min) = schema.get("minItems") {
            assert!(
                items.len() as u64 >= min.as_u64().unwrap(),
                "{at}: too few items"
            );
        }
        if let Some(max) = schema.get("maxItems") {
            assert!(
                items.len() as u64 <= max.as_u64().unwrap(),
                "{at}: too many items"
            );
        }
        for (i, item) in items.iter().enumerate() {
            check(&schema["items"], item, &format!("{at}[{i}]"));
        }
    }
    if let Value::Object(fields) = value {
        let properties = schema["properties"].as_object().unwrap();
        let declared: BTreeSet<&str> = properties.keys().map(String::as_str).collect();
        let written: BTreeSet<&str> = fields.keys().map(String::as_str).collect();
        let required: BTreeSet<&str> = schema["required"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_str().unwrap())
            .collect();
        assert_eq!(declared, written, "{at}: schema properties vs serde keys");
        assert_eq!(required, written, "{at}: every field is required");
        assert_eq!(schema["additionalProperties"], false, "{at}");
        for (key, field) in fields {
            check(&properties[key], field, &format!("{at}.{key}"));
        }
    }
}

#[test]
fn every_schema_matches_the_keys_and_types_serde_writes() {
    let samples = all_samples();
    // One sample set per JSON schema of the topics, no more, no fewer.
    let sampled: BTreeSet<&str> = samples.iter().map(|s| s.0).collect();
    assert_eq!(
        sampled.len(),
        samples.len(),
        "one sample set per JSON schema"
    );
    let logged: BTreeSet<&str> = topics::ALL
        .iter()
        .chain(topics::ACTION)
        .map(|t| t.schema_name)
        .collect();
    assert_eq!(sampled, logged);
    for (name, schema_text, values) in &samples {
        let schema: Value =
            serde_json::from_str(schema_text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(schema["title"], *name);
        assert_eq!(schema["type"], "object");
        for value in values {
            check(&schema, value, name);
        }
    }
}

#[test]
fn the_checker_rejects_a_message_that_breaks_its_schema() {
    // A wrong key, a null where a number is required (what NaN serialises to), a wrong
    // enum value: the checker used above must catch each, or the test above proves nothing.
    let schema: Value = serde_json::from_str(&TouchLikelihood::schema()).unwrap();
    let nan = serde_json::to_value(TouchLikelihood {
        g_t: f64::NAN,
        s_t: 1.0,
        synchrony_s: None,
    })
    .unwrap();
    assert!(std::panic::catch_unwind(|| check(&schema, &nan, "nan")).is_err());
    let event: Value = serde_json::from_str(&TouchEvent::schema()).unwrap();
    let bad = serde_json::json!({"kind": "visual_start", "time_s": 1.0, "stroke": 0});
    assert!(std::panic::catch_unwind(|| check(&event, &bad, "enum")).is_err());
    let extra = serde_json::json!({"kind": "visual_onset", "time_s": 1.0, "stroke": 0, "x": 1});
    assert!(std::panic::catch_unwind(|| check(&event, &extra, "extra")).is_err());
}

#[test]
fn every_topic_is_listed_once_with_its_schema() {
    let names: BTreeSet<&str> = topics::ALL.iter().map(|t| t.name).collect();
    assert_eq!(names.len(), 15);
    let expected = [
        "/joints/true",
        "/joints/measured",
        "/hand/own_px",
        "/hand/fake_px",
        "/skin/proximity",
        "/touch/events",
        "/estimator/belief",
        "/estimator/prior",
        "/estimator/errors",
        "/estimator/g_v",
        "/estimator/g_t",
        "/estimator/free_energy",
        "/joints/chain",
        "/robot_description",
        "/trial/drift",
    ];
    assert_eq!(names, expected.into_iter().collect());
    let schemas: BTreeSet<&str> = all_samples().iter().map(|s| s.0).collect();
    for topic in topics::ALL.iter().chain(topics::ACTION) {
        assert!(schemas.contains(topic.schema_name), "{}", topic.name);
    }
    let action: BTreeSet<&str> = topics::ACTION.iter().map(|t| t.name).collect();
    assert_eq!(
        action,
        ["/action/command", "/action/torques", "/action/end_effector"]
            .into_iter()
            .collect()
    );
    assert!(action.is_disjoint(&names));
}
