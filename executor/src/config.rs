//! The executor's one configuration file (TOML, unknown keys refused). Every field has a
//! default, so an empty file is a working loopback configuration for the mock robot.

pub use crate::perception::PerceptionConfig;
use protocol::Pose2;
pub use protocol::session::ZenohConfig;
use rearrange_types::PoseTolerance;
use robot_description::{Approach, TableGeometry};
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("cannot read config {0}: {1}")]
    Io(String, String),
    #[error("bad config {0}: {1}")]
    Parse(String, String),
    #[error("bad config: {0}")]
    Invalid(String),
}

/// The whole configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Prefixes every key expression: `rearrange/<robot_id>/...`.
    pub robot_id: String,
    pub zenoh: ZenohConfig,
    pub table: TableGeometry,
    /// The planner's length unit in metres (the planner table is `table / metres_per_unit`).
    pub metres_per_unit: f64,
    pub objects: ObjectConfig,
    pub gripper: GripperConfig,
    pub approach: Approach,
    pub noise: Noise,
    pub tolerances: Tolerances,
    pub retries: Retries,
    pub timeouts: Timeouts,
    pub planner: PlannerConfig,
    pub planning: PlanningConfig,
    pub perception: PerceptionConfig,
    /// JSON-lines log of every message in and out, appended to; empty = no log.
    pub log: String,
    /// The log is rotated past this size, keeping `log_keep` old files (`<log>.1`, ...).
    pub log_max_bytes: u64,
    pub log_keep: u32,
    /// Directory for one MCAP file per task (`executor::recording`: every wire message,
    /// events and status as Foxglove logs); empty = no recording.
    pub recording: String,
    /// The live view for Foxglove (`executor::live`); off unless `listen` is set.
    pub live: LiveConfig,
    /// The task journal a restarted executor resumes an unfinished task from (see
    /// `executor::journal`). Absent: `$XDG_STATE_HOME/rearrange/<robot_id>.journal.jsonl`
    /// (`~/.local/state/...` without it); empty: no journal, nothing survives a restart.
    pub journal: Option<String>,
    /// Between tasks, a journal over this size is rotated to `<journal>.1`.
    pub journal_max_bytes: u64,
}

/// The live view: a Foxglove WebSocket server streaming the recording's channels
/// (`executor::live`, whose `check_listen` says where it may listen).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LiveConfig {
    /// Address and port to listen on (`127.0.0.1:8765`); empty = no live view.
    pub listen: String,
    /// Listen off loopback too (refused under the secure profile).
    pub allow_remote: bool,
}

/// The objects on the table (equal disks).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectConfig {
    /// Footprint radius (m).
    pub radius: f64,
    /// Height of an object's top above the table (m): where the gripper closes.
    pub height: f64,
    /// Pre-grasp height above the grasp (m).
    pub pregrasp_height: f64,
    /// The straight descent and lift are sent as IK waypoints at most this far apart (m).
    pub descent_step: f64,
    /// The open fingers and the descending gripper keep at least this far (m) from every
    /// neighbouring object and from the table; a grasp yaw that does not is refused.
    pub finger_clearance: f64,
}

/// The gripper goals sent with picks and places (as `control_msgs/GripperCommand`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GripperConfig {
    /// Finger gap a place opens to (m); a pick closes to 0.
    pub open_width: f64,
    /// Most force the fingers may use (N).
    pub max_effort: f64,
}

impl GripperConfig {
    /// The gripper goal of a pick (`pick`: close to 0) or a place (open to `open_width`).
    pub fn goal(&self, pick: bool) -> protocol::robot::GripperGoal {
        protocol::robot::GripperGoal {
            position: if pick { 0.0 } else { self.open_width },
            max_effort: self.max_effort,
        }
    }
}

impl Default for GripperConfig {
    fn default() -> Self {
        // The Fetch's gripper opens 10 cm; its driver's default effort limit.
        Self {
            open_width: 0.10,
            max_effort: 60.0,
        }
    }
}

/// The robot's own errors (1 sigma), from which the tolerances that judge its work come
/// (`Config::placement_tolerance` and the two after it; `docs/DEPLOYMENT.md` says how to
/// measure them on a robot). The defaults are a Fetch localised by AMCL in a mapped room and
/// seeing AprilTags with its head camera, as the ROS-side simulator models them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Noise {
    /// The base pose estimate against the truth after a drive, per axis (m).
    pub localisation: f64,
    /// The same in heading (rad).
    pub localisation_yaw: f64,
    /// A detection's position at the range the robot works at (m).
    pub perception: f64,
    /// How far from the base the arm works (m): a heading error moves what is placed there
    /// by this times the error.
    pub working_range: f64,
}

impl Default for Noise {
    fn default() -> Self {
        Self {
            localisation: 0.005,
            localisation_yaw: 0.005,
            perception: 0.003,
            working_range: 0.8,
        }
    }
}

/// How many sigmas a tolerance allows: 3 (a 2-D error beyond 3 sigma is about one in a
/// hundred; the tolerances judge differences of two sightings, hence the sqrt(2)s).
const SIGMAS: f64 = 3.0;

impl Noise {
    /// A placement seen from the stand it was made from: the base has not moved since the
    /// object was seen and aimed at, so only the two sightings' perception error is in it.
    pub fn placement(&self) -> f64 {
        SIGMAS * std::f64::consts::SQRT_2 * self.perception
    }

    /// An object seen from any stand against where it was put from another: both stands'
    /// localisation error (position, and heading at the working range) and both sightings'.
    pub fn between_stands(&self) -> f64 {
        let heading = self.localisation_yaw * self.working_range;
        SIGMAS
            * (2.0 * (self.localisation.powi(2) + heading.powi(2) + self.perception.powi(2))).sqrt()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tolerances {
    /// A placed object must be observed this close to its target (m). Absent: from `noise`
    /// (`Noise::placement`).
    pub placement: Option<f64>,
    /// An object further than this from where the plan expects it has been moved (m).
    /// Absent: from `noise` (`Noise::between_stands`).
    pub belief: Option<f64>,
    /// An object this close to its goal counts as at goal (m). Absent: from `noise`
    /// (`Noise::between_stands`).
    pub at_goal: Option<f64>,
    /// Two base poses closer than this (position m, yaw rad, yaw modulo 2 pi) are the same
    /// stand: the base does not drive between a pick and a place from the same stand.
    pub same_pose: PoseTolerance,
    /// Objects seen overlapping by at most this much (m) after `retries.unplannable` fresh
    /// observations are taken as perception noise and pushed apart; a deeper overlap fails
    /// the task.
    pub overlap_noise: f64,
    /// Where an object moved out of a grasp's way goes: at least this far from the object
    /// being picked and from that object's goal (m; the open fingers reach about 0.07 m
    /// from its centre, the moved disk is 0.04 m).
    pub make_room: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Retries {
    /// Pick attempts per action before replanning. Each retry looks again, turns the
    /// fingers (bearing, +pi/2, -pi/2) and aims `grasp_offset` (m) off the seen centre
    /// (further, nearer, left, right); 0 = no offset.
    pub grasp: u32,
    pub grasp_offset: f64,
    /// Navigation attempts per goal before replanning.
    pub navigation: u32,
    /// Plan requests before the task fails (backoff doubles from `planner_backoff_s`).
    pub planner: u32,
    pub planner_backoff_s: f64,
    /// Replans per task before it fails.
    pub max_replans: u32,
    /// Observation attempts before the task fails (the wait grows by
    /// `observe_backoff_s` per attempt).
    pub observe: u32,
    pub observe_backoff_s: f64,
    /// Free spots tried when putting a held object down before the task fails.
    pub put_down: u32,
    /// Stands tried for one pick or place when a navigation keeps failing or the arm cannot
    /// reach from where the base arrived: the approach pose, then `approach_shift` (m) to
    /// either side along the same edge, then the next-closest edge (at most 4).
    pub approach_poses: u32,
    pub approach_shift: f64,
    /// Fresh observations taken when the planner's problem cannot be built from the scene
    /// (two disks seen overlapping), before overlaps are pushed apart.
    pub unplannable: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Timeouts {
    /// One look (s): on a Fetch, the arm clearing the camera's view (up to ~20 s from over
    /// the table at `velocity_scale` 0.5, by a path that keeps clear of the table and the
    /// base), the head turning to each point looked at and an image's detections each time.
    pub observe_s: f64,
    /// Goal acceptance query (s).
    pub accept_s: f64,
    /// The deadline every robot goal is sent with (s from acceptance); the executor waits
    /// that long for the result, then cancels and waits `protocol::CANCEL_RESULT_WITHIN_S`.
    pub action_s: f64,
    /// Extra wait for the planner's reply beyond its budget (s).
    pub plan_reply_margin_s: f64,
    /// How long to hold for a lost robot bridge before failing the task (s).
    pub robot_lost_s: f64,
    /// A bridge whose heartbeats stop for this long counts as gone even while its
    /// liveliness token stays (a hung process), s. Heartbeats come every 0.2 s.
    pub heartbeat_miss_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    pub algorithm: String,
    /// Planning budget per request (s), at most `protocol::limits::MAX_PLAN_TIMEOUT_S`.
    pub timeout_s: f64,
    /// Iteration cap per request; with it (and a generous timeout) plans are reproducible,
    /// which replay tests need.
    pub iterations: Option<u64>,
    pub seed: u64,
    /// In-process planners tried in order when the service gives no valid plan (down after
    /// its retries, refused with `no_plan`/`infeasible`, or answered a plan that fails
    /// validation). Empty: no fallback.
    pub fallback: Vec<FallbackPlanner>,
    /// The planner service to ask (`planner serve --name`), and only it. Absent: any live
    /// service, the least loaded (`docs/PROTOCOL.md`, "Several services").
    pub service: Option<String>,
}

/// One rung of the in-process fallback.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FallbackPlanner {
    pub algorithm: String,
    /// Its budget (s).
    pub timeout_s: f64,
}

impl Config {
    /// What the recording and the live view draw the scene with.
    pub fn scene(&self) -> crate::scene::SceneConfig {
        crate::scene::SceneConfig {
            table: self.table,
            radius: self.objects.radius,
            height: self.objects.height,
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Self {
            robot_id: "fetch".into(),
            zenoh: ZenohConfig::default(),
            table: TableGeometry {
                corner: Pose2::new(0.0, 0.0, 0.0),
                width: 1.2,
                depth: 0.8,
                height: 0.72,
            },
            metres_per_unit: 0.001,
            objects: ObjectConfig::default(),
            gripper: GripperConfig::default(),
            approach: Approach::default(),
            noise: Noise::default(),
            tolerances: Tolerances::default(),
            retries: Retries::default(),
            timeouts: Timeouts::default(),
            planner: PlannerConfig::default(),
            planning: PlanningConfig::default(),
            perception: PerceptionConfig::default(),
            log: String::new(),
            log_max_bytes: 64 << 20,
            log_keep: 3,
            recording: String::new(),
            live: LiveConfig::default(),
            journal: None,
            journal_max_bytes: 4 << 20,
        }
    }
}

impl Default for ObjectConfig {
    fn default() -> Self {
        Self {
            radius: 0.04,
            height: 0.06,
            pregrasp_height: 0.10,
            descent_step: 0.02,
            finger_clearance: 0.005,
        }
    }
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            placement: None,
            belief: None,
            at_goal: None,
            same_pose: PoseTolerance {
                position: 0.01,
                yaw: 0.02,
            },
            overlap_noise: 0.01,
            make_room: 0.2,
        }
    }
}

impl Default for Retries {
    fn default() -> Self {
        Self {
            grasp: 3,
            grasp_offset: 0.008,
            navigation: 2,
            planner: 4,
            planner_backoff_s: 0.2,
            max_replans: 20,
            observe: 3,
            observe_backoff_s: 0.1,
            put_down: 5,
            approach_poses: 4,
            approach_shift: 0.15,
            unplannable: 2,
        }
    }
}

impl Default for Timeouts {
    fn default() -> Self {
        Self {
            observe_s: 30.0,
            accept_s: 2.0,
            action_s: 60.0,
            plan_reply_margin_s: 3.0,
            robot_lost_s: 30.0,
            heartbeat_miss_s: 1.0,
        }
    }
}

/// When the robot moves relative to planning (`[planning]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanningConfig {
    pub mode: PlanningMode,
    /// `anytime`: the budget of the first plan of a round (s); the robot starts on it and
    /// the rest is improved while it moves. A first plan that does not come within it is
    /// asked for again with the whole `planner.timeout_s`.
    pub first_plan_s: f64,
    /// `anytime`: how long to wait, once an action has ended, for the plan asked for while
    /// it ran, after asking the planner to stop (s). Past it the robot goes on with the rest
    /// of the plan it has.
    pub lookahead_wait_s: f64,
    /// Where the base stands for the plan's picks and places.
    pub stands: Stands,
    /// `stands = "reach"`: what is taken off the reach the arm has from a stand (m,
    /// `robot_description::reach::reach_disk`) before planning with it: the gaps between
    /// the probes it was measured on, and part of the base's arrival error (`move_base`
    /// stops within 0.1 m; an arrival that leaves a point out of reach is the recovery's:
    /// the next approach pose, then a replan).
    pub reach_margin: f64,
    /// What one pick-and-place costs in the plans the executor asks for, in metres of
    /// base walk: the plan's cost is then the robot's time in units of walking, so a plan
    /// buys a buffer move only with the walk it saves. On the Fetch a pick and a place take
    /// about 8 s of arm motion (5.3 s and 2.9 s, mean of 57 of each at the Fetch's timings,
    /// BENCHMARKS.md "Several manipulations per stand") and `move_base` covers a metre in
    /// about 1.4 s once moving (1.0 m/s, 0.35 m/s^2): 6 m. The paper's costs (`1`, one
    /// planner unit) make a manipulation nearly free, and a planner then trades a metre of
    /// walk for extra picks and places that take the robot far longer.
    pub manipulation_cost_m: f64,
    /// `stands = "reach"`: what each drive to another stand costs in the plans beside its
    /// walk, in the same metres as `manipulation_cost_m`. A stop is not free on a
    /// differential base: it turns to its path and back to the table (half a turn at
    /// 1.5 rad/s) and starts and stops whatever the drive's length. At the Fetch's timings
    /// a drive took 2.6 s plus 2.0 s per metre of perimeter walk (least squares over 72
    /// drives of the mock, BENCHMARKS.md "Several manipulations per stand"): a third of a
    /// pick-and-place's 8.2 s, so a third of its 6 m, 2 m. 0 plans by walk alone (#32's
    /// model).
    pub stop_cost_m: f64,
}

/// The planner's model of where the base stands (`[planning] stands`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stands {
    /// The robot's reach from a stand on the table's perimeter, from the arm's kinematics
    /// at this table's height (#32): the plan says where the base stands for each pick and
    /// place, and work within reach of where it stands is done without moving. A scene with
    /// a point no stand reaches is planned `closest_edge` instead, saying so.
    Reach,
    /// The paper's model: the base goes to the table-edge point closest to every pick and
    /// every place.
    ClosestEdge,
}

/// How planning and motion interleave.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanningMode {
    /// The first action starts as soon as a plan validates; while each action runs, the
    /// rest of the plan is replanned from the arrangement the action is expected to leave.
    Anytime,
    /// Each round waits for the plan of the whole budget before the robot moves.
    Wait,
}

impl Default for PlanningConfig {
    fn default() -> Self {
        Self {
            mode: PlanningMode::Anytime,
            first_plan_s: 0.05,
            lookahead_wait_s: 0.5,
            stands: Stands::Reach,
            reach_margin: 0.05,
            manipulation_cost_m: 6.0,
            stop_cost_m: 2.0,
        }
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            algorithm: "strap".into(),
            timeout_s: 1.0,
            iterations: None,
            seed: 0,
            // TRLB first (fast, usually finds a plan), then STRAP with a larger budget.
            fallback: vec![
                FallbackPlanner {
                    algorithm: "trlb".into(),
                    timeout_s: 1.0,
                },
                FallbackPlanner {
                    algorithm: "strap".into(),
                    timeout_s: 5.0,
                },
            ],
            service: None,
        }
    }
}

impl Config {
    /// How close to its target a placed object must be seen (m): `tolerances.placement`,
    /// else from `noise`.
    pub fn placement_tolerance(&self) -> f64 {
        self.tolerances
            .placement
            .unwrap_or_else(|| self.noise.placement())
    }

    /// How far from where it is believed an object must be seen to have been moved (m).
    pub fn belief_tolerance(&self) -> f64 {
        self.tolerances
            .belief
            .unwrap_or_else(|| self.noise.between_stands())
    }

    /// How close to its goal an object counts as at goal (m).
    pub fn at_goal_tolerance(&self) -> f64 {
        self.tolerances
            .at_goal
            .unwrap_or_else(|| self.noise.between_stands())
    }

    /// Where the journal is (`journal`'s rule), or `None` for no journal.
    pub fn journal_path(&self) -> Option<std::path::PathBuf> {
        match self.journal.as_deref() {
            Some("") => None,
            Some(p) => Some(p.into()),
            None => {
                let state = std::env::var_os("XDG_STATE_HOME")
                    .filter(|s| !s.is_empty())
                    .map(std::path::PathBuf::from)
                    .or_else(|| {
                        std::env::var_os("HOME")
                            .map(|h| std::path::PathBuf::from(h).join(".local/state"))
                    })?;
                Some(
                    state
                        .join("rearrange")
                        .join(format!("{}.journal.jsonl", self.robot_id)),
                )
            }
        }
    }

    pub fn from_toml(text: &str, name: &str) -> Result<Self, ConfigError> {
        let c: Self =
            toml::from_str(text).map_err(|e| ConfigError::Parse(name.into(), e.to_string()))?;
        c.check()?;
        Ok(c)
    }

    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::Io(path.display().to_string(), e.to_string()))?;
        let mut c = Self::from_toml(&text, &path.display().to_string())?;
        // A relative zenoh file is the config's neighbour, wherever the executor is started
        // (executor/config/robot-zenohd.toml names the secure profile's file in the repo).
        if let Some(f) = c.zenoh.config_file.as_mut()
            && Path::new(f.as_str()).is_relative()
            && let Some(dir) = path.parent()
        {
            *f = dir.join(&*f).display().to_string();
        }
        Ok(c)
    }

    /// Checks values serde cannot.
    pub fn check(&self) -> Result<(), ConfigError> {
        protocol::keys::Keys::new(&self.robot_id)
            .map_err(|e| ConfigError::Invalid(e.to_string()))?;
        self.table
            .check()
            .map_err(|e| ConfigError::Invalid(e.to_string()))?;
        for (name, v) in [
            ("noise.localisation", self.noise.localisation),
            ("noise.localisation_yaw", self.noise.localisation_yaw),
            ("noise.perception", self.noise.perception),
            ("planning.reach_margin", self.planning.reach_margin),
            (
                "planning.manipulation_cost_m",
                self.planning.manipulation_cost_m,
            ),
            ("planning.stop_cost_m", self.planning.stop_cost_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::Invalid(format!(
                    "{name} must be a number >= 0, got {v}"
                )));
            }
        }
        let positive = [
            ("metres_per_unit", self.metres_per_unit),
            ("objects.radius", self.objects.radius),
            ("objects.height", self.objects.height),
            ("objects.pregrasp_height", self.objects.pregrasp_height),
            ("objects.descent_step", self.objects.descent_step),
            ("gripper.open_width", self.gripper.open_width),
            ("gripper.max_effort", self.gripper.max_effort),
            ("tolerances.placement", self.placement_tolerance()),
            ("tolerances.belief", self.belief_tolerance()),
            ("tolerances.at_goal", self.at_goal_tolerance()),
            ("noise.working_range", self.noise.working_range),
            (
                "tolerances.same_pose.position",
                self.tolerances.same_pose.position,
            ),
            ("tolerances.same_pose.yaw", self.tolerances.same_pose.yaw),
            ("tolerances.overlap_noise", self.tolerances.overlap_noise),
            ("tolerances.make_room", self.tolerances.make_room),
            ("retries.approach_shift", self.retries.approach_shift),
            ("timeouts.observe_s", self.timeouts.observe_s),
            ("timeouts.accept_s", self.timeouts.accept_s),
            ("timeouts.action_s", self.timeouts.action_s),
            ("timeouts.robot_lost_s", self.timeouts.robot_lost_s),
            ("timeouts.heartbeat_miss_s", self.timeouts.heartbeat_miss_s),
            ("planner.timeout_s", self.planner.timeout_s),
            ("planning.first_plan_s", self.planning.first_plan_s),
            ("planning.lookahead_wait_s", self.planning.lookahead_wait_s),
        ];
        for (i, f) in self.planner.fallback.iter().enumerate() {
            if !(f.timeout_s.is_finite() && f.timeout_s > 0.0) {
                return Err(ConfigError::Invalid(format!(
                    "planner.fallback[{i}].timeout_s must be a positive number, got {}",
                    f.timeout_s
                )));
            }
            if planner::algorithms::by_name(&f.algorithm, &Default::default()).is_err() {
                return Err(ConfigError::Invalid(format!(
                    "planner.fallback[{i}].algorithm `{}` is not a planner",
                    f.algorithm
                )));
            }
        }
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::Invalid(format!(
                    "{name} must be a positive number, got {v}"
                )));
            }
        }
        if let Some(name) = &self.planner.service {
            protocol::keys::Name::new(name)
                .map_err(|e| ConfigError::Invalid(format!("planner.service: {e}")))?;
        }
        use protocol::limits::{MAX_PLAN_ITERATIONS, MAX_PLAN_TIMEOUT_S};
        if self.planner.timeout_s > MAX_PLAN_TIMEOUT_S {
            return Err(ConfigError::Invalid(format!(
                "planner.timeout_s must be at most {MAX_PLAN_TIMEOUT_S} s (what the planner \
                 service accepts), got {}",
                self.planner.timeout_s
            )));
        }
        if let Some(n) = self.planner.iterations.filter(|&n| n > MAX_PLAN_ITERATIONS) {
            return Err(ConfigError::Invalid(format!(
                "planner.iterations must be at most {MAX_PLAN_ITERATIONS}, got {n}"
            )));
        }
        if let Some(mode) = &self.zenoh.mode
            && !["peer", "client", "router"].contains(&mode.as_str())
        {
            return Err(ConfigError::Invalid(format!(
                "zenoh.mode must be peer, client or router, got `{mode}`"
            )));
        }
        for (name, v) in [
            ("retries.grasp", self.retries.grasp),
            ("retries.navigation", self.retries.navigation),
            ("retries.planner", self.retries.planner),
            ("retries.observe", self.retries.observe),
            ("retries.put_down", self.retries.put_down),
            ("retries.approach_poses", self.retries.approach_poses),
            (
                "perception.missing_in_a_row",
                self.perception.missing_in_a_row,
            ),
            ("perception.confirm_after", self.perception.confirm_after),
            (
                "perception.placement_looks",
                self.perception.placement_looks,
            ),
        ] {
            if v == 0 {
                return Err(ConfigError::Invalid(format!("{name} must be at least 1")));
            }
        }
        if !(self.objects.finger_clearance.is_finite() && self.objects.finger_clearance >= 0.0) {
            return Err(ConfigError::Invalid(format!(
                "objects.finger_clearance must be a number >= 0, got {}",
                self.objects.finger_clearance
            )));
        }
        robot_description::clearance::Gripper::fetch(self.gripper.open_width)
            .map_err(|e| ConfigError::Invalid(format!("gripper.open_width: {e}")))?;
        if !(self.retries.grasp_offset.is_finite()
            && (0.0..=0.02).contains(&self.retries.grasp_offset))
        {
            return Err(ConfigError::Invalid(format!(
                "retries.grasp_offset must be between 0 and 0.02 m (the fingers' clearance), \
                 got {}",
                self.retries.grasp_offset
            )));
        }
        if !(self.retries.observe_backoff_s.is_finite() && self.retries.observe_backoff_s >= 0.0) {
            return Err(ConfigError::Invalid(format!(
                "retries.observe_backoff_s must be a number >= 0, got {}",
                self.retries.observe_backoff_s
            )));
        }
        Ok(())
    }
}
