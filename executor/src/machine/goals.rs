//! Running one robot goal to its end, the machine's side of [`GoalHandle`].
//!
//! The robot adapters send a goal and hand back its handle; what happens while it runs is
//! decided here, once for every adapter and fake: an operator command that preempts
//! (abort, pause, replan, stop) cancels the goal, and so does the goal outliving its
//! deadline; the goal's feedback is shown in the status, each new phase at once and
//! progress within a phase at most every [`FEEDBACK_SHOWN_EVERY`]. A goal that ended on its
//! own before its cancel took keeps its outcome.

use crate::capabilities::{GoalEvent, GoalHandle, RobotError};
use crate::control::Inbox;
use protocol::CANCEL_RESULT_WITHIN_S;
use protocol::operator::GoalProgress;
use std::time::{Duration, Instant};

/// Where the feedback on the goal in flight is shown (the executor's status).
pub trait ProgressSink {
    fn progress(&self, p: GoalProgress);
}

/// A sink that drops progress (for callers with nobody to tell).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl ProgressSink for NoProgress {
    fn progress(&self, _: GoalProgress) {}
}

/// How often the machine looks at the inbox and the deadline while a goal runs: bounds
/// the latency from an operator command to the cancel.
pub const POLL: Duration = Duration::from_millis(10);
/// Progress within one phase is shown at most this often.
pub const FEEDBACK_SHOWN_EVERY: Duration = Duration::from_millis(250);
/// How long a cancelled goal may take to end before the machine stops waiting for it:
/// the handle's contract is the cancel window plus one status query, so this only bounds
/// a handle that breaks it.
const SETTLE_LIMIT: Duration = Duration::from_secs(CANCEL_RESULT_WITHIN_S as u64 + 30);

/// Sends a goal with `start`, unless a preempting operator command already waits (then
/// nothing is sent and the command is the machine's to act on), and drives it to its end
/// ([`drive`]).
pub fn run_goal<T, G: GoalHandle<T> + ?Sized>(
    inbox: &Inbox,
    sink: &dyn ProgressSink,
    start: impl FnOnce() -> Result<Box<G>, RobotError>,
) -> Result<T, RobotError> {
    if let Some(c) = inbox.preempting() {
        return Err(RobotError::Preempted(format!(
            "{c:?} before the goal was sent"
        )));
    }
    let mut goal = start()?;
    drive(&mut *goal, inbox, sink)
}

/// Waits for `goal`'s end, showing its feedback; cancels it for a preempting operator
/// command (the end is then [`RobotError::Preempted`] unless the goal ended otherwise
/// first) or when it outlives its deadline ([`RobotError::Timeout`], likewise).
pub fn drive<T, G: GoalHandle<T> + ?Sized>(
    goal: &mut G,
    inbox: &Inbox,
    sink: &dyn ProgressSink,
) -> Result<T, RobotError> {
    let mut shown = Shown::default();
    loop {
        if let Some(c) = inbox.preempting() {
            return settle(goal, &mut shown, sink).map_err(|e| match e {
                RobotError::Cancelled(d) => RobotError::Preempted(format!("{c:?}: {d}")),
                e => e,
            });
        }
        let deadline = goal.deadline();
        if Instant::now() >= deadline {
            let id = goal.goal_id();
            return settle(goal, &mut shown, sink).map_err(|e| match e {
                RobotError::Cancelled(d) => {
                    RobotError::Timeout(format!("goal {id} gave no result by its deadline; {d}"))
                }
                e => e,
            });
        }
        match goal.wait((Instant::now() + POLL).min(deadline)) {
            Some(GoalEvent::Progress(p)) => shown.show(p, sink),
            Some(GoalEvent::Ended(r)) => return r,
            None => {}
        }
    }
}

/// Cancels `goal` and waits for its end.
fn settle<T, G: GoalHandle<T> + ?Sized>(
    goal: &mut G,
    shown: &mut Shown,
    sink: &dyn ProgressSink,
) -> Result<T, RobotError> {
    goal.cancel();
    let limit = Instant::now() + SETTLE_LIMIT;
    loop {
        match goal.wait(limit) {
            Some(GoalEvent::Progress(p)) => shown.show(p, sink),
            Some(GoalEvent::Ended(r)) => return r,
            None => {
                return Err(RobotError::Cancelled(format!(
                    "goal {} cancelled; it did not end within {} s",
                    goal.goal_id(),
                    SETTLE_LIMIT.as_secs()
                )));
            }
        }
    }
}

/// What feedback was last shown.
#[derive(Default)]
struct Shown {
    phase: Option<String>,
    at: Option<Instant>,
}

impl Shown {
    fn show(&mut self, p: GoalProgress, sink: &dyn ProgressSink) {
        let new_phase = self.phase.as_deref() != Some(p.phase.as_str());
        if new_phase || self.at.is_none_or(|t| t.elapsed() >= FEEDBACK_SHOWN_EVERY) {
            self.phase = Some(p.phase.clone());
            self.at = Some(Instant::now());
            sink.progress(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Control;
    use protocol::Pose2;
    use std::cell::RefCell;

    /// A scripted goal: its events in order (`None` = nothing by that wait's `until`),
    /// what it does when cancelled, and a record of the calls.
    struct Scripted {
        events: Vec<Option<GoalEvent<u32>>>,
        on_cancel: Vec<Option<GoalEvent<u32>>>,
        deadline: Instant,
        cancels: u32,
    }

    impl GoalHandle<u32> for Scripted {
        fn goal_id(&self) -> u64 {
            7
        }
        fn deadline(&self) -> Instant {
            self.deadline
        }
        fn wait(&mut self, until: Instant) -> Option<GoalEvent<u32>> {
            let next = if self.cancels > 0 {
                &mut self.on_cancel
            } else {
                &mut self.events
            };
            if next.is_empty() {
                std::thread::sleep(until.saturating_duration_since(Instant::now()));
                return None;
            }
            next.remove(0)
        }
        fn cancel(&mut self) {
            self.cancels += 1;
        }
    }

    fn progress(phase: &str, fraction: f64) -> GoalEvent<u32> {
        GoalEvent::Progress(GoalProgress {
            goal_id: 7,
            kind: "navigate".into(),
            phase: phase.into(),
            fraction,
            robot: Pose2::new(0.0, 0.0, 0.0),
        })
    }

    struct Seen(RefCell<Vec<(String, f64)>>);
    impl ProgressSink for Seen {
        fn progress(&self, p: GoalProgress) {
            self.0.borrow_mut().push((p.phase, p.fraction));
        }
    }

    fn inbox() -> (std::sync::mpsc::Sender<Control>, Inbox) {
        let (tx, rx) = std::sync::mpsc::channel();
        (tx, Inbox::new(rx))
    }

    fn goal(
        events: Vec<Option<GoalEvent<u32>>>,
        on_cancel: Vec<Option<GoalEvent<u32>>>,
    ) -> Scripted {
        Scripted {
            events,
            on_cancel,
            deadline: Instant::now() + Duration::from_secs(60),
            cancels: 0,
        }
    }

    #[test]
    fn a_goal_left_alone_ends_as_it_ends_and_each_new_phase_is_shown() {
        let (_tx, inbox) = inbox();
        let seen = Seen(RefCell::new(Vec::new()));
        let mut g = goal(
            vec![
                Some(progress("a", 0.1)),
                Some(progress("a", 0.2)), // the same phase at once: not shown
                None,
                Some(progress("b", 0.5)),
                Some(GoalEvent::Ended(Ok(3))),
            ],
            vec![],
        );
        assert_eq!(drive(&mut g, &inbox, &seen), Ok(3));
        assert_eq!(g.cancels, 0);
        assert_eq!(*seen.0.borrow(), vec![("a".into(), 0.1), ("b".into(), 0.5)]);
    }

    #[test]
    fn a_preempting_command_cancels_and_the_cancelled_end_is_a_preemption() {
        let (tx, inbox) = inbox();
        tx.send(Control::Resume).unwrap(); // does not preempt
        let mut g = goal(
            vec![None, None],
            vec![Some(GoalEvent::Ended(Err(RobotError::Cancelled(
                "goal 7 cancelled".into(),
            ))))],
        );
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        std::thread::scope(|s| {
            s.spawn(|| done_tx.send(drive(&mut g, &inbox, &NoProgress)).unwrap());
            // Running (the goal has had no end): now the pause.
            assert!(done_rx.recv_timeout(Duration::from_millis(50)).is_err());
            tx.send(Control::Pause).unwrap();
            let r = done_rx.recv_timeout(Duration::from_secs(5)).unwrap();
            assert_eq!(
                r,
                Err(RobotError::Preempted("Pause: goal 7 cancelled".into()))
            );
        });
        assert_eq!(g.cancels, 1);
    }

    #[test]
    fn a_goal_that_ended_on_its_own_before_the_cancel_keeps_its_outcome() {
        let (tx, inbox) = inbox();
        tx.send(Control::Abort).unwrap();
        let failed = RobotError::Failed {
            reason: protocol::robot::Failure::GraspMissed,
            message: "closed on nothing".into(),
        };
        let mut g = goal(vec![], vec![Some(GoalEvent::Ended(Err(failed.clone())))]);
        assert_eq!(drive(&mut g, &inbox, &NoProgress), Err(failed));
        let mut g = goal(vec![], vec![Some(GoalEvent::Ended(Ok(5)))]);
        assert_eq!(drive(&mut g, &inbox, &NoProgress), Ok(5));
    }

    #[test]
    fn an_overdue_goal_is_cancelled_as_a_timeout() {
        let (_tx, inbox) = inbox();
        let mut g = goal(
            vec![None],
            vec![Some(GoalEvent::Ended(Err(RobotError::Cancelled(
                "goal 7 cancelled".into(),
            ))))],
        );
        g.deadline = Instant::now() + Duration::from_millis(30);
        match drive(&mut g, &inbox, &NoProgress) {
            Err(RobotError::Timeout(m)) => assert!(m.contains("goal 7 gave no result"), "{m}"),
            other => panic!("{other:?}"),
        }
        assert_eq!(g.cancels, 1);
    }

    #[test]
    fn nothing_is_sent_when_a_command_already_waits() {
        let (tx, inbox) = inbox();
        tx.send(Control::Stop).unwrap();
        let mut started = false;
        let r = run_goal::<u32, Scripted>(&inbox, &NoProgress, || {
            started = true;
            Ok(Box::new(goal(vec![], vec![])))
        });
        assert!(!started);
        match r {
            Err(RobotError::Preempted(m)) => assert!(m.contains("before the goal was sent")),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            inbox.try_take(),
            Some(Control::Stop),
            "left for the machine"
        );
    }
}
