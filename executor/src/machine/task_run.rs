//! What lives for one task, apart from what lives for the process ([`super::Executor`]):
//! made afresh when a task is accepted or resumed (`Executor::start_with`), so nothing of
//! one task's beliefs, pending commands or retries leaks into the next. What is kept across
//! tasks on purpose (where this executor put objects down, the counters that number plans
//! and events) stays on the executor.

use super::Carry;
use super::commands::Pending;
use crate::perception::Tracker;
use protocol::Pose2;
use protocol::operator::State;
use protocol::robot::ObservedObject;
use std::collections::BTreeMap;
use std::time::Instant;

/// One task's run.
#[derive(Debug)]
pub(super) struct TaskRun {
    /// When the task started.
    pub task_t0: Instant,
    /// The task's goals, by object.
    pub goals: BTreeMap<String, [f64; 2]>,
    /// Operator commands taken and not acted on yet, and the robot's run-stop.
    pub pending: Pending,
    /// What the gripper holds by this executor's account, and its planned place.
    pub carry: Option<Carry>,
    /// The flicker filter over this task's observations.
    pub tracker: Tracker,
    /// The last checkpoint journaled (state, done, total, replans, faults recovered).
    pub checkpoint: Option<(State, usize, usize, u32, u32)>,
    /// The objects on the table in the last filtered observation: what a grasp must clear.
    pub seen: Vec<ObservedObject>,
    /// The objects the filter held over (not really seen) in the last observation.
    pub held_over: Vec<String>,
    /// Where each object was last really seen, as seen (not snapped to where it was
    /// placed), and where the base stood for that look: what a grasp from that stand aims
    /// at (`Executor::aimed`). Cleared for an object when the robot moves it.
    pub sightings: BTreeMap<String, (Pose2, [f64; 2])>,
    /// The last look came from a bridge that models its camera (it says why expected
    /// objects are unseen): only then can looking elsewhere find more.
    pub camera_modelled: bool,
    /// Task objects the grasps of the current pick refused yaws for (`Executor::resolve`).
    pub pick_blockers: Vec<String>,
    /// Objects room was made for in this task (once each: `Executor::make_room`).
    pub made_room_for: Vec<String>,
    /// The objects the refused yaws of the last grasp with no clear yaw would have touched
    /// (`Executor::resolve`, a `Blocked` grasp): what making room may move.
    pub grasp_blocked_by: Vec<String>,
    /// The stand the base last drove to and where it arrived, while it has not been asked
    /// to move since (nor held by an operator, who may have pushed it): a pick or place
    /// whose stand this is is done without driving.
    pub stood: Option<(Pose2, Pose2)>,
    /// How long the last pick-and-place took (s): the budget of a look-ahead (`anytime`).
    pub last_action_s: Option<f64>,
    /// Seconds the robot stood waiting for a plan.
    pub plan_wait_s: f64,
    /// Seconds in each kind of robot step (`Metrics::step_s`).
    pub step_s: BTreeMap<String, f64>,
    /// Where the base was last known to be (a look's or a goal's pose), and the walk of
    /// this task's drives so far (m, `World::walk`).
    pub base_at: Option<Pose2>,
    pub base_walk_m: f64,
    /// Eq. A.1 over the actions carried out, and the first plan's cost.
    pub executed_cost: Option<f64>,
    pub first_plan_cost: Option<f64>,
}

impl Default for TaskRun {
    fn default() -> Self {
        Self {
            task_t0: Instant::now(),
            goals: BTreeMap::new(),
            pending: Pending::default(),
            carry: None,
            tracker: Tracker::default(),
            checkpoint: None,
            seen: Vec::new(),
            held_over: Vec::new(),
            sightings: BTreeMap::new(),
            camera_modelled: false,
            pick_blockers: Vec::new(),
            made_room_for: Vec::new(),
            grasp_blocked_by: Vec::new(),
            stood: None,
            last_action_s: None,
            plan_wait_s: 0.0,
            step_s: BTreeMap::new(),
            base_at: None,
            base_walk_m: 0.0,
            executed_cost: None,
            first_plan_cost: None,
        }
    }
}

impl TaskRun {
    /// A run of a task with these goals, filtered by `tracker`, carrying `carry` (a
    /// resumed task's object in hand).
    pub fn new(goals: BTreeMap<String, [f64; 2]>, tracker: Tracker, carry: Option<Carry>) -> Self {
        Self {
            goals,
            tracker,
            carry,
            ..Self::default()
        }
    }
}
