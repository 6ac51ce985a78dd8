//! STRAP (Hu, Szczekulski, Peddabomma, Christensen): A* over robot pose + arrangement with
//! goal attempting after every expansion, best-plan pruning and plan refinement.
//!
//! * **State**: the arrangement and the robot pose (where the last place left the robot).
//!   `g` is Eq. A.1 along the path, `h` is [`CostModel::heuristic`](crate::cost::CostModel::heuristic) (Eq. A.2 plus the robot's
//!   approach to the nearest object not at goal), which is consistent, so a popped state's
//!   `g` is optimal within the graph the search has generated.
//! * **Open list**: ordered by `f = g + h`; ties go to the larger `g` (the deeper state,
//!   closer to a goal), then to the earlier generated state, so the order never depends on
//!   hashing. A state generated again keeps its lower-`g` (same `h`, so lower-`f`) version;
//!   stale heap entries are skipped when popped. Closed states are never reopened (sound
//!   for a consistent heuristic).
//! * **Successors** ([`successors`]): each object not at goal, except the one moved to reach
//!   this state (rule 1), goes to its goal if free, else to sampled buffers; an object
//!   already in a buffer only samples poses where it would have collided with the
//!   arrangement of the state in which it was last moved (rule 2).
//! * **Goal attempting**: after each expansion, TRLB from the expanded arrangement; path +
//!   attempt is a complete plan, kept when cheapest, and every open state with `f` at or
//!   above the best cost is dropped (it cannot lead to a strictly cheaper plan). Each kept
//!   plan is refined at once by a cheap Alg. 1 pass (32 candidates per buffer): the bound
//!   then prunes with the cost the plan will really have, and an anytime caller holds what a
//!   deadline at that moment would return (on 3 + 3 small ORLA* comparison scenes this moved
//!   STRAP's mobile n = 9 cost from 1.063 to 1.046 of ORLA*'s).
//! * **Termination**: a goal state popped, open list empty, or budget spent; the best plan
//!   is then refined ([`refine`], the paper's Alg. 1).
//!
//! Children's `h` comes from [`ChildHeuristic`] (O(1) per buffer child, O(n) per goal
//! child, checked against the full Eq. A.2 in debug builds).
//!
//! The open list holds only (parent, action, g, f, hash) per state; arrangements are
//! materialised when a state is expanded, which keeps memory per generated state small.

/// The open-list order shared by the A* searches (STRAP, ORLA*), as a max-heap order on
/// `(f, g, seq)`: lower `f` is greater, then higher `g` (deeper), then lower `seq` (earlier).
pub(crate) fn best_first(a: (f64, f64, u64), b: (f64, f64, u64)) -> Ordering {
    b.0.total_cmp(&a.0)
        .then(a.1.total_cmp(&b.1))
        .then(b.2.cmp(&a.2))
}

/// Orders an open-list entry type that has a `key(&self) -> (f, g, seq)` method by
/// [`best_first`], so a `BinaryHeap` pops the best entry first.
macro_rules! best_first_ord {
    ($t:ty) => {
        impl PartialEq for $t {
            fn eq(&self, o: &Self) -> bool {
                self.cmp(o) == std::cmp::Ordering::Equal
            }
        }
        impl Eq for $t {}
        impl PartialOrd for $t {
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for $t {
            fn cmp(&self, o: &Self) -> std::cmp::Ordering {
                $crate::strap::best_first(self.key(), o.key())
            }
        }
    };
}
pub(crate) use best_first_ord;

pub mod refine;

use crate::budget::{Budget, Improvement, Outcome, Planner, SolveError, StopReason};
use crate::cost::ChildHeuristic;
use crate::geometry::{POSE_TOL, Point};
use crate::plan::{Action, AnytimeStats, Stats};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::scene::Scene;
use crate::trlb::{self, Query, SearchStats, TravelAware, TrlbConfig};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::time::{Duration, Instant};

/// STRAP's options; the defaults are the full algorithm.
#[derive(Clone, Debug, PartialEq)]
pub struct StrapConfig {
    /// Run TRLB after every expansion (off: pure A*, the paper's Fig. 7 ablation).
    pub goal_attempting: bool,
    /// Refine the returned plan by Alg. 1.
    pub refinement: bool,
    /// Keep the robot pose in the state (off: arrangement only, as ORLA*'s states are).
    pub robot_in_state: bool,
    /// Buffer samples per blocked object and expansion; `0` means "the number of objects",
    /// the paper's choice.
    pub buffer_samples: usize,
    /// Tree attempts per goal attempt (the first one, from the start state, is unlimited
    /// within the budget so that it equals a plain TRLB run with the same seed).
    pub attempt_iterations: u64,
    /// Candidate poses per to-buffer action and refinement pass (of the returned plan).
    pub refine_samples: usize,
    /// Candidate poses per to-buffer action when each improved plan is refined as it is
    /// found (`0`: only the returned plan is refined).
    pub improve_refine_samples: usize,
    /// Safety valve on memory: when the open list exceeds this many states, the worst half
    /// (highest `f`) is dropped and counted in `stats.open_dropped`.
    pub max_open: usize,
    pub trlb: TrlbConfig,
    /// Pruning rules of section IV-B; both on in STRAP, switchable for tests.
    pub rules: Rules,
}

/// The two pruning rules of section IV-B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rules {
    /// Never move the object that was moved to reach the state.
    pub no_repeat: bool,
    /// A buffered object only samples poses it could not have reached directly.
    pub buffer_to_buffer: bool,
}

impl Default for StrapConfig {
    fn default() -> Self {
        Self {
            goal_attempting: true,
            refinement: true,
            robot_in_state: true,
            buffer_samples: 0,
            attempt_iterations: 8,
            refine_samples: 256,
            improve_refine_samples: 32,
            max_open: 1_000_000,
            trlb: TrlbConfig::default(),
            rules: Rules {
                no_repeat: true,
                buffer_to_buffer: true,
            },
        }
    }
}

/// What the successor generator needs to know about a state.
#[derive(Clone, Copy, Debug)]
pub struct StateView<'a> {
    pub arr: &'a [Point],
    /// Object moved to reach this state, if any.
    pub last_moved: Option<usize>,
}

/// Successor actions of a state under the decision policy and the pruning rules.
///
/// `ancestor_of(k)` returns, for an object `k` that sits in a buffer, the arrangement of the
/// state in which `k` was last moved (the state that move created; the other objects are
/// where they were when `k` was picked). Buffer poses are kept `2R + margin` clear of every
/// other object; for rule 2 they are drawn within `2R` of a random other object of that
/// ancestor arrangement, which samples exactly the region the rule allows.
pub fn successors<'a>(
    scene: &Scene,
    state: StateView<'_>,
    goal: &[Point],
    ancestor_of: impl Fn(usize) -> Option<&'a [Point]>,
    samples: usize,
    rules: Rules,
    rng: &mut Rng,
) -> Vec<Action> {
    let arr = state.arr;
    let n = arr.len();
    let mut out = Vec::new();
    for k in 0..n {
        if arr[k].dist2(goal[k]) <= POSE_TOL * POSE_TOL {
            continue;
        }
        if rules.no_repeat && state.last_moved == Some(k) {
            continue;
        }
        let g = goal[k];
        let others = || (0..n).filter(move |&j| j != k).map(|j| arr[j]);
        if scene.free_among(g, others()) {
            out.push(Action {
                object: k,
                pick: arr[k],
                place: g,
            });
            continue;
        }
        let anc = if rules.buffer_to_buffer {
            ancestor_of(k)
        } else {
            None
        };
        for _ in 0..samples {
            let p = match anc {
                None => scene.sample(rng),
                Some(a) => {
                    // A point within 2R of some other object of the ancestor arrangement.
                    let mut j = rng.below(n - 1);
                    if j >= k {
                        j += 1;
                    }
                    let ang = rng.range(0.0, std::f64::consts::TAU);
                    let rad = 2.0 * scene.radius * rng.f64().sqrt();
                    let q = Point::new(a[j].x + rad * ang.cos(), a[j].y + rad * ang.sin());
                    if !scene.overlaps(q, a[j]) {
                        continue;
                    }
                    q
                }
            };
            if scene.within_margin(p) && scene.clear_among(p, others()) {
                out.push(Action {
                    object: k,
                    pick: arr[k],
                    place: p,
                });
            }
        }
    }
    out
}

/// Incremental 128-bit Zobrist-style hash of (object, pose) pairs.
fn zob(object: usize, p: Point) -> u128 {
    let (x, y) = p.key();
    let mut s = (object as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ x.rotate_left(17) ^ y;
    let mut mix = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    ((mix() as u128) << 64) | mix() as u128
}

fn robot_hash(p: Point) -> u128 {
    zob(usize::MAX, p)
}

/// A state waiting in the open list.
#[derive(Clone, Copy, Debug)]
struct Open {
    f: f64,
    g: f64,
    seq: u64,
    parent: usize,
    action: Action,
    arr_hash: u128,
}

impl Open {
    fn key(&self) -> (f64, f64, u64) {
        (self.f, self.g, self.seq)
    }
}

best_first_ord!(Open);

/// The state about to be expanded (the start state, or one popped from the open list).
struct Pending {
    parent: Option<usize>,
    arr: Vec<Point>,
    robot: Point,
    g: f64,
    action: Option<Action>,
    arr_hash: u128,
}

/// An expanded state: part of the search tree.
struct Closed {
    arr: Vec<Point>,
    parent: Option<usize>,
    action: Option<Action>,
}

/// Counters reported in `stats`.
#[derive(Clone, Debug, Default)]
struct Counters {
    expansions: u64,
    generated: u64,
    duplicates: u64,
    goal_attempts: u64,
    improvements: u64,
    pruned: u64,
    open_dropped: u64,
    max_open: usize,
}

/// STRAP behind the planner interface.
#[derive(Clone, Debug, Default)]
pub struct Strap {
    pub config: StrapConfig,
    pub seed: u64,
}

struct Best {
    cost: f64,
    actions: Vec<Action>,
    at: Duration,
}

struct Search<'p> {
    cfg: &'p StrapConfig,
    problem: &'p Problem,
    /// For refining improvements (its own stream, so refinement never shifts the search's).
    refine_rng: Rng,
    closed: Vec<Closed>,
    closed_index: HashMap<u128, usize>,
    best_g: HashMap<u128, f64>,
    open: BinaryHeap<Open>,
    seq: u64,
    best: Option<Best>,
    first_at: Option<Duration>,
    c: Counters,
    t0: Instant,
}

impl Search<'_> {
    fn state_hash(&self, arr_hash: u128, robot: Point) -> u128 {
        if self.cfg.robot_in_state {
            arr_hash ^ robot_hash(robot)
        } else {
            arr_hash
        }
    }

    fn path(&self, mut i: usize) -> Vec<Action> {
        let mut v = Vec::new();
        while let (Some(a), Some(p)) = (self.closed[i].action, self.closed[i].parent) {
            v.push(a);
            i = p;
        }
        v.reverse();
        v
    }

    /// Offers a complete plan; on improvement records it, reports it and prunes the open
    /// list.
    fn offer(
        &mut self,
        cost: f64,
        actions: impl FnOnce() -> Vec<Action>,
        on_improve: &mut dyn FnMut(&Improvement<'_>),
    ) {
        if self.best.as_ref().is_some_and(|b| cost >= b.cost - 1e-9) {
            return;
        }
        let mut actions = actions();
        let mut cost = cost;
        if self.cfg.refinement && self.cfg.improve_refine_samples > 0 {
            // Refined as found, so the bound prunes with the cost the plan will have, and an
            // anytime caller holds a plan as good as the one a deadline then would return.
            let refined = refine::refine(
                self.problem,
                &actions,
                self.cfg.improve_refine_samples,
                &mut self.refine_rng,
            );
            let rc = self
                .problem
                .cost_model()
                .plan_cost(self.problem.robot().start, &refined);
            if rc < cost - 1e-9 {
                (actions, cost) = (refined, rc);
            }
        }
        let at = self.t0.elapsed();
        on_improve(&Improvement {
            cost,
            elapsed: at,
            actions: &actions,
        });
        self.first_at.get_or_insert(at);
        self.c.improvements += 1;
        self.best = Some(Best { cost, actions, at });
        let bound = cost - 1e-9;
        let (keep, gone): (Vec<Open>, Vec<Open>) = std::mem::take(&mut self.open)
            .into_vec()
            .into_iter()
            .partition(|o| o.f < bound);
        self.c.pruned += gone.len() as u64;
        self.forget(&gone);
        self.open = keep.into();
    }

    /// Memory valve: keeps the better half of the open list (O(n) selection plus an O(n)
    /// heap rebuild, so a full list costs about as much as one pass over it).
    fn drop_worst_half(&mut self) {
        let mut v = std::mem::take(&mut self.open).into_vec();
        let keep = v.len() / 2;
        // Descending by Ord puts the best entries first.
        v.select_nth_unstable_by(keep, |a, b| b.cmp(a));
        let gone = v.split_off(keep);
        self.c.open_dropped += gone.len() as u64;
        self.forget(&gone);
        self.open = v.into();
    }

    /// Removes dropped open entries from the duplicate table, so memory stays bounded by
    /// the open and closed lists rather than by everything ever generated.
    fn forget(&mut self, gone: &[Open]) {
        for o in gone {
            let h = self.state_hash(o.arr_hash, o.action.place);
            if self.best_g.get(&h) == Some(&o.g) {
                self.best_g.remove(&h);
            }
        }
    }

    fn bound(&self) -> f64 {
        self.best.as_ref().map_or(f64::INFINITY, |b| b.cost - 1e-9)
    }
}

impl Planner for Strap {
    fn name(&self) -> &'static str {
        "strap"
    }

    fn solve_with(
        &self,
        problem: &Problem,
        budget: &Budget,
        on_improve: &mut dyn FnMut(&Improvement<'_>),
    ) -> Result<Outcome, SolveError> {
        let cfg = &self.config;
        let n = problem.len();
        let samples = if cfg.buffer_samples == 0 {
            n
        } else {
            cfg.buffer_samples
        };
        let scene = *problem.scene();
        let goal = problem.goal();
        let cm = problem.cost_model();
        let mut rng = Rng::seed_from_u64(self.seed);
        let mut s = Search {
            cfg,
            problem,
            refine_rng: Rng::seed_from_u64(self.seed ^ 0x0005_EED0_FA12),
            closed: Vec::new(),
            closed_index: HashMap::new(),
            best_g: HashMap::new(),
            open: BinaryHeap::new(),
            seq: 0,
            best: None,
            first_at: None,
            c: Counters::default(),
            t0: Instant::now(),
        };
        let start = problem.start().to_vec();
        let robot0 = problem.robot().start;
        let arr_hash0 = start
            .iter()
            .enumerate()
            .fold(0u128, |h, (i, p)| h ^ zob(i, *p));
        let mut stopped_by: Option<StopReason> = None;
        // The start state is expanded first, outside the heap.
        let mut next = Some(Pending {
            parent: None,
            arr: start,
            robot: robot0,
            g: 0.0,
            action: None,
            arr_hash: arr_hash0,
        });
        let mut attempt_rng = Rng::seed_from_u64(self.seed);
        loop {
            if let Some(r) = budget.spent(s.c.expansions) {
                stopped_by = Some(r);
                break;
            }
            let Pending {
                parent,
                arr,
                robot,
                g,
                action,
                arr_hash,
            } = match next.take() {
                Some(x) => x,
                None => {
                    let Some(o) = s.open.pop() else {
                        break;
                    };
                    let h = s.state_hash(o.arr_hash, o.action.place);
                    if s.closed_index.contains_key(&h)
                        || s.best_g.get(&h).is_some_and(|&bg| bg < o.g)
                    {
                        continue;
                    }
                    if o.f >= s.bound() {
                        continue;
                    }
                    let mut arr = s.closed[o.parent].arr.clone();
                    arr[o.action.object] = o.action.place;
                    Pending {
                        parent: Some(o.parent),
                        arr,
                        robot: o.action.place,
                        g: o.g,
                        action: Some(o.action),
                        arr_hash: o.arr_hash,
                    }
                }
            };
            let id = s.closed.len();
            let h_state = s.state_hash(arr_hash, robot);
            s.closed_index.insert(h_state, id);
            s.closed.push(Closed {
                arr,
                parent,
                action,
            });
            s.c.expansions += 1;
            let at_goal = s.closed[id]
                .arr
                .iter()
                .zip(goal)
                .all(|(p, q)| p.dist2(*q) <= POSE_TOL * POSE_TOL);
            if at_goal {
                let path = s.path(id);
                // A popped goal state ends A*.
                s.offer(g, || path, on_improve);
                break;
            }
            // Goal attempting from this state.
            if cfg.goal_attempting {
                s.c.goal_attempts += 1;
                let first = id == 0;
                let (mut arng, sub) = if first {
                    // Exactly a plain TRLB run with this seed.
                    (Rng::seed_from_u64(self.seed), budget.sub(None))
                } else {
                    (attempt_rng.fork(), budget.sub(Some(cfg.attempt_iterations)))
                };
                let mut st = SearchStats::default();
                // Later attempts are travel-aware; the first is the published TRLB.
                let travel = (!first).then_some(TravelAware { cost: &cm, robot });
                let query = Query {
                    scene: &scene,
                    from: &s.closed[id].arr,
                    target: goal,
                    travel,
                };
                if let Ok(rest) = trlb::search(query, &cfg.trlb, &mut arng, &sub, &mut st) {
                    let cost = g + cm.plan_cost(robot, &rest);
                    if cost < s.bound() {
                        let mut full = s.path(id);
                        full.extend(rest);
                        s.offer(cost, || full, on_improve);
                    }
                }
            }
            // Successors.
            let last_moved = s.closed[id].action.map(|a| a.object);
            let succ = {
                let closed = &s.closed;
                // For each object, the closed state whose action last moved it.
                let mut moved_in: Vec<Option<usize>> = vec![None; n];
                let mut i = id;
                let mut remaining = n;
                while let (Some(a), Some(p)) = (closed[i].action, closed[i].parent) {
                    if moved_in[a.object].is_none() {
                        moved_in[a.object] = Some(i);
                        remaining -= 1;
                        if remaining == 0 {
                            break;
                        }
                    }
                    i = p;
                }
                successors(
                    &scene,
                    StateView {
                        arr: &closed[id].arr,
                        last_moved,
                    },
                    goal,
                    |k| moved_in[k].map(|c| closed[c].arr.as_slice()),
                    samples,
                    cfg.rules,
                    &mut rng,
                )
            };
            let bound = s.bound();
            let parent_arr = s.closed[id].arr.clone();
            let child_h = ChildHeuristic::new(cm, &parent_arr, goal);
            for a in succ {
                s.c.generated += 1;
                let cg = g + cm.action_cost(robot, a.pick, a.place);
                let ch = child_h.child(a.object, a.place);
                debug_assert!(
                    {
                        let mut child = s.closed[id].arr.clone();
                        child[a.object] = a.place;
                        let full = cm.heuristic(a.place, &child, goal);
                        (full - ch).abs() <= 1e-6 * full.max(1.0)
                    },
                    "incremental h disagrees with Eq. A.2"
                );
                let f = cg + ch;
                if f >= bound {
                    s.c.pruned += 1;
                    continue;
                }
                let ah = arr_hash ^ zob(a.object, a.pick) ^ zob(a.object, a.place);
                let sh = s.state_hash(ah, a.place);
                if s.closed_index.contains_key(&sh) {
                    s.c.duplicates += 1;
                    continue;
                }
                match s.best_g.get(&sh) {
                    Some(&bg) if bg <= cg => {
                        s.c.duplicates += 1;
                        continue;
                    }
                    _ => {}
                }
                s.best_g.insert(sh, cg);
                s.seq += 1;
                s.open.push(Open {
                    f,
                    g: cg,
                    seq: s.seq,
                    parent: id,
                    action: a,
                    arr_hash: ah,
                });
            }
            s.c.max_open = s.c.max_open.max(s.open.len());
            if s.open.len() > cfg.max_open {
                s.drop_worst_half();
            }
        }
        let elapsed_search = s.t0.elapsed();
        let Some(best) = s.best.take() else {
            return Ok(match stopped_by {
                Some(r) => Outcome::TimedOut { stopped_by: r },
                None => Outcome::Infeasible {
                    reason:
                        "the search space (with its sampled buffers) was exhausted without a plan"
                            .into(),
                },
            });
        };
        let before = best.cost;
        let mut actions = best.actions;
        let mut cost = before;
        let mut best_at = best.at;
        if cfg.refinement {
            let mut rrng = Rng::seed_from_u64(self.seed ^ 0x0005_EED0_FA11);
            let refined = refine::refine(problem, &actions, cfg.refine_samples, &mut rrng);
            let rc = cm.plan_cost(robot0, &refined);
            if rc < cost - 1e-9 {
                actions = refined;
                cost = rc;
                best_at = s.t0.elapsed();
                on_improve(&Improvement {
                    cost,
                    elapsed: best_at,
                    actions: &actions,
                });
                s.c.improvements += 1;
            }
        }
        let total = s.t0.elapsed();
        let mut stats = Stats::new();
        let c = &s.c;
        stats.insert("expansions".into(), c.expansions.into());
        stats.insert("generated".into(), c.generated.into());
        stats.insert("duplicates".into(), c.duplicates.into());
        stats.insert("goal_attempts".into(), c.goal_attempts.into());
        stats.insert("pruned".into(), c.pruned.into());
        stats.insert("open_dropped".into(), c.open_dropped.into());
        stats.insert("max_open".into(), c.max_open.into());
        stats.insert("states_stored".into(), (s.closed.len() + c.max_open).into());
        stats.insert("buffer_samples".into(), samples.into());
        stats.insert("search_time_s".into(), elapsed_search.as_secs_f64().into());
        stats.insert("cost_before_refinement".into(), before.into());
        stats.insert("cost_after_refinement".into(), cost.into());
        let plan = AnytimeStats {
            seed: self.seed,
            improvements: c.improvements,
            time_to_first: s.first_at,
            time_best_s: best_at.as_secs_f64(),
            time: total,
            stopped_by,
        }
        .into_plan(self.name(), cost, actions, stats, goal);
        Ok(Outcome::Solved(plan))
    }
}
