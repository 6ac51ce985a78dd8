//! The execution stack: takes a task from the operator, plans it with the planner service
//! from the observed scene, and carries it out on a Fetch-class robot, checking every step
//! against what the robot observes and replanning when the world disagrees.
//!
//! * [`capabilities`] (the crate of that name, re-exported): the robot (navigate,
//!   manipulate, observe, with goal handles) and the planner service as small traits with
//!   typed errors, and no zenoh.
//! * [`machine`]: the state machine, written against those traits only; it drives each
//!   goal to its end and decides when to cancel it ([`machine::goals`]), and which operator
//!   commands are accepted ([`machine::commands`]).
//! * [`control`]: operator commands and the inbox they wait in.
//! * [`perception`]: the flicker filter between raw observations and the machine.
//! * [`world`]: units and frames between the robot's world and the planner's problem.
//! * [`zenoh_io`]: the Zenoh adapters, one a module (robot, planner, operator, reporter,
//!   presence), and the wire log ([`wirelog`]).
//! * [`in_process`]: the planner library behind the planner-service trait (the fallback
//!   ladder's planner).
//! * [`config`]: the typed configuration file.
//! * [`readable`]: the status's metrics as text for a person.
//! * [`recording`]: one MCAP file per task, from the wire log's lines.
//! * `fake` (feature `test-support`): in-process fakes for tests.

pub use capabilities;
pub mod config;
pub mod control;
#[cfg(feature = "test-support")]
pub mod fake;
#[cfg(feature = "test-support")]
pub mod fixtures;
pub mod in_process;
pub mod journal;
pub mod live;
pub mod machine;
pub mod perception;
pub mod readable;
pub mod recording;
pub mod scene;
pub mod wirelog;
pub mod world;
pub mod zenoh_io;
