//! MCTS baseline, after Huang et al. (2024): Monte Carlo tree search over (arrangement,
//! robot pose) with PUCT selection and bounded-depth random rollouts.
//!
//! * **Actions** of a state: every object not at its goal (except the one just moved) goes
//!   to its goal if that is free; otherwise to sampled buffers, in the order the method
//!   prescribes: near the goal first, then near the object's current pose, then uniform.
//! * **Reward** of a state `s` at depth `d`: `gamma^d * (at_goal(s) / n - g(s) / C)`, a
//!   per-object bonus minus the cost so far, with `C = 2 * LB` (Eq. A.2 from the start) so both
//!   terms are of order one. A rollout scores the **best** reward it reaches; a node's value is
//!   the mean of the best rewards of the rollouts through it.
//! * **Selection**: PUCT, `Q + c * P * sqrt(N_parent) / (1 + N)`, with priors twice as high
//!   for to-goal moves as for buffer moves. Ties go to the earlier child (generation order),
//!   so a seed fixes the search.
//! * **Rollouts** move a random object with a free goal to it when one exists, else a random
//!   object to a random buffer, up to `3n + 5` steps; one that reaches the goal arrangement is a
//!   complete plan. Anytime: the cheapest complete plan is kept and reported.
//!
//! One iteration (selection, expansion, one rollout, back-propagation) is one unit of the
//! budget's iteration cap.

use crate::budget::{Budget, Improvement, Outcome, Planner, StopReason};
use crate::geometry::{Point, all_at_goal};
use crate::incumbent::Incumbent;
use crate::plan::{Action, Stats};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::scene::Scene;

#[derive(Clone, Debug, PartialEq)]
pub struct MctsConfig {
    /// PUCT exploration constant.
    pub exploration: f64,
    /// Depth discount of rewards.
    pub discount: f64,
    /// Buffer samples per blocked object at expansion (near goal, near pose, uniform, ...).
    pub buffer_samples: usize,
}

impl Default for MctsConfig {
    fn default() -> Self {
        Self {
            exploration: 1.0,
            discount: 0.99,
            buffer_samples: 3,
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct Mcts {
    pub config: MctsConfig,
    pub seed: u64,
}

struct Node {
    arr: Vec<Point>,
    robot: Point,
    g: f64,
    depth: u32,
    parent: Option<usize>,
    action: Option<Action>,
    children: Vec<usize>,
    expanded: bool,
    visits: u32,
    value: f64,
    prior: f64,
}

fn at_goal(p: Point, q: Point) -> bool {
    p.same_place(q)
}

struct Ctx<'a> {
    scene: &'a Scene,
    goal: &'a [Point],
    cm: crate::cost::CostModel,
    n: usize,
    norm: f64,
    discount: f64,
    /// Buffer poses drawn (the allocation work, reported in stats).
    buffer_samples: std::cell::Cell<u64>,
}

impl Ctx<'_> {
    fn reward(&self, arr: &[Point], g: f64, depth: u32) -> f64 {
        let k = arr
            .iter()
            .zip(self.goal)
            .filter(|(p, q)| at_goal(**p, **q))
            .count();
        self.discount.powi(depth as i32) * (k as f64 / self.n as f64 - g / self.norm)
    }

    fn free_goal(&self, arr: &[Point], k: usize) -> bool {
        let others = (0..arr.len()).filter(|&j| j != k).map(|j| arr[j]);
        self.scene.free_among(self.goal[k], others)
    }

    fn buffer_ok(&self, arr: &[Point], k: usize, p: Point) -> bool {
        let others = (0..arr.len()).filter(|&j| j != k).map(|j| arr[j]);
        self.scene.within_margin(p) && self.scene.clear_among(p, others)
    }

    /// A buffer sample: `which` 0 = near the goal, 1 = near the current pose, else uniform.
    fn sample_buffer(&self, arr: &[Point], k: usize, which: usize, rng: &mut Rng) -> Option<Point> {
        let r = self.scene.radius;
        for _ in 0..8 {
            let p = match which {
                0 | 1 => {
                    let c = if which == 0 { self.goal[k] } else { arr[k] };
                    let ang = rng.range(0.0, std::f64::consts::TAU);
                    let rad = rng.range(2.0 * r, 6.0 * r);
                    Point::new(c.x + rad * ang.cos(), c.y + rad * ang.sin())
                }
                _ => self.scene.sample(rng),
            };
            self.buffer_samples.set(self.buffer_samples.get() + 1);
            if self.buffer_ok(arr, k, p) {
                return Some(p);
            }
        }
        None
    }

    fn actions(&self, node: &Node, samples: usize, rng: &mut Rng) -> Vec<(Action, f64)> {
        let last = node.action.map(|a| a.object);
        let mut out = Vec::new();
        for k in 0..self.n {
            if at_goal(node.arr[k], self.goal[k]) || last == Some(k) {
                continue;
            }
            if self.free_goal(&node.arr, k) {
                out.push((Action::new(k, node.arr[k], self.goal[k]), 2.0));
                continue;
            }
            for s in 0..samples {
                if let Some(p) = self.sample_buffer(&node.arr, k, s, rng) {
                    out.push((Action::new(k, node.arr[k], p), 1.0));
                }
            }
        }
        let total: f64 = out.iter().map(|a| a.1).sum();
        out.into_iter().map(|(a, w)| (a, w / total)).collect()
    }
}

/// The search tree (node 0 is the root, the start state).
struct Tree {
    nodes: Vec<Node>,
}

/// What one rollout reached.
struct Rollout {
    /// Cost of the path to the rolled-out node plus the rollout's actions.
    g: f64,
    tail: Vec<Action>,
    /// The best (discounted) reward along the rollout.
    best_reward: f64,
    complete: bool,
}

impl Tree {
    fn path(&self, i: usize) -> Vec<Action> {
        crate::search::path_to(i, |j| Some((self.nodes[j].parent?, self.nodes[j].action?)))
    }

    /// Selection: from the root, the child with the best PUCT score (ties to the first
    /// child), down to a leaf or an unexpanded node.
    fn select(&self, exploration: f64) -> usize {
        let nodes = &self.nodes;
        let mut i = 0usize;
        while nodes[i].expanded && !nodes[i].children.is_empty() {
            let nv = (nodes[i].visits.max(1) as f64).sqrt();
            let mut pick = nodes[i].children[0];
            let mut score = f64::NEG_INFINITY;
            for &ch in &nodes[i].children {
                let q = if nodes[ch].visits == 0 {
                    0.0
                } else {
                    nodes[ch].value / nodes[ch].visits as f64
                };
                let s = q + exploration * nodes[ch].prior * nv / (1.0 + nodes[ch].visits as f64);
                if s > score {
                    score = s;
                    pick = ch;
                }
            }
            i = pick;
        }
        i
    }

    /// Expansion of node `i` (unless expanded or at the goal): one child per action of the
    /// decision policy; returns the node to roll out from, the child of highest prior
    /// (ties to the first), or `i` itself.
    fn expand(&mut self, i: usize, ctx: &Ctx<'_>, samples: usize, rng: &mut Rng) -> usize {
        let done = all_at_goal(&self.nodes[i].arr, ctx.goal);
        if self.nodes[i].expanded || done {
            return i;
        }
        self.nodes[i].expanded = true;
        for (a, prior) in ctx.actions(&self.nodes[i], samples, rng) {
            let parent = &self.nodes[i];
            let mut arr = parent.arr.clone();
            arr[a.object] = a.place;
            let g = parent.g + ctx.cm.action_cost(parent.robot, a.pick, a.place);
            let depth = parent.depth + 1;
            let id = self.nodes.len();
            self.nodes.push(Node {
                arr,
                robot: a.place,
                g,
                depth,
                parent: Some(i),
                action: Some(a),
                children: vec![],
                expanded: false,
                visits: 0,
                value: 0.0,
                prior,
            });
            self.nodes[i].children.push(id);
        }
        let nodes = &self.nodes;
        nodes[i]
            .children
            .iter()
            .copied()
            .max_by(|&a, &b| nodes[a].prior.total_cmp(&nodes[b].prior).then(b.cmp(&a)))
            .unwrap_or(i)
    }

    /// A bounded random rollout from node `i` under the decision policy: a random object
    /// whose goal is free goes there; otherwise a random blocked object goes to a sampled
    /// buffer.
    fn rollout(&self, i: usize, ctx: &Ctx<'_>, depth: usize, rng: &mut Rng) -> Rollout {
        let node = &self.nodes[i];
        let mut arr = node.arr.clone();
        let mut robot = node.robot;
        let mut g = node.g;
        let mut last = node.action.map(|a| a.object);
        let mut tail = Vec::new();
        let mut best_reward = ctx.reward(&arr, g, node.depth);
        let mut complete = all_at_goal(&arr, ctx.goal);
        for step in 0..depth {
            if complete {
                break;
            }
            let open: Vec<usize> = (0..ctx.n)
                .filter(|&k| !at_goal(arr[k], ctx.goal[k]) && last != Some(k))
                .collect();
            if open.is_empty() {
                break;
            }
            let ready: Vec<usize> = open
                .iter()
                .copied()
                .filter(|&k| ctx.free_goal(&arr, k))
                .collect();
            let a = if !ready.is_empty() {
                let k = ready[rng.below(ready.len())];
                Some(Action::new(k, arr[k], ctx.goal[k]))
            } else {
                let k = open[rng.below(open.len())];
                let which = rng.below(3);
                ctx.sample_buffer(&arr, k, which, rng)
                    .map(|p| Action::new(k, arr[k], p))
            };
            let Some(a) = a else { continue };
            g += ctx.cm.action_cost(robot, a.pick, a.place);
            arr[a.object] = a.place;
            robot = a.place;
            last = Some(a.object);
            tail.push(a);
            let d = node.depth + step as u32 + 1;
            best_reward = best_reward.max(ctx.reward(&arr, g, d));
            complete = all_at_goal(&arr, ctx.goal);
        }
        Rollout {
            g,
            tail,
            best_reward,
            complete,
        }
    }

    /// Back-propagation of a reward from node `i` to the root.
    fn backpropagate(&mut self, i: usize, reward: f64) {
        let mut j = Some(i);
        while let Some(k) = j {
            self.nodes[k].visits += 1;
            self.nodes[k].value += reward;
            j = self.nodes[k].parent;
        }
    }
}

impl Planner for Mcts {
    fn name(&self) -> &'static str {
        "mcts"
    }

    fn solve_with(
        &self,
        problem: &Problem,
        budget: &Budget,
        on_improve: &mut dyn FnMut(&Improvement<'_>),
    ) -> Outcome {
        let mut incumbent = Incumbent::new(on_improve);
        let cm = problem.cost_model();
        let robot0 = problem.robot().start;
        let lb = cm.heuristic(robot0, problem.start(), problem.goal());
        let ctx = Ctx {
            scene: problem.scene(),
            goal: problem.goal(),
            cm,
            n: problem.len(),
            norm: (2.0 * lb).max(1e-9),
            discount: self.config.discount,
            buffer_samples: std::cell::Cell::new(0),
        };
        let mut rng = Rng::seed_from_u64(self.seed);
        let mut tree = Tree {
            nodes: vec![Node {
                arr: problem.start().to_vec(),
                robot: robot0,
                g: 0.0,
                depth: 0,
                parent: None,
                action: None,
                children: vec![],
                expanded: false,
                visits: 0,
                value: 0.0,
                prior: 1.0,
            }],
        };
        let (mut iterations, mut rollouts) = (0u64, 0u64);
        let rollout_depth = 3 * ctx.n + 5;
        let stopped_by: StopReason = loop {
            if let Some(r) = budget.spent(iterations) {
                break r;
            }
            iterations += 1;
            let leaf = tree.select(self.config.exploration);
            let i = tree.expand(leaf, &ctx, self.config.buffer_samples, &mut rng);
            rollouts += 1;
            let r = tree.rollout(i, &ctx, rollout_depth, &mut rng);
            if r.complete && incumbent.improves(r.g) {
                let mut plan = tree.path(i);
                plan.extend(r.tail);
                incumbent.offer(r.g, plan);
            }
            tree.backpropagate(i, r.best_reward);
        };
        let mut stats = Stats::new();
        stats.insert("iterations".into(), iterations.into());
        stats.insert("rollouts".into(), rollouts.into());
        stats.insert("nodes".into(), tree.nodes.len().into());
        stats.insert("states_stored".into(), tree.nodes.len().into());
        stats.insert("buffer_samples".into(), ctx.buffer_samples.get().into());
        incumbent.finish(
            self.name(),
            self.seed,
            Some(stopped_by),
            stats,
            problem.goal(),
            String::new,
        )
    }
}
