//! The topics of a trial log, each bound to its message type.

use std::fmt;
use std::marker::PhantomData;

use foxglove::schemas::{CameraCalibration, FrameTransforms, RawImage, SceneUpdate};

use super::messages::{
    ActionCommand, Belief, Drift, EndEffectorPath, ErrorUnits, FreeEnergy, HandPixel, JointTorques,
    Joints, LogMessage, Prior, SkinProximity, TouchEvent, TouchLikelihood, VisualPrediction,
};
use super::views::RobotDescription;

/// A topic name bound to the type of its messages, so a message cannot go to the wrong
/// topic. The constants of this module are all the topics of a trial.
pub struct Topic<M> {
    name: &'static str,
    message: PhantomData<fn() -> M>,
}

impl<M> Topic<M> {
    /// A topic named `name` carrying messages of type `M`.
    pub const fn new(name: &'static str) -> Self {
        Self {
            name,
            message: PhantomData,
        }
    }

    /// The topic name, e.g. `/joints/true`.
    pub const fn name(&self) -> &'static str {
        self.name
    }
}

impl<M: LogMessage> Topic<M> {
    /// The topic with its schema name and schema.
    pub const fn info(&self) -> TopicInfo {
        TopicInfo {
            name: self.name,
            schema_name: M::SCHEMA_NAME,
            schema: M::SCHEMA,
        }
    }
}

// Manual impls: derives would demand `M: Clone` etc., which the marker does not need.
impl<M> Clone for Topic<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Topic<M> {}
impl<M> fmt::Debug for Topic<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("Topic").field(&self.name).finish()
    }
}

/// A topic's name, schema name and JSON Schema, without its message type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicInfo {
    /// The topic name, e.g. `/joints/true`.
    pub name: &'static str,
    /// The schema name, e.g. `rhi.Joints`.
    pub schema_name: &'static str,
    /// The JSON Schema text.
    pub schema: &'static str,
}

/// True joint angles of the estimated joints, rad ([`Joints`]).
pub const JOINTS_TRUE: Topic<Joints> = Topic::new("/joints/true");
/// Measured joint angles s_p (true plus noise), rad ([`Joints`]).
pub const JOINTS_MEASURED: Topic<Joints> = Topic::new("/joints/measured");
/// The own end-effector in the image, s_v ([`HandPixel`]).
pub const HAND_OWN_PX: Topic<HandPixel> = Topic::new("/hand/own_px");
/// The touch point on the fake arm in the image, o_v ([`HandPixel`]).
pub const HAND_FAKE_PX: Topic<HandPixel> = Topic::new("/hand/fake_px");
/// The 117 proximity values and s_t ([`SkinProximity`]).
pub const SKIN_PROXIMITY: Topic<SkinProximity> = Topic::new("/skin/proximity");
/// Visual and tactile onsets and ends ([`TouchEvent`]).
pub const TOUCH_EVENTS: Topic<TouchEvent> = Topic::new("/touch/events");
/// The belief x̂ ([`Belief`]).
pub const ESTIMATOR_BELIEF: Topic<Belief> = Topic::new("/estimator/belief");
/// The prior μ_x ([`Prior`]).
pub const ESTIMATOR_PRIOR: Topic<Prior> = Topic::new("/estimator/prior");
/// The error units e_x, e_p, e_v, e_vt ([`ErrorUnits`]).
pub const ESTIMATOR_ERRORS: Topic<ErrorUnits> = Topic::new("/estimator/errors");
/// g_v(x̂) in normalised units and pixels ([`VisualPrediction`]).
pub const ESTIMATOR_G_V: Topic<VisualPrediction> = Topic::new("/estimator/g_v");
/// g_t(x̂), s_t and δ ([`TouchLikelihood`]).
pub const ESTIMATOR_G_T: Topic<TouchLikelihood> = Topic::new("/estimator/g_t");
/// The negative free energy F ([`FreeEnergy`]).
pub const ESTIMATOR_FREE_ENERGY: Topic<FreeEnergy> = Topic::new("/estimator/free_energy");

/// True angles of every chain joint (the estimated ones and the fixed rest), rad
/// ([`Joints`]): what `/tf`'s true arm is drawn from.
pub const JOINTS_CHAIN: Topic<Joints> = Topic::new("/joints/chain");
/// The URDF with visuals, once at time 0 ([`RobotDescription`]).
pub const ROBOT_DESCRIPTION: Topic<RobotDescription> = Topic::new("/robot_description");
/// The drift toward the fake arm at every step ([`Drift`]).
pub const TRIAL_DRIFT: Topic<Drift> = Topic::new("/trial/drift");

/// The action's joint-velocity command, while it acts ([`ActionCommand`]).
pub const ACTION_COMMAND: Topic<ActionCommand> = Topic::new("/action/command");
/// The torques the velocity controller requests, while the action acts ([`JointTorques`]).
pub const ACTION_TORQUES: Topic<JointTorques> = Topic::new("/action/torques");
/// The true end-effector's path, its displacement and (clamped) force toward the fake arm
/// ([`EndEffectorPath`]).
pub const ACTION_END_EFFECTOR: Topic<EndEffectorPath> = Topic::new("/action/end_effector");

/// The JSON topics a closed-loop trial (the action on) writes besides [`ALL`].
pub const ACTION: [TopicInfo; 3] = [
    ACTION_COMMAND.info(),
    ACTION_TORQUES.info(),
    ACTION_END_EFFECTOR.info(),
];

/// Every JSON topic of a trial, in the order above.
pub const ALL: [TopicInfo; 15] = [
    JOINTS_TRUE.info(),
    JOINTS_MEASURED.info(),
    HAND_OWN_PX.info(),
    HAND_FAKE_PX.info(),
    SKIN_PROXIMITY.info(),
    TOUCH_EVENTS.info(),
    ESTIMATOR_BELIEF.info(),
    ESTIMATOR_PRIOR.info(),
    ESTIMATOR_ERRORS.info(),
    ESTIMATOR_G_V.info(),
    ESTIMATOR_G_T.info(),
    ESTIMATOR_FREE_ENERGY.info(),
    JOINTS_CHAIN.info(),
    ROBOT_DESCRIPTION.info(),
    TRIAL_DRIFT.info(),
];

/// The true and the estimated arm's frames and the camera's ([`FrameTransforms`],
/// protobuf; [`super::views::frame_transforms`]).
pub const TF: Topic<FrameTransforms> = Topic::new("/tf");
/// The head camera's intrinsics, once at time 0 ([`CameraCalibration`], protobuf).
pub const CAMERA_CALIBRATION: Topic<CameraCalibration> = Topic::new("/camera/calibration");
/// The head camera's rendered view, rgb8 ([`RawImage`], protobuf).
pub const CAMERA_IMAGE: Topic<RawImage> = Topic::new("/camera/image");
/// The fake arm, brushes, board, skin cells and seen touch ([`SceneUpdate`], protobuf).
pub const SCENE: Topic<SceneUpdate> = Topic::new("/scene");
