//! In-process fakes of the robot and the planner service, for unit tests of the state
//! machine without Zenoh. The fake robot keeps a ground truth and a script of faults;
//! the fake planner calls the planner library directly.

use crate::capabilities::{
    GoalEvent, GoalHandle, Look, Manipulate, Manipulation, Navigate, Observe, PlanRequest,
    PlanService, PlanServiceError, Robot, RobotError,
};
use crate::control::Control;
use protocol::Pose2;
use protocol::VERSION;
use protocol::operator::GoalProgress;
use protocol::robot::{Failure, Observation, ObservedObject, Unseen, UnseenWhy};
use std::collections::BTreeMap;
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Faults the fake robot injects, each consumed when it fires.
#[derive(Clone, Debug, Default)]
pub struct Faults {
    /// Object -> number of picks that miss.
    pub grasp_misses: BTreeMap<String, u32>,
    /// The next time this object is carried, it falls at the given spot.
    pub drop: Option<(String, [f64; 2])>,
    /// After this many robot commands, a person moves an object.
    pub moves: Vec<(usize, String, [f64; 2])>,
    /// Object -> number of places that find the spot blocked.
    pub blocked_places: BTreeMap<String, u32>,
    /// Navigation failures left.
    pub nav_failures: u32,
    /// After this many commands, the bridge disappears for this many availability polls.
    pub bridge_gone: Option<(usize, u32)>,
    /// Observations that time out.
    pub perception_dropouts: u32,
    /// After this many commands, send this operator command.
    pub operator: Vec<(usize, Control)>,
    /// The next picks fail with these reasons, in order (one per pick).
    pub pick_failures: Vec<Failure>,
    /// The next places fail with these reasons, in order (one per place).
    pub place_failures: Vec<Failure>,
    /// Objects whose picks miss until one is aimed at least 4 mm from where the first was.
    pub grasp_needs_offset: Vec<String>,
    /// Objects whose picks miss until the fingers come at least 45 degrees turned from the
    /// first pick's yaw (the mock's `grasp_needs_turn`).
    pub grasp_needs_turn: Vec<String>,
    /// (observation number from 1, object): the object is missing from that observation.
    pub missed_detections: Vec<(u64, String)>,
    /// (observation number from 1, name, position): a detection of nothing real.
    pub false_detections: Vec<(u64, String, [f64; 2])>,
    /// (observation number from 1, object): the object is outside that observation's view,
    /// unless one of its `look_at` points is within `LOOK_REACH` of it; an expected object
    /// out of view is said to be (`Observation::unseen`), as a bridge modelling its camera
    /// does. With any of these set, every observation says why expected objects are unseen.
    pub out_of_view: Vec<(u64, String)>,
    /// Object -> offsets: once the object is placed (the first time), the looks that see it
    /// next see it off by these, one look each, in order (a noisy camera, or a placement
    /// truly off when they agree).
    pub sighted_off_after_place: BTreeMap<String, Vec<[f64; 2]>>,
    /// The base pose estimate's error after each navigation, in turn (cycled): from the
    /// k-th navigation on, the robot believes itself the k-th of these off where it truly
    /// stands, as AMCL's estimate is after a drive (a translation here): it reports every
    /// sighting shifted by it, and its arm lands that much short of every position it is
    /// sent to. A grasp aimed at a sighting from the same stand lands on the object.
    pub localisation_error: Vec<[f64; 2]>,
}

/// A fake look pointed within this of an object sees it (m).
pub const LOOK_REACH: f64 = 0.1;

/// The fake robot's state.
#[derive(Clone, Debug)]
pub struct FakeWorld {
    pub objects: BTreeMap<String, [f64; 2]>,
    pub holding: Option<String>,
    pub robot: Pose2,
    pub radius: f64,
    pub faults: Faults,
    /// Every command the robot received, as `kind object`.
    pub commands: Vec<String>,
    /// Faults that fired.
    pub fired: Vec<String>,
    /// Where the first pick of each object was aimed.
    first_pick: BTreeMap<String, [f64; 2]>,
    /// The yaw of each object's first pick (for `grasp_needs_turn`).
    first_yaw: BTreeMap<String, f64>,
    gone_polls: u32,
    seq: u64,
    /// Every look asked of the robot, in order.
    pub looks: Vec<Look>,
    /// Offsets still to come for objects placed (`Faults::sighted_off_after_place`).
    sighting_offsets: BTreeMap<String, Vec<[f64; 2]>>,
    /// Navigations so far, and the pose estimate's error now
    /// (`Faults::localisation_error`).
    navigations: usize,
    estimate_error: [f64; 2],
}

impl FakeWorld {
    pub fn new(objects: &[(&str, [f64; 2])], radius: f64, robot: Pose2) -> Self {
        Self {
            objects: objects.iter().map(|(n, p)| (n.to_string(), *p)).collect(),
            holding: None,
            robot,
            radius,
            faults: Faults::default(),
            commands: vec![],
            fired: vec![],
            first_pick: BTreeMap::new(),
            first_yaw: BTreeMap::new(),
            gone_polls: 0,
            seq: 0,
            looks: vec![],
            sighting_offsets: BTreeMap::new(),
            navigations: 0,
            estimate_error: [0.0, 0.0],
        }
    }
}

impl FakeWorld {
    /// Observations answered so far.
    pub fn observations(&self) -> u64 {
        self.seq
    }

    /// Where the arm truly goes for a commanded position `p` (the estimate's error short).
    fn truly(&self, p: [f64; 2]) -> [f64; 2] {
        [p[0] - self.estimate_error[0], p[1] - self.estimate_error[1]]
    }
}

/// The fake robot: shares its world with the test.
#[derive(Clone, Debug)]
pub struct FakeRobot {
    pub world: Arc<Mutex<FakeWorld>>,
    ctl: Option<Sender<Control>>,
}

impl FakeRobot {
    pub fn new(world: FakeWorld, ctl: Option<Sender<Control>>) -> Self {
        Self {
            world: Arc::new(Mutex::new(world)),
            ctl,
        }
    }

    /// Records a command and fires the faults due at this count; `Err` when the bridge is
    /// gone.
    fn command(&mut self, what: String) -> Result<(), RobotError> {
        let mut w = self.world.lock().unwrap();
        if w.gone_polls > 0 {
            return Err(RobotError::Unavailable("liveliness lost".into()));
        }
        w.commands.push(what);
        let n = w.commands.len();
        if let Some((at, polls)) = w.faults.bridge_gone
            && n >= at
        {
            w.faults.bridge_gone = None;
            w.gone_polls = polls;
            w.fired.push("bridge_gone".into());
            return Err(RobotError::Unavailable("liveliness lost".into()));
        }
        let due: Vec<_> = w
            .faults
            .moves
            .iter()
            .filter(|m| n >= m.0)
            .cloned()
            .collect();
        w.faults.moves.retain(|m| n < m.0);
        for (_, name, p) in due {
            w.objects.insert(name, p);
            w.fired.push("moved".into());
        }
        let ops: Vec<_> = w
            .faults
            .operator
            .iter()
            .filter(|m| n >= m.0)
            .cloned()
            .collect();
        w.faults.operator.retain(|m| n < m.0);
        drop(w);
        for (_, c) in ops {
            if let Some(tx) = &self.ctl {
                let _ = tx.send(c);
            }
        }
        Ok(())
    }
}

/// A goal of the fake robot. Its motion takes no time but happens at the first wait, so a
/// cancel that comes before it (an operator command a fault sent with the command) stops it
/// before it does anything: the base stays, the gripper is as it was. A navigation reports
/// one feedback first.
pub struct FakeGoal<T> {
    world: Arc<Mutex<FakeWorld>>,
    goal_id: u64,
    feedback: Option<GoalProgress>,
    motion: Option<Motion<T>>,
    cancelled: bool,
}

/// What a fake goal does to the world when it runs.
type Motion<T> = Box<dyn FnOnce(&mut FakeWorld) -> Result<T, RobotError>>;

impl<T> std::fmt::Debug for FakeGoal<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FakeGoal")
            .field("goal_id", &self.goal_id)
            .field("cancelled", &self.cancelled)
            .finish_non_exhaustive()
    }
}

impl<T> GoalHandle<T> for FakeGoal<T> {
    fn goal_id(&self) -> u64 {
        self.goal_id
    }

    fn deadline(&self) -> Instant {
        Instant::now() + Duration::from_secs(3600)
    }

    fn wait(&mut self, _until: Instant) -> Option<GoalEvent<T>> {
        let motion = self.motion.take()?;
        if self.cancelled {
            return Some(GoalEvent::Ended(Err(RobotError::Cancelled(format!(
                "goal {} cancelled",
                self.goal_id
            )))));
        }
        if let Some(p) = self.feedback.take() {
            self.motion = Some(motion);
            return Some(GoalEvent::Progress(p));
        }
        let mut w = self.world.lock().unwrap();
        Some(GoalEvent::Ended(motion(&mut w)))
    }

    fn cancel(&mut self) {
        self.cancelled = true;
    }
}

impl FakeRobot {
    /// A goal of this robot that runs `motion` when waited on.
    fn goal<T>(&self, feedback: Option<GoalProgress>, motion: Motion<T>) -> FakeGoal<T> {
        FakeGoal {
            world: self.world.clone(),
            goal_id: self.world.lock().unwrap().commands.len() as u64,
            feedback,
            motion: Some(motion),
            cancelled: false,
        }
    }
}

fn failed(reason: Failure, message: &str) -> RobotError {
    RobotError::Failed {
        reason,
        message: message.into(),
    }
}

impl Navigate for FakeRobot {
    type Goal<'a> = FakeGoal<Pose2>;

    fn navigate(&mut self, _task_id: &str, goal: &Pose2) -> Result<FakeGoal<Pose2>, RobotError> {
        self.command(format!("navigate {:.3} {:.3}", goal.x, goal.y))?;
        let n = self.world.lock().unwrap().commands.len() as u64;
        let goal = *goal;
        let feedback = GoalProgress {
            goal_id: n,
            kind: "navigate".into(),
            phase: "navigating".into(),
            fraction: 0.5,
            robot: goal,
        };
        Ok(self.goal(Some(feedback), Box::new(move |w| drive_to(w, goal))))
    }
}

fn drive_to(w: &mut FakeWorld, goal: Pose2) -> Result<Pose2, RobotError> {
    if w.faults.nav_failures > 0 {
        w.faults.nav_failures -= 1;
        w.fired.push("nav_failure".into());
        return Err(failed(Failure::NavigationFailed, "path blocked"));
    }
    w.navigations += 1;
    if !w.faults.localisation_error.is_empty() {
        let errors = &w.faults.localisation_error;
        w.estimate_error = errors[(w.navigations - 1) % errors.len()];
    }
    w.robot = goal;
    Ok(goal)
}

impl Manipulate for FakeRobot {
    type Goal<'a> = FakeGoal<()>;

    fn pick(&mut self, _task_id: &str, m: &Manipulation) -> Result<FakeGoal<()>, RobotError> {
        self.command(format!("pick {}", m.object))?;
        let m = m.clone();
        Ok(self.goal(None, Box::new(move |w| pick_up(w, &m))))
    }

    fn place(&mut self, _task_id: &str, m: &Manipulation) -> Result<FakeGoal<()>, RobotError> {
        self.command(format!("place {}", m.object))?;
        let m = m.clone();
        Ok(self.goal(None, Box::new(move |w| put_down(w, &m))))
    }
}

fn pick_up(w: &mut FakeWorld, m: &Manipulation) -> Result<(), RobotError> {
    if w.holding.is_some() {
        return Err(failed(Failure::BadCommand, "already holding"));
    }
    if !w.faults.pick_failures.is_empty() {
        let reason = w.faults.pick_failures.remove(0);
        w.fired.push(format!("pick_failure {}", reason.name()));
        return Err(failed(reason, "the arm controller reported a failure"));
    }
    if let Some(k) = w.faults.grasp_misses.get_mut(&m.object)
        && *k > 0
    {
        *k -= 1;
        w.fired.push("grasp_miss".into());
        return Err(failed(Failure::GraspMissed, "gripper closed on nothing"));
    }
    if w.faults.grasp_needs_offset.contains(&m.object) {
        let first = *w.first_pick.entry(m.object.clone()).or_insert(m.position);
        if crate::world::dist(first, m.position) < 0.004 {
            return Err(failed(Failure::GraspMissed, "fingers on the rim (offset)"));
        }
        w.faults.grasp_needs_offset.retain(|n| n != &m.object);
        w.fired.push("grasp_needs_offset".into());
    }
    if w.faults.grasp_needs_turn.contains(&m.object) {
        let first = *w.first_yaw.entry(m.object.clone()).or_insert(m.yaw);
        // The fingers' line is the same every half turn.
        let d = rearrange_types::wrap_angle(2.0 * (m.yaw - first)).abs() / 2.0;
        if d < std::f64::consts::FRAC_PI_4 - 1e-9 {
            return Err(failed(
                Failure::GraspMissed,
                "the fingers slid off at this yaw",
            ));
        }
        w.faults.grasp_needs_turn.retain(|n| n != &m.object);
        w.fired.push("grasp_needs_turn".into());
    }
    let aim = w.truly(m.position);
    match w.objects.get(&m.object) {
        Some(p) if crate::world::dist(*p, aim) < 0.01 => {
            w.objects.remove(&m.object);
            w.holding = Some(m.object.clone());
            Ok(())
        }
        _ => Err(failed(Failure::GraspMissed, "nothing at the grasp point")),
    }
}

fn put_down(w: &mut FakeWorld, m: &Manipulation) -> Result<(), RobotError> {
    if w.holding.as_deref() != Some(m.object.as_str()) {
        return Err(failed(Failure::NothingHeld, "gripper is empty"));
    }
    if !w.faults.place_failures.is_empty() {
        let reason = w.faults.place_failures.remove(0);
        w.fired.push(format!("place_failure {}", reason.name()));
        return Err(failed(reason, "the arm controller reported a failure"));
    }
    if let Some((name, at)) = w.faults.drop.clone()
        && name == m.object
    {
        w.faults.drop = None;
        w.holding = None;
        w.objects.insert(name, at);
        w.fired.push("drop".into());
        return Err(failed(Failure::NothingHeld, "object fell during transport"));
    }
    if let Some(k) = w.faults.blocked_places.get_mut(&m.object)
        && *k > 0
    {
        *k -= 1;
        w.fired.push("blocked".into());
        return Err(failed(Failure::PlacementBlocked, "something is in the way"));
    }
    let r = w.radius;
    let at = w.truly(m.position);
    if w.objects
        .values()
        .any(|p| crate::world::dist(*p, at) < 2.0 * r - 1e-6)
    {
        return Err(failed(Failure::PlacementBlocked, "overlaps another object"));
    }
    w.holding = None;
    w.objects.insert(m.object.clone(), at);
    if let Some(offsets) = w.faults.sighted_off_after_place.remove(&m.object) {
        w.sighting_offsets.insert(m.object.clone(), offsets);
    }
    Ok(())
}

impl Observe for FakeRobot {
    fn observe(&mut self, look: &Look) -> Result<Observation, RobotError> {
        let mut w = self.world.lock().unwrap();
        w.looks.push(look.clone());
        if w.gone_polls > 0 {
            return Err(RobotError::Unavailable("liveliness lost".into()));
        }
        if w.faults.perception_dropouts > 0 {
            w.faults.perception_dropouts -= 1;
            w.fired.push("perception_dropout".into());
            return Err(RobotError::Timeout("no scene from perception".into()));
        }
        w.seq += 1;
        let k = w.seq;
        let missed: Vec<String> = w
            .faults
            .missed_detections
            .iter()
            .filter(|m| m.0 == k)
            .map(|m| m.1.clone())
            .collect();
        let ghosts: Vec<ObservedObject> = w
            .faults
            .false_detections
            .iter()
            .filter(|m| m.0 == k)
            .map(|m| ObservedObject {
                name: m.1.clone(),
                position: m.2,
            })
            .collect();
        let hidden: Vec<String> = w
            .faults
            .out_of_view
            .iter()
            .filter(|m| m.0 == k)
            .filter(|m| {
                let at = w.objects.get(&m.1).copied();
                !look
                    .look_at
                    .iter()
                    .any(|p| at.is_some_and(|a| crate::world::dist(a, *p) <= LOOK_REACH))
            })
            .map(|m| m.1.clone())
            .collect();
        let models_view = !w.faults.out_of_view.is_empty();
        w.fired
            .extend(hidden.iter().map(|_| "out_of_view".to_string()));
        w.fired
            .extend(missed.iter().map(|_| "missed_detection".to_string()));
        w.fired
            .extend(ghosts.iter().map(|_| "false_detection".to_string()));
        let mut objects: Vec<ObservedObject> = w
            .objects
            .iter()
            .filter(|(n, _)| !missed.contains(n) && !hidden.contains(n))
            .map(|(n, p)| ObservedObject {
                name: n.clone(),
                position: *p,
            })
            .collect();
        let e = w.estimate_error;
        for o in &mut objects {
            o.position = [o.position[0] + e[0], o.position[1] + e[1]];
            if let Some(offsets) = w.sighting_offsets.get_mut(&o.name)
                && !offsets.is_empty()
            {
                let d = offsets.remove(0);
                o.position = [o.position[0] + d[0], o.position[1] + d[1]];
                w.fired.push(format!("sighted_off {}", o.name));
            }
        }
        objects.extend(ghosts);
        let unseen = models_view.then(|| {
            look.expect
                .iter()
                .filter(|e| !objects.iter().any(|o| o.name == e.name))
                .filter(|e| w.holding.as_deref() != Some(e.name.as_str()))
                .map(|e| Unseen {
                    name: e.name.clone(),
                    why: if hidden.contains(&e.name) {
                        UnseenWhy::OutOfView
                    } else {
                        UnseenWhy::NotThere
                    },
                })
                .collect()
        });
        Ok(Observation {
            v: VERSION,
            request_id: format!("obs-{}", w.seq),
            seq: w.seq,
            header: protocol::Header {
                frame_id: protocol::MAP_FRAME.into(),
                stamp: w.seq as f64,
            },
            robot: w.robot,
            objects,
            holding: w.holding.clone(),
            unseen,
        })
    }
}

impl Robot for FakeRobot {
    fn wait_available(&mut self, _timeout: Duration) -> bool {
        let mut w = self.world.lock().unwrap();
        if w.gone_polls > 0 {
            w.gone_polls -= 1;
        }
        w.gone_polls == 0
    }
}

/// How a rogue planner service spoils its plans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rogue {
    /// An action for object 99.
    UnknownObject,
    /// The second action places its object where the first one's is.
    Overlap,
    /// A place far off the table.
    OffTable,
    /// A plan for another problem (every pick shifted).
    OtherProblem,
    /// The right actions with a cost that is not theirs.
    WrongCost,
    /// Always `no_plan`.
    NoPlan,
}

/// The planner library in-process, optionally unavailable for the first requests, or a
/// rogue that spoils every answer.
#[derive(Clone, Debug, Default)]
pub struct FakePlanner {
    pub unavailable_for: u32,
    pub requests: u32,
    pub rogue: Option<Rogue>,
}

impl PlanService for FakePlanner {
    fn plan(&mut self, req: &PlanRequest) -> Result<planner::Plan, PlanServiceError> {
        self.requests += 1;
        if self.unavailable_for > 0 {
            self.unavailable_for -= 1;
            return Err(PlanServiceError::Unavailable("no reply".into()));
        }
        let Some(rogue) = self.rogue else {
            return solve_request(req);
        };
        if rogue == Rogue::NoPlan {
            return Err(PlanServiceError::Refused {
                kind: protocol::planning::PlanErrorKind::NoPlan,
                message: "no plan within the budget (rogue)".into(),
            });
        }
        let mut plan = solve_request(req)?;
        let a = &mut plan.actions;
        match rogue {
            Rogue::UnknownObject => a[0].object = 99,
            Rogue::Overlap if a.len() > 1 => a[1].place = a[0].place,
            Rogue::Overlap => a.push(a[0]),
            Rogue::OffTable => a[0].place = planner::Point::new(1e9, 1e9),
            Rogue::OtherProblem => {
                for x in a.iter_mut() {
                    x.pick = planner::Point::new(x.pick.x + 7.0, x.pick.y);
                }
            }
            Rogue::WrongCost => plan.cost *= 0.5,
            Rogue::NoPlan => unreachable!(),
        }
        Ok(plan)
    }
}

/// Solves a plan request with the planner library, exactly as `planner serve` does.
pub fn solve_request(req: &PlanRequest) -> Result<planner::Plan, PlanServiceError> {
    crate::in_process::InProcessPlanner.plan(req)
}
