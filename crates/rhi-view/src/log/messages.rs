//! The message of every topic of a trial log, and its JSON Schema.
//!
//! Each message is a plain serde struct; the world and the experiment fill it and hand it to
//! [`TrialLog::write`](super::TrialLog::write) with its [`Topic`](super::Topic). Every
//! field is always written (an absent value as JSON `null`), so each schema lists every
//! field as required and forbids others. Floats must be finite: serde_json writes NaN
//! and ±∞ as `null`, which the schemas reject where a number is required.
//!
//! The schemas are derived from the types ([`schemars`], JSON Schema draft-07 with every
//! subschema inlined, which Foxglove reads; doc comments become descriptions): every
//! property required and no other allowed, since serde writes every field. The tests check
//! every schema against the keys serde writes and validate sample messages with the Python
//! `jsonschema` package.

use nalgebra::Point3;
use schemars::JsonSchema;
use schemars::generate::SchemaSettings;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use rhi_sim::camera::{Camera, Visibility};

/// A message type of the trial log: a serde struct with a named JSON Schema.
pub trait LogMessage: Serialize + JsonSchema {
    /// The schema name in the MCAP file, e.g. `rhi.Joints`.
    const SCHEMA_NAME: &'static str;

    /// The JSON Schema (draft-07) of the serialised message, derived from the type
    /// ([`derived_schema`]).
    #[must_use]
    fn schema() -> String {
        derived_schema::<Self>(Self::SCHEMA_NAME)
    }
}

/// The JSON Schema (draft-07) of `T` as serde writes it, titled `title`: schemars' schema
/// with every subschema inlined (Foxglove follows no references), and every object
/// closed: each of its properties required (serde writes every field, an absent value as
/// `null`) and no other allowed.
#[must_use]
pub fn derived_schema<T: JsonSchema + ?Sized>(title: &str) -> String {
    let settings = SchemaSettings::draft07().with(|s| s.inline_subschemas = true);
    let mut schema = settings
        .into_generator()
        .into_root_schema_for::<T>()
        .to_value();
    close_objects(&mut schema);
    if let Value::Object(m) = &mut schema {
        m.insert("title".to_owned(), title.into());
    }
    serde_json::to_string_pretty(&schema).unwrap_or_default()
}

/// Every object schema below `v` requires all its properties and allows no other.
fn close_objects(v: &mut Value) {
    match v {
        Value::Object(m) => {
            let keys: Option<Vec<Value>> = match m.get("properties") {
                Some(Value::Object(properties)) => {
                    Some(properties.keys().cloned().map(Value::from).collect())
                }
                _ => None,
            };
            if let Some(keys) = keys {
                m.insert("required".to_owned(), Value::Array(keys));
                m.insert("additionalProperties".to_owned(), Value::Bool(false));
            }
            for child in m.values_mut() {
                close_objects(child);
            }
        }
        Value::Array(items) => items.iter_mut().for_each(close_objects),
        _ => {}
    }
}

/// Joint angles of the estimated joints, in the order of the robot's estimated joints
/// (default shoulder_pan, shoulder_lift, elbow). Topics `/joints/true` (ground truth)
/// and `/joints/measured` (s_p: measured plus noise).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Joints {
    /// Joint angles, rad.
    pub angles_rad: Vec<f64>,
}

impl LogMessage for Joints {
    const SCHEMA_NAME: &'static str = "rhi.Joints";
}

/// A hand (end-effector) as the head camera sees it. Topics `/hand/own_px` (the own
/// end-effector; s_v when seen) and `/hand/fake_px` (the other agent's touch point on the
/// fake arm; o_v when seen).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct HandPixel {
    /// Whether the camera sees the point (its true projection is inside the image).
    pub visible: bool,
    /// Why it is or is not seen.
    pub visibility: Visibility,
    /// The observed location (projection plus pixel noise), px; `null` when not seen.
    pub pixel_uv: Option<[f64; 2]>,
    /// The observed location in normalised image units (px / image width, SPEC.md §1);
    /// `null` when not seen.
    pub normalised: Option<[f64; 2]>,
    /// The noise-free projection, px; `null` behind the camera.
    pub true_pixel_uv: Option<[f64; 2]>,
    /// The point in the world (robot base) frame, m; `null` when unknown.
    pub position_m: Option<[f64; 3]>,
}

impl HandPixel {
    /// The message for a hand at `position_m` (world frame) observed as `observed_px`
    /// (e.g. from [`Camera::observe`]; `None` when not seen).
    pub fn new(camera: &Camera, position_m: &Point3<f64>, observed_px: Option<[f64; 2]>) -> Self {
        let projection = camera.project(position_m);
        Self {
            visible: observed_px.is_some(),
            visibility: projection.visible,
            pixel_uv: observed_px,
            normalised: observed_px.map(|px| camera.pixel_to_normalised(px)),
            true_pixel_uv: (projection.visible != Visibility::BehindCamera)
                .then_some(projection.pixel_uv),
            position_m: Some([position_m.x, position_m.y, position_m.z]),
        }
    }
}

impl LogMessage for HandPixel {
    const SCHEMA_NAME: &'static str = "rhi.HandPixel";
}

/// The filtered proximity of every skin cell, in cell order. Topic `/skin/proximity`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct SkinProximity {
    /// Proximity of each cell (117 on the forearm), in (0, 1).
    pub proximity: Vec<f64>,
    /// Tactile activation s_t: 1 while any cell reads proximity > 0.7, else 0.
    pub touch: f64,
}

impl LogMessage for SkinProximity {
    const SCHEMA_NAME: &'static str = "rhi.SkinProximity";
}

/// What happened at a touch event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TouchKind {
    /// The fake brush starts a stroke (from its velocity).
    VisualOnset,
    /// The fake brush ends a stroke.
    VisualEnd,
    /// The skin activation rises (s_t 0 → 1).
    TactileOnset,
    /// The skin activation falls (s_t 1 → 0).
    TactileEnd,
}

/// A touch event. Topic `/touch/events`; the synchrony δ is the time between the latest
/// visual and the latest tactile onset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TouchEvent {
    /// What happened.
    pub kind: TouchKind,
    /// When it happened, trial time, s (may precede the log time of the sample that
    /// detected it).
    pub time_s: f64,
    /// Index of the stroke of the experimenter it belongs to, from 0; `null` if unknown.
    pub stroke: Option<u32>,
}

impl LogMessage for TouchEvent {
    const SCHEMA_NAME: &'static str = "rhi.TouchEvent";
}

/// The belief about the joint angles (x̂ in the paper). Topic `/estimator/belief`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Belief {
    /// Belief x̂, rad, one per estimated joint.
    pub x_hat_rad: Vec<f64>,
    /// Forward kinematics of x̂: the estimated end-effector in the world frame, m;
    /// `null` when not computed.
    pub end_effector_m: Option<[f64; 3]>,
}

impl LogMessage for Belief {
    const SCHEMA_NAME: &'static str = "rhi.Belief";
}

/// The adapted prior belief (μ_x in the paper). Topic `/estimator/prior`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Prior {
    /// Prior μ_x, rad, one per estimated joint.
    pub mu_x_rad: Vec<f64>,
}

impl LogMessage for Prior {
    const SCHEMA_NAME: &'static str = "rhi.Prior";
}

/// The prediction-error units of SPEC.md §1. Topic `/estimator/errors`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ErrorUnits {
    /// e_x, prior error, one per joint (rad / σ_x).
    pub e_x: Vec<f64>,
    /// e_p, proprioceptive error, one per joint.
    pub e_p: Vec<f64>,
    /// e_v, visual error of the own hand, 2 values (normalised units); empty while
    /// vision of the own arm is off.
    pub e_v: Vec<f64>,
    /// e_vt, visuo-tactile error: 1 value (`Likelihood`) or 2 (`GatedFusion`).
    pub e_vt: Vec<f64>,
}

impl LogMessage for ErrorUnits {
    const SCHEMA_NAME: &'static str = "rhi.ErrorUnits";
}

/// The visual prediction of the own hand g_v(x̂). Topic `/estimator/g_v`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct VisualPrediction {
    /// g_v(x̂) in normalised image units (px / image width).
    pub normalised: [f64; 2],
    /// g_v(x̂) in pixels.
    pub pixel_uv: [f64; 2],
}

impl LogMessage for VisualPrediction {
    const SCHEMA_NAME: &'static str = "rhi.VisualPrediction";
}

/// The visuo-tactile likelihood g_t(x̂) of SPEC.md §1 and its inputs. Topic
/// `/estimator/g_t`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct TouchLikelihood {
    /// g_t(x̂) = s_t · a1·exp(−b1‖g_v(x̂) − o_v‖²) · a2·exp(−b2·δ²).
    pub g_t: f64,
    /// The felt touch s_t ∈ {0, 1}.
    pub s_t: f64,
    /// The synchrony δ, s; `null` before the first visual–tactile onset pair.
    pub synchrony_s: Option<f64>,
}

impl LogMessage for TouchLikelihood {
    const SCHEMA_NAME: &'static str = "rhi.TouchLikelihood";
}

/// The negative free energy F of SPEC.md §1 (up to its constant). Topic
/// `/estimator/free_energy`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct FreeEnergy {
    /// F = −(x̂−μ_x)²/2σ_x − (s_p−x̂)²/2σ_p − … (larger is better; ≤ 0 without the
    /// constant).
    pub f: f64,
}

impl LogMessage for FreeEnergy {
    const SCHEMA_NAME: &'static str = "rhi.FreeEnergy";
}

/// The drift of the trial at a step. Topic `/trial/drift`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Drift {
    /// Proprioceptive drift of the belief toward the fake arm, cm
    /// (`FakeArm::drift_cm`, SPEC.md §4).
    pub drift_cm: f64,
    /// Visual drift of the rubber hand's estimate toward the real arm, cm; `null` without
    /// the latent rubber hand.
    pub visual_drift_cm: Option<f64>,
}

impl LogMessage for Drift {
    const SCHEMA_NAME: &'static str = "rhi.Drift";
}

/// The action's joint-velocity command a of the estimated joints (active inference, SPEC.md
/// "Action (active inference)"), written while the action acts. Topic `/action/command`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ActionCommand {
    /// a, rad/s, one per estimated joint (the motors' velocity targets for the next tick).
    pub command_rad_s: Vec<f64>,
}

impl LogMessage for ActionCommand {
    const SCHEMA_NAME: &'static str = "rhi.ActionCommand";
}

/// The joint torques the velocity controller asks for to follow the action's command
/// (SPEC.md §3 "Velocity control and the clamped arm"), of the estimated joints, written
/// while the action acts. Topic `/action/torques`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct JointTorques {
    /// τ, N·m, one per estimated joint (capped at the URDF's effort limits).
    pub torques_nm: Vec<f64>,
}

impl LogMessage for JointTorques {
    const SCHEMA_NAME: &'static str = "rhi.JointTorques";
}

/// The true end-effector's path in a closed-loop trial, every step. Topic
/// `/action/end_effector`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct EndEffectorPath {
    /// The true end-effector in the world (robot base) frame, m.
    pub position_m: [f64; 3],
    /// Its horizontal displacement toward the fake arm since the stimulation's start, cm;
    /// `null` before the action acts.
    pub displacement_toward_fake_cm: Option<f64>,
    /// Clamped: the horizontal end-effector force toward the fake arm, N (least squares
    /// from the requested torques through the Jacobian); `null` when not clamped or before
    /// the action acts.
    pub force_toward_fake_n: Option<f64>,
}

impl LogMessage for EndEffectorPath {
    const SCHEMA_NAME: &'static str = "rhi.EndEffectorPath";
}
