//! Which operator commands the executor accepts, decided here, by the state machine's
//! rules, and nowhere else.
//!
//! The command server (Zenoh, `crate::zenoh_io::operator`) only decodes a command and asks
//! the [`Gate`]; the gate decides against the machine's current status ([`judge`]), checks
//! a submitted task once ([`accept_task`]), and forwards what it accepts: a task to the
//! main loop, a control command to the machine's inbox. The machine updates the gate's
//! status whenever it publishes one and marks itself idle when a task ends, so "is a task
//! running" is the machine's own word, not a flag the I/O layer keeps.
//!
//! What the machine took from its inbox and has not acted on yet is a [`Pending`], and the
//! order it acts in ([`Pending::first`]) is written there once.

use crate::control::Control;
use crate::world::World;
use protocol::operator::{OpCommand, State, Status, Task};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};

/// A task that passed [`accept_task`]; only the machine's own checks make one.
#[derive(Clone, Debug, PartialEq)]
pub struct AcceptedTask(Task);

impl AcceptedTask {
    pub fn task(&self) -> &Task {
        &self.0
    }
}

/// Checks a task before it is accepted (unique names, finite goals on the table, goals
/// apart from each other).
pub fn accept_task(world: &World, task: Task) -> Result<AcceptedTask, String> {
    world.check_task(&task)?;
    Ok(AcceptedTask(task))
}

/// Decides an operator command against whether a task runs and the machine's state.
pub fn judge(cmd: &OpCommand, busy: bool, state: State) -> Result<(), String> {
    match cmd {
        OpCommand::Submit { .. } if busy => Err("a task is already running; abort it first".into()),
        OpCommand::Status | OpCommand::Submit { .. } => Ok(()),
        _ if !busy => Err(format!("no task is running; `{}` does nothing", cmd.name())),
        OpCommand::Resume if !matches!(state, State::Paused | State::Stopped) => {
            Err("not paused or stopped".into())
        }
        _ => Ok(()),
    }
}

#[derive(Debug)]
struct Inner {
    busy: bool,
    status: Status,
}

/// The door operator commands come through (module docs). Cheap to clone.
#[derive(Clone, Debug)]
pub struct Gate {
    inner: Arc<Mutex<Inner>>,
    control: Sender<Control>,
    tasks: Sender<AcceptedTask>,
    world: Arc<World>,
}

impl Gate {
    /// A gate, the machine's control channel and the main loop's task channel.
    pub fn new(world: World) -> (Self, Receiver<Control>, Receiver<AcceptedTask>) {
        let (control, ctl_rx) = channel();
        let (tasks, task_rx) = channel();
        let gate = Self {
            inner: Arc::new(Mutex::new(Inner {
                busy: false,
                status: Status::idle(),
            })),
            control,
            tasks,
            world: Arc::new(world),
        };
        (gate, ctl_rx, task_rx)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The machine's latest status.
    pub fn status(&self) -> Status {
        self.lock().status.clone()
    }

    /// Decides `cmd` and forwards it when accepted; the reason when refused.
    pub fn offer(&self, cmd: &OpCommand) -> Result<(), String> {
        let mut g = self.lock();
        judge(cmd, g.busy, g.status.state)?;
        let sent = match cmd {
            OpCommand::Submit { task } => {
                let accepted = accept_task(&self.world, task.clone())?;
                g.busy = true;
                self.tasks.send(accepted).is_ok()
            }
            OpCommand::Replan => self.control.send(Control::Replan).is_ok(),
            OpCommand::Pause => self.control.send(Control::Pause).is_ok(),
            OpCommand::Resume => self.control.send(Control::Resume).is_ok(),
            OpCommand::Abort => self.control.send(Control::Abort).is_ok(),
            OpCommand::Stop => self.control.send(Control::Stop).is_ok(),
            OpCommand::Status => true,
        };
        if sent {
            Ok(())
        } else {
            g.busy = false;
            Err("the executor is shutting down".into())
        }
    }

    /// A task taken up from the journal at start-up runs: commands are judged against it
    /// as against a submitted one.
    pub fn set_busy(&self) {
        self.lock().busy = true;
    }

    /// The machine published `status`.
    pub(crate) fn set_status(&self, status: &Status) {
        self.lock().status = status.clone();
    }

    /// The machine finished its task.
    pub(crate) fn set_idle(&self) {
        self.lock().busy = false;
    }
}

/// The operator's commands the machine has taken from its inbox and not acted on yet, and
/// the robot's run-stop: what it acts on at its next checkpoint. Cleared when a task starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Pending {
    abort: bool,
    run_stop: bool,
    stop: bool,
    pause: bool,
    replan: bool,
}

/// What the machine does at a checkpoint ([`Pending::first`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Act {
    /// End the task (the round's end puts a held object down).
    Abort,
    /// Hold still in `stopped` until `resume`: the robot's run-stop.
    HoldForRunStop,
    /// Hold still in `stopped` until `resume`: the operator's `stop`.
    HoldForStop,
    /// Hold still in `paused` until `resume`.
    HoldForPause,
    /// Replan now (only with nothing held).
    Replan,
}

impl Pending {
    /// Takes one operator command: a `resume` withdraws a pause not acted on yet (while held,
    /// it ends the hold instead, which the hold itself reads).
    pub fn take(&mut self, c: Control) {
        match c {
            Control::Abort => self.abort = true,
            Control::Pause => self.pause = true,
            Control::Resume => self.pause = false,
            Control::Replan => self.replan = true,
            Control::Stop => self.stop = true,
        }
    }

    /// The robot said its run-stop is pressed.
    pub fn run_stop(&mut self) {
        self.run_stop = true;
    }

    /// An abort is pending.
    pub fn aborting(&self) -> bool {
        self.abort
    }

    /// What to act on first, taken off the list, in the one precedence there is: an abort;
    /// the robot's run-stop; the operator's stop; a pause; a replan, only when nothing is
    /// held (`holding`: with an object in the gripper the caller finishes placing it, and
    /// the replan waits for the next checkpoint). A hold in `stopped` answers a pending
    /// stop as well as the run-stop; an abort stays pending (the task ends).
    pub fn first(&mut self, holding: bool) -> Option<Act> {
        if self.abort {
            return Some(Act::Abort);
        }
        if self.run_stop {
            (self.run_stop, self.stop) = (false, false);
            return Some(Act::HoldForRunStop);
        }
        if self.stop {
            self.stop = false;
            return Some(Act::HoldForStop);
        }
        if self.pause {
            self.pause = false;
            return Some(Act::HoldForPause);
        }
        if self.replan && !holding {
            self.replan = false;
            return Some(Act::Replan);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn after(cmds: &[Control]) -> Pending {
        let mut p = Pending::default();
        for c in cmds {
            p.take(*c);
        }
        p
    }

    /// Whatever arrived, an abort comes first, then the run-stop, a stop, a pause, and a
    /// replan last and only with nothing held; each act taken once.
    #[test]
    fn pending_commands_are_acted_on_in_one_precedence() {
        let mut p = after(&[Control::Replan, Control::Pause, Control::Stop]);
        p.run_stop();
        assert_eq!(p.first(false), Some(Act::HoldForRunStop));
        // The hold for the run-stop answered the operator's stop too.
        assert_eq!(p.first(false), Some(Act::HoldForPause));
        assert_eq!(
            p.first(true),
            None,
            "a replan waits while an object is held"
        );
        assert_eq!(p.first(false), Some(Act::Replan));
        assert_eq!(p.first(false), None);

        let mut p = after(&[
            Control::Replan,
            Control::Stop,
            Control::Abort,
            Control::Pause,
        ]);
        assert!(p.aborting());
        assert_eq!(p.first(false), Some(Act::Abort));
        assert_eq!(p.first(false), Some(Act::Abort), "an abort stays");

        let mut p = after(&[Control::Pause, Control::Stop]);
        assert_eq!(p.first(true), Some(Act::HoldForStop));
        assert_eq!(p.first(true), Some(Act::HoldForPause));
        assert_eq!(p.first(true), None);
    }

    #[test]
    fn a_resume_withdraws_a_pause_not_acted_on() {
        let mut p = after(&[Control::Pause, Control::Resume]);
        assert_eq!(p.first(false), None);
        let mut p = after(&[Control::Resume, Control::Pause]);
        assert_eq!(p.first(false), Some(Act::HoldForPause));
    }
}
