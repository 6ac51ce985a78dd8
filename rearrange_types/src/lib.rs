//! The vocabulary every other crate of the workspace speaks, and nothing else.
//!
//! These are the plain values that cross a process boundary (instance and plan files, wire
//! messages) or that two crates must agree on to the bit:
//!
//! * [`point`]: planner points, and when two of them are [the same place](Point::same_place);
//! * [`pose`]: a base pose on the floor, angle wrapping, and when two poses are the same;
//! * [`table`]: the table rectangle and **the one closest-edge rule** (which edge a point
//!   belongs to, its edge point and its arc along the perimeter): the mobile cost model,
//!   the robot's approach pose, the executor's view of the base and the Python mock all
//!   use this rule (the mock mirrors it and is tested against fixtures written from here);
//! * [`instance`] and [`plan`]: the planner's exchange formats;
//! * [`rng`]: the one seeded random source, so that a seed names the same stream in every
//!   crate and across dependency upgrades.
//!
//! The crate depends on serde and on `rand_core` / `rand_xoshiro` only, so the message crate
//! (`protocol`), the algorithms (`planner`) and the robot model (`robot_description`) can all
//! depend on it without depending on each other.

pub mod instance;
pub mod plan;
pub mod point;
pub mod pose;
pub mod rng;
pub mod table;

pub use instance::{Instance, Robot, RobotModel};
pub use plan::{Action, Plan, Stats};
pub use point::{POSE_TOL, Point};
pub use pose::{Pose2, PoseTolerance, wrap_angle};
pub use rng::{Rng, SplitMixRng};
pub use table::{Edge, EdgePoint, Table};

/// Degrees of freedom of a Fetch-class arm chain as the wire and the IK see it: the torso
/// lift joint and the seven arm joints.
pub const DOF: usize = 8;

/// One joint vector of the chain, in [`DOF`] order (torso first), radians and metres.
pub type JointVector = [f64; DOF];
