//! The rearrangement problem (TORO with equal disks) and its exchange format.
//!
//! A [`Problem`] can only be built through [`Problem::new`] or [`Problem::from_json`], which
//! validate everything, so planners may assume a well-formed problem: finite numbers, both
//! arrangements on the table and collision-free, one goal per object.

use crate::cost::CostModel;
use crate::deps::CyclePacking;
use crate::geometry::Point;
use crate::scene::{Scene, Table};
use crate::stands::ReachModel;
use thiserror::Error;

pub use rearrange_types::instance::{Instance, Robot, RobotModel};

/// Why an instance was refused. Every message names the offending field and object.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ProblemError {
    #[error("malformed instance JSON: {0}")]
    Json(String),
    #[error("{field} must be a finite number, got {value}")]
    NotFinite { field: String, value: f64 },
    #[error("{field} must be positive, got {value}")]
    NotPositive { field: String, value: f64 },
    #[error("manipulation_cost must be >= 0, got {0}")]
    NegativeManipulationCost(f64),
    #[error("start has {start} objects but goal has {goal}: object i must be index i in both")]
    LengthMismatch { start: usize, goal: usize },
    #[error(
        "{which}[{index}]: disk at {pos} with radius {radius} is not wholly on the {width} x {height} table"
    )]
    OffTable {
        which: &'static str,
        index: usize,
        pos: Point,
        radius: f64,
        width: f64,
        height: f64,
    },
    #[error(
        "{which}: objects {a} and {b} overlap (centres {dist:.4} apart, less than 2R = {min:.4})"
    )]
    Overlap {
        which: &'static str,
        a: usize,
        b: usize,
        dist: f64,
        min: f64,
    },
    #[error("robot.start {pos} is not on the {width} x {height} table")]
    RobotOffTable { pos: Point, width: f64, height: f64 },
    #[error("an instance needs at least one object")]
    Empty,
    #[error("robot.reach is for the mobile model only (this robot is {0})")]
    ReachNotMobile(RobotModel),
    #[error("robot.stop_cost is for a robot with a reach only (robot.reach is absent)")]
    StopCostWithoutReach,
    #[error("robot.stop_cost must be >= 0, got {0}")]
    NegativeStopCost(f64),
    #[error(
        "{which}[{index}] at {pos}: no stand on the table's perimeter is within robot.reach = {reach} of it"
    )]
    Unreachable {
        which: &'static str,
        index: usize,
        pos: Point,
        reach: f64,
    },
}

/// A validated rearrangement problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    scene: Scene,
    manipulation_cost: f64,
    robot: Robot,
    start: Vec<Point>,
    goal: Vec<Point>,
}

fn finite(field: impl Into<String>, value: f64) -> Result<f64, ProblemError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ProblemError::NotFinite {
            field: field.into(),
            value,
        })
    }
}

fn positive(field: &str, value: f64) -> Result<f64, ProblemError> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ProblemError::NotPositive {
            field: field.into(),
            value,
        })
    }
}

/// Checks that an arrangement is wholly on the table and collision-free; the error names the
/// first offending object (or pair). `which` labels the arrangement in messages.
pub fn check_arrangement(
    scene: &Scene,
    which: &'static str,
    arr: &[Point],
) -> Result<(), ProblemError> {
    for (i, p) in arr.iter().enumerate() {
        finite(format!("{which}[{i}].x"), p.x)?;
        finite(format!("{which}[{i}].y"), p.y)?;
        if !scene.on_table(*p) {
            return Err(ProblemError::OffTable {
                which,
                index: i,
                pos: *p,
                radius: scene.radius,
                width: scene.table.width,
                height: scene.table.height,
            });
        }
    }
    for i in 0..arr.len() {
        for j in i + 1..arr.len() {
            if scene.overlaps(arr[i], arr[j]) {
                return Err(ProblemError::Overlap {
                    which,
                    a: i,
                    b: j,
                    dist: arr[i].dist(arr[j]),
                    min: 2.0 * scene.radius,
                });
            }
        }
    }
    Ok(())
}

impl Problem {
    /// Validates an instance and builds the problem.
    pub fn new(inst: Instance) -> Result<Self, ProblemError> {
        let width = positive("table.width", inst.table.width)?;
        let height = positive("table.height", inst.table.height)?;
        let radius = positive("radius", inst.radius)?;
        let mc = finite("manipulation_cost", inst.manipulation_cost)?;
        if mc < 0.0 {
            return Err(ProblemError::NegativeManipulationCost(mc));
        }
        finite("robot.start.x", inst.robot.start.x)?;
        finite("robot.start.y", inst.robot.start.y)?;
        let rs = inst.robot.start;
        if rs.x < 0.0 || rs.x > width || rs.y < 0.0 || rs.y > height {
            return Err(ProblemError::RobotOffTable {
                pos: rs,
                width,
                height,
            });
        }
        if inst.start.len() != inst.goal.len() {
            return Err(ProblemError::LengthMismatch {
                start: inst.start.len(),
                goal: inst.goal.len(),
            });
        }
        if inst.start.is_empty() {
            return Err(ProblemError::Empty);
        }
        let scene = Scene::new(inst.table, radius).with_reach(inst.robot.reach);
        check_arrangement(&scene, "start", &inst.start)?;
        check_arrangement(&scene, "goal", &inst.goal)?;
        if let Some(stop) = inst.robot.stop_cost {
            finite("robot.stop_cost", stop)?;
            if stop < 0.0 {
                return Err(ProblemError::NegativeStopCost(stop));
            }
            if inst.robot.reach.is_none() {
                return Err(ProblemError::StopCostWithoutReach);
            }
        }
        if let Some(reach) = inst.robot.reach {
            positive("robot.reach", reach)?;
            if inst.robot.model != RobotModel::Mobile {
                return Err(ProblemError::ReachNotMobile(inst.robot.model));
            }
            for (which, arr) in [("start", &inst.start), ("goal", &inst.goal)] {
                if let Err(index) = crate::stands::reach_sets(&inst.table, arr, reach) {
                    return Err(ProblemError::Unreachable {
                        which,
                        index,
                        pos: arr[index],
                        reach,
                    });
                }
            }
        }
        Ok(Self {
            scene,
            manipulation_cost: mc,
            robot: inst.robot,
            start: inst.start,
            goal: inst.goal,
        })
    }

    /// Parses and validates instance JSON. Never panics on bad input.
    pub fn from_json(text: &str) -> Result<Self, ProblemError> {
        let inst: Instance =
            serde_json::from_str(text).map_err(|e| ProblemError::Json(e.to_string()))?;
        Self::new(inst)
    }

    /// The same problem started from another (valid) arrangement and robot pose, as the
    /// executor needs after the world deviated from the plan.
    pub fn with_start(&self, start: Vec<Point>, robot_start: Point) -> Result<Self, ProblemError> {
        let mut inst = self.to_instance();
        inst.start = start;
        inst.robot.start = robot_start;
        Self::new(inst)
    }

    pub fn to_instance(&self) -> Instance {
        Instance {
            table: self.scene.table,
            radius: self.scene.radius,
            manipulation_cost: self.manipulation_cost,
            robot: self.robot,
            start: self.start.clone(),
            goal: self.goal.clone(),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.to_instance()).expect("instance serialises")
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    pub fn table(&self) -> Table {
        self.scene.table
    }
    pub fn radius(&self) -> f64 {
        self.scene.radius
    }
    pub fn manipulation_cost(&self) -> f64 {
        self.manipulation_cost
    }
    pub fn robot(&self) -> Robot {
        self.robot
    }
    /// The mobile base's reach when the instance gives one (the reach model,
    /// [`crate::stands`]); `None`: closest-edge.
    pub fn reach(&self) -> Option<f64> {
        self.robot.reach
    }
    pub fn start(&self) -> &[Point] {
        &self.start
    }
    pub fn goal(&self) -> &[Point] {
        &self.goal
    }
    pub fn len(&self) -> usize {
        self.start.len()
    }
    pub fn is_empty(&self) -> bool {
        self.start.is_empty()
    }
    /// The cost model the instance's robot implies.
    pub fn cost_model(&self) -> CostModel {
        CostModel::for_robot(self.robot.model, self.scene.table, self.manipulation_cost)
    }

    /// What `actions` cost from the robot's start under the instance's model: the cost
    /// model's (Eq. A.1) without a reach; with one, through the stands each action names
    /// (`Err` names an action with a stand missing or off the perimeter).
    pub fn plan_cost(&self, actions: &[crate::Action]) -> Result<f64, String> {
        match self.reach_model() {
            None => Ok(self.cost_model().plan_cost(self.robot.start, actions)),
            Some(m) => m.plan_cost(self.robot.start, actions),
        }
    }

    /// The lower bound of [`CostModel::transit_bound`] on any plan from `robot` and
    /// arrangement `current` (the problem's start: [`Problem::lower_bound`]).
    pub fn transit_bound_from(&self, robot: Point, current: &[Point]) -> f64 {
        self.cost_model()
            .transit_bound(robot, current, &self.goal, self.scene.radius)
    }

    /// A lower bound on the cost of every valid plan from `robot` and `current`:
    /// [`Problem::transit_bound_from`] plus [`CostModel::cycle_charge`] for each cycle of
    /// the dependency graph's [`CyclePacking`] (the argument is there). Admissible, but not
    /// consistent: a move into a buffer can break a cycle and so drop `MC + 2R` while the
    /// move's cost covers only `MC` of it beyond what the transit bound already takes, so a
    /// search applies it with pathmax (a child's `f` is at least its parent's).
    ///
    /// For the mobile robot it also adds [`CostModel::balance_excess`], the perimeter balance
    /// bound's excess over the approach (the walking back that carries in one direction
    /// force); it is not consistent either.
    ///
    /// With a reach ([`Problem::reach_model`]) the closest-edge terms do not hold (a base
    /// that works from where it stands walks less): the bound is then
    /// [`ReachModel::bound`] from the stand at `robot`'s closest edge point.
    pub fn lower_bound_from(&self, robot: Point, current: &[Point]) -> f64 {
        let cycles = CyclePacking::of(&self.scene, current, &self.goal).count;
        match self.reach_model() {
            Some(m) => self.reach_bound_with(
                &m,
                self.scene.table.closest_edge(robot).arc,
                current,
                cycles,
            ),
            None => self.lower_bound_with(robot, current, cycles),
        }
    }

    /// The reach model of a robot with a reach; `None` without one (closest-edge).
    pub fn reach_model(&self) -> Option<ReachModel> {
        self.robot.reach.map(|reach| ReachModel {
            table: self.scene.table,
            reach,
            manipulation_cost: self.manipulation_cost,
            stop_cost: self.robot.stop_cost.unwrap_or(0.0),
        })
    }

    /// [`ReachModel::bound`] for a base standing at perimeter arc `from` with `current`
    /// left, the packing's cycle count known.
    pub fn reach_bound_with(
        &self,
        m: &ReachModel,
        from: f64,
        current: &[Point],
        cycles: usize,
    ) -> f64 {
        let away: Vec<(Point, Point)> = current
            .iter()
            .zip(&self.goal)
            .filter(|(p, g)| !p.same_place(**g))
            .map(|(p, g)| (*p, *g))
            .collect();
        let sets: Vec<_> = away
            .iter()
            .flat_map(|(p, g)| [m.sets(*p), m.sets(*g)])
            .collect();
        m.bound(from, away.len(), cycles, sets.iter().map(Vec::as_slice))
    }

    /// The closest-edge [`Problem::lower_bound_from`] with the packing's cycle count already
    /// known (for a robot with a reach, [`Problem::reach_bound_with`] is the bound).
    pub fn lower_bound_with(&self, robot: Point, current: &[Point], cycles: usize) -> f64 {
        self.cycle_bound_with(robot, current, cycles)
            + self.cost_model().balance_excess(robot, current, &self.goal)
    }

    /// The bound without the mobile balance term: the transit bound plus the cycle term
    /// (what STRAP's children get incrementally).
    pub fn cycle_bound_with(&self, robot: Point, current: &[Point], cycles: usize) -> f64 {
        self.transit_bound_from(robot, current)
            + cycles as f64 * self.cost_model().cycle_charge(self.scene.radius)
    }

    /// A lower bound on the cost of every valid plan of this problem
    /// ([`Problem::lower_bound_from`] the start).
    pub fn lower_bound(&self) -> f64 {
        self.lower_bound_from(self.robot.start, &self.start)
    }
}
