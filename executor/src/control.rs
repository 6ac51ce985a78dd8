//! Operator commands as the state machine sees them, and the inbox they wait in.
//!
//! The machine takes commands from the [`Inbox`] between steps, and looks into it while a
//! goal runs ([`crate::machine::goals::drive`]): a command that preempts
//! ([`Inbox::preempting`]) cancels the goal in flight, and the machine then takes it and acts
//! on it.

use std::collections::VecDeque;
use std::sync::Mutex;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Duration;

/// Operator commands the machine acts on (submit and status are answered by the gate).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Replan,
    Pause,
    Resume,
    Abort,
    Stop,
}

impl Control {
    /// Whether this command cancels the robot's motion in flight.
    pub fn preempts(self) -> bool {
        !matches!(self, Control::Resume)
    }
}

/// Commands waiting for the machine (module docs).
#[derive(Debug)]
pub struct Inbox {
    rx: Mutex<Receiver<Control>>,
    /// Commands already pulled from the channel (by [`Inbox::has_pending`]) but not taken.
    pulled: Mutex<VecDeque<Control>>,
}

impl Inbox {
    pub fn new(rx: Receiver<Control>) -> Self {
        Self {
            rx: Mutex::new(rx),
            pulled: Mutex::new(VecDeque::new()),
        }
    }

    fn pull(&self) {
        let rx = self.rx.lock().unwrap_or_else(|p| p.into_inner());
        let mut q = self.pulled.lock().unwrap_or_else(|p| p.into_inner());
        while let Ok(c) = rx.try_recv() {
            q.push_back(c);
        }
    }

    /// Is a command waiting? Leaves it for [`Inbox::try_take`].
    pub fn has_pending(&self) -> bool {
        self.pull();
        !self
            .pulled
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .is_empty()
    }

    /// The first waiting command that must stop a motion in flight (abort, pause, replan,
    /// stop), if any. Leaves it for the machine to take.
    pub fn preempting(&self) -> Option<Control> {
        self.pull();
        self.pulled
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .iter()
            .copied()
            .find(|c| c.preempts())
    }

    /// The oldest waiting command, if any.
    pub fn try_take(&self) -> Option<Control> {
        self.pull();
        self.pulled
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .pop_front()
    }

    /// The oldest waiting command, waiting for one at most `timeout`.
    pub fn take_timeout(&self, timeout: Duration) -> Result<Control, RecvTimeoutError> {
        if let Some(c) = self.try_take() {
            return Ok(c);
        }
        self.rx
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .recv_timeout(timeout)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resume_does_not_preempt_but_everything_else_does() {
        let (tx, rx) = std::sync::mpsc::channel();
        let inbox = Inbox::new(rx);
        tx.send(Control::Resume).unwrap();
        assert_eq!(inbox.preempting(), None);
        tx.send(Control::Stop).unwrap();
        assert_eq!(inbox.preempting(), Some(Control::Stop));
        assert_eq!(inbox.try_take(), Some(Control::Resume), "order is kept");
    }

    #[test]
    fn pending_commands_stay_until_taken_in_order() {
        let (tx, rx) = std::sync::mpsc::channel();
        let inbox = Inbox::new(rx);
        assert!(!inbox.has_pending());
        tx.send(Control::Pause).unwrap();
        tx.send(Control::Abort).unwrap();
        assert!(inbox.has_pending());
        assert!(inbox.has_pending(), "looking does not consume");
        assert_eq!(inbox.preempting(), Some(Control::Pause), "peeking");
        assert_eq!(inbox.try_take(), Some(Control::Pause));
        assert_eq!(
            inbox.take_timeout(Duration::from_millis(10)),
            Ok(Control::Abort)
        );
        assert_eq!(
            inbox.take_timeout(Duration::from_millis(10)),
            Err(RecvTimeoutError::Timeout)
        );
    }
}
