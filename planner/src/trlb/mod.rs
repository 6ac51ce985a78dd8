//! TRLB (Gao, Lau, Huang, Bekris, Yu, ICRA 2022): fast, feasibility-first rearrangement with
//! lazy buffer allocation.
//!
//! One *attempt* from an arrangement towards a target arrangement:
//! 1. [`crate::deps`]: the dependency graph over objects not at their target (`i -> j` when `j`'s
//!    current pose overlaps `i`'s target);
//! 2. [`rbm`]: a goal order that minimises running buffers (SCCs in topological order, DFS
//!    over the set of objects already at target, with a raising buffer limit), turned into
//!    to-buffer / to-goal steps;
//! 3. [`alloc`]: buffer poses chosen only now, by sampling against every pose that exists
//!    during each buffer's lifetime; the first step that cannot be served cuts the attempt,
//!    and the prefix before it is still a valid partial plan.
//!
//! [`search`] grows a bidirectional tree of such attempts (one tree from the start, one
//! from the goal whose actions are reversed at the end) until a complete plan appears.
//! Attempts work from any valid arrangement, including objects sitting in buffers, which is
//! what STRAP's goal attempting needs.

pub mod alloc;
pub mod rbm;

use crate::budget::{Budget, Improvement, Outcome, Planner, StopReason};
use crate::cost::CostModel;
use crate::deps::DepGraph;
use crate::geometry::{Point, arrangement_key};
use crate::hash::FastMap;
use crate::incumbent::Incumbent;
use crate::plan::{Action, Stats, reverse_actions};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::scene::Scene;

/// [`TrlbConfig::long_after`] in STRAP's configuration: more tree attempts than TRLB needs
/// on any published table, on every generated table up to D = 0.4 and on all but two of
/// the 25 generated D = 0.5 tables the benchmarks run (929 and 271 there), so only the
/// searches that take about a second or more change.
pub const LONG_AFTER: u64 = 256;

/// Tunables, with the published code's values as defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct TrlbConfig {
    /// Uniform samples drawn per buffer per round (TRLB: about 11).
    pub samples_per_round: usize,
    /// Repair rounds before an allocation gives up (TRLB: about 100).
    pub rounds: usize,
    /// Grow a second tree from the goal (the published default); off = one-directional.
    pub bidirectional: bool,
    /// DFS nodes per buffer limit in the RBM ordering before the limit is raised.
    pub dfs_node_cap: usize,
    /// Order independent components randomly (respecting dependencies) instead of in
    /// Tarjan's fixed order; iterative TRLB's later runs use it so reruns explore orders.
    pub random_component_order: bool,
    /// Tree attempts after which the search leans on its progress (`None`: never, as
    /// published): every other attempt of a tree then starts from one of its nodes with
    /// the most objects where the other tree's root has them (at random among those), not
    /// from a node drawn uniformly. On the densest tables most attempts are cut after one
    /// action, for want of room for a second buffer, and uniform picks spread them over
    /// thousands of nodes near the roots: the search took a heavy-tailed 68-3,445 attempts
    /// (generated D = 0.53, n = 100, 40 runs) where leaning on progress after 256 took at
    /// most 297. A search that ends sooner draws exactly what it drew without it.
    pub long_after: Option<u64>,
}

impl Default for TrlbConfig {
    fn default() -> Self {
        Self {
            samples_per_round: 11,
            rounds: 100,
            bidirectional: true,
            dfs_node_cap: 500,
            random_component_order: false,
            long_after: None,
        }
    }
}

/// One attempt's result: a valid action prefix, complete when it reaches the target.
#[derive(Clone, Debug, PartialEq)]
pub struct Attempt {
    pub actions: Vec<Action>,
    pub complete: bool,
}

/// Where the robot is and how it pays for travel, for travel-aware attempts.
#[derive(Clone, Copy, Debug)]
pub struct TravelAware<'a> {
    pub cost: &'a CostModel,
    pub robot: Point,
    /// Serve buffers by the travel they add too, not only order by it (`alloc`).
    pub buffers: bool,
}

/// One TRLB attempt from `from` towards `target` (steps 1-3 above); with `travel`, the
/// order prefers objects near the robot (see [`rbm::goal_order`]).
pub fn attempt(
    scene: &Scene,
    from: &[Point],
    target: &[Point],
    cfg: &TrlbConfig,
    rng: &mut Rng,
    budget: &Budget,
    travel: Option<TravelAware<'_>>,
) -> Result<Attempt, StopReason> {
    let graph = DepGraph::build(scene, from, target);
    let guide = travel.map(|t| rbm::Guide {
        cost: t.cost,
        robot: t.robot,
        from,
        target,
    });
    let order = rbm::goal_order(
        &graph,
        cfg.dfs_node_cap,
        rng,
        budget,
        guide,
        cfg.random_component_order,
    )?;
    let steps = rbm::steps_from_order(&graph, &order);
    let by_travel = travel.filter(|t| t.buffers).map(|t| t.cost);
    alloc::allocate(scene, from, target, &steps, cfg, rng, budget, by_travel)
}

struct Node {
    arr: Vec<Point>,
    parent: Option<usize>,
    /// Actions from the parent's arrangement to this one (in the tree's own direction).
    actions: Vec<Action>,
}

struct Tree {
    nodes: Vec<Node>,
    index: FastMap<Vec<u64>, usize>,
    /// The most objects any node has where the other tree's root has them, and the nodes
    /// that have that many, in the order they joined (`TrlbConfig::long_after`).
    best: usize,
    leaders: Vec<usize>,
}

impl Tree {
    fn new(root: &[Point], towards: &[Point]) -> Self {
        let mut index = FastMap::default();
        index.insert(arrangement_key(root, None), 0);
        Self {
            nodes: vec![Node {
                arr: root.to_vec(),
                parent: None,
                actions: Vec::new(),
            }],
            index,
            best: placed(root, towards),
            leaders: vec![0],
        }
    }

    /// Adds `node`, which has `placed` objects where the other tree's root has them.
    fn push(&mut self, node: Node, key: Vec<u64>, placed: usize) -> usize {
        let id = self.nodes.len();
        self.nodes.push(node);
        self.index.insert(key, id);
        if placed > self.best {
            self.best = placed;
            self.leaders.clear();
        }
        if placed == self.best {
            self.leaders.push(id);
        }
        id
    }

    /// Actions from the root to node `i`.
    fn path(&self, mut i: usize) -> Vec<Action> {
        let mut chunks = Vec::new();
        while let Some(p) = self.nodes[i].parent {
            chunks.push(&self.nodes[i].actions);
            i = p;
        }
        chunks.into_iter().rev().flatten().copied().collect()
    }
}

/// How many objects of `arr` are where `towards` has them.
fn placed(arr: &[Point], towards: &[Point]) -> usize {
    arr.iter()
        .zip(towards)
        .filter(|(a, t)| a.same_place(**t))
        .count()
}

/// Search statistics of one [`search`] call.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SearchStats {
    pub attempts: u64,
    pub tree_nodes: usize,
}

/// What one [`search`] is asked: from which arrangement to which, in which scene, and
/// (optionally) where the robot stands so attempts can prefer nearby objects.
#[derive(Clone, Copy, Debug)]
pub struct Query<'a> {
    pub scene: &'a Scene,
    pub from: &'a [Point],
    pub target: &'a [Point],
    pub travel: Option<TravelAware<'a>>,
}

/// The bidirectional TRLB search for `q`. Each tree attempt counts as one iteration against
/// `budget`. With `q.travel`, attempts from the start tree's root are travel-aware (the
/// robot's pose is only known there).
pub fn search(
    q: Query<'_>,
    cfg: &TrlbConfig,
    rng: &mut Rng,
    budget: &Budget,
    stats: &mut SearchStats,
) -> Result<Vec<Action>, StopReason> {
    let Query {
        scene,
        from,
        target,
        travel,
    } = q;
    let mut fwd = Tree::new(from, target);
    let mut bwd = Tree::new(target, from);
    if fwd.index.contains_key(&arrangement_key(target, None)) {
        return Ok(Vec::new());
    }
    loop {
        if let Some(r) = budget.spent(stats.attempts) {
            return Err(r);
        }
        // Start-side attempts first, so a one-shot solvable instance costs one attempt.
        let backward = cfg.bidirectional && stats.attempts % 2 == 1;
        let long = cfg.long_after.is_some_and(|after| stats.attempts >= after);
        stats.attempts += 1;
        let (tree, other) = if backward {
            (&mut bwd, &fwd)
        } else {
            (&mut fwd, &bwd)
        };
        let pick = if long && rng.below(2) == 0 {
            tree.leaders[rng.below(tree.leaders.len())]
        } else {
            rng.below(tree.nodes.len())
        };
        let guide = travel.filter(|_| !backward && pick == 0);
        let res = attempt(
            scene,
            &tree.nodes[pick].arr,
            &other.nodes[0].arr,
            cfg,
            rng,
            budget,
            guide,
        )?;
        if res.complete {
            let mut head = tree.path(pick);
            head.extend_from_slice(&res.actions);
            stats.tree_nodes = fwd.nodes.len() + bwd.nodes.len();
            return Ok(if backward {
                reverse_actions(&head)
            } else {
                head
            });
        }
        if res.actions.is_empty() {
            continue;
        }
        let mut arr = tree.nodes[pick].arr.clone();
        for a in &res.actions {
            arr[a.object] = a.place;
        }
        let key = arrangement_key(&arr, None);
        if tree.index.contains_key(&key) {
            continue;
        }
        let meet = other.index.get(&key).copied();
        let towards = &other.nodes[0].arr;
        let placed = placed(&arr, towards);
        let node = Node {
            arr,
            parent: Some(pick),
            actions: res.actions,
        };
        let id = tree.push(node, key, placed);
        if let Some(j) = meet {
            let (f, b) = if backward { (j, id) } else { (id, j) };
            let mut plan = fwd.path(f);
            plan.extend(reverse_actions(&bwd.path(b)));
            stats.tree_nodes = fwd.nodes.len() + bwd.nodes.len();
            return Ok(plan);
        }
    }
}

/// TRLB behind the planner interface.
#[derive(Clone, Debug, Default)]
pub struct Trlb {
    pub config: TrlbConfig,
    pub seed: u64,
}

impl Planner for Trlb {
    fn name(&self) -> &'static str {
        "trlb"
    }

    fn solve_with(
        &self,
        problem: &Problem,
        budget: &Budget,
        on_improve: &mut dyn FnMut(&Improvement<'_>),
    ) -> Outcome {
        let mut incumbent = Incumbent::new(on_improve);
        let mut rng = Rng::seed_from_u64(self.seed);
        let mut st = SearchStats::default();
        let query = Query {
            scene: problem.scene(),
            from: problem.start(),
            target: problem.goal(),
            travel: None,
        };
        // One search, one plan: TRLB is not anytime, so the search either completes with a
        // plan or a limit stops it with none.
        let stopped_by = match search(query, &self.config, &mut rng, budget, &mut st) {
            Ok(actions) => {
                let cost = problem
                    .cost_model()
                    .plan_cost(problem.robot().start, &actions);
                incumbent.offer(cost, actions);
                None
            }
            Err(r) => Some(r),
        };
        let mut stats = Stats::new();
        stats.insert("attempts".into(), st.attempts.into());
        stats.insert("tree_nodes".into(), st.tree_nodes.into());
        incumbent.finish(
            self.name(),
            self.seed,
            stopped_by,
            stats,
            problem.goal(),
            String::new,
        )
    }
}
