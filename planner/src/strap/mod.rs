//! STRAP (Hu, Szczekulski, Peddabomma, Christensen): A* over robot pose + arrangement with
//! goal attempting after every expansion, best-plan pruning and plan refinement.
//!
//! * **State**: the arrangement and the robot pose (where the last place left the robot).
//!   `g` is Eq. A.1 along the path, `h` is
//!   [`Problem::lower_bound_from`](crate::Problem::lower_bound_from): Eq. A.2 plus the
//!   robot's approach to the nearest object not at goal, plus `2R` for each further object
//!   (stationary robot; `CostModel::transit_bound`), plus `MC` (and `2R`, stationary) for
//!   each cycle of a packing of the dependency graph. The last term is admissible but not
//!   consistent (a move into a buffer may break a cycle), so a child's `f` is pathmaxed to
//!   at least its parent's: `f` never falls along a path.
//!   For the mobile robot the perimeter balance term of the bound is too dear per child
//!   (O(n^2)); it is computed once per expansion and prunes the expansion against the
//!   incumbent.
//! * **Open list**: ordered by [`crate::search::best_first`] (`f = g + h`, ties to the
//!   larger `g`, then to the earlier generated state), so the order never depends on
//!   hashing. A state generated again keeps its lower-`g` version; stale heap entries are
//!   skipped when popped. Closed states are never reopened: exact with the transit bound
//!   alone (consistent); with the cycle term a state may be closed before its cheapest
//!   path arrives, which costs optimality of the A* part only, not soundness of pruning
//!   (`f` never exceeds the cost of a completion) nor goal attempting.
//! * **Successors** ([`successors`]): each object not at goal, except the one moved to reach
//!   this state (rule 1), goes to its goal if free, else to sampled buffers; an object
//!   already in a buffer only samples poses where it would have collided with the
//!   arrangement of the state in which it was last moved (rule 2). Beside those uniform
//!   samples, an object still at its start whose goal is taken gets `anchored_buffers`
//!   children drawn around the travel's anchors and ranked by the travel they add
//!   ([`buffers`], #33); `--paper` turns them off.
//! * **Goal attempting**: after each expansion, TRLB from the expanded arrangement (after
//!   the first, ordered by travel and with each buffer the valid sample adding the least
//!   travel, `travel_buffers`, not TRLB's first fit); path + attempt is a complete plan,
//!   kept when cheapest, and every open state with `f` at or above the best cost is
//!   dropped (it cannot lead to a strictly cheaper plan). Each kept
//!   plan is refined at once by a cheap Alg. 1 pass (32 candidates per buffer): the bound
//!   then prunes with the cost the plan will really have, and an anytime caller holds what a
//!   deadline at that moment would return (measured in BENCHMARKS.md, "STRAP's anytime
//!   refinement"). The first plan alone is also held before its refinement
//!   (`offer_unrefined_first`, #33; off in `--paper`), so the first plan comes at TRLB's
//!   own time. STRAP's TRLB is the published one but on the longest searches: after 256
//!   tree attempts it leans on its progress (`TrlbConfig::long_after`, #33; off in
//!   `--paper`), which on the densest tables cut a heavy-tailed first plan (up to 3,445
//!   attempts) to at most 297 attempts.
//! * **The best plan improved** (#33; `--paper` turns it off): every `REORDER_EVERY`
//!   expansions and whenever a plan was found since the last round (a round that improves
//!   the plan counts, so rounds follow each other, one expansion apart, while they pay), a
//!   local search pass over its order ([`reorder`]: every block move priced, then random
//!   moves), a sweep of parks ([`crate::search::parks`]: an object parked on the way, or a
//!   buffer visit dropped) when the order moves find nothing, and one window of
//!   `window_actions` consecutive actions put in its cheapest feasible order by exact A*
//!   ([`window`]; the windows slide by half their length; a plan one window holds gets
//!   that window and the parks, not the order moves, which it makes redundant). When
//!   neither pays: descents from the plan with each of its buffer visits dropped (another
//!   object may be the cheaper one to park), and `kicks` rounds of an iterated local
//!   search (a few random feasible moves, then sweeps, parks and windows from there, kept
//!   when cheaper). A goal attempt's plan within `descend_within` of the best plan gets
//!   such a descent too. When the A* ends with budget left, all of it until nothing pays.
//!   Each improvement is offered as a goal attempt's plan is (refined, with the band along
//!   the edges for a mobile robot, `edge_poses`, and it prunes). At scale this is where the
//!   plan improves: the whole-state A* rarely finds a cheaper plan there.
//! * **Termination**: a goal state popped, open list empty, or budget spent; the best plan
//!   is then refined ([`crate::search::refine`], the paper's Alg. 1).
//! * **Anytime contract**: the best plan lives in an [`Incumbent`]; its bound is the
//!   pruning bound.
//!
//! * **With a reach** (#32's model, [`crate::stands`]; `stand_in_state`, the default): the
//!   robot pose of a state is the base's stand on the perimeter. A child's stands come from
//!   where the base stands ([`ReachModel::step`]: the pick from there when it reaches, else
//!   from the nearest stand that does; the place likewise from the pick's), so its `g` is
//!   the reach model's cost of the path with those stands. Its `h` is the reach model's
//!   bound ([`ReachModel::bound`]: `MC` per object not at goal and per packed cycle, plus the
//!   covering walk over the stands that reach every remaining pick and place), admissible
//!   and pathmaxed as above; it prunes. That bound is weak (a walk that covers an arc, not
//!   one that carries), and ordered by it alone A* stayed among cheap moves near the root
//!   and its plans were no better than the closest-edge search's with stands chosen
//!   afterwards; so the open list's *order* takes a child's remaining cost as at least
//!   `reach_order_weight` (0.7) times the closest-edge transit bound from its place, while
//!   pruning keeps the admissible `f` (BENCHMARKS.md, "STRAP with the stand in its state").
//!   Goal attempts cost TRLB's completion by the cheapest stands for its order from where
//!   the base stands ([`stands::cheapest`], after the covering bound says it can beat the
//!   incumbent), and every offered plan gets the cheapest stands for its whole order, which
//!   is never dearer than the path's greedy ones. Alg. 1 still relocates buffers by the
//!   closest-edge terms; a relocation is kept only when the plan's reach-model cost falls.
//!
//! Children's `h` comes from [`ChildHeuristic`] (O(1) per buffer child, O(n) per goal
//! child, checked against the full transit bound in debug builds) and the parent's cycle
//! packing (O(n^2) once per expansion, O(1) per child).
//!
//! The open list holds only (parent, action, g, f, hash) per state; arrangements are
//! materialised when a state is expanded, which keeps memory per generated state small.

pub mod buffers;
pub mod window;

use crate::budget::{Budget, Improvement, Outcome, Planner, StopReason};
use crate::cost::{ChildHeuristic, CostModel};
use crate::deps::CyclePacking;
use crate::geometry::{Point, all_at_goal};
use crate::incumbent::Incumbent;
use crate::plan::{Action, Stats};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::scene::Scene;
use crate::search::poses::Band;
use crate::search::{Entry, OpenList, ancestors, parks, path_to, refine, reorder};

/// Expansions between two local search passes over the best plan's order.
const REORDER_EVERY: u64 = 32;
/// Passes at most after the A* has ended (each must improve for the next to run).
const POLISH_PASSES: usize = 64;
/// Descents from the best plan with a buffer visit dropped, per round at most.
const UNPARKS_PER_ROUND: usize = 8;
use crate::hash::FastMap;
use crate::stands::{self, ReachModel};
use crate::trlb::{self, Query, SearchStats, TravelAware, TrlbConfig};
use rearrange_types::table::Stretch;
use std::time::Duration;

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
    /// Buffers where they pay ([`buffers`]): for each object at its start whose goal is
    /// blocked, this many extra buffer children drawn around the travel's anchors, ranked
    /// by the travel they add and refined, beside the uniform samples. `0`: the paper's
    /// sampler alone.
    pub anchored_buffers: usize,
    /// Goal attempts after the first serve each buffer by the travel it adds (the valid
    /// sample nearest the pick-to-goal travel, `trlb::alloc`), not by TRLB's first fit.
    /// Off, with `anchored_buffers`, `reorder_moves` and `window_actions` 0: the paper's
    /// STRAP, its plans exactly as they were.
    pub travel_buffers: bool,
    /// Improvement at scale ([`crate::search::reorder`]): in each round of improvement
    /// (`Search::improve_best`) and in passes after the A* ends with budget left, a local
    /// search over the best plan's order: the sweep of every block move, then this many
    /// random moves per action; `0`: neither.
    pub reorder_moves: usize,
    /// Exact search over windows of this many consecutive actions of the best plan
    /// ([`window`], at most `window::MAX_LEN`): one window in each round of improvement,
    /// the windows sliding by half their length, and whole sweeps after the A* ends with
    /// budget left; `0`: none.
    pub window_actions: usize,
    /// Iterated local search: when a pass and a window find nothing, this many rounds of a
    /// kick (`kick_moves` random feasible moves of the best plan) and a descent (sweeps and
    /// windows) from it; `0`: none.
    pub kicks: usize,
    pub kick_moves: usize,
    /// Buffer visits added and dropped ([`crate::search::parks`]): after the sweep of
    /// block moves finds nothing, and in every descent, a sweep that parks an object on the
    /// way (splits an action in two at a buffer) or drops a buffer visit (merges an
    /// object's two actions), the best kept when it pays; and descents from the best plan
    /// with a buffer visit dropped. Off: the order search keeps the plan's actions.
    pub parks: bool,
    /// For a mobile robot, buffer poses also from the band along the table's edges
    /// ([`crate::search::poses::Band`]) in the refinement of every plan (the parks
    /// always look there). Off: Alg. 1 draws as the paper's does.
    pub edge_poses: bool,
    /// A goal attempt's plan dearer than the best one by less than this share of the best
    /// one's cost gets a descent (the kicks' sweeps, parks and windows), offered when it ends below
    /// the best plan; `0`: none.
    pub descend_within: f64,
    /// After the first goal attempt (TRLB's own run), a second from the start ordered by
    /// travel, as every later attempt is.
    pub guided_root: bool,
    /// The first plan is held as soon as it is found, before Alg. 1 refines it (the
    /// refined plan follows): an anytime caller has a plan a refinement earlier. Off: the
    /// first plan held is the refined one, as every later one is.
    pub offer_unrefined_first: bool,
    /// Tree attempts per goal attempt (the first one, from the start state, gets the
    /// budget's own iterations so that it equals a TRLB run with `trlb`, the same seed and
    /// budget).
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
    /// For a robot with a reach (#32's model, [`crate::stands`]): search in that model, the
    /// base's stand in the state (module docs). Off: search closest-edge, as the paper's
    /// STRAP does, and leave the stands to the caller ([`crate::algorithms::solve_with_stands`]).
    pub stand_in_state: bool,
    /// With the stand in the state: the open list's order takes each child's remaining cost
    /// as at least this share of the closest-edge bound (Eq. A.2 from its place). The reach
    /// model's own bound (the covering walk) is admissible but weak, and ordered by it alone
    /// A* stays among cheap moves near the root; pruning always uses the admissible bound.
    /// `0` orders by the reach bound alone (BENCHMARKS.md, "STRAP with the stand").
    pub reach_order_weight: f64,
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
            anchored_buffers: 2,
            travel_buffers: true,
            reorder_moves: 4,
            window_actions: 10,
            kicks: 4,
            kick_moves: 3,
            parks: true,
            edge_poses: true,
            descend_within: 0.05,
            guided_root: true,
            offer_unrefined_first: true,
            attempt_iterations: 8,
            refine_samples: 256,
            improve_refine_samples: 32,
            max_open: 1_000_000,
            // Published TRLB but on the densest tables (`TrlbConfig::long_after`).
            trlb: TrlbConfig {
                long_after: Some(trlb::LONG_AFTER),
                ..TrlbConfig::default()
            },
            rules: Rules {
                no_repeat: true,
                buffer_to_buffer: true,
            },
            stand_in_state: true,
            reach_order_weight: 0.7,
        }
    }
}

impl StrapConfig {
    /// The paper's STRAP: the full algorithm without any of #33's additions (uniform
    /// buffer samples only, first-fit goal attempts, no search over the plan's order or its
    /// buffer visits, Alg. 1 drawing as the paper's); its plans exactly as they were.
    pub fn paper() -> Self {
        Self {
            anchored_buffers: 0,
            travel_buffers: false,
            reorder_moves: 0,
            window_actions: 0,
            kicks: 0,
            parks: false,
            edge_poses: false,
            descend_within: 0.0,
            guided_root: false,
            offer_unrefined_first: false,
            trlb: TrlbConfig::default(),
            ..Self::default()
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
/// other object; for rule 2 they are drawn within `2R` of the ancestor pose of a random
/// object that has moved since, which samples exactly the region the rule allows (around an
/// object that has not moved, the region is empty: it is where that object still is).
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
        if arr[k].same_place(goal[k]) {
            continue;
        }
        if rules.no_repeat && state.last_moved == Some(k) {
            continue;
        }
        let g = goal[k];
        let others = || (0..n).filter(move |&j| j != k).map(|j| arr[j]);
        if scene.free_among(g, others()) {
            out.push(Action::new(k, arr[k], g));
            continue;
        }
        let anc = if rules.buffer_to_buffer {
            ancestor_of(k)
        } else {
            None
        };
        // Rule 2's region: within 2R of an object of the ancestor arrangement, yet clear of
        // the current one, so only around objects that have moved since (around one that
        // has not, every point is refused by the clearance check below).
        let moved: Vec<usize> = match anc {
            Some(a) => (0..n)
                .filter(|&j| j != k && !a[j].same_place(arr[j]))
                .collect(),
            None => Vec::new(),
        };
        if anc.is_some() && moved.is_empty() {
            continue;
        }
        // As many draws as the old sampler (around any of the n - 1 others) spent around
        // moved objects, so the children expected are the same and no draw is wasted; `n`
        // draws all in the region multiplied the branching (an exactness search of six
        // objects went from under a second to over two minutes).
        let draws = if anc.is_some() {
            (samples * moved.len()).div_ceil(n - 1)
        } else {
            samples
        };
        for _ in 0..draws {
            let p = match anc {
                None => scene.sample(rng),
                Some(a) => {
                    // A point within 2R of a moved object's pose in the ancestor arrangement.
                    let j = moved[rng.below(moved.len())];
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
                out.push(Action::new(k, arr[k], p));
            }
        }
    }
    out
}

/// The Zobrist key of "object `object` at pose `p`": a hash, not a random source. A state's
/// key is the XOR of its (object, pose) keys, so a move updates it in O(1). 128 bits: two
/// rounds of the SplitMix64 finaliser over the object index and the pose's exact bits make
/// accidental collisions between the ~10^7 states a search can hold negligible.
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

/// A state waiting in the open list (with its `f` and `g`, [`OpenList`]'s entries).
#[derive(Clone, Copy, Debug)]
struct Open {
    parent: usize,
    action: Action,
    arr_hash: u128,
    /// The admissible `f` (pathmaxed), which prunes; the heap's key may differ (the reach
    /// model's order, [`Search::expand`]).
    lb: f64,
}

/// The state about to be expanded (the start state, or one popped from the open list).
struct Pending {
    parent: Option<usize>,
    arr: Vec<Point>,
    robot: Point,
    g: f64,
    /// `g` plus the bound, pathmaxed (the children's `f` starts from it).
    f: f64,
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
    pruned: u64,
    open_dropped: u64,
    max_open: usize,
    /// Local search passes over the order, and those that found a cheaper one.
    reorder_passes: u64,
    reordered: u64,
    /// Windows searched exactly, those that found a cheaper order, and their expansions.
    windows: u64,
    windowed: u64,
    window_expansions: u64,
    /// Rounds of the iterated local search, and those that found a cheaper plan.
    kicks: u64,
    kicked: u64,
    /// Sweeps of park and unpark moves, and those that found a cheaper plan.
    park_sweeps: u64,
    parked: u64,
    /// Descents from goal attempts' plans near the best one, and those that beat it.
    descents: u64,
    descended: u64,
    /// Descents from the best plan with a buffer visit dropped, and those that beat it.
    unparks: u64,
    unparked: u64,
}

/// STRAP behind the planner interface.
#[derive(Clone, Debug, Default)]
pub struct Strap {
    pub config: StrapConfig,
    pub seed: u64,
}

/// One STRAP search: the tree, the open list and the incumbent.
struct Search<'p, 'i> {
    cfg: &'p StrapConfig,
    problem: &'p Problem,
    scene: Scene,
    cm: CostModel,
    seed: u64,
    samples: usize,
    /// Buffer sampling for successors.
    rng: Rng,
    /// Forked for every goal attempt after the first.
    attempt_rng: Rng,
    /// For refining improvements (its own stream, so refinement never shifts the search's).
    refine_rng: Rng,
    /// For the anchored buffers (its own stream: the uniform samples stay the paper's).
    buffer_rng: Rng,
    /// For the order's local search (its own stream too).
    reorder_rng: Rng,
    /// Where the next window starts in the best plan.
    window_at: usize,
    /// Where the next round's descents from unparked plans start.
    unpark_at: usize,
    /// The best plan's cost when the last round of improvement ended.
    improved: Option<f64>,
    closed: Vec<Closed>,
    closed_index: FastMap<u128, usize>,
    best_g: FastMap<u128, f64>,
    open: OpenList<Open>,
    incumbent: Incumbent<'i>,
    c: Counters,
    /// The reach model when the search runs in it (`stand_in_state` and a robot with a
    /// reach); the robot pose of a state is then the base's stand.
    reach: Option<ReachModel>,
    /// With `reach`: the stands that reach each object's goal.
    goal_sets: Vec<Vec<Stretch>>,
    /// The band along the table's edges, made once (the parks and Alg. 1 ask it).
    band: Band,
}

impl<'p, 'i> Search<'p, 'i> {
    fn new(
        strap: &'p Strap,
        problem: &'p Problem,
        on_improve: &'i mut dyn FnMut(&Improvement<'_>),
    ) -> Self {
        let cfg = &strap.config;
        let samples = if cfg.buffer_samples == 0 {
            problem.len()
        } else {
            cfg.buffer_samples
        };
        let reach = problem.reach_model().filter(|_| cfg.stand_in_state);
        let goal_sets = reach.map_or_else(Vec::new, |m| {
            problem.goal().iter().map(|g| m.sets(*g)).collect()
        });
        Self {
            cfg,
            problem,
            scene: *problem.scene(),
            cm: problem.cost_model(),
            seed: strap.seed,
            samples,
            rng: Rng::seed_from_u64(strap.seed),
            attempt_rng: Rng::seed_from_u64(strap.seed),
            refine_rng: Rng::seed_from_u64(strap.seed ^ 0x0005_EED0_FA12),
            buffer_rng: Rng::seed_from_u64(strap.seed ^ 0x00B0_FFE2_5A3D),
            reorder_rng: Rng::seed_from_u64(strap.seed ^ 0x0000_02DE_2F00),
            window_at: 0,
            unpark_at: 0,
            improved: None,
            closed: Vec::new(),
            closed_index: FastMap::default(),
            best_g: FastMap::default(),
            open: OpenList::default(),
            incumbent: Incumbent::new(on_improve),
            c: Counters::default(),
            reach,
            goal_sets,
            band: Band::new(problem.scene()),
        }
    }

    /// Where the robot is after `a`: its place, or with the reach model the stand it placed
    /// from.
    fn robot_after(&self, a: &Action) -> Point {
        match (self.reach, a.place_from) {
            (Some(_), Some(s)) => Point::new(s.x, s.y),
            _ => a.place,
        }
    }

    /// The perimeter arc of a stand (a point on the perimeter).
    fn arc(&self, stand: Point) -> f64 {
        self.scene.table.closest_edge(stand).arc
    }

    /// A complete plan as the problem's robot carries it out, and its cost: with the reach
    /// model, the cheapest stands for its order (never dearer than the stands the search
    /// chose); else unchanged, Eq. A.1. `None` if a point is out of every stand's reach
    /// (not for plans of this search: its points are all reachable).
    fn costed(&self, actions: Vec<Action>) -> Option<(Vec<Action>, f64)> {
        match self.reach {
            None => {
                let c = self.cm.plan_cost(self.problem.robot().start, &actions);
                Some((actions, c))
            }
            Some(m) => m.assign(self.problem.robot().start, &actions).ok(),
        }
    }

    fn state_hash(&self, arr_hash: u128, robot: Point) -> u128 {
        if self.cfg.robot_in_state {
            arr_hash ^ robot_hash(robot)
        } else {
            arr_hash
        }
    }

    /// The tree's parent pointer and action of closed state `i` (`None` at the root).
    fn link(&self, i: usize) -> Option<(usize, Action)> {
        let c = &self.closed[i];
        Some((c.parent?, c.action?))
    }

    fn path(&self, i: usize) -> Vec<Action> {
        path_to(i, |j| self.link(j))
    }

    /// The start state, expanded first, outside the heap.
    fn start_state(&self) -> Pending {
        let start = self.problem.start().to_vec();
        let arr_hash = start
            .iter()
            .enumerate()
            .fold(0u128, |h, (i, p)| h ^ zob(i, *p));
        let cycles = CyclePacking::of(&self.scene, &start, self.problem.goal()).count;
        let (robot, f) = match self.reach {
            // The base starts at its start's closest edge point, as the stands' walk does.
            Some(m) => {
                let e = self.scene.table.closest_edge(self.problem.robot().start);
                let f = self.problem.reach_bound_with(&m, e.arc, &start, cycles);
                (e.point, f)
            }
            None => {
                let robot = self.problem.robot().start;
                // The bound the children get (no balance term), so pathmax starts level.
                (robot, self.problem.cycle_bound_with(robot, &start, cycles))
            }
        };
        Pending {
            parent: None,
            arr: start,
            robot,
            g: 0.0,
            f,
            action: None,
            arr_hash,
        }
    }

    /// The best open state worth expanding: stale entries (closed since, or superseded by
    /// a cheaper copy) and entries the incumbent's bound prunes are skipped. `None` when
    /// the open list is empty.
    fn pop(&mut self) -> Option<Pending> {
        while let Some(Entry { g, item: o, .. }) = self.open.pop() {
            let f = o.lb;
            let robot = self.robot_after(&o.action);
            let h = self.state_hash(o.arr_hash, robot);
            if self.closed_index.contains_key(&h) || self.best_g.get(&h).is_some_and(|&bg| bg < g) {
                continue;
            }
            if f >= self.incumbent.bound() {
                continue;
            }
            let mut arr = self.closed[o.parent].arr.clone();
            arr[o.action.object] = o.action.place;
            return Some(Pending {
                parent: Some(o.parent),
                arr,
                robot,
                g,
                f,
                action: Some(o.action),
                arr_hash: o.arr_hash,
            });
        }
        None
    }

    /// Moves a state into the tree and returns its index.
    fn close(&mut self, p: Pending) -> usize {
        let id = self.closed.len();
        let h = self.state_hash(p.arr_hash, p.robot);
        self.closed_index.insert(h, id);
        self.closed.push(Closed {
            arr: p.arr,
            parent: p.parent,
            action: p.action,
        });
        self.c.expansions += 1;
        id
    }

    /// Offers a complete plan; on improvement refines it (cheaply), records it and prunes
    /// the open list with the new bound.
    ///
    /// `cost` is what the plan costs at most: with the reach model the plan's stands are
    /// then chosen afresh for its whole order ([`Search::costed`]), which can only lower it.
    fn offer(&mut self, cost: f64, actions: impl FnOnce() -> Vec<Action>) {
        if !self.incumbent.improves(cost) {
            return;
        }
        let Some((mut actions, mut cost)) = self.costed(actions()) else {
            return;
        };
        if self.cfg.refinement && self.cfg.improve_refine_samples > 0 {
            if self.cfg.offer_unrefined_first && self.incumbent.cost().is_none() {
                self.incumbent.offer(cost, actions.clone());
            }
            // Refined as found, so the bound prunes with the cost the plan will have, and an
            // anytime caller holds a plan as good as the one a deadline then would return.
            let refined = refine::refine(
                self.problem,
                &actions,
                self.cfg.improve_refine_samples,
                self.cfg.edge_poses.then_some(&self.band),
                &mut self.refine_rng,
            );
            if let Some((refined, rc)) = self.costed(refined)
                && rc < cost - 1e-9
            {
                (actions, cost) = (refined, rc);
            }
        }
        self.incumbent.offer(cost, actions);
        let bound = self.incumbent.bound();
        let gone = self.open.prune(|e| e.item.lb < bound);
        self.c.pruned += gone.len() as u64;
        self.forget(&gone);
    }

    /// Goal attempting from closed state `id` (robot at `robot`, path cost `g`): TRLB to
    /// the goal; path + attempt is offered as a complete plan. The first attempt, from the
    /// start, is exactly a TRLB run with `cfg.trlb`, this seed and budget (published TRLB's
    /// run whenever it ends within `trlb::LONG_AFTER` tree attempts); later ones are
    /// travel-aware and capped at `attempt_iterations` tree attempts.
    fn attempt_goal(&mut self, id: usize, robot: Point, g: f64, budget: &Budget, first: bool) {
        self.c.goal_attempts += 1;
        let (mut arng, sub) = if first {
            // Capped by the budget's own iterations, as a plain TRLB run with this budget
            // is: uncapped, an iteration-only budget on an instance TRLB cannot solve never
            // ended (nothing else interrupts the attempt).
            (
                Rng::seed_from_u64(self.seed),
                budget.sub(budget.max_iterations),
            )
        } else {
            (
                self.attempt_rng.fork(),
                budget.sub(Some(self.cfg.attempt_iterations)),
            )
        };
        let mut st = SearchStats::default();
        let cm = self.cm;
        let travel = (!first).then_some(TravelAware {
            cost: &cm,
            robot,
            buffers: self.cfg.travel_buffers,
        });
        let query = Query {
            scene: &self.scene,
            from: &self.closed[id].arr,
            target: self.problem.goal(),
            travel,
        };
        if let Ok(rest) = trlb::search(query, &self.cfg.trlb, &mut arng, &sub, &mut st) {
            let rest_cost = match self.reach {
                None => Some(cm.plan_cost(robot, &rest)),
                // The attempt's cheapest stands from where the base stands (exact for its
                // order); the offer then chooses the whole plan's.
                Some(m) => {
                    let sets: Vec<_> = rest
                        .iter()
                        .flat_map(|a| [m.sets(a.pick), m.sets(a.place)])
                        .collect();
                    let from = self.arc(robot);
                    let mc = m.manipulation_cost * rest.len() as f64;
                    // The programme only when the order's bound leaves room under the
                    // incumbent (it is most of an attempt's cost).
                    let lb = mc + m.moved(stands::walk_bound(&m.table, from, &sets));
                    if g + lb >= self.incumbent.bound() {
                        return;
                    }
                    m.cheapest(from, &sets).map(|(_, w)| mc + w)
                }
            };
            let Some(rest_cost) = rest_cost else { return };
            let cost = g + rest_cost;
            let bound = self.incumbent.bound();
            if cost < bound {
                let mut full = self.path(id);
                full.extend(rest);
                self.offer(cost, || full);
            } else if cost < bound + self.cfg.descend_within * bound.abs() {
                // Dearer than the best plan, but near it: its descent may end below it
                // (another object parked, another order), where the best plan's does not.
                let mut full = self.path(id);
                full.extend(rest);
                self.c.descents += 1;
                if let Some((better, c)) = self.descend(full, cost, budget)
                    && c < bound
                {
                    self.c.descended += 1;
                    self.offer(c, || better);
                }
            }
        }
    }

    /// For each object, the closed state whose action last moved it (rule 2's ancestors),
    /// walking up from `id`.
    fn moved_in(&self, id: usize) -> Vec<Option<usize>> {
        let n = self.problem.len();
        let mut moved_in: Vec<Option<usize>> = vec![None; n];
        let mut remaining = n;
        for (i, a) in ancestors(id, |j| self.link(j)) {
            if moved_in[a.object].is_none() {
                moved_in[a.object] = Some(i);
                remaining -= 1;
                if remaining == 0 {
                    break;
                }
            }
        }
        moved_in
    }

    /// Generates the children of closed state `id` and pushes those that neither the
    /// bound nor a cheaper copy rule out.
    fn expand(&mut self, id: usize, robot: Point, g: f64, parent_f: f64, arr_hash: u128) {
        let goal = self.problem.goal();
        let bound = self.incumbent.bound();
        let cm = self.cm;
        let parent_arr = self.closed[id].arr.clone();
        // The cycle term of `Problem::lower_bound_from`: a child keeps the parent's packed
        // cycles but the one holding the object it moved.
        let cycles = CyclePacking::of(&self.scene, &parent_arr, goal);
        let charge = cm.cycle_charge(self.scene.radius);
        // The parent's full bound, with the mobile balance term the children's incremental
        // `h` leaves out (O(n log n), once per expansion), prunes the whole expansion when
        // the incumbent is no worse. Not pathmaxed into the children: they would all tie at
        // it and be taken costliest first (mobile n = 20-50 plans got 12-17% dearer).
        // Without an incumbent nothing is pruned, so the term is not computed (without goal
        // attempting that is the whole search: a quarter to a third of its time on Fig. 7's
        // mobile scenes). The reach model's bound is the children's own, already checked
        // when this state was popped.
        if self.reach.is_none()
            && bound.is_finite()
            && g + self
                .problem
                .lower_bound_with(robot, &parent_arr, cycles.count)
                >= bound
        {
            self.c.pruned += 1;
            return;
        }
        let last_moved = self.closed[id].action.map(|a| a.object);
        let moved_in = self.moved_in(id);
        let mut succ = {
            let closed = &self.closed;
            successors(
                &self.scene,
                StateView {
                    arr: &closed[id].arr,
                    last_moved,
                },
                goal,
                |k| moved_in[k].map(|c| closed[c].arr.as_slice()),
                self.samples,
                self.cfg.rules,
                &mut self.rng,
            )
        };
        if self.cfg.anchored_buffers > 0 {
            // Objects still at their start (rule 2 governs the buffered ones), not the one
            // just moved (rule 1), whose goal is taken: `successors` gave each object whose
            // goal is free its one to-goal child, so the others are the taken ones.
            let mut goal_free = vec![false; parent_arr.len()];
            for a in &succ {
                if a.place.same_place(goal[a.object]) {
                    goal_free[a.object] = true;
                }
            }
            for k in 0..parent_arr.len() {
                let blocked = !parent_arr[k].same_place(goal[k])
                    && last_moved != Some(k)
                    && moved_in[k].is_none()
                    && !goal_free[k];
                if !blocked {
                    continue;
                }
                let near = buffers::anchored(
                    &self.scene,
                    &cm,
                    &parent_arr,
                    goal,
                    k,
                    robot,
                    buffers::DRAWS.min(self.samples.max(8)),
                    self.cfg.anchored_buffers,
                    &mut self.buffer_rng,
                );
                succ.extend(near.into_iter().map(|b| Action::new(k, parent_arr[k], b)));
            }
        }
        let transit = cm.transit_per_object(self.scene.radius);
        let child_h = ChildHeuristic::new(cm, &parent_arr, goal, transit);
        // With the reach model: the stands reaching each object not at goal where it is.
        let at_goal: Vec<bool> = parent_arr
            .iter()
            .zip(goal)
            .map(|(p, q)| p.same_place(*q))
            .collect();
        let cur_sets: Vec<Vec<Stretch>> = match self.reach {
            Some(m) => parent_arr
                .iter()
                .zip(&at_goal)
                .map(|(p, done)| if *done { Vec::new() } else { m.sets(*p) })
                .collect(),
            None => Vec::new(),
        };
        let away = at_goal.iter().filter(|d| !**d).count();
        let from = self.arc(robot);
        for a in succ {
            self.c.generated += 1;
            let k = a.object;
            let (a, cg, ch, child_robot, order_h) = match self.reach {
                None => {
                    let cg = g + cm.action_cost(robot, a.pick, a.place);
                    let ch = child_h.child(k, a.place);
                    debug_assert!(
                        {
                            let mut child = parent_arr.clone();
                            child[k] = a.place;
                            let full = cm.transit_bound(a.place, &child, goal, self.scene.radius);
                            (full - ch).abs() <= 1e-6 * full.max(1.0)
                        },
                        "incremental h disagrees with the transit bound"
                    );
                    (a, cg, ch, a.place, ch)
                }
                Some(m) => {
                    let to_goal = a.place.same_place(goal[k]);
                    let buffer_sets = (!to_goal).then(|| m.sets(a.place));
                    let place_sets = buffer_sets.as_deref().unwrap_or(&self.goal_sets[k]);
                    // A buffer no stand reaches is no move for this robot.
                    let Some(step) = m.step(from, &cur_sets[k], place_sets) else {
                        continue;
                    };
                    let gs = &self.goal_sets;
                    let others = (0..parent_arr.len())
                        .filter(|&j| j != k && !at_goal[j])
                        .flat_map(|j| [cur_sets[j].as_slice(), gs[j].as_slice()]);
                    let mine = buffer_sets
                        .iter()
                        .flat_map(|b| [b.as_slice(), gs[k].as_slice()]);
                    // The cycle term is added below, as for the other models.
                    let ch = m.bound(
                        step.place_arc,
                        away - usize::from(to_goal),
                        0,
                        others.chain(mine),
                    );
                    let table = &m.table;
                    let a = Action {
                        pick_from: Some(stands::stand_pose(table, step.pick_arc)),
                        place_from: Some(stands::stand_pose(table, step.place_arc)),
                        ..a
                    };
                    let oh = ch.max(self.cfg.reach_order_weight * child_h.child(k, a.place));
                    (a, g + step.cost, ch, table.at_arc(step.place_arc), oh)
                }
            };
            // Pathmax: the cycle term is not consistent, and a child's completions are its
            // parent's, so the parent's `f` bounds them too.
            let f = (cg + ch + cycles.after_moving(k) as f64 * charge).max(parent_f);
            let key = (cg + order_h + cycles.after_moving(k) as f64 * charge).max(parent_f);
            if f >= bound {
                self.c.pruned += 1;
                continue;
            }
            let ah = arr_hash ^ zob(k, a.pick) ^ zob(k, a.place);
            let sh = self.state_hash(ah, child_robot);
            if self.closed_index.contains_key(&sh)
                || self.best_g.get(&sh).is_some_and(|&bg| bg <= cg)
            {
                self.c.duplicates += 1;
                continue;
            }
            self.best_g.insert(sh, cg);
            self.open.push(
                key,
                cg,
                Open {
                    parent: id,
                    action: a,
                    arr_hash: ah,
                    lb: f,
                },
            );
        }
        self.c.max_open = self.c.max_open.max(self.open.len());
        if self.open.len() > self.cfg.max_open {
            self.drop_worst_half();
        }
    }

    /// Memory valve: keeps the better half of the open list (O(n) selection plus an O(n)
    /// heap rebuild, so a full list costs about as much as one pass over it).
    fn drop_worst_half(&mut self) {
        let gone = self.open.keep_best(self.open.len() / 2);
        self.c.open_dropped += gone.len() as u64;
        self.forget(&gone);
    }

    /// Removes dropped open entries from the duplicate table, so memory stays bounded by
    /// the open and closed lists rather than by everything ever generated.
    fn forget(&mut self, gone: &[Entry<Open>]) {
        for e in gone {
            let h = self.state_hash(e.item.arr_hash, self.robot_after(&e.item.action));
            if self.best_g.get(&h) == Some(&e.g) {
                self.best_g.remove(&h);
            }
        }
    }

    /// The A* loop: expand until a goal state is popped, the open list empties or the
    /// budget is spent (which is returned).
    fn run(&mut self, budget: &Budget) -> Option<StopReason> {
        let mut next = Some(self.start_state());
        loop {
            if let Some(r) = budget.spent(self.c.expansions) {
                return Some(r);
            }
            // An empty open list ends the search with no limit hit.
            // A plan found since the last round is improved at once (in a dense scene an
            // expansion can take a tenth of a second, and 32 of them most of the budget).
            let fresh = self.incumbent.cost().is_some() && self.incumbent.cost() != self.improved;
            if fresh || (self.c.expansions > 0 && self.c.expansions % REORDER_EVERY == 0) {
                self.improve_best(budget);
            }
            let Some(p) = next.take().or_else(|| self.pop()) else {
                return self.polish(budget);
            };
            let (robot, g, f, arr_hash) = (p.robot, p.g, p.f, p.arr_hash);
            let id = self.close(p);
            if all_at_goal(&self.closed[id].arr, self.problem.goal()) {
                // A popped goal state ends A*.
                let path = self.path(id);
                self.offer(g, || path);
                return self.polish(budget);
            }
            if self.cfg.goal_attempting {
                self.attempt_goal(id, robot, g, budget, id == 0);
                if id == 0 && self.cfg.guided_root {
                    // TRLB's own plan first (STRAP is never dearer than it), then one
                    // ordered by travel from the same root, usually the cheaper start.
                    self.attempt_goal(id, robot, g, budget, false);
                }
            }
            self.expand(id, robot, g, f, arr_hash);
        }
    }

    /// The best plan improved, every `REORDER_EVERY` expansions and whenever a plan was found
    /// since the last round: one local search pass (order moves, then parks) and one
    /// window, and when neither pays (the plan is at a local optimum of both) the descents
    /// from it with a buffer visit dropped ([`Search::unpark_pass`]) and `kicks` rounds of
    /// the iterated local search ([`Search::kick_pass`]).
    fn improve_best(&mut self, budget: &Budget) {
        let c0 = self.incumbent.cost();
        let reordered = self.reorder_pass(budget);
        let windowed = self.window_pass(budget);
        if !reordered && !windowed {
            self.unpark_pass(budget);
            for _ in 0..self.kick_rounds() {
                if budget.interrupted().is_some() {
                    break;
                }
                self.kick_pass(budget);
            }
        }
        // A round that improved the plan is followed by another after the next expansion
        // (the plan it left is as fresh as a goal attempt's); one that did not waits for a
        // new plan or the next `REORDER_EVERY` expansions.
        self.improved = if self.incumbent.cost() == c0 {
            c0
        } else {
            None
        };
    }

    /// One local search pass over the best plan ([`crate::search::reorder`]): the sweep of
    /// every block move, then (when it finds nothing) a sweep of parks, then the random
    /// pass, which also tries reversals; for a plan one window holds, the parks alone. An
    /// improvement is offered (and so refined, and prunes). Whether it found one.
    fn reorder_pass(&mut self, budget: &Budget) -> bool {
        if self.cfg.reorder_moves == 0 {
            return false;
        }
        let (Some(actions), Some(cost)) = (self.incumbent.actions(), self.incumbent.cost()) else {
            return false;
        };
        let actions = actions.to_vec();
        self.c.reorder_passes += 1;
        // A plan one window holds is put in its best order by that window, which no order
        // move beats: only the parks are left for this pass.
        let whole = self.one_window(actions.len());
        let mut found = if whole {
            None
        } else {
            reorder::sweep(self.problem, &actions, cost, budget, &|a| self.costed(a))
        };
        if found.is_none() {
            found = self.park_sweep(&actions, cost, budget);
        }
        if found.is_none() && !whole {
            let tries = self.cfg.reorder_moves * actions.len();
            let mut rng = std::mem::replace(&mut self.reorder_rng, Rng::seed_from_u64(0));
            found = reorder::pass(
                self.problem,
                &actions,
                cost,
                tries,
                &|a| self.costed(a),
                &mut rng,
            );
            self.reorder_rng = rng;
        }
        match found {
            Some((better, c)) => {
                self.c.reordered += 1;
                self.offer(c, || better);
                true
            }
            None => false,
        }
    }

    /// One sweep of park and unpark moves over `actions` (cost `cost`,
    /// [`crate::search::parks`]), its poses drawn from the order search's generator,
    /// counted; `None` when `parks` is off or nothing pays.
    fn park_sweep(
        &mut self,
        actions: &[Action],
        cost: f64,
        budget: &Budget,
    ) -> Option<(Vec<Action>, f64)> {
        if !self.cfg.parks {
            return None;
        }
        let mut rng = std::mem::replace(&mut self.reorder_rng, Rng::seed_from_u64(0));
        let found = parks::sweep(
            self.problem,
            actions,
            cost,
            budget,
            &|a| self.costed(a),
            &self.band,
            &mut rng,
        );
        self.reorder_rng = rng;
        self.c.park_sweeps += 1;
        if found.is_some() {
            self.c.parked += 1;
        }
        found
    }

    /// Window `w` of `actions` (cost `cost`) searched exactly ([`window`]), counted.
    fn window(
        &mut self,
        actions: &[Action],
        cost: f64,
        w: window::Window,
        budget: &Budget,
    ) -> Option<(Vec<Action>, f64)> {
        let (found, searched) =
            window::improve(self.problem, actions, cost, w, budget, &|a| self.costed(a));
        self.c.windows += 1;
        self.c.window_expansions += searched.expansions;
        if found.is_some() {
            self.c.windowed += 1;
        }
        found
    }

    /// One window of the best plan searched exactly, from where the last one left off; an
    /// improvement is offered. Whether it found one.
    fn window_pass(&mut self, budget: &Budget) -> bool {
        let len = self.cfg.window_actions;
        let (Some(actions), Some(cost)) = (self.incumbent.actions(), self.incumbent.cost()) else {
            return false;
        };
        if len < 2 || actions.len() < 2 {
            return false;
        }
        if self.window_at + 2 > actions.len() || self.one_window(actions.len()) {
            self.window_at = 0;
        }
        let w = window::Window {
            from: self.window_at,
            len,
        };
        self.window_at += (len / 2).max(1);
        let actions = actions.to_vec();
        match self.window(&actions, cost, w, budget) {
            Some((better, c)) => {
                self.offer(c, || better);
                true
            }
            None => false,
        }
    }

    /// Does one window hold a plan of `len` actions (so that it alone puts the plan in its
    /// best order)?
    fn one_window(&self, len: usize) -> bool {
        self.cfg.window_actions >= 2 && len <= self.cfg.window_actions
    }

    /// Windows from the best plan's start to its end, each improvement offered; whether
    /// any found a cheaper order.
    fn window_sweep(&mut self, budget: &Budget) -> bool {
        let Some(len) = self.incumbent.actions().map(<[Action]>::len) else {
            return false;
        };
        let step = (self.cfg.window_actions / 2).max(1);
        self.window_at = 0;
        let mut improved = false;
        for _ in (0..len.saturating_sub(1)).step_by(step) {
            if self.cfg.window_actions < 2 || budget.interrupted().is_some() {
                break;
            }
            improved |= self.window_pass(budget);
        }
        improved
    }

    /// How many rounds of the iterated local search a round of improvement runs: `kicks`,
    /// or none for a plan no longer than a window (a window from its start covers all of it
    /// and puts it in its best order, where a kick's descent would end again).
    fn kick_rounds(&self) -> usize {
        let longer = self
            .incumbent
            .actions()
            .is_some_and(|a| a.len() > self.cfg.window_actions);
        if longer { self.cfg.kicks } else { 0 }
    }

    /// One round of the iterated local search: the best plan kicked by `kick_moves` random
    /// feasible moves ([`reorder::kick`]), then sweeps until none pays and windows over the
    /// whole plan; the result is offered when it beats the best plan. The kick leaves the
    /// local optimum the passes and windows stopped at, and the descent from it often ends
    /// in a cheaper one (at scale the A* rarely does: BENCHMARKS.md). Whether it did.
    fn kick_pass(&mut self, budget: &Budget) -> bool {
        let (Some(actions), Some(cost)) = (self.incumbent.actions(), self.incumbent.cost()) else {
            return false;
        };
        let mut rng = std::mem::replace(&mut self.reorder_rng, Rng::seed_from_u64(0));
        let kicked = reorder::kick(self.problem, actions, self.cfg.kick_moves, &mut rng);
        self.reorder_rng = rng;
        self.c.kicks += 1;
        let Some((cur, c)) = self.costed(kicked) else {
            return false;
        };
        let Some((cur, c)) = self.descend(cur, c, budget) else {
            return false;
        };
        if c >= cost - 1e-9 * cost.abs().max(1.0) {
            return false;
        }
        self.c.kicked += 1;
        self.offer(c, || cur);
        true
    }

    /// Descents from the best plan with one buffer visit dropped ([`parks::unparked`]),
    /// each that ends below the best plan offered; whether any did. A plan at a local
    /// optimum of single moves often has a cheaper one that parks another object instead.
    fn unpark_pass(&mut self, budget: &Budget) -> bool {
        if !self.cfg.parks {
            return false;
        }
        let Some(actions) = self.incumbent.actions() else {
            return false;
        };
        let starts = parks::unparked(self.problem, actions);
        if starts.is_empty() {
            return false;
        }
        // At most `UNPARKS_PER_ROUND` descents a round, from where the last round stopped:
        // at scale a plan has dozens of buffer visits and each descent many sweeps.
        let from = self.unpark_at % starts.len();
        let take = UNPARKS_PER_ROUND.min(starts.len());
        self.unpark_at = from + take;
        let mut improved = false;
        for start in starts.into_iter().cycle().skip(from).take(take) {
            if budget.interrupted().is_some() {
                break;
            }
            self.c.unparks += 1;
            let Some((cur, c)) = self.costed(start) else {
                continue;
            };
            // The descent offers what it finds as it goes: count against the bound before.
            let before = self.incumbent.bound();
            if let Some((cur, c)) = self.descend(cur, c, budget)
                && c < before
            {
                self.c.unparked += 1;
                self.offer(c, || cur);
                improved = true;
            }
        }
        improved
    }

    /// A descent from `cur` (cost `c`): sweeps of block moves and parks until none pays,
    /// then windows over the whole plan; `None` when the budget interrupts it.
    fn descend(
        &mut self,
        mut cur: Vec<Action>,
        mut c: f64,
        budget: &Budget,
    ) -> Option<(Vec<Action>, f64)> {
        for _ in 0..POLISH_PASSES {
            budget.interrupted().is_none().then_some(())?;
            // A plan one window holds gets that window instead of the order moves.
            let len = self.cfg.window_actions;
            let found = if self.one_window(cur.len()) {
                self.window(&cur, c, window::Window { from: 0, len }, budget)
            } else {
                reorder::sweep(self.problem, &cur, c, budget, &|a| self.costed(a))
            };
            match found.or_else(|| self.park_sweep(&cur, c, budget)) {
                Some(better) => {
                    (cur, c) = better;
                    // Offered as it comes (anytime): a descent can take many sweeps.
                    if c < self.incumbent.bound() {
                        self.offer(c, || cur.clone());
                    }
                }
                None => break,
            }
        }
        let (len, mut from) = (self.cfg.window_actions, 0);
        while len >= 2 && from + 2 <= cur.len() && !self.one_window(cur.len()) {
            budget.interrupted().is_none().then_some(())?;
            let w = window::Window { from, len };
            if let Some(better) = self.window(&cur, c, w, budget) {
                (cur, c) = better;
            }
            from += (len / 2).max(1);
        }
        Some((cur, c))
    }

    /// After the A* has ended with budget left: local search passes on the best plan until
    /// one finds nothing, then a sweep of windows over the whole plan, then the kicks'
    /// rounds, again until none of them finds anything (at most `POLISH_PASSES` rounds) or
    /// the budget is spent. The end of the search (no limit hit) is returned as the A*'s
    /// was.
    fn polish(&mut self, budget: &Budget) -> Option<StopReason> {
        for _ in 0..POLISH_PASSES {
            if let Some(r) = budget.interrupted() {
                return Some(r);
            }
            if self.reorder_pass(budget) || self.window_sweep(budget) {
                continue;
            }
            let mut kicked = false;
            for _ in 0..self.kick_rounds() {
                kicked |= self.kick_pass(budget);
            }
            if !kicked {
                break;
            }
        }
        None
    }

    /// The returned plan: the incumbent refined by Alg. 1 (offered again, so a cheaper
    /// refinement counts as an improvement), with STRAP's counters.
    fn finish(mut self, stopped_by: Option<StopReason>, search_time: Duration) -> Outcome {
        let before = self.incumbent.cost();
        let refined = match self.incumbent.actions() {
            Some(actions) if self.cfg.refinement => {
                let mut rrng = Rng::seed_from_u64(self.seed ^ 0x0005_EED0_FA11);
                Some(refine::refine(
                    self.problem,
                    actions,
                    self.cfg.refine_samples,
                    self.cfg.edge_poses.then_some(&self.band),
                    &mut rrng,
                ))
            }
            _ => None,
        };
        if let Some((refined, rc)) = refined.and_then(|r| self.costed(r)) {
            self.incumbent.offer(rc, refined);
        }
        let mut stats = Stats::new();
        let c = &self.c;
        stats.insert("expansions".into(), c.expansions.into());
        stats.insert("generated".into(), c.generated.into());
        stats.insert("duplicates".into(), c.duplicates.into());
        stats.insert("goal_attempts".into(), c.goal_attempts.into());
        stats.insert("pruned".into(), c.pruned.into());
        stats.insert("open_dropped".into(), c.open_dropped.into());
        stats.insert("reorder_passes".into(), c.reorder_passes.into());
        stats.insert("reordered".into(), c.reordered.into());
        stats.insert("windows".into(), c.windows.into());
        stats.insert("windowed".into(), c.windowed.into());
        stats.insert("window_expansions".into(), c.window_expansions.into());
        stats.insert("kicks".into(), c.kicks.into());
        stats.insert("kicked".into(), c.kicked.into());
        stats.insert("park_sweeps".into(), c.park_sweeps.into());
        stats.insert("parked".into(), c.parked.into());
        stats.insert("descents".into(), c.descents.into());
        stats.insert("descended".into(), c.descended.into());
        stats.insert("unparks".into(), c.unparks.into());
        stats.insert("unparked".into(), c.unparked.into());
        stats.insert("max_open".into(), c.max_open.into());
        stats.insert(
            "states_stored".into(),
            (self.closed.len() + c.max_open).into(),
        );
        stats.insert("buffer_samples".into(), self.samples.into());
        if self.problem.reach().is_some() {
            stats.insert("stand_in_state".into(), self.reach.is_some().into());
        }
        stats.insert("search_time_s".into(), search_time.as_secs_f64().into());
        if let (Some(before), Some(after)) = (before, self.incumbent.cost()) {
            stats.insert("cost_before_refinement".into(), before.into());
            stats.insert("cost_after_refinement".into(), after.into());
        }
        self.incumbent.finish(
            "strap",
            self.seed,
            stopped_by,
            stats,
            self.problem.goal(),
            || "the search space (with its sampled buffers) was exhausted without a plan".into(),
        )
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
    ) -> Outcome {
        let mut s = Search::new(self, problem, on_improve);
        let stopped_by = s.run(budget);
        let search_time = s.incumbent.elapsed();
        s.finish(stopped_by, search_time)
    }
}
