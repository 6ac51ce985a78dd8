//! A Fetch-class mobile manipulator from URDF, answering the executor's geometric
//! questions: where must the base stand to work on a table point, and can an overhand grasp
//! be made there.
//!
//! * [`model`]: the base-to-gripper chain loaded with urdf-rs and checked against a small
//!   typed [`config::ChainConfig`] (torso joint, seven arm joints, tip link), so another
//!   Fetch-class robot with other names loads without code changes.
//! * [`kinematics`]: forward kinematics and a Jacobian on nalgebra; damped-least-squares IK
//!   with joint limits and seeded restarts for an overhand grasp (gripper pointing down at
//!   `(x, y, z)` with a yaw); unreachable targets are errors, never approximations.
//! * [`table`]: the table in the world frame, approach poses at the closest edge, the reach
//!   test with pre-grasp, and the mapping from planner units to metres.
//! * [`clearance`]: the gripper's collision boxes from the URDF, fingers open, checked with
//!   parry against the neighbouring objects and the table along the descent, so a grasp
//!   yaw can be chosen that clears them.
//! * [`reach`]: a reach map built from the IK, for quick coverage questions.
//!
//! Units are metres and radians throughout; see [`table`] for the planner's units.

pub mod clearance;
pub mod config;
pub mod error;
pub mod kinematics;
pub mod model;
pub mod reach;
pub mod table;

pub use config::ChainConfig;
pub use error::ModelError;
pub use kinematics::{GraspTarget, IkError, IkOptions, Joints, Torso};
pub use model::Chain;
pub use reach::ReachMap;
pub use rearrange_types::Pose2;
pub use table::{Approach, OverhandGrasp, PlannerUnits, TableError, TableGeometry};
