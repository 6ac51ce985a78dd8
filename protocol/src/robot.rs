//! Executor <-> robot bridge, in the world frame (metres, radians).
//!
//! Robot commands follow the pattern that bridges ROS actions: a short query on
//! `robot/action/goal` only accepts or rejects a goal; progress and the result come as
//! publications tagged with the goal's `goal_id`; `robot/action/cancel` cancels. A query is
//! never held open during a motion. Every goal ends in exactly one published result; a
//! cancelled one within [`crate::CANCEL_RESULT_WITHIN_S`] of its cancel ack, and a result
//! can be fetched again from `robot/status` (`last_result`).
//!
//! Arm goals carry the whole motion as joint waypoints per phase ([`ArmMotion`]), solved by
//! the executor's IK, so a bridge never needs IK of its own. Waypoints carry no times: the
//! bridge sets `time_from_start` from the joints' URDF velocity limits (`docs/PROTOCOL.md`,
//! "Arm motions").

use crate::{Header, Xy};
use rearrange_types::{JointVector, Pose2};
use serde::{Deserialize, Serialize};

/// Query payload on `robot/action/goal` (executor -> bridge).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ActionGoal {
    pub v: u32,
    /// Unique per executor session and strictly increasing; results carry it back.
    pub goal_id: u64,
    pub task_id: String,
    /// The frame of the command's pose or position ([`crate::MAP_FRAME`]).
    pub header: Header,
    /// The goal must end within this many seconds of being accepted; a bridge whose goal
    /// runs longer stops it and reports [`Failure::Timeout`].
    pub deadline_s: f64,
    pub command: Command,
}

/// What the robot is asked to do.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Command {
    /// Drive the base to `pose` (the bridge's navigation goes around the table).
    Navigate { pose: Pose2 },
    /// Overhand pick of the object at `position`: `arm` goes to the pre-grasp above it,
    /// descends, closes the gripper and lifts. `yaw` is the gripper's yaw in the world frame.
    Pick {
        object: String,
        position: Xy,
        yaw: f64,
        arm: ArmMotion,
    },
    /// Overhand place of the held object at `position`: pre-place above, descend, open,
    /// retreat.
    Place {
        object: String,
        position: Xy,
        yaw: f64,
        arm: ArmMotion,
    },
}

/// An overhand pick or place as joint waypoints per phase, in the order the arm runs
/// them: `pregrasp` (from wherever the arm is to above the object), `descend` (the straight
/// descent, ending at the grasp), the `gripper` closing (pick) or opening (place), then
/// `retreat` (the lift or retreat, ending back above). Each waypoint is a joint vector in
/// `joints` order (torso first, then the seven arm joints); no phase is empty.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ArmMotion {
    /// The URDF joint names, in waypoint order.
    pub joints: Vec<String>,
    pub pregrasp: Vec<JointVector>,
    pub descend: Vec<JointVector>,
    pub gripper: GripperGoal,
    pub retreat: Vec<JointVector>,
}

/// A gripper command, as `control_msgs/GripperCommand`: the finger gap to reach (m) and
/// the most force to use getting there (N).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct GripperGoal {
    pub position: f64,
    pub max_effort: f64,
}

impl ArmMotion {
    /// Why the motion cannot be run as sent, if it cannot: names the first problem.
    pub fn check(&self) -> Result<(), String> {
        if self.joints.len() != rearrange_types::DOF {
            return Err(format!(
                "{} joint names, expected {}",
                self.joints.len(),
                rearrange_types::DOF
            ));
        }
        for (name, phase) in [
            ("pregrasp", &self.pregrasp),
            ("descend", &self.descend),
            ("retreat", &self.retreat),
        ] {
            if phase.is_empty() {
                return Err(format!("phase `{name}` has no waypoints"));
            }
            if let Some(i) = phase.iter().position(|q| q.iter().any(|x| !x.is_finite())) {
                return Err(format!("phase `{name}` waypoint {i} is not finite"));
            }
        }
        let g = self.gripper;
        if !(g.position.is_finite() && g.position >= 0.0 && g.max_effort.is_finite()) {
            return Err(format!("bad gripper goal {g:?}"));
        }
        Ok(())
    }
}

impl Command {
    pub fn name(&self) -> &'static str {
        match self {
            Command::Navigate { .. } => "navigate",
            Command::Pick { .. } => "pick",
            Command::Place { .. } => "place",
        }
    }
}

/// Reply to an `ActionGoal`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct GoalAck {
    pub v: u32,
    pub goal_id: u64,
    pub accepted: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Query payload on `robot/action/cancel`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CancelRequest {
    pub v: u32,
    pub goal_id: u64,
}

/// Reply to a `CancelRequest`; `cancelled` is false when the goal was not running.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CancelAck {
    pub v: u32,
    pub goal_id: u64,
    pub cancelled: bool,
}

/// Publication on `robot/action/feedback` while a goal runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ActionFeedback {
    pub v: u32,
    /// Per bridge session, strictly increasing over feedback and results together.
    pub seq: u64,
    pub goal_id: u64,
    pub header: Header,
    /// `navigating`, `pregrasp`, `descend`, `close`, `lift`, `open`, `retreat`.
    pub phase: String,
    /// 0..1 within the goal.
    pub progress: f64,
    pub robot: Pose2,
}

/// Publication on `robot/action/result`: the end of a goal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ActionResult {
    pub v: u32,
    pub seq: u64,
    pub goal_id: u64,
    pub header: Header,
    pub outcome: Outcome,
    /// Where the base ended up.
    pub robot: Pose2,
    /// The object in the gripper after the goal, if any.
    #[serde(default)]
    pub holding: Option<String>,
}

/// How a goal ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "status", rename_all = "snake_case", deny_unknown_fields)]
pub enum Outcome {
    Succeeded,
    Failed { reason: Failure, message: String },
    Cancelled,
}

/// Typed failure reasons the executor's recovery matches on.
///
/// On the wire each is its snake_case name. A receiver that meets a name it does not know
/// decodes it as [`Failure::Unknown`] with the text kept, instead of refusing the whole
/// message (which would leave the executor waiting out its timeout): so a newer bridge can
/// report a reason this executor predates, and the executor still sees that the goal failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Failure {
    /// The gripper closed on nothing.
    GraspMissed,
    /// The object to place is no longer in the gripper (dropped in transport).
    NothingHeld,
    /// The place location is occupied.
    PlacementBlocked,
    /// The base did not reach its goal.
    NavigationFailed,
    /// The arm cannot reach the target from where the base stands.
    Unreachable,
    /// The command did not make sense to the bridge (e.g. pick while holding).
    BadCommand,
    /// The robot's run-stop is pressed.
    EmergencyStop,
    /// A controller aborted or rejected the motion.
    ControllerFailed,
    /// The motion planner found no path.
    MotionPlanningFailed,
    /// The robot detected a collision.
    Collision,
    /// The goal ran past its deadline.
    Timeout,
    /// Perception failed while the goal needed it.
    PerceptionFailed,
    /// A reason this build does not know, as the sender spelled it.
    Unknown(String),
}

impl Failure {
    /// Every reason this build knows, in wire order.
    pub const KNOWN: [Failure; 12] = [
        Self::GraspMissed,
        Self::NothingHeld,
        Self::PlacementBlocked,
        Self::NavigationFailed,
        Self::Unreachable,
        Self::BadCommand,
        Self::EmergencyStop,
        Self::ControllerFailed,
        Self::MotionPlanningFailed,
        Self::Collision,
        Self::Timeout,
        Self::PerceptionFailed,
    ];

    /// The name on the wire (for [`Failure::Unknown`], the text as received).
    pub fn name(&self) -> &str {
        match self {
            Self::GraspMissed => "grasp_missed",
            Self::NothingHeld => "nothing_held",
            Self::PlacementBlocked => "placement_blocked",
            Self::NavigationFailed => "navigation_failed",
            Self::Unreachable => "unreachable",
            Self::BadCommand => "bad_command",
            Self::EmergencyStop => "emergency_stop",
            Self::ControllerFailed => "controller_failed",
            Self::MotionPlanningFailed => "motion_planning_failed",
            Self::Collision => "collision",
            Self::Timeout => "timeout",
            Self::PerceptionFailed => "perception_failed",
            Self::Unknown(s) => s,
        }
    }

    /// The reason a wire name stands for; unknown names are kept as [`Failure::Unknown`].
    pub fn from_name(name: &str) -> Self {
        Self::KNOWN
            .iter()
            .find(|f| f.name() == name)
            .cloned()
            .unwrap_or_else(|| Self::Unknown(name.to_string()))
    }

    /// The reason recovery acts on: an unknown reason is handled as
    /// [`Failure::ControllerFailed`] (something below the bridge failed in a way this
    /// build cannot name); its text stays in the [`Failure::Unknown`] it came as.
    pub fn for_recovery(&self) -> Failure {
        match self {
            Self::Unknown(_) => Self::ControllerFailed,
            f => f.clone(),
        }
    }
}

impl Serialize for Failure {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Failure {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Ok(Self::from_name(&name))
    }
}

/// On the wire a string: one of the known names, or any other (kept as
/// [`Failure::Unknown`]). The schema says both, so a generated receiver also keeps an unknown
/// reason, and a generated sender can be held to the known ones.
#[cfg(feature = "schema")]
impl schemars::JsonSchema for Failure {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Failure".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let known: Vec<&str> = Self::KNOWN.iter().map(Failure::name).collect();
        schemars::json_schema!({
            "description": "Why a goal failed: a known reason, or one this build does not know (kept as sent).",
            "anyOf": [{ "enum": known }, { "type": "string" }],
        })
    }
}

/// Query payload on `robot/status` (anyone -> bridge).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct RobotStatusRequest {
    pub v: u32,
    pub request_id: String,
}

/// Reply on `robot/status`: what the bridge is doing. A restarted executor finds an orphaned
/// goal here, and a result whose publication it missed (`last_result`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct RobotStatus {
    pub v: u32,
    pub request_id: String,
    /// The bridge's name and version, e.g. `mock-fetch 0.1.0`.
    pub bridge: String,
    /// The goal in flight, if any.
    pub goal: Option<GoalInFlight>,
    pub holding: Option<String>,
    /// The robot's run-stop is pressed.
    pub emergency_stop: bool,
    /// The result of the last goal that ended, as it was published.
    pub last_result: Option<ActionResult>,
    /// The robot's clock minus the bridge's (s), where the bridge measures it (from the
    /// robot's message stamps); a bridge serves only within its bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clock_offset_s: Option<f64>,
}

/// A goal the bridge is running.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct GoalInFlight {
    pub goal_id: u64,
    pub task_id: String,
    /// `navigate`, `pick` or `place`.
    pub kind: String,
    pub state: GoalState,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum GoalState {
    Running,
    /// A cancel was accepted; the terminal result is still to come.
    Cancelling,
}

/// Query payload on `robot/observe`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ObserveRequest {
    pub v: u32,
    pub request_id: String,
    /// Points on the table (world frame) to point the camera at, one image each, in order;
    /// the observation merges them. Empty: the bridge's own default view.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub look_at: Vec<Xy>,
    /// Where the executor believes objects are: a bridge that models its camera says of
    /// each one it does not see why ([`Observation::unseen`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub expect: Vec<ObservedObject>,
}

impl ObserveRequest {
    /// A request for the bridge's default view, nothing expected.
    pub fn new(request_id: impl Into<String>) -> Self {
        Self {
            v: crate::VERSION,
            request_id: request_id.into(),
            look_at: Vec::new(),
            expect: Vec::new(),
        }
    }
}

/// Why an expected object is not in an observation (a bridge that models its camera).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum UnseenWhy {
    /// Where it was expected was outside every image's field of view or range.
    OutOfView,
    /// Where it was expected was in view, but the arm or another object was in the way.
    Hidden,
    /// Where it was expected was in view and unobstructed, and it was not there.
    NotThere,
}

/// An expected object an observation does not list, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Unseen {
    pub name: String,
    pub why: UnseenWhy,
}

/// Reply on `robot/observe`: what perception sees now.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Observation {
    pub v: u32,
    pub request_id: String,
    /// Per bridge session, strictly increasing.
    pub seq: u64,
    /// The frame of every pose and position below; `stamp` is when the scene was captured.
    pub header: Header,
    pub robot: Pose2,
    /// Objects on the table (world frame); a held object is not listed here.
    pub objects: Vec<ObservedObject>,
    pub holding: Option<String>,
    /// Each object of the request's `expect` that `objects` does not list, and why. Absent:
    /// the bridge does not say (every miss is taken as one at an object in view).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unseen: Option<Vec<Unseen>>,
}

/// One object seen on the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ObservedObject {
    pub name: String,
    pub position: Xy,
}

/// Query payload on `sim/ground_truth` (mock bridges only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct GroundTruthRequest {
    pub v: u32,
}

/// The simulator's true state (tests only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct GroundTruth {
    pub v: u32,
    pub header: Header,
    pub robot: Pose2,
    pub objects: Vec<ObservedObject>,
    pub holding: Option<String>,
    /// Faults injected so far, in order (`grasp_miss`, `drop`, ...).
    pub faults: Vec<String>,
}
