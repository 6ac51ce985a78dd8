//! ORLA* (Gao et al., "ORLA*: Mobile Manipulator-Based Object Rearrangement with Lazy A*"),
//! the paper's optimal-planner baseline, reimplemented from its description.
//!
//! * **State**: each object's status, at start / at goal / in a buffer, and nothing else:
//!   no robot pose (the paper's point against it). A state is *deterministic* when no object
//!   is in a buffer, so every pose is known.
//! * **Actions** follow the same decision policy as STRAP: an object goes to its goal if that
//!   is free of every object whose pose is known, else (from its start) to a buffer whose pose
//!   is left open; a buffered object goes to its goal when free; the object just moved is not
//!   moved again.
//! * **Lazy costs**: travel through an open buffer is estimated by the triangle inequality,
//!   `d(a, b) + d(b, c) >= d(a, c)`: carrying into a buffer costs no travel and leaves the robot
//!   (for costing) where it picked; taking out of a buffer costs the direct travel from the
//!   robot to the goal. So `f` stays a lower bound.
//! * **Allocation**: when a deterministic state is popped with estimated costs, the buffers of
//!   the segment since the previous deterministic state are allocated jointly: in order of
//!   their to-buffer actions, each takes the sampled pose (uniform and near the travel's
//!   anchor points) clear of everything present during its lifetime that minimises its local
//!   travel; then the segment is locally optimised (the refinement pass of
//!   [`crate::search::refine`]). The state is re-queued with its true cost, or dropped when
//!   some buffer has no pose.
//! * **Heuristic**: Eq. A.2 over the known poses (a buffered object contributes only `MC`),
//!   plus the stationary robot's transit term (`CostModel::transit_bound`), plus the cycle
//!   term of `Problem::lower_bound_from` over the cycles among known poses, and in
//!   deterministic states (every pose known) the mobile robot's perimeter balance term
//!   (`CostModel::balance_excess`).
//!   This `h` is admissible but not consistent: a start-to-buffer move drops the object's
//!   carry term while its lazy cost is less than that term (and may break a cycle), so a
//!   state can be expanded before its cheapest path is found. Such a path is kept and the
//!   state expanded again (reopening; `reopened` in the stats counts those expansions).
//!   Unlike STRAP, no pathmax: reopening is what makes an inconsistent `h` safe here, and
//!   pathmax's ties between parent and children (broken to the larger `g`) doubled the
//!   reopenings (15,057 expansions against 8,161 on the behaviour set's stationary n = 8).
//! * **Duplicates**: a deterministic state is keyed by its status and judged on true cost
//!   (a path whose estimate is no lower than the known true cost is dropped: true costs
//!   never undercut estimates). An in-buffer state is keyed by its status *and its
//!   deterministic anchor*, and judged on its estimate and on the most buffers its path
//!   held at once since the anchor (`peak`): a path is dropped only when another to the
//!   state has no higher estimate and no higher peak. Estimates favour paths with more
//!   buffers (the lazy cost of a buffer visit is small), and without the peak the kept
//!   path to a status could be one whose buffers do not fit where another path's would
//!   (a ring of eight whose only room is one buffer at its centre had no plan). When the
//!   search would otherwise end without a plan, the dominated paths (kept aside,
//!   `shelved`) are queued (`released` in the stats), since neither estimates nor peaks say
//!   where buffers must fit.
//!   The open list is ordered by [`crate::search::best_first`] (ties in `f` to the larger
//!   `g`, then to the earlier state).
//! * **Goal attempting** (off by default, the paper's Fig. 8 variant): TRLB from every
//!   allocated deterministic state; the best complete plan prunes the open list.
//!
//! Choices where the description is open: buffers are allocated sequentially (not by a
//! joint optimiser) with 96 candidates each, then the cheapest point of a lattice with
//! spacing R / 3 when no candidate is clear (dense tables), the whole segment retried once
//! with 384; an allocated state keeps its allocation (no re-allocation when it is reached
//! again by a cheaper estimate); one iteration of the budget is one expansion.
//! The status model allows one buffer visit per object, so scenes whose every solution
//! moves an object from buffer to buffer (some dense D = 0.4 scenes) have no ORLA* plan:
//! the search then reports its space exhausted.

use crate::budget::{Budget, Improvement, Outcome, Planner, StopReason};
use crate::cost::CostModel;
use crate::deps::CyclePacking;
use crate::geometry::Point;
use crate::hash::{FastMap, FastSet};
use crate::incumbent::Incumbent;
use crate::plan::{Action, Stats};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::scene::Scene;
use crate::search::{OpenList, ancestors, refine};
use crate::trlb::{self, Query, SearchStats, TrlbConfig};

#[derive(Clone, Debug, PartialEq)]
pub struct OrlaConfig {
    /// TRLB from allocated deterministic states (the Fig. 8 variant).
    pub goal_attempting: bool,
    /// Candidate poses per buffer at allocation.
    pub alloc_samples: usize,
    pub trlb: TrlbConfig,
}

impl Default for OrlaConfig {
    fn default() -> Self {
        Self {
            goal_attempting: false,
            alloc_samples: 96,
            trlb: TrlbConfig::default(),
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct Orla {
    pub config: OrlaConfig,
    pub seed: u64,
}

/// Where an object is, as ORLA*'s state sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Status {
    AtStart,
    /// In a buffer whose pose is chosen only when the segment is allocated.
    InBuffer,
    AtGoal,
}

/// A status move: which object, from which status to which.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Move {
    object: usize,
    from: Status,
    to: Status,
}

struct Node {
    status: Vec<Status>,
    parent: Option<usize>,
    /// The status move that made this node.
    moved: Option<Move>,
    /// Estimated (or, once allocated, true) cost from the root.
    g: f64,
    /// Where the robot is taken to be, for costing the next action.
    robot: Point,
    /// For non-root nodes: the index of the previous deterministic ancestor.
    anchor: Option<usize>,
    /// The most buffers in use at once since the anchor (0 for deterministic nodes): paths
    /// to one status that needed more buffers at once are harder to allocate.
    peak: usize,
    /// For allocated deterministic nodes: the concrete actions from the root.
    actions: Option<Vec<Action>>,
}

impl Node {
    fn deterministic(&self) -> bool {
        !self.status.contains(&Status::InBuffer)
    }
}

/// An action whose buffer poses may still be open (`None`) during allocation.
#[derive(Clone, Copy, Debug)]
struct Draft {
    object: usize,
    pick: Option<Point>,
    place: Option<Point>,
}

struct Ctx<'a> {
    problem: &'a Problem,
    scene: &'a Scene,
    cm: CostModel,
    start: &'a [Point],
    goal: &'a [Point],
}

impl Ctx<'_> {
    fn pose(&self, status: &[Status], j: usize) -> Option<Point> {
        match status[j] {
            Status::AtStart => Some(self.start[j]),
            Status::AtGoal => Some(self.goal[j]),
            Status::InBuffer => None,
        }
    }

    fn goal_free(&self, status: &[Status], k: usize) -> bool {
        let others = (0..status.len())
            .filter(|&j| j != k)
            .filter_map(|j| self.pose(status, j));
        self.scene.free_among(self.goal[k], others)
    }

    /// The packed cycles of the dependency graph among the known poses (a buffered object
    /// is taken to be at its goal, so it is no vertex and blocks no one: goals are disjoint).
    fn cycles(&self, status: &[Status]) -> CyclePacking {
        CyclePacking::of(self.scene, &self.known_poses(status), self.goal)
    }

    /// Every object's pose, a buffered one taken to be at its goal (for the bound's terms,
    /// which then see it neither as a vertex nor as a blocker).
    fn known_poses(&self, status: &[Status]) -> Vec<Point> {
        (0..status.len())
            .map(|j| self.pose(status, j).unwrap_or(self.goal[j]))
            .collect()
    }

    fn h(&self, status: &[Status], robot: Point) -> f64 {
        self.h_with(status, robot, self.cycles(status).count)
    }

    /// `h` with `cycles` packed cycles among the known poses (`Problem::lower_bound_from`'s
    /// cycle term: each needs an extra action; the argument holds with buffers unknown,
    /// since the cycles are among known poses).
    fn h_with(&self, status: &[Status], robot: Point, cycles: usize) -> f64 {
        let mc = self.cm.manipulation_cost;
        let mut sum = 0.0;
        let mut approach = f64::INFINITY;
        let mut any_buffer = false;
        let mut open = 0;
        for (k, &s) in status.iter().enumerate() {
            match s {
                Status::AtStart => {
                    open += 1;
                    sum += mc + self.cm.tc(self.start[k], self.goal[k]);
                    approach = approach.min(self.cm.tc(robot, self.start[k]));
                }
                Status::InBuffer => {
                    open += 1;
                    any_buffer = true;
                    sum += mc;
                }
                Status::AtGoal => {}
            }
        }
        // The stationary transit term of `CostModel::transit_bound`: each further object
        // costs at least 2R of true travel (the lazy costs only undercharge, so `f` stays
        // below the true cost of every completion).
        let transit = self.cm.transit_per_object(self.scene.radius) * (open.max(1) - 1) as f64
            + self.cm.cycle_charge(self.scene.radius) * cycles as f64;
        if open == 0 {
            0.0
        } else if any_buffer {
            sum + transit
        } else {
            // Every pose is known: the mobile balance term applies too (it needs every
            // object's edge point).
            sum + approach
                + transit
                + self
                    .cm
                    .balance_excess(robot, &self.known_poses(status), self.goal)
        }
    }

    /// Allocates the buffers of the segment `moves` (whose buffers all live inside it),
    /// from the anchor's arrangement; `None` when some buffer has no pose.
    fn allocate(
        &self,
        anchor_arr: &[Point],
        anchor_robot: Point,
        moves: &[Move],
        samples: usize,
        rng: &mut Rng,
    ) -> Option<Vec<Action>> {
        let mut acts: Vec<Draft> = Vec::with_capacity(moves.len());
        let mut cur: Vec<Option<Point>> = anchor_arr.iter().copied().map(Some).collect();
        let mut opened: FastMap<usize, usize> = FastMap::default();
        let mut lifetimes = Vec::new();
        for (idx, m) in moves.iter().enumerate() {
            let k = m.object;
            let pick = if m.from == Status::InBuffer {
                None
            } else {
                cur[k]
            };
            let place = if m.to == Status::InBuffer {
                None
            } else {
                Some(self.goal[k])
            };
            if m.to == Status::InBuffer {
                opened.insert(k, idx);
            }
            if m.from == Status::InBuffer {
                let t = opened.remove(&k)?;
                lifetimes.push((t, idx, k));
            }
            acts.push(Draft {
                object: k,
                pick,
                place,
            });
            cur[k] = place;
        }
        if !opened.is_empty() {
            return None;
        }
        lifetimes.sort_unstable();
        for &(t, i, k) in &lifetimes {
            let b = self.buffer_pose(anchor_arr, &acts, t, i, k, samples, rng)?;
            acts[t].place = Some(b);
            acts[i].pick = Some(b);
        }
        // Every pose is known now: the first loop set all but the buffers, which the second
        // set in pairs.
        let acts: Vec<Action> = acts
            .iter()
            .map(|d| Some(Action::new(d.object, d.pick?, d.place?)))
            .collect::<Option<_>>()?;
        // Local optimisation of the segment's travel.
        let sub = self
            .problem
            .with_start(anchor_arr.to_vec(), anchor_robot)
            .ok()?;
        Some(refine::refine(&sub, &acts, samples, None, rng))
    }

    /// The pose of the buffer object `k` occupies from action `t` to action `i`: of the
    /// sampled poses (uniform and near the travel's anchor points) clear of everything
    /// present during its lifetime, the one that minimises its local travel; on a dense
    /// table the cheapest clear lattice point.
    #[allow(clippy::too_many_arguments)]
    fn buffer_pose(
        &self,
        anchor_arr: &[Point],
        acts: &[Draft],
        t: usize,
        i: usize,
        k: usize,
        samples: usize,
        rng: &mut Rng,
    ) -> Option<Point> {
        let r = self.scene.radius;
        // Everything else present during (t, i): poses before i, and picks in (t, i).
        let mut arr: Vec<Option<Point>> = anchor_arr.iter().copied().map(Some).collect();
        for a in &acts[..i] {
            arr[a.object] = a.place;
        }
        let obstacles: Vec<Point> = (0..arr.len())
            .filter(|&j| j != k)
            .filter_map(|j| arr[j])
            .chain(acts[t + 1..i].iter().filter_map(|a| a.pick))
            .collect();
        // The to-buffer action picks from a known pose and the from-buffer one places at
        // the goal, so both ends are known.
        let p1 = acts[t].pick?;
        let p4 = acts[i].place?;
        let p3 = acts[t + 1].pick.unwrap_or(p4);
        let p2 = acts[i - 1].place.or(acts[i - 1].pick).unwrap_or(p1);
        let anchors = [p1, p2, p3, p4];
        // The travel this buffer adds: in from its pick and the step before its place,
        // out to the next pick and to its goal.
        let local = |q: Point| {
            if t + 1 == i {
                self.cm.tc(p1, q) + self.cm.tc(q, p4)
            } else {
                self.cm.tc(p1, q) + self.cm.tc(q, p3) + self.cm.tc(p2, q) + self.cm.tc(q, p4)
            }
        };
        let clear = |q: Point| self.scene.clear_among(q, obstacles.iter().copied());
        let mut best: Option<(f64, Point)> = None;
        for s in 0..samples {
            let q = if s % 2 == 0 {
                self.scene.sample(rng)
            } else {
                let a = anchors[rng.below(4)];
                let spread = 4.0 * r;
                Point::new(
                    a.x + rng.range(-spread, spread),
                    a.y + rng.range(-spread, spread),
                )
            };
            if !self.scene.within_margin(q) || !clear(q) {
                continue;
            }
            let c = local(q);
            if best.is_none_or(|b| c < b.0) {
                best = Some((c, q));
            }
        }
        // Dense tables leave little free space that uniform samples rarely hit: take the
        // cheapest clear point of the scene's lattice (TRLB's fallback too).
        let best = best.or_else(|| {
            self.scene
                .lattice(0.0, 0.0)
                .filter(|&q| clear(q))
                .map(|q| (local(q), q))
                .fold(None, |best: Option<(f64, Point)>, c| {
                    if best.is_none_or(|b| c.0 < b.0) {
                        Some(c)
                    } else {
                        best
                    }
                })
        });
        best.map(|b| b.1)
    }
}

/// Counters reported in `stats`.
#[derive(Clone, Debug, Default)]
struct Counters {
    expansions: u64,
    allocations: u64,
    failed_allocations: u64,
    goal_attempts: u64,
    /// Expansions of a state already expanded on a costlier path (reopenings).
    reopened: u64,
    /// Dominated paths queued when the open list ran dry.
    released: u64,
}

/// The anchor part of a deterministic state's key (they are keyed by status alone).
const DETERMINISTIC: usize = usize::MAX;

/// A state as duplicates are judged: (anchor, status); the anchor is [`DETERMINISTIC`]
/// for deterministic states.
type Key = (usize, Vec<Status>);

/// The paths kept to one in-buffer state: none of them reached it with both no more
/// buffers at once (`peak`) and no higher estimated `g` than another.
#[derive(Default)]
struct Front(Vec<(usize, f64, usize)>);

impl Front {
    /// Whether a path with this peak and g is no better than one kept.
    fn dominates(&self, peak: usize, g: f64) -> bool {
        self.0.iter().any(|&(p, h, _)| p <= peak && h <= g)
    }

    /// Keeps node `id`'s path, dropping the paths it dominates.
    fn insert(&mut self, peak: usize, g: f64, id: usize) {
        self.0.retain(|&(p, h, _)| !(peak <= p && g <= h));
        self.0.push((peak, g, id));
    }

    /// Keeps node `id`'s path beside those that dominate it (a released path).
    fn keep(&mut self, peak: usize, g: f64, id: usize) {
        self.0.push((peak, g, id));
    }

    fn holds(&self, id: usize) -> bool {
        self.0.iter().any(|e| e.2 == id)
    }
}

/// One ORLA* search.
struct Search<'a, 'i> {
    orla: &'a Orla,
    ctx: Ctx<'a>,
    rng: Rng,
    nodes: Vec<Node>,
    /// Node indices.
    open: OpenList<usize>,
    /// The kept paths per (anchor, in-buffer status): duplicates are judged on estimates,
    /// as lazily as the method is, and on how many buffers they held at once.
    fronts: FastMap<Key, Front>,
    /// Lowest true g per deterministic status, and the node that has it.
    best_true: FastMap<Vec<Status>, (f64, usize)>,
    /// Dominated in-buffer paths, by state: queued if the open list runs dry.
    shelved: FastMap<Key, Vec<usize>>,
    /// States expanded at least once (for the `reopened` count).
    expanded: FastSet<Key>,
    incumbent: Incumbent<'i>,
    c: Counters,
    /// Every in-buffer child generated, kept or not: (state, peak, g, f), for the test of
    /// how duplicates are judged.
    #[cfg(test)]
    generated: Vec<(Key, usize, f64, f64)>,
    #[cfg(test)]
    expanded_nodes: Vec<usize>,
}

impl<'a, 'i> Search<'a, 'i> {
    fn new(
        orla: &'a Orla,
        problem: &'a Problem,
        on_improve: &'i mut dyn FnMut(&Improvement<'_>),
    ) -> Self {
        let ctx = Ctx {
            problem,
            scene: problem.scene(),
            cm: problem.cost_model(),
            start: problem.start(),
            goal: problem.goal(),
        };
        let robot0 = problem.robot().start;
        let status0: Vec<Status> = (0..problem.len())
            .map(|k| {
                if ctx.start[k].same_place(ctx.goal[k]) {
                    Status::AtGoal
                } else {
                    Status::AtStart
                }
            })
            .collect();
        let mut open = OpenList::default();
        open.push(ctx.h(&status0, robot0), 0.0, 0);
        Self {
            orla,
            ctx,
            rng: Rng::seed_from_u64(orla.seed),
            nodes: vec![Node {
                status: status0.clone(),
                parent: None,
                moved: None,
                g: 0.0,
                robot: robot0,
                anchor: None,
                peak: 0,
                actions: Some(Vec::new()),
            }],
            open,
            fronts: FastMap::default(),
            shelved: FastMap::default(),
            best_true: FastMap::from_iter([(status0, (0.0, 0))]),
            expanded: FastSet::default(),
            incumbent: Incumbent::new(on_improve),
            c: Counters::default(),
            #[cfg(test)]
            generated: Vec::new(),
            #[cfg(test)]
            expanded_nodes: Vec::new(),
        }
    }

    /// The arrangement after an allocated node's actions.
    fn arrangement(&self, actions: &[Action]) -> Vec<Point> {
        let mut arr = self.ctx.start.to_vec();
        for a in actions {
            arr[a.object] = a.place;
        }
        arr
    }

    /// The state of node `id` as duplicates are judged.
    fn key(&self, id: usize) -> Key {
        let node = &self.nodes[id];
        let anchor = if node.deterministic() {
            DETERMINISTIC
        } else {
            node.anchor.unwrap_or(id)
        };
        (anchor, node.status.clone())
    }

    fn push(&mut self, f: f64, g: f64, node: usize) {
        self.open.push(f, g, node);
    }

    /// Lazy allocation of the buffers in the segment since `id`'s anchor; the node is
    /// re-queued with its true cost, or dropped when some buffer has no pose.
    fn allocate(&mut self, id: usize) {
        self.c.allocations += 1;
        let Some(anchor) = self.nodes[id].anchor else {
            return; // only the root has no anchor, and it is allocated
        };
        let mut moves: Vec<Move> =
            ancestors(id, |j| Some((self.nodes[j].parent?, self.nodes[j].moved?)))
                .take_while(|&(j, _)| j != anchor)
                .map(|(_, m)| m)
                .collect();
        moves.reverse();
        let Some(base) = self.nodes[anchor].actions.clone() else {
            return; // anchors are allocated before their descendants are popped
        };
        let arr = self.arrangement(&base);
        let arobot = base.last().map_or(self.nodes[0].robot, |a| a.place);
        let samples = self.orla.config.alloc_samples;
        let seg = self
            .ctx
            .allocate(&arr, arobot, &moves, samples, &mut self.rng)
            .or_else(|| {
                self.ctx
                    .allocate(&arr, arobot, &moves, 4 * samples, &mut self.rng)
            });
        let Some(seg) = seg else {
            self.c.failed_allocations += 1;
            return;
        };
        let g = self.nodes[anchor].g + self.ctx.cm.plan_cost(arobot, &seg);
        let robot = seg.last().map_or(arobot, |a| a.place);
        let mut all = base;
        all.extend(seg);
        let node = &mut self.nodes[id];
        node.g = g;
        node.robot = robot;
        node.actions = Some(all);
        let st = node.status.clone();
        // Compare true costs with true costs: estimates are lower.
        if self.best_true.get(&st).is_none_or(|&(b, _)| g < b - 1e-9) {
            self.best_true.insert(st.clone(), (g, id));
            let f = g + self.ctx.h(&st, robot);
            self.push(f, g, id);
        }
    }

    /// When the open list runs dry without a plan: queues every path kept aside as
    /// dominated, in the order they were made; `false` when there were none. Paths are judged on estimates
    /// and buffer counts, which say nothing of where the buffers must fit, so when every
    /// kept path's allocation failed a dominated one may be the path whose buffers fit.
    fn release(&mut self) -> bool {
        let mut ids: Vec<usize> = self.shelved.drain().flat_map(|(_, v)| v).collect();
        ids.sort_unstable();
        for &s in &ids {
            let node = &self.nodes[s];
            let (peak, g) = (node.peak, node.g);
            let f = g + self.ctx.h(&node.status, node.robot);
            let key = self.key(s);
            self.fronts.entry(key).or_default().keep(peak, g, s);
            self.open.push(f, g, s);
        }
        self.c.released += ids.len() as u64;
        !ids.is_empty()
    }

    /// TRLB from an allocated deterministic node; an improving plan prunes the open list.
    fn attempt_goal(&mut self, id: usize, budget: &Budget) {
        self.c.goal_attempts += 1;
        let Some(base) = self.nodes[id].actions.clone() else {
            return;
        };
        let arr = self.arrangement(&base);
        let mut arng = self.rng.fork();
        let mut st = SearchStats::default();
        let q = Query {
            scene: self.ctx.scene,
            from: &arr,
            target: self.ctx.goal,
            travel: None,
        };
        if let Ok(rest) = trlb::search(
            q,
            &self.orla.config.trlb,
            &mut arng,
            &budget.sub(Some(8)),
            &mut st,
        ) {
            let cost = self.nodes[id].g + self.ctx.cm.plan_cost(self.nodes[id].robot, &rest);
            let mut full = base;
            full.extend(rest);
            if self.incumbent.offer(cost, full) {
                let bound = self.incumbent.bound();
                self.open.prune(|e| e.f < bound);
            }
        }
    }

    /// The children of node `id` under the decision policy (see the module docs).
    fn expand(&mut self, id: usize) {
        let det = self.nodes[id].deterministic();
        let last = self.nodes[id].moved.map(|m| m.object);
        let anchor = if det {
            id
        } else {
            self.nodes[id].anchor.unwrap_or(id)
        };
        let (status, robot, g) = (
            self.nodes[id].status.clone(),
            self.nodes[id].robot,
            self.nodes[id].g,
        );
        let ctx = &self.ctx;
        let mc = ctx.cm.manipulation_cost;
        // A child keeps the parent's packed cycles but the one holding the object it
        // moves. No pathmax: the search reopens states anyway, and raising children to
        // their parent's `f` made ties that cost more reopenings than it saved (module docs).
        let packing = ctx.cycles(&status);
        for k in 0..status.len() {
            if status[k] == Status::AtGoal || last == Some(k) {
                continue;
            }
            let free = ctx.goal_free(&status, k);
            let (to, cost, next_robot) = match (status[k], free) {
                (Status::AtStart, true) => (
                    Status::AtGoal,
                    mc + ctx.cm.tc(robot, ctx.start[k]) + ctx.cm.tc(ctx.start[k], ctx.goal[k]),
                    ctx.goal[k],
                ),
                (Status::AtStart, false) => (
                    Status::InBuffer,
                    mc + ctx.cm.tc(robot, ctx.start[k]),
                    ctx.start[k],
                ),
                (Status::InBuffer, true) => (
                    Status::AtGoal,
                    mc + ctx.cm.tc(robot, ctx.goal[k]),
                    ctx.goal[k],
                ),
                _ => continue,
            };
            let mut st = status.clone();
            st[k] = to;
            let cg = g + cost;
            let buffers = st.iter().filter(|&&s| s == Status::InBuffer).count();
            let child_det = buffers == 0;
            // A deterministic child of a deterministic state has an exact cost; one
            // reached through buffers has an estimate that only allocation can judge.
            let exact = child_det && det;
            let peak = if det {
                buffers
            } else {
                buffers.max(self.nodes[id].peak)
            };
            let nid = self.nodes.len();
            // Dominated: an in-buffer state by a kept path with no higher estimate and no
            // more buffers at once; a deterministic one by a known true cost no higher than
            // this path's estimate (which true costs never undercut). A cheaper path to a
            // state already expanded is kept and expanded again: `h` is not consistent
            // (module docs).
            let dominated = if child_det {
                self.best_true.get(&st).is_some_and(|&(b, _)| b <= cg)
            } else {
                self.fronts
                    .get(&(anchor, st.clone()))
                    .is_some_and(|f| f.dominates(peak, cg))
            };
            if dominated && child_det {
                continue;
            }
            let f = cg + ctx.h_with(&st, next_robot, packing.after_moving(k));
            #[cfg(test)]
            if !child_det {
                self.generated.push(((anchor, st.clone()), peak, cg, f));
            }
            if f >= self.incumbent.bound() {
                continue;
            }
            if dominated {
                // Kept aside: the path that dominates it may yet find no buffer poses.
                self.shelved
                    .entry((anchor, st.clone()))
                    .or_default()
                    .push(nid);
            } else if !child_det {
                self.fronts
                    .entry((anchor, st.clone()))
                    .or_default()
                    .insert(peak, cg, nid);
            } else if exact {
                self.best_true.insert(st.clone(), (cg, nid));
            }
            // start -> goal from an allocated deterministic state: the cost is exact and
            // the child needs no allocation.
            let actions = if exact {
                self.nodes[id].actions.clone().map(|mut all| {
                    all.push(Action::new(k, ctx.start[k], ctx.goal[k]));
                    all
                })
            } else {
                None
            };
            if !dominated {
                // Not `self.push`: `ctx` borrows `self` here.
                self.open.push(f, cg, nid);
            }
            self.nodes.push(Node {
                status: st,
                parent: Some(id),
                moved: Some(Move {
                    object: k,
                    from: status[k],
                    to,
                }),
                g: cg,
                robot: next_robot,
                anchor: Some(anchor),
                peak: if child_det { 0 } else { peak },
                actions,
            });
        }
    }

    /// The lazy A* loop; returns the limit that stopped it, if any.
    fn run(&mut self, budget: &Budget) -> Option<StopReason> {
        loop {
            if let Some(r) = budget.spent(self.c.expansions) {
                return Some(r);
            }
            let Some(o) = self.open.pop() else {
                // Kept-aside paths are a way to some plan, not to a better one: with a plan
                // in hand (goal attempting) the search ends as A* does.
                if self.incumbent.cost().is_none() && self.release() {
                    continue;
                }
                return None;
            };
            if o.f >= self.incumbent.bound() {
                continue;
            }
            let id = o.item;
            if (o.g - self.nodes[id].g).abs() > 1e-9 {
                continue; // stale entry
            }
            let det = self.nodes[id].deterministic();
            if det && self.nodes[id].actions.is_none() {
                self.allocate(id);
                continue;
            }
            // A path no longer kept (a better one to its state was found since it was
            // queued) is not expanded.
            let key = self.key(id);
            let current = if det {
                self.best_true.get(&key.1).is_some_and(|b| b.1 == id)
            } else {
                self.fronts.get(&key).is_some_and(|f| f.holds(id))
            };
            if !current {
                continue;
            }
            if !self.expanded.insert(key) {
                self.c.reopened += 1;
            }
            #[cfg(test)]
            self.expanded_nodes.push(id);
            self.c.expansions += 1;
            if self.nodes[id].status.iter().all(|&s| s == Status::AtGoal) {
                let acts = self.nodes[id].actions.clone().unwrap_or_default();
                self.incumbent.offer(self.nodes[id].g, acts);
                return None;
            }
            if det && self.orla.config.goal_attempting {
                self.attempt_goal(id, budget);
            }
            self.expand(id);
        }
    }

    fn finish(self, stopped_by: Option<StopReason>) -> Outcome {
        let c = self.c;
        let mut stats = Stats::new();
        stats.insert("expansions".into(), c.expansions.into());
        stats.insert("states_stored".into(), self.nodes.len().into());
        stats.insert("allocations".into(), c.allocations.into());
        stats.insert("failed_allocations".into(), c.failed_allocations.into());
        stats.insert("goal_attempts".into(), c.goal_attempts.into());
        stats.insert("reopened".into(), c.reopened.into());
        stats.insert("released".into(), c.released.into());
        self.incumbent.finish(
            self.orla.name(),
            self.orla.seed,
            stopped_by,
            stats,
            self.ctx.goal,
            || {
                format!(
                    "ORLA* exhausted its search space without a plan ({} expansions, \
                     {} buffer allocations of which {} found no poses)",
                    c.expansions, c.allocations, c.failed_allocations
                )
            },
        )
    }
}

impl Planner for Orla {
    fn name(&self) -> &'static str {
        if self.config.goal_attempting {
            "orla-ga"
        } else {
            "orla"
        }
    }

    fn solve_with(
        &self,
        problem: &Problem,
        budget: &Budget,
        on_improve: &mut dyn FnMut(&Improvement<'_>),
    ) -> Outcome {
        let mut s = Search::new(self, problem, on_improve);
        let stopped_by = s.run(budget);
        s.finish(stopped_by)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotModel;
    use crate::instances::test_support::generated;

    /// `h` is not consistent (a start-to-buffer move drops the object's carry term while
    /// costing less than it), so a state can be expanded before its cheapest path is
    /// found. Such a path must not be thrown away: every in-buffer path generated with `f`
    /// below the plan's cost is matched by an expansion of its state with no higher `g`
    /// and no more buffers at once (what A* with reopening guarantees).
    #[test]
    fn no_cheaper_path_to_an_expanded_state_is_thrown_away() {
        let (mut reopened, mut checked) = (0, 0);
        for robot in [RobotModel::Stationary, RobotModel::Mobile] {
            for seed in 0..6 {
                let problem = generated(6, 0.35, robot, seed);
                let orla = Orla::default();
                let mut ignore = |_: &Improvement<'_>| {};
                let mut s = Search::new(&orla, &problem, &mut ignore);
                let stop = s.run(&Budget::unlimited().with_iterations(50_000));
                assert_eq!(stop, None, "{robot} seed {seed}: budget too small");
                let Some(cost) = s.incumbent.cost() else {
                    continue; // exhausted: no plan to measure paths against
                };
                let mut expanded: FastMap<Key, Vec<(usize, f64)>> = FastMap::default();
                for &id in &s.expanded_nodes {
                    let n = &s.nodes[id];
                    expanded.entry(s.key(id)).or_default().push((n.peak, n.g));
                }
                for (key, peak, g, f) in &s.generated {
                    if *f >= cost - 1e-9 {
                        continue;
                    }
                    checked += 1;
                    assert!(
                        expanded
                            .get(key)
                            .is_some_and(|e| e.iter().any(|&(p, h)| p <= *peak && h <= g + 1e-9)),
                        "{robot} seed {seed}: a path with g {g}, peak {peak}, f {f} < {cost} \
                         to {key:?} was never expanded, nor one dominating it"
                    );
                }
                reopened += s.c.reopened;
            }
        }
        // Not vacuous: the instances do reach expanded states again more cheaply.
        assert!(
            reopened > 0 && checked > 0,
            "reopened {reopened}, checked {checked}"
        );
        eprintln!("reopened {reopened}, checked {checked}");
    }
}
