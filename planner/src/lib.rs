//! Tabletop object rearrangement with overhand grasps (TORO) for equal disks: a pure
//! library (no I/O beyond files, no networking, no command line), so the planner service,
//! the command line, the benchmark harness and the executor's fallback all call the same
//! code. The value types (points, instances, plans) come from [`rearrange_types`].
//!
//! * [`problem`]: the validated problem and its JSON exchange format;
//! * [`scene`]: collision and sampling questions, answered in one place;
//! * [`cost`]: the stationary and mobile travel models, Eq. A.1 and Eq. A.2;
//! * [`plan`] and [`validate`]: plans and the independent plan validator;
//! * [`budget`]: the one planner interface (`solve(&problem, &budget) -> Outcome`);
//! * [`incumbent`]: the one anytime contract (best plan, improvements, finishing stats);
//! * [`search`]: the pieces the A* searches share (open-list order, Alg. 1 refinement);
//! * [`trlb`]: the TRLB engine (also STRAP's goal attempter);
//! * [`strap`]: STRAP, A* over robot pose + arrangement with goal attempting;
//! * [`itrlb`]: iterative TRLB, the anytime baseline;
//! * [`mcts`]: Monte Carlo tree search baseline (PUCT, bounded rollouts);
//! * [`orla`]: ORLA*, lazy A* over object statuses (optimal-planner baseline);
//! * [`instances`]: seeded generation and import of the published TRLB files;
//! * [`render`]: SVG pictures of instances and plans.

pub mod algorithms;
pub mod budget;
pub mod cost;
pub mod deps;
pub mod geometry;
pub mod hash;
pub mod incumbent;
pub mod instances;
pub mod itrlb;
pub mod mcts;
pub mod orla;
pub mod plan;
pub mod problem;
pub mod render;
pub mod rng;
pub mod scene;
pub mod search;
pub mod stands;
pub mod strap;
pub mod trlb;
pub mod validate;

pub use budget::{Budget, Improvement, Outcome, Planner, SolveError, StopReason};
pub use geometry::Point;
pub use plan::{Action, Plan};
pub use problem::{Instance, Problem, ProblemError, RobotModel};
pub use rearrange_types;
