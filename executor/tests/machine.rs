//! The state machine against the in-process fakes: the nominal run, every failure path and
//! every operator command, without Zenoh. Each test checks the fake's ground truth.

use executor::capabilities::{PlanRequest, PlanService, PlanServiceError};
use executor::config::{Config, PlanningMode};
use executor::fake::{FakePlanner, FakeRobot, FakeWorld, Faults, solve_request};
use executor::machine::{Control, Executor, Reporter};
use executor::world::dist;
use protocol::operator::{Event, EventPhase, ObjectGoal, State, Status, Task};
use robot_description::Pose2;
use std::sync::mpsc::{Sender, channel};
use std::sync::{Arc, Mutex};

#[derive(Clone, Default)]
struct Record {
    statuses: Arc<Mutex<Vec<Status>>>,
    events: Arc<Mutex<Vec<Event>>>,
    /// Sends Resume when the executor reports Paused (a stand-in operator).
    resume_on_pause: Option<Sender<Control>>,
    /// Sends this when the executor reports Stopped.
    on_stop: Option<(Sender<Control>, Control)>,
}

impl Reporter for Record {
    fn status(&mut self, s: &Status) {
        if s.state == State::Paused
            && let Some(tx) = &self.resume_on_pause
        {
            let _ = tx.send(Control::Resume);
        }
        if s.state == State::Stopped
            && let Some((tx, c)) = &self.on_stop
        {
            let _ = tx.send(*c);
        }
        self.statuses.lock().unwrap().push(s.clone());
    }
    fn event(&mut self, e: &Event) {
        self.events.lock().unwrap().push(e.clone());
    }
}

fn config() -> Config {
    let mut c = Config::default();
    c.planner.timeout_s = 0.2;
    c.timeouts.robot_lost_s = 5.0;
    c.retries.planner_backoff_s = 0.01;
    c
}

/// Five objects along the front of the table; the task shifts them and swaps two.
fn scene() -> (Vec<(&'static str, [f64; 2])>, Task) {
    let objs = vec![
        ("a", [0.2, 0.15]),
        ("b", [0.4, 0.15]),
        ("c", [0.6, 0.15]),
        ("d", [0.8, 0.3]),
        ("e", [1.0, 0.6]),
    ];
    let goals = vec![
        ("a", [0.4, 0.15]),
        ("b", [0.2, 0.15]),
        ("c", [0.6, 0.65]),
        ("d", [0.3, 0.5]),
        ("e", [1.0, 0.2]),
    ];
    let task = Task {
        task_id: "t1".into(),
        header: protocol::Header::map(),
        goals: goals
            .into_iter()
            .map(|(n, p)| ObjectGoal {
                name: n.into(),
                position: p,
            })
            .collect(),
    };
    (objs, task)
}

struct Run {
    status: Status,
    world: FakeWorld,
    rec: Record,
}

fn run_with(faults: Faults, planner: FakePlanner, auto_resume: bool, task: Option<Task>) -> Run {
    run_full(faults, planner, auto_resume, None, task)
}

/// As [`run_with`], answering a stop with `on_stop`.
fn run_full(
    faults: Faults,
    planner: FakePlanner,
    auto_resume: bool,
    on_stop: Option<Control>,
    task: Option<Task>,
) -> Run {
    run_configured(config(), faults, planner, auto_resume, on_stop, task)
}

fn run_configured(
    cfg: Config,
    faults: Faults,
    planner: FakePlanner,
    auto_resume: bool,
    on_stop: Option<Control>,
    task: Option<Task>,
) -> Run {
    run_planned(cfg, faults, planner, None, (auto_resume, on_stop), task)
}

/// As [`run_configured`], the fallback ladder planning with `fallback` if given.
fn run_planned<P: PlanService>(
    cfg: Config,
    faults: Faults,
    planner: P,
    fallback: Option<FakePlanner>,
    (auto_resume, on_stop): (bool, Option<Control>),
    task: Option<Task>,
) -> Run {
    let (objs, default_task) = scene();
    let task = task.unwrap_or(default_task);
    let (tx, rx) = channel();
    let mut w = FakeWorld::new(
        &objs,
        0.04,
        Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
    );
    w.faults = faults;
    let robot = FakeRobot::new(w, Some(tx.clone()));
    let shared = robot.world.clone();
    let rec = Record {
        resume_on_pause: auto_resume.then_some(tx.clone()),
        on_stop: on_stop.map(|c| (tx, c)),
        ..Record::default()
    };
    let mut ex = Executor::new(cfg, robot, planner, rx, Box::new(rec.clone()));
    if let Some(f) = fallback {
        ex = ex.with_fallback(Box::new(f));
    }
    let status = ex.run_task(&task);
    let world = shared.lock().unwrap().clone();
    Run { status, world, rec }
}

fn run(faults: Faults) -> Run {
    run_with(faults, FakePlanner::default(), true, None)
}

/// As [`run`] with the paper's closest-edge stands: a drive before every pick and every
/// place, for the tests of what happens while the base drives (carrying, or at a stand that
/// fails). Under the reach model, with a manipulation priced at its 6 m of walk, the scene's
/// plans place most objects from the stand they were picked from.
fn run_closest_edge(faults: Faults) -> Run {
    let mut c = config();
    c.planning.stands = executor::config::Stands::ClosestEdge;
    run_configured(c, faults, FakePlanner::default(), true, None, None)
}

/// Every object exists exactly once, on the table or in the gripper.
fn conserved(w: &FakeWorld) {
    let mut names: Vec<&str> = w.objects.keys().map(String::as_str).collect();
    if let Some(h) = &w.holding {
        names.push(h);
    }
    names.sort();
    assert_eq!(
        names,
        ["a", "b", "c", "d", "e"],
        "objects lost or duplicated"
    );
}

fn all_at_goal(r: &Run) {
    let (_, task) = scene();
    assert_eq!(r.status.state, State::Succeeded, "{:?}", r.status);
    conserved(&r.world);
    assert!(r.world.holding.is_none());
    for g in &task.goals {
        let p = r.world.objects[&g.name];
        assert!(
            dist(p, g.position) < 1e-9,
            "{} at {p:?}, goal {:?}",
            g.name,
            g.position
        );
    }
    assert!(r.status.not_at_goal.is_empty());
    // The event log tells the same story: the task ended in success.
    let ev = r.rec.events.lock().unwrap();
    let last = ev.last().unwrap();
    assert_eq!(
        (last.step.name(), &last.phase),
        ("task", &EventPhase::Succeeded)
    );
}

fn count(w: &FakeWorld, prefix: &str) -> usize {
    w.commands.iter().filter(|c| c.starts_with(prefix)).count()
}

#[test]
fn nominal_task_puts_everything_at_its_goal() {
    let r = run(Faults::default());
    all_at_goal(&r);
    assert_eq!(r.status.faults_recovered, 0);
    assert!(count(&r.world, "pick") >= 5);
    assert_eq!(count(&r.world, "pick"), count(&r.world, "place"));
}

#[test]
fn a_missed_grasp_is_retried() {
    let mut f = Faults::default();
    f.grasp_misses.insert("c".into(), 1);
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["grasp_miss"]);
    assert_eq!(count(&r.world, "pick c"), 2);
    assert_eq!(r.status.replans, 0, "one miss is absorbed by a retry");
    assert!(r.status.faults_recovered >= 1);
}

#[test]
fn repeated_grasp_misses_lead_to_a_replan() {
    let mut f = Faults::default();
    f.grasp_misses.insert("c".into(), 3);
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(count(&r.world, "pick c"), 4);
    assert!(r.status.replans >= 1);
}

#[test]
fn a_dropped_object_is_replanned_from_where_it_landed() {
    let f = Faults {
        drop: Some(("d".into(), [0.9, 0.55])),
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["drop"]);
    assert!(r.status.replans >= 1);
    assert!(count(&r.world, "pick d") >= 2);
}

#[test]
fn an_object_moved_by_a_person_triggers_a_replan() {
    let mut f = Faults::default();
    // After the third command, someone moves `e` (not yet handled) elsewhere.
    f.moves.push((3, "e".into(), [0.15, 0.6]));
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["moved"]);
    assert!(r.status.replans >= 1);
    let ev = r.rec.events.lock().unwrap();
    assert!(ev.iter().any(|e| e.phase
        == EventPhase::Failed {
            reason: "object_moved".into()
        }));
}

#[test]
fn a_blocked_placement_puts_the_object_down_and_replans() {
    let mut f = Faults::default();
    f.blocked_places.insert("a".into(), 1);
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["blocked"]);
    let ev = r.rec.events.lock().unwrap();
    assert!(
        ev.iter()
            .any(|e| e.step.name() == "put_down" && e.phase == EventPhase::Succeeded)
    );
    assert!(r.status.replans >= 1);
}

#[test]
fn navigation_failures_are_retried_then_the_next_approach_pose_then_replanned() {
    let f = Faults {
        nav_failures: 1,
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(r.status.replans, 0);
    // Two failures exhaust the plan's stand's two attempts: the next pose is tried (the
    // approach poses come after the plan's stand; how many there are depends on the
    // object the plan moves first), no replan.
    let f = Faults {
        nav_failures: 2,
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(r.status.replans, 0);
    let ev = r.rec.events.lock().unwrap();
    assert!(
        ev.iter()
            .any(|e| e.detail.contains("trying approach pose 2 of ")),
        "the next approach pose was tried"
    );
    drop(ev);
    // Every pose (the plan's stand and the four approach poses) fails twice: then the
    // round replans.
    let f = Faults {
        nav_failures: 10,
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    assert!(r.status.replans >= 1);
}

#[test]
fn a_lost_bridge_is_waited_for_then_the_scene_is_reobserved() {
    let f = Faults {
        bridge_gone: Some((4, 3)),
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    let st = r.rec.statuses.lock().unwrap();
    assert!(st.iter().any(|s| s.state == State::WaitingForRobot));
    let ev = r.rec.events.lock().unwrap();
    assert!(
        ev.iter()
            .any(|e| e.step.name() == "wait_for_robot" && e.phase == EventPhase::Succeeded)
    );
}

#[test]
fn a_bridge_that_never_returns_fails_the_task_clearly() {
    let f = Faults {
        bridge_gone: Some((2, u32::MAX)),
        ..Faults::default()
    };
    let r = run(f);
    assert_eq!(r.status.state, State::Failed);
    assert!(
        r.status.message.contains("did not come back"),
        "{}",
        r.status.message
    );
    assert!(!r.status.not_at_goal.is_empty());
}

#[test]
fn planner_outages_are_waited_for_then_the_fallback_plans() {
    let r = run_with(
        Faults::default(),
        FakePlanner {
            unavailable_for: 2,
            ..FakePlanner::default()
        },
        true,
        None,
    );
    all_at_goal(&r);
    assert_eq!(r.status.planner.as_deref(), Some("service strap"));
    let st = r.rec.statuses.lock().unwrap();
    assert!(st.iter().any(|s| s.state == State::WaitingForPlanner));
    drop(st);
    // Down for good: after its retries the in-process fallback plans, and the task ends.
    let r = run_with(
        Faults::default(),
        FakePlanner {
            unavailable_for: 100,
            ..FakePlanner::default()
        },
        true,
        None,
    );
    all_at_goal(&r);
    assert_eq!(r.status.planner.as_deref(), Some("fallback trlb"));
    let ev = r.rec.events.lock().unwrap();
    assert!(ev.iter().any(|e| e.step.name() == "wait_for_planner"));
    drop(ev);
    // With no fallback configured, the task fails clearly and nothing moved.
    let mut cfg = config();
    cfg.planner.fallback.clear();
    let r = run_configured(
        cfg,
        Faults::default(),
        FakePlanner {
            unavailable_for: 100,
            ..FakePlanner::default()
        },
        true,
        None,
        None,
    );
    assert_eq!(r.status.state, State::Failed);
    assert!(
        r.status.message.contains("unreachable after 4 attempts"),
        "{}",
        r.status.message
    );
    assert_eq!(r.world.commands.len(), 0);
    assert_eq!(r.status.not_at_goal.len(), 5);
}

/// The fallback ladder plans through the planner-service trait, like the service: a rung
/// whose planner does not answer is passed over (its failure an event) for the next.
#[test]
fn a_fallback_rung_that_does_not_answer_gives_way_to_the_next() {
    let down = || FakePlanner {
        unavailable_for: 100,
        ..FakePlanner::default()
    };
    let first_rung_down = FakePlanner {
        unavailable_for: 1,
        ..FakePlanner::default()
    };
    let r = run_planned(
        config(),
        Faults::default(),
        down(),
        Some(first_rung_down),
        (true, None),
        None,
    );
    all_at_goal(&r);
    assert_eq!(r.status.planner.as_deref(), Some("fallback strap"));
    let ev = r.rec.events.lock().unwrap();
    assert!(
        ev.iter().any(|e| e.step.name() == "plan"
            && matches!(e.phase, EventPhase::Failed { .. })
            && e.detail.starts_with("fallback trlb: no reply")),
        "the first rung's failure is an event"
    );
    drop(ev);
    // Every rung down: the task fails, naming the last.
    let r = run_planned(
        config(),
        Faults::default(),
        down(),
        Some(down()),
        (true, None),
        None,
    );
    assert_eq!(r.status.state, State::Failed);
    assert!(
        r.status.message.contains("fallback strap: no reply"),
        "{}",
        r.status.message
    );
    assert_eq!(r.world.commands.len(), 0);
}

/// A planner service that answers bad plans: each is refused by the validator (the
/// violation named in the events), nothing of it reaches the robot, and the task succeeds
/// through the fallback.
#[test]
fn rogue_plans_are_refused_and_the_fallback_finishes_the_task() {
    use executor::fake::Rogue;
    for (rogue, names) in [
        (Rogue::UnknownObject, "unknown object 99"),
        (Rogue::Overlap, "collides"),
        (Rogue::OffTable, "not wholly on the table"),
        (Rogue::OtherProblem, "but lies at"),
        (Rogue::WrongCost, "differs from the recomputed cost"),
        (Rogue::NoPlan, "no_plan"),
    ] {
        let r = run_with(
            Faults::default(),
            FakePlanner {
                rogue: Some(rogue),
                ..FakePlanner::default()
            },
            true,
            None,
        );
        all_at_goal(&r);
        assert_eq!(
            r.status.planner.as_deref(),
            Some("fallback trlb"),
            "{rogue:?}"
        );
        let ev = r.rec.events.lock().unwrap();
        let refused: Vec<&Event> = ev
            .iter()
            .filter(|e| e.step.name() == "plan" && matches!(e.phase, EventPhase::Failed { .. }))
            .collect();
        assert!(!refused.is_empty(), "{rogue:?}");
        assert!(
            refused
                .iter()
                .any(|e| e.detail.contains(names) || format!("{:?}", e.phase).contains(names)),
            "{rogue:?}: {refused:?}"
        );
    }
}

#[test]
fn a_perception_dropout_is_retried() {
    let f = Faults {
        perception_dropouts: 2,
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["perception_dropout", "perception_dropout"]);
    assert!(r.status.faults_recovered >= 1);
}

/// Positions of the events matching (step, phase, object), in order.
fn at(ev: &[Event], step: &str, phase: &EventPhase, object: Option<&str>) -> Vec<usize> {
    ev.iter()
        .enumerate()
        .filter(|(_, e)| {
            e.step.name() == step
                && &e.phase == phase
                && (object.is_none() || e.object.as_deref() == object)
        })
        .map(|(i, _)| i)
        .collect()
}

fn preempted() -> EventPhase {
    EventPhase::Failed {
        reason: "preempted".into(),
    }
}

/// `pause` cancels the pick in flight (nothing is held: the fingers had not closed), holds
/// still, and after `resume` the task re-observes, replans and finishes.
#[test]
fn pause_cancels_the_motion_in_flight_and_resume_replans() {
    let f = Faults {
        // Arrives with the first pick (command 2: navigate, pick).
        operator: vec![(2, Control::Pause)],
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    let ev = r.rec.events.lock().unwrap();
    let paused = at(&ev, "pause", &EventPhase::Started, None);
    assert_eq!(paused.len(), 1);
    let cancelled = at(&ev, "pick", &preempted(), None);
    assert_eq!(cancelled.len(), 1, "the pick was cancelled");
    assert!(cancelled[0] < paused[0]);
    assert!(
        at(&ev, "pick", &EventPhase::Succeeded, None)
            .iter()
            .all(|&i| i > paused[0]),
        "nothing was picked before the pause"
    );
    let st = r.rec.statuses.lock().unwrap();
    assert!(st.iter().any(|s| s.state == State::Paused));
    assert!(r.status.replans >= 1);
}

/// `pause` while carrying holds the object still; after `resume` it goes to its planned
/// place first (nothing put down elsewhere), then the task replans and finishes.
#[test]
fn pause_while_carrying_holds_the_object_then_places_it_where_planned() {
    let f = Faults {
        // Command 3: the navigation to the first place, with the object held.
        operator: vec![(3, Control::Pause)],
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    let ev = r.rec.events.lock().unwrap();
    let paused = at(&ev, "pause", &EventPhase::Started, None)[0];
    let held = ev[paused].object.clone().expect("paused holding an object");
    assert!(
        ev[paused].detail.contains("holding"),
        "{}",
        ev[paused].detail
    );
    let placed = at(&ev, "place", &EventPhase::Succeeded, Some(&held));
    assert!(
        placed.iter().any(|&i| i > paused),
        "placed after the resume"
    );
    assert!(
        at(&ev, "put_down", &EventPhase::Started, None).is_empty(),
        "nothing put down at a free spot"
    );
}

/// `abort` during a pick cancels it: nothing is held, nothing to put down, the task ends
/// aborted after the two commands it had sent.
#[test]
fn abort_during_a_pick_cancels_it_and_ends_the_task() {
    let f = Faults {
        operator: vec![(2, Control::Abort)],
        ..Faults::default()
    };
    let r = run(f);
    assert_eq!(r.status.state, State::Aborted);
    conserved(&r.world);
    assert!(r.world.holding.is_none());
    assert_eq!(r.world.commands.len(), 2, "{:?}", r.world.commands);
    let ev = r.rec.events.lock().unwrap();
    assert!(at(&ev, "put_down", &EventPhase::Started, None).is_empty());
}

/// `abort` while carrying cancels the navigation and puts the object down at a free spot.
#[test]
fn abort_while_carrying_puts_the_object_down_and_ends_the_task() {
    let f = Faults {
        operator: vec![(3, Control::Abort)],
        ..Faults::default()
    };
    let r = run_closest_edge(f);
    assert_eq!(r.status.state, State::Aborted);
    conserved(&r.world);
    assert!(r.world.holding.is_none(), "nothing is left in the gripper");
    // The status says where the objects not at goal are, and it matches the truth.
    for n in &r.status.not_at_goal {
        assert_eq!(Some(r.world.objects[&n.name]), n.position, "{}", n.name);
    }
    assert_eq!(count(&r.world, "pick"), 1);
    let ev = r.rec.events.lock().unwrap();
    assert_eq!(at(&ev, "navigate", &preempted(), None).len(), 1);
    assert_eq!(at(&ev, "put_down", &EventPhase::Succeeded, None).len(), 1);
}

/// `replan` while carrying cancels the navigation, places the object at its planned place
/// first, then replans.
#[test]
fn replan_while_carrying_places_first_then_replans() {
    let f = Faults {
        operator: vec![(3, Control::Replan)],
        ..Faults::default()
    };
    let r = run_closest_edge(f);
    all_at_goal(&r);
    assert_eq!(r.status.replans, 1);
    let ev = r.rec.events.lock().unwrap();
    let nav_cancelled = at(&ev, "navigate", &preempted(), None);
    assert_eq!(nav_cancelled.len(), 1);
    let held = ev[nav_cancelled[0]].object.clone().unwrap();
    let placed = at(&ev, "place", &EventPhase::Succeeded, Some(&held))[0];
    let replan = ev
        .iter()
        .position(|e| e.step.name() == "plan" && e.detail.starts_with("replan"))
        .expect("a replan");
    assert!(nav_cancelled[0] < placed && placed < replan);
    assert!(at(&ev, "put_down", &EventPhase::Started, None).is_empty());
}

/// `stop` while carrying cancels the navigation and holds still with the object in the
/// gripper (state `stopped`, no command meanwhile) until `resume`, which re-observes, places
/// the object where planned and replans.
#[test]
fn stop_holds_still_with_the_object_and_resume_replans() {
    let f = Faults {
        operator: vec![(3, Control::Stop)],
        ..Faults::default()
    };
    let r = run_full(f, FakePlanner::default(), true, Some(Control::Resume), None);
    all_at_goal(&r);
    assert!(r.status.replans >= 1);
    let ev = r.rec.events.lock().unwrap();
    let step = |name: &str, phase: EventPhase| {
        ev.iter()
            .position(|e| e.step.name() == name && e.phase == phase)
            .unwrap_or_else(|| panic!("no {name} {phase:?}"))
    };
    let picked = step("pick", EventPhase::Succeeded);
    let stopped = step("stop", EventPhase::Started);
    let resumed = step("resume", EventPhase::Started);
    assert!(picked < stopped && stopped < resumed);
    // Between the stop and the resume the robot did nothing: no step started.
    assert!(
        ev[stopped + 1..resumed]
            .iter()
            .all(|e| e.phase != EventPhase::Started),
        "{:?}",
        &ev[stopped..=resumed]
    );
    let held = ev[picked].object.clone().unwrap();
    let placed = at(&ev, "place", &EventPhase::Succeeded, Some(&held));
    assert!(!placed.is_empty() && placed.iter().all(|&i| i > resumed));
    assert!(at(&ev, "put_down", &EventPhase::Started, None).is_empty());
    let st = r.rec.statuses.lock().unwrap();
    assert!(st.iter().any(|s| s.state == State::Stopped));
}

/// A goal that fails `emergency_stop` (the robot's run-stop is pressed) is not retried or
/// replanned around: the executor holds still, state `stopped` "by the robot's run-stop",
/// sends nothing, and `resume` re-observes and finishes the task.
#[test]
fn the_run_stop_holds_the_task_until_resume() {
    use protocol::robot::Failure;
    let f = Faults {
        place_failures: vec![Failure::EmergencyStop],
        ..Faults::default()
    };
    let r = run_full(f, FakePlanner::default(), true, Some(Control::Resume), None);
    all_at_goal(&r);
    let st = r.rec.statuses.lock().unwrap();
    let stopped = st
        .iter()
        .find(|s| s.state == State::Stopped)
        .expect("the task held in `stopped`");
    assert!(stopped.message.contains("run-stop"), "{}", stopped.message);
    let ev = r.rec.events.lock().unwrap();
    let held = ev
        .iter()
        .position(|e| e.step.name() == "stop" && e.phase == EventPhase::Started)
        .expect("a stop event");
    let resumed = ev
        .iter()
        .position(|e| e.step.name() == "resume" && e.phase == EventPhase::Started)
        .expect("a resume event");
    assert!(
        ev[held + 1..resumed]
            .iter()
            .all(|e| e.phase != EventPhase::Started),
        "nothing started while the run-stop held the task: {:?}",
        &ev[held..=resumed]
    );
}

/// `abort` from `stopped` puts down what is held and ends the task.
#[test]
fn abort_from_stopped_puts_the_object_down() {
    let f = Faults {
        operator: vec![(3, Control::Stop)],
        ..Faults::default()
    };
    let r = run_full(f, FakePlanner::default(), true, Some(Control::Abort), None);
    assert_eq!(r.status.state, State::Aborted);
    conserved(&r.world);
    assert!(r.world.holding.is_none(), "nothing is left in the gripper");
    assert_eq!(count(&r.world, "pick"), 1);
}

/// A failure reason this build does not know is handled as `controller_failed`: the same
/// commands follow as for a controller failure (no retry of the same grasp; a replan), and
/// the event keeps the reason's text.
#[test]
fn an_unknown_failure_reason_is_handled_as_a_controller_failure() {
    use protocol::robot::Failure;
    let run_failing = |reason: Failure| {
        run(Faults {
            pick_failures: vec![reason],
            ..Faults::default()
        })
    };
    let unknown = run_failing(Failure::Unknown("gripper_sneezed".into()));
    let controller = run_failing(Failure::ControllerFailed);
    all_at_goal(&unknown);
    all_at_goal(&controller);
    assert_eq!(unknown.world.commands, controller.world.commands);
    assert_eq!(unknown.status.replans, controller.status.replans);
    let ev = unknown.rec.events.lock().unwrap();
    assert!(ev.iter().any(|e| e.phase
        == EventPhase::Failed {
            reason: "gripper_sneezed".into()
        }));
}

/// The bridge's feedback shows up as progress in the status, and every status (progress
/// ones included) has a fresh `seq`; events carry typed data and the map frame.
#[test]
fn feedback_is_shown_as_progress_in_the_status() {
    let r = run(Faults::default());
    all_at_goal(&r);
    let st = r.rec.statuses.lock().unwrap();
    let with: Vec<_> = st.iter().filter_map(|s| s.progress.as_ref()).collect();
    assert!(!with.is_empty(), "progress was published");
    assert!(
        with.iter()
            .all(|p| p.kind == "navigate" && p.phase == "navigating")
    );
    assert!(st.windows(2).all(|w| w[0].seq < w[1].seq), "seq only grows");
    assert!(
        st.last().unwrap().progress.is_none(),
        "no progress once ended"
    );
    let m = st.last().unwrap().metrics.clone().expect("metrics");
    assert_eq!(m.goals_sent, r.world.commands.len() as u64);
    assert!(m.plan_cost.is_some_and(|c| c > 0.0));
    let ev = r.rec.events.lock().unwrap();
    assert!(ev.iter().all(|e| e.header.frame_id == "map"));
    assert!(
        ev.iter()
            .any(|e| e.step.name() == "navigate" && e.data.pose.is_some())
    );
    assert!(
        ev.iter()
            .any(|e| e.step.name() == "plan" && e.data.cost.is_some())
    );
}

#[test]
fn replan_command_replans_and_still_finishes() {
    let f = Faults {
        operator: vec![(3, Control::Replan)],
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(r.status.replans, 1);
}

#[test]
fn bad_tasks_are_refused_with_the_reason() {
    let (_, mut task) = scene();
    task.goals[1].position = [0.41, 0.16];
    let r = run_with(Faults::default(), FakePlanner::default(), true, Some(task));
    assert_eq!(r.status.state, State::Failed);
    assert!(r.status.message.contains("overlap"), "{}", r.status.message);
    assert!(r.world.commands.is_empty());

    let (_, mut task) = scene();
    task.goals[0].name = "zebra".into();
    let r = run_with(Faults::default(), FakePlanner::default(), true, Some(task));
    assert_eq!(r.status.state, State::Failed);
    assert!(
        r.status.message.contains("`zebra` is not on the table"),
        "{}",
        r.status.message
    );

    let (_, mut task) = scene();
    task.goals[0].position = [f64::NAN, 0.1];
    let r = run_with(Faults::default(), FakePlanner::default(), true, Some(task));
    assert!(
        r.status.message.contains("not finite"),
        "{}",
        r.status.message
    );

    let (_, mut task) = scene();
    task.goals[0].position = [1.19, 0.1];
    let r = run_with(Faults::default(), FakePlanner::default(), true, Some(task));
    assert!(
        r.status.message.contains("off the table"),
        "{}",
        r.status.message
    );
}

#[test]
fn operator_command_rules() {
    use executor::machine::commands::judge as judge_command;
    use protocol::operator::OpCommand;
    let (_, task) = scene();
    let submit = OpCommand::Submit { task };
    assert!(judge_command(&submit, false, State::Idle).is_ok());
    assert!(judge_command(&submit, true, State::Executing).is_err());
    assert!(judge_command(&OpCommand::Pause, false, State::Idle).is_err());
    assert!(judge_command(&OpCommand::Pause, true, State::Executing).is_ok());
    assert!(judge_command(&OpCommand::Resume, true, State::Executing).is_err());
    assert!(judge_command(&OpCommand::Resume, true, State::Paused).is_ok());
    assert!(judge_command(&OpCommand::Resume, true, State::Stopped).is_ok());
    assert!(judge_command(&OpCommand::Stop, false, State::Idle).is_err());
    assert!(judge_command(&OpCommand::Stop, true, State::Executing).is_ok());
    assert!(judge_command(&OpCommand::Status, false, State::Idle).is_ok());
    assert!(judge_command(&OpCommand::Abort, true, State::Planning).is_ok());
}

/// The gate is the machine's: it refuses a second task while one runs and a bad task with
/// its reason, forwards what it accepts, and takes tasks again once the machine ends one.
#[test]
fn the_gate_accepts_by_the_machines_state() {
    use executor::machine::commands::Gate;
    use executor::world::World;
    use protocol::operator::OpCommand;
    let (objs, task) = scene();
    let (gate, ctl_rx, task_rx) = Gate::new(World::new(config()));
    let (_, mut bad) = scene();
    bad.goals[1].position = [0.41, 0.16];
    let e = gate.offer(&OpCommand::Submit { task: bad }).unwrap_err();
    assert!(e.contains("overlap"), "{e}");
    assert!(
        gate.offer(&OpCommand::Pause)
            .unwrap_err()
            .contains("no task")
    );
    gate.offer(&OpCommand::Submit { task: task.clone() })
        .unwrap();
    let e = gate
        .offer(&OpCommand::Submit { task: task.clone() })
        .unwrap_err();
    assert!(e.contains("already running"), "{e}");
    let accepted = task_rx.try_recv().expect("the accepted task was forwarded");
    assert!(task_rx.try_recv().is_err(), "exactly one task forwarded");
    assert_eq!(accepted.task(), &task);
    let w = FakeWorld::new(
        &objs,
        0.04,
        Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
    );
    let robot = FakeRobot::new(w, None);
    let mut ex = Executor::new(
        config(),
        robot,
        FakePlanner::default(),
        ctl_rx,
        Box::new(Record::default()),
    )
    .with_gate(gate.clone());
    let s = ex.run_accepted(&accepted);
    assert_eq!(s.state, State::Succeeded);
    assert_eq!(
        gate.status().state,
        State::Succeeded,
        "the gate saw the final status"
    );
    gate.offer(&OpCommand::Submit { task }).unwrap();
}

/// Runs the default task on a scene with two objects seen `gap` metres apart (centre to
/// centre; the disks need 0.08).
fn run_with_gap(gap: f64) -> Run {
    let (mut objs, task) = scene();
    // `b` beside `a`, overlapping it by 0.08 - gap.
    objs[1].1 = [objs[0].1[0] + gap, objs[0].1[1]];
    let w = FakeWorld::new(
        &objs,
        0.04,
        Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
    );
    run_on(w, &task)
}

type FakeExecutor = Executor<FakeRobot, FakePlanner>;

/// An executor with `cfg` and the default planner on the fake world `w`; the world it
/// shares with the test and its event record.
fn executor_on(cfg: Config, w: FakeWorld) -> (FakeExecutor, Arc<Mutex<FakeWorld>>, Record) {
    let (tx, rx) = channel();
    let robot = FakeRobot::new(w, Some(tx));
    let shared = robot.world.clone();
    let rec = Record::default();
    let ex = Executor::new(
        cfg,
        robot,
        FakePlanner::default(),
        rx,
        Box::new(rec.clone()),
    );
    (ex, shared, rec)
}

/// Runs `task` on the fake world `w` with the default config and planner.
fn run_on(w: FakeWorld, task: &Task) -> Run {
    let (mut ex, shared, rec) = executor_on(config(), w);
    let status = ex.run_task(task);
    let world = shared.lock().unwrap().clone();
    Run { status, world, rec }
}

/// Two disks seen overlapping by a few millimetres (perception noise) are looked at again,
/// then pushed apart with a logged warning, and the task succeeds; a deep overlap is not
/// noise, and the task fails naming the pair.
#[test]
fn a_shallow_overlap_is_pushed_apart_and_a_deep_one_fails_clearly() {
    let r = run_with_gap(0.076);
    assert_eq!(r.status.state, State::Succeeded, "{:?}", r.status);
    conserved(&r.world);
    let ev = r.rec.events.lock().unwrap();
    let looked = ev
        .iter()
        .filter(|e| {
            e.phase
                == EventPhase::Failed {
                    reason: "unplannable".into(),
                }
        })
        .count();
    assert_eq!(looked, 2, "looked again retries.unplannable times");
    assert!(
        ev.iter()
            .any(|e| e.detail.contains("onto the table as perception noise")
                && e.detail.contains("a, b")),
        "the warning names the objects"
    );
    drop(ev);
    let r = run_with_gap(0.05);
    assert_eq!(r.status.state, State::Failed);
    assert!(
        r.status
            .message
            .contains("`a` and `b` are seen 0.050 m apart"),
        "{}",
        r.status.message
    );
    assert!(r.world.commands.is_empty(), "nothing moved");
}

/// A task that starts with an object in the gripper and the base away from the table (no
/// free spot in reach): the put-down drives back to the table first, then the task runs.
#[test]
fn the_put_down_drives_back_to_the_table_when_nothing_is_in_reach() {
    let (objs, task) = scene();
    let mut w = FakeWorld::new(&objs[1..], 0.04, Pose2::new(3.0, 2.5, 0.0));
    w.holding = Some("a".into());
    let r = run_on(w, &task);
    all_at_goal(&r);
    let ev = r.rec.events.lock().unwrap();
    let drive = ev
        .iter()
        .position(|e| e.step.name() == "put_down" && e.detail.contains("driving back"))
        .expect("drove back");
    assert_eq!(
        ev[drive + 1].step.name(),
        "navigate",
        "{:?}",
        &ev[drive..drive + 2]
    );
    assert!(
        ev[drive..]
            .iter()
            .any(|e| e.step.name() == "put_down" && e.phase == EventPhase::Succeeded)
    );
}

fn counted(s: &Status, rule: &str) -> u64 {
    s.metrics
        .as_ref()
        .and_then(|m| m.counts.get(rule).copied())
        .unwrap_or(0)
}

/// The default task on the default scene with one more object, not in the task, at `p`.
fn run_with_object(name: &'static str, p: [f64; 2]) -> (Run, Task) {
    let (mut objs, task) = scene();
    objs.push((name, p));
    let w = FakeWorld::new(
        &objs,
        0.04,
        Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
    );
    (run_on(w, &task), task)
}

fn run_perceiving(cfg: Config, faults: Faults) -> Run {
    run_configured(cfg, faults, FakePlanner::default(), true, None, None)
}

#[test]
fn a_missed_detection_is_held_over_not_taken_as_a_move() {
    // `e` missing from the second and third observations: two in a row, fewer than
    // `perception.missing_in_a_row` = 3.
    let misses = || Faults {
        missed_detections: (2..4).map(|k| (k, "e".to_string())).collect(),
        ..Faults::default()
    };
    let r = run_perceiving(config(), misses());
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["missed_detection", "missed_detection"]);
    assert_eq!(r.status.replans, 0, "a flicker is not a move");
    assert_eq!(counted(&r.status, "perception.held_over"), 2);
    let ev = r.rec.events.lock().unwrap().clone();
    let missed = EventPhase::Failed {
        reason: "object_missed".into(),
    };
    assert_eq!(at(&ev, "observe", &missed, Some("e")).len(), 2);

    // Believing every observation, the same two misses cost a replan.
    let mut cfg = config();
    cfg.perception.missing_in_a_row = 1;
    let r = run_perceiving(cfg, misses());
    all_at_goal(&r);
    assert!(r.status.replans >= 1, "{:?}", r.status);
}

#[test]
fn a_false_detection_is_ignored() {
    let ghost = || Faults {
        false_detections: vec![(2, "ghost".into(), [0.9, 0.7])],
        ..Faults::default()
    };
    let r = run_perceiving(config(), ghost());
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["false_detection"]);
    assert_eq!(r.status.replans, 0, "one sighting is not an object");
    assert_eq!(counted(&r.status, "perception.ignored"), 1);
    assert_eq!(counted(&r.status, "perception.confirmed"), 0);
    assert!(r.world.commands.iter().all(|c| !c.contains("ghost")));

    // Believing every observation, the ghost is a new object: a replan.
    let mut cfg = config();
    cfg.perception.confirm_after = 1;
    let r = run_perceiving(cfg, ghost());
    all_at_goal(&r);
    assert!(r.status.replans >= 1, "{:?}", r.status);
}

#[test]
fn a_persistent_unknown_object_is_planned_around_from_the_first_plan() {
    let (r, task) = run_with_object("box", [0.95, 0.74]);
    assert_eq!(r.status.state, State::Succeeded, "{:?}", r.status);
    // The first look saw the box once; the machine looked again at once and took it as
    // an obstacle, so the first plan had it (otherwise the check before the first action
    // would find "a new object" and replan).
    assert_eq!(counted(&r.status, "perception.ignored"), 1);
    assert_eq!(counted(&r.status, "perception.confirmed"), 1);
    assert_eq!(r.status.replans, 0);
    assert!(
        r.world.objects.contains_key("box"),
        "the obstacle is conserved"
    );
    for g in &task.goals {
        assert!(
            dist(r.world.objects[&g.name], g.position) < 1e-9,
            "{}",
            g.name
        );
    }
}

#[test]
fn a_grasp_retry_aims_off_the_seen_centre() {
    let needs = || Faults {
        grasp_needs_offset: vec!["c".into()],
        ..Faults::default()
    };
    let r = run_perceiving(config(), needs());
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["grasp_needs_offset"]);
    assert_eq!(
        count(&r.world, "pick c"),
        2,
        "the first retry's offset gets it"
    );
    assert_eq!(r.status.replans, 0);
    assert_eq!(counted(&r.status, "grasp.retry_turned_and_offset"), 1);
    let ev = r.rec.events.lock().unwrap().clone();
    let picks: Vec<_> = ev
        .iter()
        .filter(|e| e.step.name() == "pick" && e.phase == EventPhase::Started)
        .filter(|e| e.object.as_deref() == Some("c"))
        .map(|e| e.data.position.unwrap())
        .collect();
    assert!((dist(picks[0], picks[1]) - 0.008).abs() < 1e-9, "{picks:?}");

    // Without the offset every retry aims at the same centre: the pick never holds and the
    // task runs out of replans.
    let mut cfg = config();
    cfg.retries.grasp_offset = 0.0;
    cfg.retries.max_replans = 2;
    let r = run_perceiving(cfg, needs());
    assert_eq!(r.status.state, State::Failed, "{:?}", r.status);
    conserved(&r.world);
}

#[test]
fn the_grasp_yaw_turns_so_the_fingers_clear_a_neighbour() {
    // `n` (not in the task) stands 9 cm beside `c`'s pick along the table's front, where
    // the plan picks `c` from the front: the bearing yaw opens the fingers along that line,
    // into `n`. (It stood beside `a` until STRAP's plans for this scene changed with #33's
    // parks: `a` is now picked from the left edge, where its bearing yaw clears `n`.)
    let (r, task) = run_with_object("n", [0.69, 0.15]);
    assert_eq!(r.status.state, State::Succeeded, "{:?}", r.status);
    for g in &task.goals {
        assert!(
            dist(r.world.objects[&g.name], g.position) < 1e-9,
            "{}",
            g.name
        );
    }
    assert!(counted(&r.status, "grasp.clearance_refused") >= 1);
    assert!(counted(&r.status, "grasp.yaw.quarter_turn") >= 1);
    assert!(counted(&r.status, "grasp.yaw.bearing") >= 1);
    let ev = r.rec.events.lock().unwrap().clone();
    let refused: Vec<_> = ev
        .iter()
        .filter(|e| {
            e.phase
                == EventPhase::Failed {
                    reason: "clearance".into(),
                }
        })
        .collect();
    assert!(!refused.is_empty());
    assert!(
        refused.iter().any(|e| e.detail.contains("`n`")),
        "{:?}",
        refused.iter().map(|e| &e.detail).collect::<Vec<_>>()
    );
}

/// `a` at (0.6, 0.4) with `k` neighbours `radius` away, the first at `first` degrees, and a
/// task that only moves `a`.
fn ringed(k: usize, radius: f64, first: f64) -> (FakeWorld, Task) {
    let names = ["e1", "e2", "e3", "e4", "e5", "e6", "e7", "e8"];
    let mut objs = vec![("a", [0.6, 0.4])];
    for (i, n) in names.iter().take(k).enumerate() {
        let th = (first + 360.0 / k as f64 * i as f64).to_radians();
        objs.push((n, [0.6 + radius * th.cos(), 0.4 + radius * th.sin()]));
    }
    let task = Task {
        task_id: "t-ringed".into(),
        header: protocol::Header::map(),
        goals: vec![ObjectGoal {
            name: "a".into(),
            position: [1.0, 0.7],
        }],
    };
    let w = FakeWorld::new(
        &objs,
        0.04,
        Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
    );
    (w, task)
}

#[test]
fn a_grasp_blocked_from_one_stand_is_made_from_the_next() {
    // Four neighbours 10 cm away at 22.5 + k 90 degrees: from the first stand every yaw puts
    // a finger on one of them; the next stand comes at `a` from another bearing, where an
    // eighth turn clears.
    let (w, task) = ringed(4, 0.10, 22.5);
    let r = run_on(w, &task);
    assert_eq!(r.status.state, State::Succeeded, "{:?}", r.status);
    assert_eq!(r.world.objects["a"], [1.0, 0.7]);
    assert!(counted(&r.status, "grasp.blocked") >= 1, "{:?}", r.status);
    assert_eq!(r.status.replans, 0);
}

#[test]
fn a_grasp_no_yaw_clears_is_refused_without_touching_the_robot() {
    // Eight neighbours 10.5 cm away all round: whatever the bearing, every yaw's finger line
    // passes within reach of one. The pick is never sent; the task fails after its replans,
    // with the neighbours named.
    let (w, task) = ringed(8, 0.105, 0.0);
    let mut cfg = config();
    cfg.retries.max_replans = 1;
    let (mut ex, shared, _) = executor_on(cfg, w);
    let s = ex.run_task(&task);
    let world = shared.lock().unwrap().clone();
    assert_eq!(s.state, State::Failed, "{s:?}");
    assert!(counted(&s, "grasp.blocked") >= 2, "{s:?}");
    assert!(s.message.contains("clears its neighbours"), "{}", s.message);
    assert!(
        world.commands.iter().all(|c| !c.starts_with("pick")),
        "{:?}",
        world.commands
    );
    assert_eq!(world.objects["a"], [0.6, 0.4], "nothing moved");
}

#[test]
fn an_arm_that_cannot_reach_after_arrival_moves_to_the_next_stand() {
    use protocol::robot::Failure;
    let f = Faults {
        pick_failures: vec![Failure::Unreachable],
        place_failures: vec![Failure::Unreachable],
        ..Faults::default()
    };
    let r = run_closest_edge(f);
    all_at_goal(&r);
    assert_eq!(
        r.world.fired,
        ["pick_failure unreachable", "place_failure unreachable"]
    );
    assert_eq!(r.status.replans, 0, "the next stand, not a replan");
    assert_eq!(counted(&r.status, "approach.after_unreachable"), 2);
    let ev = r.rec.events.lock().unwrap().clone();
    let moved_on: Vec<_> = ev
        .iter()
        .filter(|e| e.step.name() == "navigate" && e.detail.contains("trying approach pose 2"))
        .collect();
    assert_eq!(moved_on.len(), 2, "{moved_on:?}");
    // Every stand saying no ends the round: a replan, and the task still finishes.
    let f = Faults {
        pick_failures: vec![Failure::Unreachable; 4],
        ..Faults::default()
    };
    let r = run_closest_edge(f);
    all_at_goal(&r);
    assert!(r.status.replans >= 1);
}

#[test]
fn a_journaled_task_is_resumed_with_the_held_object_placed_where_planned() {
    use executor::journal::{Journal, Record as J};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("journal.jsonl");
    let (objs, task) = scene();
    // A dead executor's journal: the task, a checkpoint, `a` picked for its goal, and the
    // place in flight when it died.
    {
        let mut j = Journal::open(&path, 1 << 20).unwrap().journal;
        j.write(J::TaskStarted {
            task: task.clone(),
            resumes: 0,
        });
        j.write(J::Checkpoint {
            state: State::Executing,
            done: 0,
            total: 5,
            replans: 1,
            faults_recovered: 2,
        });
        j.write(J::Carry {
            object: Some("a".into()),
            place: Some([0.4, 0.15]),
        });
        j.write(J::Command {
            kind: "place".into(),
            object: Some("a".into()),
        });
    }
    // The robot holds `a`, and `b` (whose goal is `a`'s start) waits where it was.
    let mut w = FakeWorld::new(
        &objs[1..],
        0.04,
        Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
    );
    w.holding = Some("a".into());
    let opened = Journal::open(&path, 1 << 20).unwrap();
    let r = opened
        .unfinished
        .clone()
        .expect("the journal has an unfinished task");
    assert_eq!(r.in_flight.as_deref(), Some("place a"));
    let (ex, shared, rec) = executor_on(config(), w);
    let mut ex = ex.with_journal(opened.journal);
    let accepted = executor::machine::commands::accept_task(ex.world(), r.task.clone()).unwrap();
    let status = ex.resume(&accepted, &r);
    let world = shared.lock().unwrap().clone();
    let run = Run { status, world, rec };
    all_at_goal(&run);
    assert_eq!(counted(&run.status, "task.resumed"), 1);
    assert!(run.status.replans >= 1, "the journaled counters carry on");
    // `a` went straight to its planned place: the first command is its place.
    assert_eq!(
        run.world.commands.first().map(String::as_str),
        Some("place a")
    );
    let ev = run.rec.events.lock().unwrap().clone();
    let resumed: Vec<_> = ev.iter().filter(|e| e.step.name() == "resume").collect();
    assert_eq!(resumed.len(), 1);
    assert!(
        resumed[0].detail.contains("`place a` was in flight"),
        "{}",
        resumed[0].detail
    );
    // The plan in use was journaled, whole, with the names its indices refer to.
    let text = std::fs::read_to_string(&path).unwrap();
    let plan_line = text
        .lines()
        .find(|l| l.contains("\"record\":\"plan\""))
        .expect("a plan record");
    let v: serde_json::Value = serde_json::from_str(plan_line).unwrap();
    assert!(
        v["plan"]["actions"]
            .as_array()
            .is_some_and(|a| !a.is_empty())
    );
    assert!(v["names"].as_array().is_some_and(|n| n.len() == 5), "{v}");
    // Finished: a third executor finds nothing to resume.
    let again = Journal::open(&path, 1 << 20).unwrap();
    assert_eq!(again.unfinished, None);
    assert!(again.warnings.is_empty());
}

/// A placement is judged by looking at it, not by one noisy look: the first sighting of
/// `a` after it is placed is 2 cm off (beyond the 1.27 cm the default noise allows), the next
/// is exact, and their mean (1 cm) confirms it. Sightings that agree on 3 cm off do not.
#[test]
fn one_noisy_look_does_not_fail_a_placement_looks_that_agree_do() {
    let cfg = config();
    let tol = cfg.placement_tolerance();
    assert!((0.012..0.013).contains(&tol), "{tol}");
    let noisy = |offsets: Vec<[f64; 2]>| Faults {
        sighted_off_after_place: [("a".to_string(), offsets)].into_iter().collect(),
        ..Faults::default()
    };
    let run = |cfg: Config, offsets| {
        run_configured(
            cfg,
            noisy(offsets),
            FakePlanner::default(),
            false,
            None,
            None,
        )
    };
    let r = run(cfg.clone(), vec![[0.02, 0.0]]);
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["sighted_off a"]);
    assert_eq!(counted(&r.status, "perception.placement_looked_again"), 1);
    assert_eq!(r.status.replans, 0, "{:?}", r.status);
    let not_confirmed = EventPhase::Failed {
        reason: "placement_not_confirmed".into(),
    };
    let ev = r.rec.events.lock().unwrap().clone();
    assert!(at(&ev, "place", &not_confirmed, Some("a")).is_empty());

    // Judged by that one look, the same placement is not confirmed.
    let mut one = cfg.clone();
    one.perception.placement_looks = 1;
    let r = run(one, vec![[0.02, 0.0]]);
    let ev = r.rec.events.lock().unwrap().clone();
    assert_eq!(at(&ev, "place", &not_confirmed, Some("a")).len(), 1);

    // Three looks that agree on 3 cm off: the placement is off, and replanned.
    let r = run(cfg, vec![[0.03, 0.0]; 3]);
    let ev = r.rec.events.lock().unwrap().clone();
    assert_eq!(at(&ev, "place", &not_confirmed, Some("a")).len(), 1);
    assert_eq!(counted(&r.status, "perception.placement_looked_again"), 2);
    assert!(r.status.replans >= 1, "{:?}", r.status);
}

#[test]
fn success_is_judged_on_a_sighting_not_on_the_filters_memory() {
    // A nominal run, to learn when it ends: its commands and observations.
    let r = run(Faults::default());
    all_at_goal(&r);
    let (cmds, looks) = (r.world.commands.len(), r.world.observations());
    // The last command's object (`place x`) is still to be put at its goal then; `b` is
    // the moved object unless it is that one (the plan's order decides), then `a`.
    let last = r.world.commands.last().cloned().unwrap_or_default();
    let moved = if last.ends_with(" b") { "a" } else { "b" };
    // Now a person moves it (already at its goal) as the last command starts, and the last
    // two looks miss it: the filter would keep it at its goal. The executor looks until it
    // sees it, finds it moved, and puts it back.
    let f = Faults {
        moves: vec![(cmds, moved.into(), [1.05, 0.7])],
        missed_detections: (looks - 1..=looks)
            .map(|k| (k, moved.to_string()))
            .collect(),
        ..Faults::default()
    };
    let r = run(f);
    all_at_goal(&r);
    assert!(r.world.fired.contains(&"moved".to_string()));
    assert!(r.status.replans >= 1, "the move was seen and undone");
}

#[test]
fn a_put_down_goes_to_the_goal_when_it_is_free() {
    // `c`'s place (its goal) is blocked once, a transient obstruction: the settle's put-down
    // tries `c`'s own goal first, which is free now, so `c` ends there without another pick.
    let mut f = Faults::default();
    f.blocked_places.insert("c".into(), 1);
    let r = run(f);
    all_at_goal(&r);
    assert_eq!(r.world.fired, ["blocked"]);
    assert_eq!(count(&r.world, "place c"), 2, "{:?}", r.world.commands);
    assert_eq!(count(&r.world, "pick c"), 1, "{:?}", r.world.commands);
}

/// `a` can only be grasped with the fingers turned from its first pick's yaw, and task
/// object `n` stands 9 cm behind it, where the turned fingers would go: every turned grasp
/// is refused for clearance, so every retry comes at the same yaw and misses. The executor
/// moves `n` out of the way once (a free spot 0.2 m from `a` and from `a`'s goal), picks `a`
/// with the fingers turned, and the next plan takes `n` back to its goal. Without the
/// recovery the same grasp came back after every replan until they ran out.
#[test]
fn a_task_object_in_the_way_of_a_turned_grasp_is_moved_once() {
    let objs = [("a", [0.6, 0.3]), ("n", [0.6, 0.39])];
    let task = Task {
        task_id: "t-room".into(),
        header: protocol::Header::map(),
        goals: vec![
            ObjectGoal {
                name: "a".into(),
                position: [1.0, 0.6],
            },
            ObjectGoal {
                name: "n".into(),
                position: [0.6, 0.39],
            },
        ],
    };
    let mut w = FakeWorld::new(
        &objs,
        0.04,
        Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
    );
    w.faults.grasp_needs_turn = vec!["a".into()];
    let mut cfg = config();
    cfg.retries.max_replans = 3;
    let (mut ex, shared, rec) = executor_on(cfg, w);
    let status = ex.run_task(&task);
    let world = shared.lock().unwrap().clone();
    assert_eq!(status.state, State::Succeeded, "{status:?}");
    assert_eq!(world.fired, ["grasp_needs_turn"]);
    for g in &task.goals {
        assert!(
            dist(world.objects[&g.name], g.position) < 1e-9,
            "{}",
            g.name
        );
    }
    assert_eq!(counted(&status, "grasp.made_room"), 1, "{status:?}");
    let ev = rec.events.lock().unwrap().clone();
    assert!(
        ev.iter()
            .any(|e| e.detail.contains("making room: moving `n`")),
        "no room made"
    );
    // `n` went somewhere 0.2 m clear of `a`'s pick and goal, and back.
    assert_eq!(count(&world, "pick n"), 2, "{:?}", world.commands);
}

/// The arrangement of the anytime benchmark's one failed task (wait mode, n = 20, task 6):
/// `a` is 0.154 m from the far edge with task objects 8.2 and 9.2 cm from it on two sides
/// (the planner's disks may stand 2R apart), so from each of the three stands on that edge
/// every grasp yaw would put a finger on `n1` or `n2`; the fourth stand, on the next edge,
/// is out of the arm's reach. The object is within reach, so the task must not fail: the
/// nearest neighbour a refused yaw touched is moved out of the way once, `a` is picked,
/// and the next plan takes the neighbour back. (Before: "`a` cannot be reached for an
/// overhand grasp from any of 4 approach poses", taken from the last stand alone.)
#[test]
fn an_object_whose_grasps_all_hit_neighbours_gets_room_made_not_a_failure() {
    let objs = [
        ("a", [0.692, 0.646]),
        ("n1", [0.703, 0.565]),
        ("n2", [0.783, 0.661]),
    ];
    let stay = |name: &str, p: [f64; 2]| ObjectGoal {
        name: name.into(),
        position: p,
    };
    let task = Task {
        task_id: "t-crowded".into(),
        header: protocol::Header::map(),
        goals: vec![
            stay("a", [0.3, 0.2]),
            stay("n1", objs[1].1),
            stay("n2", objs[2].1),
        ],
    };
    let w = FakeWorld::new(
        &objs,
        0.04,
        Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
    );
    let mut cfg = config();
    cfg.retries.max_replans = 3;
    let (mut ex, shared, rec) = executor_on(cfg, w);
    let status = ex.run_task(&task);
    let world = shared.lock().unwrap().clone();
    assert_eq!(status.state, State::Succeeded, "{status:?}");
    for g in &task.goals {
        assert!(
            dist(world.objects[&g.name], g.position) < 1e-9,
            "{}",
            g.name
        );
    }
    assert!(counted(&status, "grasp.blocked") >= 1, "{status:?}");
    assert_eq!(counted(&status, "grasp.made_room"), 1, "{status:?}");
    let ev = rec.events.lock().unwrap().clone();
    assert!(
        ev.iter()
            .any(|e| e.detail.contains("making room: moving `n1`")),
        "the nearest neighbour (n1, 8.2 cm) was not the one moved: {:?}",
        ev.iter().map(|e| &e.detail).collect::<Vec<_>>()
    );
}

/// Out of view for every look not pointed at it, from the first look to the last.
fn out_of_view(name: &str) -> Vec<(u64, String)> {
    (1..=500).map(|k| (k, name.to_string())).collect()
}

/// A bridge that models its camera says a believed object was out of view: it keeps its
/// believed position (never counted gone), the next look points at it, and the task goes
/// on without a replan.
#[test]
fn an_object_out_of_view_is_looked_at_not_taken_as_gone() {
    let e0 = [1.0, 0.6];
    let faults = Faults {
        out_of_view: (2..=500).map(|k| (k, "e".to_string())).collect(),
        ..Faults::default()
    };
    let r = run_perceiving(config(), faults);
    all_at_goal(&r);
    assert_eq!(counted(&r.status, "perception.gone"), 0, "{:?}", r.status);
    assert!(
        counted(&r.status, "perception.unseen") >= 1,
        "{:?}",
        r.status
    );
    assert_eq!(r.status.replans, 0, "out of view is not a move");
    // A look after the first pointed at where e was believed, and every look from the
    // second on told the bridge where e was believed to be.
    assert!(
        r.world.looks[1..]
            .iter()
            .any(|l| l.look_at.iter().any(|p| dist(*p, e0) < 1e-9)),
        "{:?}",
        r.world.looks
    );
    assert!(
        r.world.looks[1..]
            .iter()
            .any(|l| l.expect.iter().any(|o| o.name == "e"))
    );
    assert!(r.world.fired.iter().any(|f| f == "out_of_view"));
}

/// The same look without the bridge saying why (a bridge that does not model its camera):
/// the misses count, and e is taken as gone, as before.
#[test]
fn a_miss_the_bridge_does_not_explain_still_counts() {
    let faults = Faults {
        missed_detections: (2..5).map(|k| (k, "e".to_string())).collect(),
        ..Faults::default()
    };
    let r = run_perceiving(config(), faults);
    all_at_goal(&r);
    assert_eq!(counted(&r.status, "perception.unseen"), 0);
    assert!(counted(&r.status, "perception.gone") >= 1, "{:?}", r.status);
}

/// A task object no look has seen is looked for over the whole table from where the robot
/// stands (it lies under one of the scan points) before anything is planned.
#[test]
fn a_task_object_never_seen_is_found_by_scanning_the_table() {
    let faults = Faults {
        out_of_view: out_of_view("e"),
        ..Faults::default()
    };
    let r = run_perceiving(config(), faults);
    all_at_goal(&r);
    let scan = &r.world.looks[1].look_at;
    assert!(scan.len() >= 6, "the second look scans the table: {scan:?}");
    assert!(scan.iter().any(|p| dist(*p, [1.0, 0.6]) < 1e-9), "{scan:?}");
    assert_eq!(
        counted(&r.status, "perception.search"),
        0,
        "found from here"
    );
}

/// A task object under none of the scan points from any side is not on the table: the
/// robot looks from every other side first, and the task fails naming what was searched.
#[test]
fn a_task_object_found_from_no_side_fails_naming_what_was_searched() {
    let (mut objs, task) = scene();
    // Away from every scan point (cell centres 0.2/0.6/1.0 x 0.2/0.6).
    objs.retain(|o| o.0 != "e");
    objs.push(("e", [1.15, 0.75]));
    let mut w = FakeWorld::new(
        &objs,
        0.04,
        Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
    );
    w.faults.out_of_view = out_of_view("e");
    let r = run_on(w, &task);
    assert_eq!(r.status.state, State::Failed, "{:?}", r.status);
    let msg = r.status.message.clone();
    assert!(
        msg.contains("e not on the table") && msg.contains("from 4 stands"),
        "{msg}"
    );
    assert_eq!(counted(&r.status, "perception.search"), 3, "{:?}", r.status);
    assert_eq!(count(&r.world, "navigate"), 3, "{:?}", r.world.commands);
    assert!(r.world.commands.iter().all(|c| !c.starts_with("pick")));
}

/// A grasp aims where the object is seen from the stand it is picked from. The base's pose
/// estimate is 6 mm off one way after one drive and 6 mm the other way after the next (AMCL
/// after a drive), so an object placed from one stand and picked again from another (the
/// swap of `a` and `b` goes through a buffer) is, by the second stand's estimate, 12 mm from
/// where the executor placed it: beyond the fake's 1 cm grasp. Aimed at the placement (what
/// the scene snaps to, for planning), every grasp misses; aimed at the sighting, the first
/// lands.
#[test]
fn a_grasp_aims_at_the_sighting_from_its_own_stand_not_at_the_placement() {
    let faults = Faults {
        localisation_error: vec![[0.006, 0.0], [-0.006, 0.0]],
        ..Faults::default()
    };
    let r = run_with(faults, FakePlanner::default(), false, None);
    assert_eq!(r.status.state, State::Succeeded, "{:?}", r.status);
    conserved(&r.world);
    let (_, task) = scene();
    for g in &task.goals {
        // Where it truly is: placed by an estimate 6 mm off.
        let p = r.world.objects[&g.name];
        assert!(
            dist(p, g.position) < 0.0061,
            "{} at {p:?}, goal {:?}",
            g.name,
            g.position
        );
    }
    assert!(
        counted(&r.status, "grasp.aimed_at_sighting") >= 1,
        "{:?}",
        r.status
    );
    assert_eq!(r.status.replans, 0, "{:?}", r.status);
    let missed = EventPhase::Failed {
        reason: "grasp_missed".into(),
    };
    let ev = r.rec.events.lock().unwrap().clone();
    let misses: Vec<_> = ev
        .iter()
        .filter(|e| e.step == protocol::operator::EventStep::Pick && e.phase == missed)
        .collect();
    assert!(misses.is_empty(), "{misses:?}");
}

/// A planner that answers a round's plan with TRLB and every look-ahead with STRAP (both
/// seeded, STRAP bounded by iterations: the same plans every run), and keeps every request.
#[derive(Clone, Default)]
struct TwoPlanners {
    requests: Arc<Mutex<Vec<PlanRequest>>>,
}

impl PlanService for TwoPlanners {
    fn plan(&mut self, req: &PlanRequest) -> Result<planner::Plan, PlanServiceError> {
        self.requests.lock().unwrap().push(req.clone());
        let ahead = req.request_id.contains("-ahead-");
        solve_request(&PlanRequest {
            algorithm: if ahead { "strap" } else { "trlb" }.into(),
            iterations: ahead.then_some(3000),
            timeout_s: 30.0,
            ..req.clone()
        })
    }
}

fn anytime_config() -> Config {
    let mut c = config();
    // Iterations set: every answer waited for, so the run is the same every time.
    c.planner.iterations = Some(3000);
    c
}

/// While each action runs, the rest is planned from the arrangement it is expected to
/// leave, warm-started with the rest of the current plan (valid there: the service's
/// validator would otherwise ignore it), and replaces the rest only when cheaper.
#[test]
fn anytime_replans_the_rest_while_each_action_runs() {
    let planner = TwoPlanners::default();
    let requests = planner.requests.clone();
    let r = run_planned(
        anytime_config(),
        Faults::default(),
        planner,
        None,
        (true, None),
        None,
    );
    all_at_goal(&r);
    let reqs = requests.lock().unwrap();
    let ahead: Vec<_> = reqs
        .iter()
        .filter(|q| q.request_id.contains("-ahead-"))
        .collect();
    assert!(!ahead.is_empty(), "no look-ahead was asked for");
    for q in &ahead {
        let problem = planner::Problem::new(q.problem.clone()).expect("a valid problem");
        let warm = q.warm_start.as_ref().expect("a warm start");
        let cost = planner::validate::validate(&problem, warm)
            .unwrap_or_else(|v| panic!("{}: the rest is not valid from there: {v}", q.request_id));
        assert!(
            (cost - warm.cost).abs() < 1e-6,
            "{}: {cost} vs {}",
            q.request_id,
            warm.cost
        );
    }
    let ev = r.rec.events.lock().unwrap();
    let switched: Vec<_> = ev
        .iter()
        .filter(|e| e.detail.contains("the rest replaced"))
        .collect();
    let m = r.status.metrics.as_ref().expect("metrics");
    let counts = |k: &str| m.counts.get(k).copied().unwrap_or(0);
    assert_eq!(counts("plan.switched") as usize, switched.len());
    assert_eq!(
        counts("plan.switched") + counts("plan.kept"),
        ahead.len() as u64
    );
    // On this scene STRAP betters TRLB's rest at least once (seeded: the same every run).
    assert!(!switched.is_empty(), "no cheaper rest was ever found");
    let (first, executed) = (m.first_plan_cost.unwrap(), m.executed_cost.unwrap());
    assert!(
        executed < first - 1e-6,
        "executed {executed} vs first plan {first}"
    );
    assert!(m.plan_wait_s.is_some());
}

/// `wait` keeps the old behaviour: one request per round, the whole budget, no look-ahead.
#[test]
fn wait_mode_asks_once_per_round_with_the_whole_budget() {
    let planner = TwoPlanners::default();
    let requests = planner.requests.clone();
    let mut cfg = config();
    cfg.planning.mode = PlanningMode::Wait;
    let r = run_planned(cfg, Faults::default(), planner, None, (true, None), None);
    all_at_goal(&r);
    let reqs = requests.lock().unwrap();
    assert!(!reqs.is_empty());
    assert!(reqs.iter().all(|q| !q.request_id.contains("-ahead-")));
    assert!(reqs.iter().all(|q| q.timeout_s == 0.2), "the whole budget");
    let m = r.status.metrics.as_ref().unwrap();
    assert_eq!(m.counts.get("plan.switched"), None);
}

/// Anytime with no iteration cap: a round's first plan is asked for with
/// `planning.first_plan_s`, the look-aheads with at most the planner's budget.
#[test]
fn anytime_asks_for_the_first_plan_with_the_short_budget() {
    let planner = TwoPlanners::default();
    let requests = planner.requests.clone();
    let r = run_planned(
        config(),
        Faults::default(),
        planner,
        None,
        (true, None),
        None,
    );
    all_at_goal(&r);
    let reqs = requests.lock().unwrap();
    assert_eq!(reqs[0].timeout_s, 0.05, "{:?}", reqs[0].request_id);
    assert!(reqs.iter().all(|q| q.timeout_s <= 0.2));
    // Every request has its own id: a service answers a repeated id from its cache, so a
    // whole-budget request after a failed first one must not repeat the first's id.
    let mut ids: Vec<&str> = reqs.iter().map(|q| q.request_id.as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), reqs.len(), "{ids:?}");
}

/// A first plan that does not come within `first_plan_s` is asked for again with the whole
/// budget, under another request id.
#[test]
fn anytime_falls_back_to_the_whole_budget_when_no_first_plan_comes() {
    #[derive(Clone, Default)]
    struct SlowFirst(Arc<Mutex<Vec<PlanRequest>>>);
    impl PlanService for SlowFirst {
        fn plan(&mut self, req: &PlanRequest) -> Result<planner::Plan, PlanServiceError> {
            self.0.lock().unwrap().push(req.clone());
            if req.timeout_s < 0.1 {
                return Err(PlanServiceError::Refused {
                    kind: protocol::planning::PlanErrorKind::NoPlan,
                    message: "no plan within the budget".into(),
                });
            }
            solve_request(req)
        }
    }
    let planner = SlowFirst::default();
    let requests = planner.0.clone();
    let r = run_planned(
        config(),
        Faults::default(),
        planner,
        None,
        (true, None),
        None,
    );
    all_at_goal(&r);
    let reqs = requests.lock().unwrap();
    assert!(reqs[0].request_id.ends_with("-first") && reqs[0].timeout_s == 0.05);
    assert_eq!(reqs[1].timeout_s, 0.2, "the whole budget next");
    assert_ne!(reqs[0].request_id, reqs[1].request_id);
    assert_eq!(r.status.planner.as_deref(), Some("service strap"));
}

/// Plans as the fake service gives them, kept.
#[derive(Default)]
struct KeptPlans {
    plans: Arc<Mutex<Vec<planner::Plan>>>,
}

impl PlanService for KeptPlans {
    fn plan(&mut self, req: &PlanRequest) -> Result<planner::Plan, PlanServiceError> {
        let p = solve_request(req)?;
        self.plans.lock().unwrap().push(p.clone());
        Ok(p)
    }
}

/// `[planning] stands`: with the reach model (the default) the plan says where the base
/// stands and work reachable from where it stands is done without driving; the same task
/// under the closest-edge model drives before every pick and every place. Both end with
/// every object at its goal.
#[test]
fn the_reach_model_drives_only_to_the_plans_stands_and_less_often() {
    use executor::config::Stands;
    let navigations = |stands: Stands| {
        let mut c = config();
        c.planning.stands = stands;
        let planner = KeptPlans::default();
        let plans = planner.plans.clone();
        let r = run_planned(c, Faults::default(), planner, None, (true, None), None);
        all_at_goal(&r);
        let goals: Vec<Pose2> = r
            .rec
            .events
            .lock()
            .unwrap()
            .iter()
            .filter(|e| {
                e.step == protocol::operator::EventStep::Navigate && e.phase == EventPhase::Started
            })
            .filter_map(|e| e.data.pose)
            .collect();
        let plans = plans.lock().unwrap().clone();
        (goals, plans)
    };
    let (reach, plans) = navigations(Stands::Reach);
    let (edge, _) = navigations(Stands::ClosestEdge);
    assert!(
        reach.len() < edge.len(),
        "reach model drove {} times, closest-edge {}",
        reach.len(),
        edge.len()
    );
    // Every drive under the reach model went to a stand a plan gave (the base's pose
    // `base_radius + clearance` out from it), not to an approach pose of its own.
    let world = executor::world::World::new(config());
    let stands: Vec<Pose2> = plans
        .iter()
        .flat_map(|p| p.actions.iter().flat_map(|a| [a.pick_from, a.place_from]))
        .map(|s| {
            world
                .stand_point(s.expect("a reach plan names its stands"))
                .unwrap()
        })
        .collect();
    for g in &reach {
        assert!(
            stands
                .iter()
                .any(|b| (b.x - g.x).hypot(b.y - g.y) < 1e-9 && (b.yaw - g.yaw).abs() < 1e-9),
            "drove to {g:?}, which is no stand of the plans"
        );
    }
}

/// The metrics say where the task's time went, by step kind, and how far the base walked:
/// each drive's walk along the perimeter from where the base was (`World::walk`).
#[test]
fn metrics_split_the_time_by_step_kind_and_add_up_the_base_walk() {
    let r = run_closest_edge(Faults::default());
    all_at_goal(&r);
    let m = r.status.metrics.as_ref().expect("metrics");
    for k in ["observe", "navigate", "pick", "place"] {
        assert!(m.step_s.contains_key(k), "no {k} in {:?}", m.step_s);
    }
    let steps: f64 = m.step_s.values().sum::<f64>() + m.plan_wait_s.unwrap_or(0.0);
    assert!(
        steps <= m.elapsed_s + 1e-9,
        "{steps} s of steps in {} s",
        m.elapsed_s
    );
    let world = executor::world::World::new(config());
    let mut at = Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2);
    let mut walk = 0.0;
    for c in r
        .world
        .commands
        .iter()
        .filter(|c| c.starts_with("navigate "))
    {
        let xy: Vec<f64> = c.split(' ').skip(1).map(|v| v.parse().unwrap()).collect();
        let to = Pose2::new(xy[0], xy[1], 0.0);
        walk += world.walk(&at, &to);
        at = to;
    }
    assert!(walk > 0.5, "the closest-edge plans drive: {walk} m");
    let got = m.base_walk_m.expect("a base walk");
    // The commands keep 3 decimals of each goal.
    assert!((got - walk).abs() < 0.01, "{got} m vs {walk} m");
}
