//! Instance sources: seeded random generation and the published TRLB arrangement files.

use crate::geometry::Point;
use crate::problem::{Instance, Problem, ProblemError, Robot, RobotModel};
use crate::rng::Rng;
use crate::scene::{Scene, Table};
use serde::Deserialize;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum InstanceError {
    #[error("{0}")]
    Problem(#[from] ProblemError),
    #[error("{0}")]
    Invalid(String),
    #[error(
        "could not place {placed} of {n} disks at density {density} after {tries} restarts; the density is too close to jamming for rejection sampling"
    )]
    TooDense {
        n: usize,
        placed: usize,
        density: f64,
        tries: usize,
    },
}

/// Parameters of a generated instance.
#[derive(Clone, Debug)]
pub struct GenSpec {
    pub objects: usize,
    /// `D = n * pi * R^2 / (W * H)`.
    pub density: f64,
    pub table: Table,
    pub robot: RobotModel,
    /// Default: the middle of the table's near (y = 0) edge.
    pub robot_start: Option<Point>,
    pub manipulation_cost: f64,
    pub seed: u64,
    /// A mobile robot's reach (`robot.reach`): the instance carries it, and every start
    /// and goal is drawn where some stand reaches (`Scene::with_reach`; without one, the
    /// draws are the same as ever).
    pub reach: Option<f64>,
    /// With a reach, what a stop at another stand costs (`robot.stop_cost`).
    pub stop_cost: Option<f64>,
}

/// Radius that gives `n` disks density `d` on the table.
pub fn radius_for_density(n: usize, d: f64, table: Table) -> f64 {
    (d * table.width * table.height / (std::f64::consts::PI * n as f64)).sqrt()
}

/// The default robot start: middle of the near edge, for both robot models.
pub fn default_robot_start(table: Table) -> Point {
    Point::new(table.width / 2.0, 0.0)
}

/// Random sequential placement of `n` disks, each kept `margin` clear of the others and of
/// the edges; restarts the arrangement when a disk cannot be placed.
fn random_arrangement(
    scene: &Scene,
    n: usize,
    density: f64,
    rng: &mut Rng,
) -> Result<Vec<Point>, InstanceError> {
    const RESTARTS: usize = 200;
    const TRIES_PER_DISK: usize = 20_000;
    let mut best = 0;
    for _ in 0..RESTARTS {
        let mut pts: Vec<Point> = Vec::with_capacity(n);
        'disk: while pts.len() < n {
            for _ in 0..TRIES_PER_DISK {
                let p = scene.sample(rng);
                if scene.clear_among(p, pts.iter().copied()) {
                    pts.push(p);
                    continue 'disk;
                }
            }
            break;
        }
        if pts.len() == n {
            return Ok(pts);
        }
        best = best.max(pts.len());
    }
    Err(InstanceError::TooDense {
        n,
        placed: best,
        density,
        tries: RESTARTS,
    })
}

/// A seeded random instance: start and goal drawn independently.
pub fn generate(spec: &GenSpec) -> Result<Problem, InstanceError> {
    if spec.objects == 0 {
        return Err(InstanceError::Invalid(
            "--objects must be at least 1".into(),
        ));
    }
    if !(spec.density > 0.0 && spec.density < 0.9) {
        return Err(InstanceError::Invalid(format!(
            "--density must be in (0, 0.9), got {}",
            spec.density
        )));
    }
    let radius = radius_for_density(spec.objects, spec.density, spec.table);
    let scene = Scene::new(spec.table, radius).with_reach(spec.reach);
    let mut rng = Rng::seed_from_u64(spec.seed);
    let start = random_arrangement(&scene, spec.objects, spec.density, &mut rng)?;
    let goal = random_arrangement(&scene, spec.objects, spec.density, &mut rng)?;
    Ok(Problem::new(Instance {
        table: spec.table,
        radius,
        manipulation_cost: spec.manipulation_cost,
        robot: Robot {
            model: spec.robot,
            start: spec.robot_start.unwrap_or(default_robot_start(spec.table)),
            reach: spec.reach,
            stop_cost: spec.stop_cost,
        },
        start,
        goal,
    })?)
}

/// One published TRLB arrangement file.
#[derive(Debug, Deserialize)]
pub struct TrlbFile {
    #[serde(rename = "Object_Radius")]
    pub object_radius: f64,
    #[serde(rename = "Object_Shape", default)]
    pub object_shape: Option<String>,
    #[serde(rename = "Workspace_Height")]
    pub workspace_height: f64,
    #[serde(rename = "Workspace_Width")]
    pub workspace_width: f64,
    #[serde(rename = "number_of_objects")]
    pub number_of_objects: usize,
    #[serde(rename = "point_list")]
    pub point_list: Vec<Point>,
}

impl TrlbFile {
    pub fn from_json(text: &str, name: &str) -> Result<Self, InstanceError> {
        let f: TrlbFile = serde_json::from_str(text)
            .map_err(|e| InstanceError::Invalid(format!("{name}: malformed TRLB file: {e}")))?;
        if f.point_list.len() != f.number_of_objects {
            return Err(InstanceError::Invalid(format!(
                "{name}: number_of_objects is {} but point_list has {} points",
                f.number_of_objects,
                f.point_list.len()
            )));
        }
        if let Some(shape) = &f.object_shape
            && shape != "disc"
        {
            return Err(InstanceError::Invalid(format!(
                "{name}: Object_Shape `{shape}` is not supported (only `disc`)"
            )));
        }
        Ok(f)
    }
}

/// Builds an instance from a start and a goal TRLB file (object i is index i in both).
pub fn from_trlb(
    start: &TrlbFile,
    goal: &TrlbFile,
    robot: RobotModel,
    robot_start: Option<Point>,
) -> Result<Problem, InstanceError> {
    if start.number_of_objects != goal.number_of_objects {
        return Err(InstanceError::Invalid(format!(
            "start has {} objects, goal has {}",
            start.number_of_objects, goal.number_of_objects
        )));
    }
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
    if !same(start.object_radius, goal.object_radius)
        || !same(start.workspace_width, goal.workspace_width)
        || !same(start.workspace_height, goal.workspace_height)
    {
        return Err(InstanceError::Invalid(
            "start and goal files differ in radius or workspace size".into(),
        ));
    }
    let table = Table {
        width: start.workspace_width,
        height: start.workspace_height,
    };
    Ok(Problem::new(Instance {
        table,
        radius: start.object_radius,
        manipulation_cost: 1.0,
        robot: Robot {
            model: robot,
            start: robot_start.unwrap_or(default_robot_start(table)),
            reach: None,
            stop_cost: None,
        },
        start: start.point_list.clone(),
        goal: goal.point_list.clone(),
    })?)
}

/// Reads a pair of TRLB files from disk.
pub fn load_trlb_pair(
    start: &std::path::Path,
    goal: &std::path::Path,
    robot: RobotModel,
) -> Result<Problem, InstanceError> {
    let read = |p: &std::path::Path| {
        std::fs::read_to_string(p)
            .map_err(|e| InstanceError::Invalid(format!("{}: {e}", p.display())))
            .and_then(|t| TrlbFile::from_json(&t, &p.display().to_string()))
    };
    from_trlb(&read(start)?, &read(goal)?, robot, None)
}

/// What the library's unit tests draw their instances and first plans from (written once).
#[cfg(test)]
pub(crate) mod test_support {
    use super::{GenSpec, generate};
    use crate::budget::{Budget, Planner};
    use crate::plan::Action;
    use crate::problem::{Problem, RobotModel};
    use crate::scene::Table;

    /// A generated instance on the 1000 x 1000 table, manipulation cost 1, no reach.
    pub(crate) fn generated(objects: usize, density: f64, robot: RobotModel, seed: u64) -> Problem {
        generate(&GenSpec {
            objects,
            density,
            table: Table {
                width: 1000.0,
                height: 1000.0,
            },
            robot,
            robot_start: None,
            manipulation_cost: 1.0,
            seed,
            reach: None,
            stop_cost: None,
        })
        .expect("a generated instance")
    }

    /// The local searches' `costed` with no stands: the plan as it is, at its cost from the
    /// robot's start.
    pub(crate) fn plan_costed(
        p: &Problem,
    ) -> impl Fn(Vec<Action>) -> Option<(Vec<Action>, f64)> + '_ {
        move |a: Vec<Action>| {
            let c = p.cost_model().plan_cost(p.robot().start, &a);
            Some((a, c))
        }
    }

    /// The validator's cost of `actions` for `p` (it panics, naming the violation, when
    /// they are not a valid plan).
    pub(crate) fn validated(p: &Problem, actions: &[Action], cost: f64) -> f64 {
        let plan = crate::plan::Plan {
            algorithm: "test".into(),
            cost,
            actions: actions.to_vec(),
            stats: crate::plan::Stats::new(),
        };
        crate::validate::validate(p, &plan).expect("a valid plan")
    }

    /// TRLB's plan for `p` with this seed (2,000 tree attempts at most).
    pub(crate) fn trlb_plan(p: &Problem, seed: u64) -> Vec<Action> {
        let trlb = crate::trlb::Trlb {
            seed,
            ..Default::default()
        };
        trlb.solve(p, &Budget::unlimited().with_iterations(2_000))
            .into_plan()
            .expect("a TRLB plan")
            .actions
    }
}
