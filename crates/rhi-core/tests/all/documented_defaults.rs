//! Every numeric default a doc comment states is the value `Default` gives: the number is
//! read from the text of the doc comment in the source (`Default 0.5`, `Default 15 cm`,
//! `Default [1, 1, 1]`, or a named constant, `Default [`PAPER_B1`] = 390.625`, whose value
//! is read from its `const` line), never from the configuration itself.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rhi_core::bci::{BciConfig, SpaceParams, TimeParams};
use rhi_core::fe::{ActionConfig, EstimatorConfig, RubberHandConfig, SlowLevel};

const BCI: &str = include_str!("../../src/bci/model.rs");
const FE_CONFIG: &str = include_str!("../../src/fe/config.rs");
const FE_ACTION: &str = include_str!("../../src/fe/action.rs");

/// The doc comment (joined, `///` stripped) of field `field` of `pub struct name` in
/// `source`.
fn field_doc(source: &str, name: &str, field: &str) -> String {
    let start = source
        .find(&format!("pub struct {name} {{"))
        .unwrap_or_else(|| panic!("no struct {name}"));
    let body = &source[start..];
    let body = &body[..body.find("\n}").unwrap()];
    let mut doc = Vec::new();
    for line in body.lines() {
        let line = line.trim();
        if let Some(text) = line.strip_prefix("///") {
            doc.push(text.trim());
        } else if line.starts_with(&format!("pub {field}:")) {
            return doc.join(" ");
        } else if !line.starts_with("#[") {
            doc.clear();
        }
    }
    panic!("no field {name}.{field}");
}

/// The value of `pub const name: f64 = …;` in `source`.
fn constant(source: &str, name: &str) -> f64 {
    let key = format!("pub const {name}: f64 = ");
    let start = source
        .find(&key)
        .unwrap_or_else(|| panic!("no const {name}"))
        + key.len();
    let rest = &source[start..];
    rest[..rest.find(';').unwrap()].trim().parse().unwrap()
}

/// The numbers after "Default" in `doc`: a number (units after it ignored), a list
/// `[a, b, …]`, or a named constant in brackets (`[`NAME`]`), resolved in `source`.
fn documented(source: &str, doc: &str) -> Vec<f64> {
    let start = doc
        .find("Default")
        .unwrap_or_else(|| panic!("no default in: {doc}"));
    let text = doc[start + "Default".len()..].trim_start_matches([':', ' ']);
    if let Some(name) = text
        .find("[`")
        .filter(|&i| i == 0 || text.starts_with("preset"))
        .map(|i| &text[i + 2..])
        .map(|t| &t[..t.find('`').unwrap()])
    {
        return vec![constant(source, name)];
    }
    let number = |s: &str| -> f64 {
        let end = s
            .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
            .unwrap_or(s.len());
        s[..end]
            .parse()
            .unwrap_or_else(|_| panic!("not a number: {s:?} in: {doc}"))
    };
    match text.strip_prefix('[') {
        Some(list) => list[..list.find(']').unwrap()]
            .split(',')
            .map(|v| number(v.trim()))
            .collect(),
        None => vec![number(text)],
    }
}

fn check(source: &str, name: &str, field: &str, actual: &[f64]) {
    let doc = field_doc(source, name, field);
    let stated = documented(source, &doc);
    assert_eq!(
        stated, actual,
        "{name}.{field}: documented {stated:?} in: {doc}"
    );
}

/// The causal-inference observer: the prior p_common and every parameter of both
/// dimensions.
#[test]
fn causal_inference_defaults_are_their_documentation() {
    let config = BciConfig::default();
    check(BCI, "BciConfig", "p_common", &[config.p_common]);
    let space = SpaceParams::default();
    for (field, value) in [
        ("sigma_felt_cm", space.sigma_felt_cm),
        ("sigma_seen_cm", space.sigma_seen_cm),
        ("prior_mean_cm", space.prior_mean_cm),
        ("prior_sd_cm", space.prior_sd_cm),
    ] {
        check(BCI, "SpaceParams", field, &[value]);
    }
    let time = TimeParams::default();
    for (field, value) in [
        ("sigma_seen_s", time.sigma_seen_s),
        ("sigma_felt_s", time.sigma_felt_s),
        ("prior_mean_s", time.prior_mean_s),
        ("prior_sd_s", time.prior_sd_s),
    ] {
        check(BCI, "TimeParams", field, &[value]);
    }
    // The default observer has a temporal dimension, as its doc says
    // ("Default `Some(TimeParams::default())`").
    assert!(field_doc(BCI, "BciConfig", "time").contains("Default `Some(TimeParams::default())`"));
    assert_eq!(config.time, Some(time));
    assert_eq!(config.space, space);
}

/// The estimator (the paper's values), its slow level, the rubber hand's latent and the
/// action. Not numeric, so not here: modality, reading, own-arm vision, the options' on/off
/// (their defaults are tested where they act), and the action's limits ("π for each of 3
/// joints", checked below by hand).
#[test]
fn estimator_and_action_defaults_are_their_documentation() {
    let c = EstimatorConfig::default();
    let name = "EstimatorConfig";
    check(FE_CONFIG, name, "dt_s", &[c.dt_s]);
    check(FE_CONFIG, name, "n_joints", &[c.n_joints as f64]);
    check(FE_CONFIG, name, "sigma_x", &c.sigma_x);
    check(FE_CONFIG, name, "sigma_p", &c.sigma_p);
    check(FE_CONFIG, name, "sigma_v", &c.sigma_v);
    check(FE_CONFIG, name, "sigma_vt", &c.sigma_vt);
    check(FE_CONFIG, name, "lambda", &[c.lambda]);
    check(FE_CONFIG, name, "a1", &[c.a1]);
    check(FE_CONFIG, name, "b1", &[c.b1]);
    check(FE_CONFIG, name, "a2", &[c.a2]);
    check(FE_CONFIG, name, "b2", &[c.b2]);
    let slow = SlowLevel::default();
    check(FE_CONFIG, "SlowLevel", "kappa", &[slow.kappa]);
    check(FE_CONFIG, "SlowLevel", "sigma_b", &[slow.sigma_b]);
    let rubber = RubberHandConfig::default();
    check(FE_CONFIG, "RubberHandConfig", "sigma_r", &[rubber.sigma_r]);
    check(FE_CONFIG, "RubberHandConfig", "sigma_o", &[rubber.sigma_o]);
    let action = ActionConfig::default();
    check(FE_ACTION, "ActionConfig", "gain", &[action.gain]);
    let limits = field_doc(FE_ACTION, "ActionConfig", "max_velocity_rad_s");
    assert!(
        limits.contains("Default π for each of 3 joints"),
        "{limits}"
    );
    assert_eq!(action.max_velocity_rad_s, vec![std::f64::consts::PI; 3]);
}
