//! Between the robot's world (metres, named objects, base poses) and the planner's problem
//! (planner units, indexed disks, the base as a point on the table's edge).
//!
//! Objects are indexed by name in sorted order, so the same scene always gives the same
//! problem. Objects the task does not name keep their observed pose as goal (they are
//! obstacles that may still be moved out of the way and back). An object already within
//! `tolerances.at_goal` of its goal gets its observed pose as goal, so noise never makes the
//! planner move it by a millimetre.

use crate::capabilities::Manipulation;
use crate::config::{Config, Stands};
use planner::problem::{Instance, Robot};
use planner::scene::Table;
use planner::{Point, RobotModel};
use protocol::Pose2;
use protocol::Xy;
use protocol::operator::Task;
use protocol::robot::Observation;
use protocol::robot::ObservedObject;
use rearrange_types::wrap_angle;
use robot_description::clearance::{Gripper, Surroundings};
use robot_description::kinematics::IkOptions;
use robot_description::reach::ReachDisk;
use robot_description::table::YawChoice;
use robot_description::{Chain, GraspTarget, PlannerUnits, TableError};
use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};

/// Unit conversion and scene questions for one configuration.
#[derive(Clone, Debug)]
pub struct World {
    pub cfg: Config,
    pub chain: Chain,
    /// The gripper's collision boxes, open `gripper.open_width`; `Err` (a configuration
    /// `Config::check` refuses) refuses every grasp with the reason.
    pub gripper: Result<Gripper, String>,
    /// The arm's reach from a stand at this table ([`World::reach_disk`]), measured once
    /// and shared by clones.
    disk: Arc<OnceLock<ReachDisk>>,
}

/// A manipulation worked out: it, the yaw rule it took, and the objects the yaws it
/// refused would have touched.
pub type Resolved = (Manipulation, YawChoice, Vec<String>);

/// Why no manipulation: the error, and the objects refused yaws would have touched
/// (boxed: the error is large).
pub type Unresolved = Box<(TableError, Vec<String>)>;

/// A problem built from an observation, with the index -> name map.
#[derive(Clone, Debug)]
pub struct Built {
    pub instance: Instance,
    pub names: Vec<String>,
    /// `stands = "reach"` but planned closest-edge: why (a point no stand reaches).
    pub closest_edge_because: Option<String>,
}

impl World {
    pub fn new(cfg: Config) -> Self {
        let gripper = Gripper::fetch(cfg.gripper.open_width).map_err(|e| e.to_string());
        Self {
            cfg,
            chain: Chain::fetch(),
            gripper,
            disk: Arc::default(),
        }
    }

    /// The disk around a stand's foot on the table's perimeter within which the arm makes
    /// every overhand grasp, for this table's height and these objects
    /// (`robot_description::reach::reach_disk`; about a second of IK, once).
    pub fn reach_disk(&self) -> ReachDisk {
        *self.disk.get_or_init(|| {
            robot_description::reach::reach_disk(
                &self.chain,
                self.cfg.table.height,
                self.cfg.objects.height,
                self.cfg.objects.pregrasp_height,
                self.cfg.objects.radius,
                &self.cfg.approach,
            )
        })
    }

    /// The planner's `robot.reach` (planner units): the reach disk less
    /// `planning.reach_margin`; `None` with `stands = "closest_edge"` or when the margin
    /// leaves nothing.
    pub fn planner_reach(&self) -> Option<f64> {
        if self.cfg.planning.stands != Stands::Reach {
            return None;
        }
        let r = self.reach_disk().radius - self.cfg.planning.reach_margin;
        (r > 0.0).then(|| r / self.cfg.metres_per_unit)
    }

    fn units(&self) -> PlannerUnits {
        PlannerUnits {
            metres_per_unit: self.cfg.metres_per_unit,
        }
    }

    pub fn planner_table(&self) -> Table {
        Table {
            width: self.cfg.table.width / self.cfg.metres_per_unit,
            height: self.cfg.table.depth / self.cfg.metres_per_unit,
        }
    }

    pub fn to_planner(&self, p: Xy) -> Point {
        let q = self.cfg.table.world_to_planner(p, self.units());
        Point::new(q[0], q[1])
    }

    pub fn to_world(&self, p: Point) -> Xy {
        self.cfg.table.planner_to_world([p.x, p.y], self.units())
    }

    /// The base as the mobile model sees it: its point on the table's boundary by the one
    /// closest-edge rule (a base stands outside the table, so this is its clamped position;
    /// one reported inside is pushed to the nearest edge).
    pub fn robot_start(&self, base: &Pose2) -> Point {
        let p = self.to_planner([base.x, base.y]);
        self.planner_table().closest_edge(p).point
    }

    /// The base's walk (m) from `a` to `b` by the mobile model: each pose's closest-edge
    /// point on the table's perimeter, the shorter way round (what the plans' walk terms
    /// count; a base that leaves the perimeter's path walks at least this).
    pub fn walk(&self, a: &Pose2, b: &Pose2) -> f64 {
        let t = self.planner_table();
        let arc = |p: &Pose2| t.closest_edge(self.to_planner([p.x, p.y])).arc;
        planner::stands::walk(&t, arc(a), arc(b)) * self.cfg.metres_per_unit
    }

    /// Checks a task before accepting it: unique names, finite goals on the table, goals
    /// apart from each other.
    pub fn check_task(&self, task: &Task) -> Result<(), String> {
        if task.goals.is_empty() {
            return Err(format!("task {} has no goals", task.task_id));
        }
        if task.goals.len() > protocol::limits::MAX_OBJECTS {
            return Err(format!(
                "task {} has {} goals; at most {} objects a task",
                task.task_id,
                task.goals.len(),
                protocol::limits::MAX_OBJECTS
            ));
        }
        task.header
            .expect("the task's goals", protocol::MAP_FRAME)
            .map_err(|e| e.to_string())?;
        let r = self.cfg.objects.radius;
        let mut seen = BTreeMap::new();
        for g in &task.goals {
            if seen.insert(g.name.clone(), g.position).is_some() {
                return Err(format!("object `{}` has two goals", g.name));
            }
            if !g.position.iter().all(|x| x.is_finite()) {
                return Err(format!(
                    "goal of `{}` is not finite: {:?}",
                    g.name, g.position
                ));
            }
            let t = self.cfg.table.to_table(g.position);
            let (w, d) = (self.cfg.table.width, self.cfg.table.depth);
            if t[0] < r - 1e-9 || t[0] > w - r + 1e-9 || t[1] < r - 1e-9 || t[1] > d - r + 1e-9 {
                return Err(format!(
                    "goal of `{}` at {:?} puts the object off the table",
                    g.name, g.position
                ));
            }
        }
        let goals: Vec<_> = task.goals.iter().collect();
        for (i, a) in goals.iter().enumerate() {
            for b in &goals[i + 1..] {
                let d = (a.position[0] - b.position[0]).hypot(a.position[1] - b.position[1]);
                if d < 2.0 * r {
                    return Err(format!(
                        "goals of `{}` and `{}` overlap ({d:.3} m apart, disks need {:.3} m)",
                        a.name,
                        b.name,
                        2.0 * r
                    ));
                }
            }
        }
        Ok(())
    }

    /// Names of task objects that are not within `at_goal` of their goal in `obs`.
    pub fn not_at_goal(&self, obs: &Observation, task: &Task) -> Vec<String> {
        task.goals
            .iter()
            .filter(|g| {
                obs.objects
                    .iter()
                    .find(|o| o.name == g.name)
                    .is_none_or(|o| dist(o.position, g.position) > self.cfg.at_goal_tolerance())
            })
            .map(|g| g.name.clone())
            .collect()
    }

    /// The observation with objects seen over the table's edge pulled onto it, and objects
    /// seen overlapping pushed apart, each pair along the line between their centres to
    /// `2R` + 1 mm (and kept on the table), with the names of those moved; `Err` naming
    /// the object or the pair when an overhang or an overlap is deeper than
    /// `tolerances.overlap_noise` (that is not noise). An object put down near the edge
    /// and seen from another stand can come out a few millimetres over it: the stands'
    /// localisation errors differ.
    pub fn separate(&self, obs: &Observation) -> Result<(Observation, Vec<String>), String> {
        let r = self.cfg.objects.radius;
        let want = 2.0 * r + 0.001;
        let limit = self.cfg.tolerances.overlap_noise;
        let mut out = obs.clone();
        let mut moved = std::collections::BTreeSet::new();
        let (w, d) = (self.cfg.table.width, self.cfg.table.depth);
        for o in &mut out.objects {
            let t = self.cfg.table.to_table(o.position);
            let over = [r - t[0], t[0] - (w - r), r - t[1], t[1] - (d - r)]
                .into_iter()
                .fold(0.0, f64::max);
            if over > limit {
                return Err(format!(
                    "`{}` is seen {over:.3} m over the table's edge, more than perception \
                     noise ({limit} m)",
                    o.name
                ));
            }
            if over > 0.0 {
                o.position = self.on_table(o.position);
                moved.insert(o.name.clone());
            }
        }
        let n = out.objects.len();
        for i in 0..n {
            for j in i + 1..n {
                let d = dist(out.objects[i].position, out.objects[j].position);
                if d < want && want - d > limit {
                    return Err(format!(
                        "`{}` and `{}` are seen {:.3} m apart, {:.3} m deeper than perception \
                         noise ({limit} m)",
                        out.objects[i].name,
                        out.objects[j].name,
                        d,
                        want - d - limit
                    ));
                }
            }
        }
        // A few passes: pushing one pair apart can close another.
        for _ in 0..20 {
            let mut any = false;
            for i in 0..n {
                for j in i + 1..n {
                    let (a, b) = (out.objects[i].position, out.objects[j].position);
                    let d = dist(a, b);
                    if d >= want {
                        continue;
                    }
                    let (ux, uy) = if d > 1e-9 {
                        ((b[0] - a[0]) / d, (b[1] - a[1]) / d)
                    } else {
                        (1.0, 0.0)
                    };
                    let h = (want - d) / 2.0 + 1e-6;
                    out.objects[i].position = self.on_table([a[0] - ux * h, a[1] - uy * h]);
                    out.objects[j].position = self.on_table([b[0] + ux * h, b[1] + uy * h]);
                    moved.insert(out.objects[i].name.clone());
                    moved.insert(out.objects[j].name.clone());
                    any = true;
                }
            }
            if !any {
                return Ok((out, moved.into_iter().collect()));
            }
        }
        Err("overlapping objects could not be pushed apart on the table".into())
    }

    /// `p` moved, if needed, so a disk there is wholly on the table.
    fn on_table(&self, p: Xy) -> Xy {
        let r = self.cfg.objects.radius + 1e-6;
        let t = self.cfg.table.to_table(p);
        let c = [
            t[0].clamp(r, self.cfg.table.width - r),
            t[1].clamp(r, self.cfg.table.depth - r),
        ];
        self.cfg.table.to_world(c)
    }

    /// The planner problem from an observation (nothing held) and a task.
    pub fn problem(&self, obs: &Observation, task: &Task) -> Result<Built, String> {
        let mut objs: Vec<_> = obs.objects.iter().collect();
        objs.sort_by(|a, b| a.name.cmp(&b.name));
        for w in objs.windows(2) {
            if w[0].name == w[1].name {
                return Err(format!("perception reports `{}` twice", w[0].name));
            }
        }
        for g in &task.goals {
            if !objs.iter().any(|o| o.name == g.name) {
                return Err(format!("object `{}` is not on the table", g.name));
            }
        }
        let mut start = Vec::new();
        let mut goal = Vec::new();
        let mut names = Vec::new();
        for o in &objs {
            let s = self.to_planner(o.position);
            let g = match task.goals.iter().find(|g| g.name == o.name) {
                Some(g) if dist(o.position, g.position) > self.cfg.at_goal_tolerance() => {
                    self.to_planner(g.position)
                }
                _ => s,
            };
            start.push(s);
            goal.push(g);
            names.push(o.name.clone());
        }
        let mut instance = Instance {
            table: self.planner_table(),
            radius: self.cfg.objects.radius / self.cfg.metres_per_unit,
            manipulation_cost: self.cfg.planning.manipulation_cost_m / self.cfg.metres_per_unit,
            robot: Robot {
                model: RobotModel::Mobile,
                start: self.robot_start(&obs.robot),
                reach: self.planner_reach(),
                stop_cost: self
                    .planner_reach()
                    .map(|_| self.cfg.planning.stop_cost_m / self.cfg.metres_per_unit),
            },
            start,
            goal,
        };
        let mut closest_edge_because = None;
        let mut checked = planner::Problem::new(instance.clone());
        if let Err(e @ planner::ProblemError::Unreachable { index, .. }) = &checked
            && instance.robot.reach.is_some()
        {
            // The paper's model then stands the base at the point's closest edge point,
            // where the IK decides: the disk is what the arm reaches in every direction,
            // so a point beyond it may still be reached from some stand.
            let named = names
                .get(*index)
                .map_or(String::new(), |n| format!(" (`{n}`)"));
            closest_edge_because = Some(format!("{e}{named}"));
            instance.robot.reach = None;
            instance.robot.stop_cost = None;
            checked = planner::Problem::new(instance.clone());
        }
        checked.map_err(|e| {
            let index: Vec<String> = names
                .iter()
                .enumerate()
                .map(|(i, n)| format!("{i}={n}"))
                .collect();
            format!(
                "the observed scene is not plannable: {e} (objects {})",
                index.join(", ")
            )
        })?;
        Ok(Built {
            instance,
            names,
            closest_edge_because,
        })
    }

    /// Where the base may stand for `p`, best first, at most `retries.approach_poses`
    /// (`robot_description::TableGeometry::approach_candidates`, shifted
    /// `retries.approach_shift` along the edge).
    pub fn approach_candidates(&self, p: Xy) -> Result<Vec<Pose2>, TableError> {
        let mut c = self.cfg.table.approach_candidates(
            p,
            &self.cfg.approach,
            self.cfg.retries.approach_shift,
        )?;
        c.truncate(self.cfg.retries.approach_poses.max(1) as usize);
        Ok(c)
    }

    /// Points over the whole table top (world frame) for a camera to look at, one image
    /// each: the centres of a grid of cells at most [`SCAN_CELL_M`] on a side, row by row,
    /// each row the other way (the head sweeps rather than jumps back).
    pub fn scan_points(&self) -> Vec<Xy> {
        let t = &self.cfg.table;
        let nx = (t.width / SCAN_CELL_M).ceil().max(1.0) as usize;
        let ny = (t.depth / SCAN_CELL_M).ceil().max(1.0) as usize;
        let mut out = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for k in 0..nx {
                let i = if j % 2 == 0 { k } else { nx - 1 - k };
                let p = [
                    (i as f64 + 0.5) * t.width / nx as f64,
                    (j as f64 + 0.5) * t.depth / ny as f64,
                ];
                out.push(t.to_world(p));
            }
        }
        out
    }

    /// Where to look for an object from, other than `here`: the stand facing the middle of
    /// each side of the table, nearest to `here` first (by straight distance; ties in the
    /// sides' order), the side `here` faces left out.
    pub fn search_stands(&self, here: &Pose2) -> Vec<Pose2> {
        let t = &self.cfg.table;
        let mids = [
            [t.width / 2.0, 0.0],
            [t.width, t.depth / 2.0],
            [t.width / 2.0, t.depth],
            [0.0, t.depth / 2.0],
        ];
        let mut stands: Vec<Pose2> = mids
            .iter()
            .filter_map(|m| t.approach_pose(t.to_world(*m), &self.cfg.approach).ok())
            .collect();
        let d = |p: &Pose2| (p.x - here.x).hypot(p.y - here.y);
        // The side `here` works from is the one already scanned.
        if let Some((i, _)) = stands
            .iter()
            .enumerate()
            .min_by(|a, b| d(a.1).total_cmp(&d(b.1)))
        {
            stands.remove(i);
        }
        stands.sort_by(|a, b| d(a).total_cmp(&d(b)));
        stands
    }

    /// A plan's stand point (table frame, planner units) as a world pose; `None` if it is
    /// not finite.
    pub fn stand_point(&self, p: Pose2) -> Option<Pose2> {
        if !p.is_finite() {
            return None;
        }
        let s = self.cfg.metres_per_unit;
        Some(
            self.cfg
                .table
                .stand_pose([p.x * s, p.y * s], p.yaw, &self.cfg.approach),
        )
    }

    /// Resolves a pick (`picking`) or place of `object` at `p` from `base` through the IK
    /// and the grasp clearance check against `seen` (the objects on the table): the first
    /// yaw of `robot_description::table::GRASP_YAWS`, from the `turn`-th on, that the arm
    /// reaches and the open fingers and descending gripper clear by
    /// `objects.finger_clearance`. For a pick the object itself only has to fit between the
    /// fingers; for a place it is in the gripper, not on the table. Also returns the objects
    /// that refused yaws would have touched (once per refusal).
    pub fn manipulation(
        &self,
        base: &Pose2,
        object: &str,
        p: Xy,
        turn: usize,
        seen: &[ObservedObject],
        picking: bool,
    ) -> Result<Resolved, Unresolved> {
        let objects: Vec<(&str, Xy)> = seen
            .iter()
            .filter(|o| picking || o.name != object)
            .map(|o| (o.name.as_str(), o.position))
            .collect();
        let around = Surroundings {
            table: &self.cfg.table,
            objects: &objects,
            radius: self.cfg.objects.radius,
            height: self.cfg.objects.height,
            margin: self.cfg.objects.finger_clearance,
            target: picking.then_some(object),
        };
        let sweep = self.cfg.objects.pregrasp_height;
        // The objects a refused yaw would have touched, for the recovery that moves one.
        let hit = std::cell::RefCell::new(Vec::<String>::new());
        let clear = |t: &GraspTarget| match &self.gripper {
            Ok(g) => match g.contact(&t.pose(), sweep, &around) {
                None => Ok(()),
                Some(c) => {
                    if let robot_description::clearance::Obstacle::Object(n) = &c.obstacle {
                        hit.borrow_mut().push(n.clone());
                    }
                    Err(c.to_string())
                }
            },
            Err(e) => Err(format!("no gripper model: {e}")),
        };
        let (g, choice) = self
            .cfg
            .table
            .overhand_grasp_clear(
                &self.chain,
                base,
                p,
                self.cfg.objects.height,
                self.cfg.objects.pregrasp_height,
                &IkOptions::default(),
                turn,
                &clear,
            )
            .map_err(|e| Box::new((e, hit.take())))?;
        let d = self
            .cfg
            .table
            .descent(
                &self.chain,
                &g,
                self.cfg.objects.pregrasp_height,
                self.cfg.objects.descent_step,
                &IkOptions::default(),
            )
            .map_err(|e| Box::new((e, Vec::new())))?;
        let arr = |q: &robot_description::Joints| {
            let mut a = [0.0; 8];
            a.copy_from_slice(q.as_slice());
            a
        };
        let m = Manipulation {
            object: object.into(),
            position: p,
            yaw: wrap_angle(base.yaw + g.target.yaw),
            joints: self.chain.joint_names(),
            pregrasp: arr(&g.pregrasp),
            descent: d.iter().map(arr).collect(),
        };
        Ok((m, choice, hit.into_inner()))
    }

    /// Where retry `attempt` (1 = the first retry) aims a grasp at an object seen at `p`
    /// from `base`: `retries.grasp_offset` off the seen centre, in turn further from the
    /// base, nearer, to its left, to its right (then round again). A miss that a fresh look
    /// does not explain is most often the detector's error along one axis; stepping around
    /// the seen centre covers it, and 1 cm of clearance per finger (10 cm open, 8 cm object)
    /// leaves room for an 8 mm step. `attempt` 0 is the seen centre.
    pub fn grasp_target(&self, base: &Pose2, p: Xy, attempt: u32) -> Xy {
        let d = self.cfg.retries.grasp_offset;
        if attempt == 0 || d == 0.0 {
            return p;
        }
        let (dx, dy) = (p[0] - base.x, p[1] - base.y);
        let n = dx.hypot(dy);
        let (ux, uy) = if n > 1e-9 {
            (dx / n, dy / n)
        } else {
            (base.yaw.cos(), base.yaw.sin())
        };
        // (along the bearing, to its left) in units of d.
        let (a, l) = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)][(attempt as usize - 1) % 4];
        [p[0] + d * (a * ux - l * uy), p[1] + d * (a * uy + l * ux)]
    }

    /// Free spots to put a held object down, best first: `preferred` (if free), then table
    /// points on a grid, nearest to `base` first. Free = on the table and `2R` + 5 mm clear of
    /// every observed object; reachability is left to the caller's IK.
    pub fn free_spots(&self, obs: &Observation, base: &Pose2, preferred: Option<Xy>) -> Vec<Xy> {
        let r = self.cfg.objects.radius;
        let clear = 2.0 * r + 0.005;
        let (w, d) = (self.cfg.table.width, self.cfg.table.depth);
        let free = |p: Xy| obs.objects.iter().all(|o| dist(o.position, p) >= clear);
        let mut out = Vec::new();
        if let Some(p) = preferred.filter(|&p| free(p)) {
            out.push(p);
        }
        let step = r;
        let mut grid = Vec::new();
        let mut x = r + 0.005;
        while x <= w - r - 0.005 {
            let mut y = r + 0.005;
            while y <= d - r - 0.005 {
                let p = self.cfg.table.to_world([x, y]);
                if free(p) {
                    grid.push(p);
                }
                y += step;
            }
            x += step;
        }
        grid.sort_by(|a, b| dist(*a, [base.x, base.y]).total_cmp(&dist(*b, [base.x, base.y])));
        out.extend(grid);
        out
    }
}

/// The largest side of a [`World::scan_points`] cell (m): about what the Fetch's head
/// camera covers of a table top at arm's length.
pub const SCAN_CELL_M: f64 = 0.4;

/// Written once, in the perception filter, the module at the bottom of the executor.
pub use crate::perception::dist;
