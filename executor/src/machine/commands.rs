//! Which operator commands the executor accepts, decided here, by the state machine's
//! rules, and nowhere else.
//!
//! The command server (Zenoh, `crate::zenoh_io::operator`) only decodes a command and asks
//! the [`Gate`]; the gate decides against the machine's current status ([`judge`]), checks
//! a submitted task once ([`accept_task`]), and forwards what it accepts: a task to the
//! main loop, a control command to the machine's inbox. The machine updates the gate's
//! status whenever it publishes one and marks itself idle when a task ends, so "is a task
//! running" is the machine's own word, not a flag the I/O layer keeps.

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
