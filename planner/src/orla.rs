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
//!   [`crate::strap::refine`]). The state is re-queued with its true cost, or dropped when
//!   some buffer has no pose.
//! * **Heuristic**: Eq. A.2 over the known poses (a buffered object contributes only `MC`).
//!   Duplicates and the closed set: an in-buffer state is keyed by its status *and its
//!   deterministic anchor* and judged on its estimate (so that an allocation failure on one
//!   path does not lose the status altogether: with the status alone as key, dense D = 0.4
//!   scenes with n = 12 had no plan; keyed per anchor they are solved, at about ten times
//!   the expansions); a deterministic state is keyed by status and judged on its true cost.
//!   Ties in `f` go to the larger `g`, then to the earlier state.
//! * **Goal attempting** (off by default, the paper's Fig. 8 variant): TRLB from every
//!   allocated deterministic state; the best complete plan prunes the open list.
//!
//! Choices where the description is open: buffers are allocated sequentially (not by a
//! joint optimiser) with 96 candidates each, then the cheapest point of a lattice with
//! spacing R / 3 when no candidate is clear (dense tables), the whole segment retried once
//! with 384; an allocated state keeps its allocation (no re-allocation when it is reached
//! again by a cheaper estimate); one iteration of the budget is one pop of the open list.
//! The status model allows one buffer visit per object, so scenes whose every solution
//! moves an object from buffer to buffer (some dense D = 0.4 scenes) have no ORLA* plan:
//! the search then reports its space exhausted.

use crate::budget::{Budget, Improvement, Outcome, Planner, SolveError, StopReason};
use crate::cost::CostModel;
use crate::geometry::Point;
use crate::plan::{Action, AnytimeStats, Stats};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::scene::Scene;
use crate::trlb::{self, Query, SearchStats, TrlbConfig};
use std::collections::{BinaryHeap, HashMap, HashSet};
use std::time::Instant;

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

const START: u8 = 0;
const BUFFER: u8 = 1;
const GOAL: u8 = 2;

struct Node {
    status: Vec<u8>,
    parent: Option<usize>,
    /// The status move that made this node: (object, from, to).
    moved: Option<(usize, u8, u8)>,
    /// Estimated (or, once allocated, true) cost from the root.
    g: f64,
    /// Where the robot is taken to be, for costing the next action.
    robot: Point,
    /// For deterministic nodes: the index of the previous deterministic ancestor.
    anchor: Option<usize>,
    /// For allocated deterministic nodes: the concrete actions from the root.
    actions: Option<Vec<Action>>,
}

#[derive(Clone, Copy, Debug)]
struct Open {
    f: f64,
    g: f64,
    seq: u64,
    node: usize,
}

impl Open {
    fn key(&self) -> (f64, f64, u64) {
        (self.f, self.g, self.seq)
    }
}

crate::strap::best_first_ord!(Open);

struct Ctx<'a> {
    problem: &'a Problem,
    scene: &'a Scene,
    cm: CostModel,
    start: &'a [Point],
    goal: &'a [Point],
}

impl Ctx<'_> {
    fn pose(&self, status: &[u8], j: usize) -> Option<Point> {
        match status[j] {
            START => Some(self.start[j]),
            GOAL => Some(self.goal[j]),
            _ => None,
        }
    }

    fn goal_free(&self, status: &[u8], k: usize) -> bool {
        let others = (0..status.len())
            .filter(|&j| j != k)
            .filter_map(|j| self.pose(status, j));
        self.scene.free_among(self.goal[k], others)
    }

    fn h(&self, status: &[u8], robot: Point) -> f64 {
        let mc = self.cm.manipulation_cost;
        let mut sum = 0.0;
        let mut approach = f64::INFINITY;
        let mut any_buffer = false;
        let mut open = 0;
        for (k, &s) in status.iter().enumerate() {
            match s {
                START => {
                    open += 1;
                    sum += mc + self.cm.tc(self.start[k], self.goal[k]);
                    approach = approach.min(self.cm.tc(robot, self.start[k]));
                }
                BUFFER => {
                    open += 1;
                    any_buffer = true;
                    sum += mc;
                }
                _ => {}
            }
        }
        if open == 0 {
            0.0
        } else if any_buffer {
            sum
        } else {
            sum + approach
        }
    }

    /// Allocates the buffers of the segment `head ++ seg` (whose buffers all live inside
    /// `seg`), from the anchor's arrangement; `None` when some buffer has no pose.
    fn allocate(
        &self,
        anchor_arr: &[Point],
        anchor_robot: Point,
        moves: &[(usize, u8, u8)],
        samples: usize,
        rng: &mut Rng,
    ) -> Option<Vec<Action>> {
        let nan = Point::new(f64::NAN, f64::NAN);
        let mut acts: Vec<Action> = Vec::with_capacity(moves.len());
        let mut cur = anchor_arr.to_vec();
        let mut opened: HashMap<usize, usize> = HashMap::new();
        let mut lifetimes = Vec::new();
        for (idx, &(k, from, to)) in moves.iter().enumerate() {
            let pick = if from == BUFFER { nan } else { cur[k] };
            let place = if to == BUFFER { nan } else { self.goal[k] };
            if to == BUFFER {
                opened.insert(k, idx);
            }
            if from == BUFFER {
                let t = opened.remove(&k)?;
                lifetimes.push((t, idx, k));
            }
            acts.push(Action {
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
        let r = self.scene.radius;
        for &(t, i, k) in &lifetimes {
            // Everything else present during (t, i): poses before i, and picks in (t, i).
            let mut arr = anchor_arr.to_vec();
            for a in &acts[..i] {
                arr[a.object] = a.place;
            }
            let mut obstacles: Vec<Point> =
                (0..arr.len()).filter(|&j| j != k).map(|j| arr[j]).collect();
            obstacles.extend(acts[t + 1..i].iter().map(|a| a.pick));
            obstacles.retain(|p| p.x.is_finite());
            let p1 = acts[t].pick;
            let p4 = acts[i].place;
            let known = |p: Point, alt: Point| if p.x.is_finite() { p } else { alt };
            let p3 = known(acts[t + 1].pick, p4);
            let p2 = known(acts[i - 1].place, known(acts[i - 1].pick, p1));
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
                if !self.scene.within_margin(q)
                    || !self.scene.clear_among(q, obstacles.iter().copied())
                {
                    continue;
                }
                let c = local(q);
                if best.is_none_or(|b| c < b.0) {
                    best = Some((c, q));
                }
            }
            // Dense tables leave little free space that uniform samples rarely hit: take
            // the cheapest clear point of the scene's lattice (TRLB's fallback too).
            let best = best.or_else(|| {
                self.scene
                    .lattice(0.0, 0.0)
                    .filter(|&q| self.scene.clear_among(q, obstacles.iter().copied()))
                    .map(|q| (local(q), q))
                    .fold(None, |best: Option<(f64, Point)>, c| {
                        if best.is_none_or(|b| c.0 < b.0) {
                            Some(c)
                        } else {
                            best
                        }
                    })
            });
            let (_, b) = best?;
            acts[t].place = b;
            acts[i].pick = b;
        }
        // Local optimisation of the segment's travel.
        let sub = self
            .problem
            .with_start(anchor_arr.to_vec(), anchor_robot)
            .ok()?;
        Some(crate::strap::refine::refine(&sub, &acts, samples, rng))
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
    ) -> Result<Outcome, SolveError> {
        let t0 = Instant::now();
        let ctx = Ctx {
            problem,
            scene: problem.scene(),
            cm: problem.cost_model(),
            start: problem.start(),
            goal: problem.goal(),
        };
        let n = problem.len();
        let robot0 = problem.robot().start;
        let mut rng = Rng::seed_from_u64(self.seed);
        let status0: Vec<u8> = (0..n)
            .map(|k| {
                if ctx.start[k].dist2(ctx.goal[k]) <= crate::geometry::POSE_TOL.powi(2) {
                    GOAL
                } else {
                    START
                }
            })
            .collect();
        let mut nodes = vec![Node {
            status: status0.clone(),
            parent: None,
            moved: None,
            g: 0.0,
            robot: robot0,
            anchor: None,
            actions: Some(Vec::new()),
        }];
        let mut open = BinaryHeap::new();
        let mut seq = 0u64;
        open.push(Open {
            f: ctx.h(&status0, robot0),
            g: 0.0,
            seq,
            node: 0,
        });
        // Lowest estimated g per status (duplicates are judged on estimates, as lazily as
        // the method is), and lowest true g per allocated deterministic status.
        let mut best_g: HashMap<(usize, Vec<u8>), f64> = HashMap::new();
        let mut best_true: HashMap<Vec<u8>, f64> = HashMap::new();
        // Expanded states: deterministic ones by status, in-buffer ones by (anchor, status),
        // matching how duplicates are judged.
        let mut closed: HashSet<(usize, Vec<u8>)> = HashSet::new();
        let mut best: Option<(f64, Vec<Action>, f64)> = None;
        let (
            mut expansions,
            mut allocations,
            mut failed_allocations,
            mut improvements,
            mut goal_attempts,
        ) = (0u64, 0u64, 0u64, 0u64, 0u64);
        let mut first_at = None;
        let mut offer =
            |cost: f64, actions: Vec<Action>, best: &mut Option<(f64, Vec<Action>, f64)>| {
                if best.as_ref().is_some_and(|b| cost >= b.0 - 1e-9) {
                    return false;
                }
                let at = t0.elapsed();
                first_at.get_or_insert(at);
                improvements += 1;
                on_improve(&Improvement {
                    cost,
                    elapsed: at,
                    actions: &actions,
                });
                *best = Some((cost, actions, at.as_secs_f64()));
                true
            };
        let stopped_by: Option<StopReason> = loop {
            if let Some(r) = budget.spent(expansions) {
                break Some(r);
            }
            let Some(o) = open.pop() else { break None };
            if best.as_ref().is_some_and(|b| o.f >= b.0 - 1e-9) {
                continue;
            }
            let id = o.node;
            if (o.g - nodes[id].g).abs() > 1e-9 {
                continue; // stale entry
            }
            let det = !nodes[id].status.contains(&BUFFER);
            if det && nodes[id].actions.is_none() {
                // Lazy allocation of the segment since the anchor, then re-queue.
                allocations += 1;
                let anchor = nodes[id]
                    .anchor
                    .expect("non-root deterministic nodes have anchors");
                let mut moves = Vec::new();
                let mut j = id;
                while j != anchor {
                    moves.push(nodes[j].moved.expect("non-root"));
                    j = nodes[j].parent.expect("non-root");
                }
                moves.reverse();
                let base = nodes[anchor]
                    .actions
                    .clone()
                    .expect("anchors are allocated");
                let mut arr = ctx.start.to_vec();
                for a in &base {
                    arr[a.object] = a.place;
                }
                let arobot = base.last().map_or(robot0, |a| a.place);
                let samples = self.config.alloc_samples;
                let seg = ctx
                    .allocate(&arr, arobot, &moves, samples, &mut rng)
                    .or_else(|| ctx.allocate(&arr, arobot, &moves, 4 * samples, &mut rng));
                match seg {
                    None => failed_allocations += 1,
                    Some(seg) => {
                        let g = nodes[anchor].g + ctx.cm.plan_cost(arobot, &seg);
                        let robot = seg.last().map_or(arobot, |a| a.place);
                        let mut all = base;
                        all.extend(seg);
                        let node = &mut nodes[id];
                        node.g = g;
                        node.robot = robot;
                        node.actions = Some(all);
                        let st = node.status.clone();
                        // Compare true costs with true costs: estimates are lower.
                        if best_true.get(&st).is_none_or(|&b| g < b - 1e-9) {
                            best_true.insert(st.clone(), g);
                            seq += 1;
                            open.push(Open {
                                f: g + ctx.h(&st, robot),
                                g,
                                seq,
                                node: id,
                            });
                        }
                    }
                }
                continue;
            }
            let det_anchor = if det {
                usize::MAX
            } else {
                nodes[id].anchor.expect("set")
            };
            if !closed.insert((det_anchor, nodes[id].status.clone())) {
                continue;
            }
            expansions += 1;
            if nodes[id].status.iter().all(|&s| s == GOAL) {
                let acts = nodes[id].actions.clone().unwrap_or_default();
                offer(nodes[id].g, acts, &mut best);
                break None;
            }
            if det && self.config.goal_attempting {
                goal_attempts += 1;
                let base = nodes[id].actions.clone().expect("allocated");
                let mut arr = ctx.start.to_vec();
                for a in &base {
                    arr[a.object] = a.place;
                }
                let mut arng = rng.fork();
                let mut st = SearchStats::default();
                let q = Query {
                    scene: ctx.scene,
                    from: &arr,
                    target: ctx.goal,
                    travel: None,
                };
                if let Ok(rest) = trlb::search(
                    q,
                    &self.config.trlb,
                    &mut arng,
                    &budget.sub(Some(8)),
                    &mut st,
                ) {
                    let cost = nodes[id].g + ctx.cm.plan_cost(nodes[id].robot, &rest);
                    let mut full = base;
                    full.extend(rest);
                    if offer(cost, full, &mut best) {
                        let bound = cost - 1e-9;
                        open.retain(|e| e.f < bound);
                    }
                }
            }
            // Successors.
            let last = nodes[id].moved.map(|m| m.0);
            let anchor = if det {
                id
            } else {
                nodes[id].anchor.expect("set")
            };
            let (status, robot, g) = (nodes[id].status.clone(), nodes[id].robot, nodes[id].g);
            let mc = ctx.cm.manipulation_cost;
            for k in 0..n {
                if status[k] == GOAL || last == Some(k) {
                    continue;
                }
                let free = ctx.goal_free(&status, k);
                let (to, cost, next_robot) = match (status[k], free) {
                    (START, true) => (
                        GOAL,
                        mc + ctx.cm.tc(robot, ctx.start[k]) + ctx.cm.tc(ctx.start[k], ctx.goal[k]),
                        ctx.goal[k],
                    ),
                    (START, false) => (BUFFER, mc + ctx.cm.tc(robot, ctx.start[k]), ctx.start[k]),
                    (BUFFER, true) => (GOAL, mc + ctx.cm.tc(robot, ctx.goal[k]), ctx.goal[k]),
                    _ => continue,
                };
                let mut st = status.clone();
                st[k] = to;
                let cg = g + cost;
                let child_det = !st.contains(&BUFFER);
                // A deterministic child of a deterministic state has an exact cost; one
                // reached through buffers has an estimate that only allocation can judge.
                let exact = child_det && det;
                let key_anchor = if child_det { usize::MAX } else { anchor };
                if closed.contains(&(key_anchor, st.clone())) {
                    continue;
                }
                let dominated = if !child_det {
                    best_g.get(&(anchor, st.clone())).is_some_and(|&b| b <= cg)
                } else {
                    exact && best_true.get(&st).is_some_and(|&b| b <= cg)
                };
                if dominated {
                    continue;
                }
                let f = cg + ctx.h(&st, next_robot);
                if best.as_ref().is_some_and(|b| f >= b.0 - 1e-9) {
                    continue;
                }
                if !child_det {
                    best_g.insert((anchor, st.clone()), cg);
                } else if exact {
                    best_true.insert(st.clone(), cg);
                }
                let nid = nodes.len();
                nodes.push(Node {
                    status: st,
                    parent: Some(id),
                    moved: Some((k, status[k], to)),
                    g: cg,
                    robot: next_robot,
                    anchor: Some(anchor),
                    // A deterministic child reached without buffers needs no allocation.
                    actions: None,
                });
                if exact {
                    // start -> goal from a deterministic state: costs are exact already.
                    if let Some(base) = nodes[id].actions.clone() {
                        let mut all = base;
                        all.push(Action {
                            object: k,
                            pick: ctx.start[k],
                            place: ctx.goal[k],
                        });
                        nodes[nid].actions = Some(all);
                    }
                }
                seq += 1;
                open.push(Open {
                    f,
                    g: cg,
                    seq,
                    node: nid,
                });
            }
        };
        let Some((cost, actions, best_at)) = best else {
            return Ok(match stopped_by {
                Some(r) => Outcome::TimedOut { stopped_by: r },
                None => Outcome::Infeasible {
                    reason: format!(
                        "ORLA* exhausted its search space without a plan ({expansions} expansions, \
                         {allocations} buffer allocations of which {failed_allocations} found no poses)"
                    ),
                },
            });
        };
        let mut stats = Stats::new();
        stats.insert("expansions".into(), expansions.into());
        stats.insert("states_stored".into(), nodes.len().into());
        stats.insert("allocations".into(), allocations.into());
        stats.insert("failed_allocations".into(), failed_allocations.into());
        stats.insert("goal_attempts".into(), goal_attempts.into());
        let plan = AnytimeStats {
            seed: self.seed,
            improvements,
            time_to_first: first_at,
            time_best_s: best_at,
            time: t0.elapsed(),
            stopped_by,
        }
        .into_plan(self.name(), cost, actions, stats, problem.goal());
        Ok(Outcome::Solved(plan))
    }
}
