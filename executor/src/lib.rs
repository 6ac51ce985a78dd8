//! The execution stack: takes a task from the operator, plans it with the planner service
//! from the observed scene, and carries it out on a Fetch-class robot, checking every step
//! against what the robot observes and replanning when the world disagrees.
//!
//! * [`capabilities`]: the robot (navigate, manipulate, observe) and the planner service
//!   as small traits with typed errors.
//! * [`core`]: the state machine, written against those traits only.
//! * [`world`]: units and frames between the robot's world and the planner's problem.
//! * `fake` (feature `test-support`): in-process fakes for tests.
//! * [`zenoh_io`]: the Zenoh implementations, the operator command server, status and
//!   event publication, and the wire log ([`wirelog`]).
//! * [`config`]: the typed configuration file.

pub mod capabilities;
pub mod config;
pub mod core;
#[cfg(feature = "test-support")]
pub mod fake;
pub mod wirelog;
pub mod world;
pub mod zenoh_io;
