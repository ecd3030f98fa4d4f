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
            schema: M::schema,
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
#[derive(Debug, Clone, Copy)]
pub struct TopicInfo {
    /// The topic name, e.g. `/joints/true`.
    pub name: &'static str,
    /// The schema name, e.g. `rhi.Joints`.
    pub schema_name: &'static str,
    /// The JSON Schema text (derived from the message type, [`LogMessage::schema`]).
    pub schema: fn() -> String,
}

/// The constants of some topics and the list of them, from one list.
macro_rules! topics {
    ($(#[$list_doc:meta])* $list:ident; $($(#[$doc:meta])* $name:ident: $message:ty = $topic:literal;)*) => {
        $($(#[$doc])* pub const $name: Topic<$message> = Topic::new($topic);)*
        $(#[$list_doc])*
        pub const $list: &[TopicInfo] = &[$($name.info()),*];
    };
}

topics! {
    /// Every JSON topic of a trial, in the order below.
    ALL;
    /// True joint angles of the estimated joints, rad ([`Joints`]).
    JOINTS_TRUE: Joints = "/joints/true";
    /// Measured joint angles s_p (true plus noise), rad ([`Joints`]).
    JOINTS_MEASURED: Joints = "/joints/measured";
    /// The own end-effector in the image, s_v ([`HandPixel`]).
    HAND_OWN_PX: HandPixel = "/hand/own_px";
    /// The touch point on the fake arm in the image, o_v ([`HandPixel`]).
    HAND_FAKE_PX: HandPixel = "/hand/fake_px";
    /// The 117 proximity values and s_t ([`SkinProximity`]).
    SKIN_PROXIMITY: SkinProximity = "/skin/proximity";
    /// Visual and tactile onsets and ends ([`TouchEvent`]).
    TOUCH_EVENTS: TouchEvent = "/touch/events";
    /// The belief x̂ ([`Belief`]).
    ESTIMATOR_BELIEF: Belief = "/estimator/belief";
    /// The prior μ_x ([`Prior`]).
    ESTIMATOR_PRIOR: Prior = "/estimator/prior";
    /// The error units e_x, e_p, e_v, e_vt ([`ErrorUnits`]).
    ESTIMATOR_ERRORS: ErrorUnits = "/estimator/errors";
    /// g_v(x̂) in normalised units and pixels ([`VisualPrediction`]).
    ESTIMATOR_G_V: VisualPrediction = "/estimator/g_v";
    /// g_t(x̂), s_t and δ ([`TouchLikelihood`]).
    ESTIMATOR_G_T: TouchLikelihood = "/estimator/g_t";
    /// The negative free energy F ([`FreeEnergy`]).
    ESTIMATOR_FREE_ENERGY: FreeEnergy = "/estimator/free_energy";
    /// True angles of every chain joint (the estimated ones and the fixed rest), rad
    /// ([`Joints`]): what `/tf`'s true arm is drawn from.
    JOINTS_CHAIN: Joints = "/joints/chain";
    /// The URDF with visuals, once at time 0 ([`RobotDescription`]).
    ROBOT_DESCRIPTION: RobotDescription = "/robot_description";
    /// The drift toward the fake arm at every step ([`Drift`]).
    TRIAL_DRIFT: Drift = "/trial/drift";
}

topics! {
    /// The JSON topics a closed-loop trial (the action on) writes besides [`ALL`].
    ACTION;
    /// The action's joint-velocity command, while it acts ([`ActionCommand`]).
    ACTION_COMMAND: ActionCommand = "/action/command";
    /// The torques the velocity controller requests, while the action acts ([`JointTorques`]).
    ACTION_TORQUES: JointTorques = "/action/torques";
    /// The true end-effector's path, its displacement and (clamped) force toward the fake arm
    /// ([`EndEffectorPath`]).
    ACTION_END_EFFECTOR: EndEffectorPath = "/action/end_effector";
}

/// The true and the estimated arm's frames and the camera's ([`FrameTransforms`],
/// protobuf; [`super::views::frame_transforms`]).
pub const TF: Topic<FrameTransforms> = Topic::new("/tf");
/// The head camera's intrinsics, once at time 0 ([`CameraCalibration`], protobuf).
pub const CAMERA_CALIBRATION: Topic<CameraCalibration> = Topic::new("/camera/calibration");
/// The head camera's rendered view, rgb8 ([`RawImage`], protobuf).
pub const CAMERA_IMAGE: Topic<RawImage> = Topic::new("/camera/image");
/// The fake arm, brushes, board, skin cells and seen touch ([`SceneUpdate`], protobuf).
pub const SCENE: Topic<SceneUpdate> = Topic::new("/scene");
