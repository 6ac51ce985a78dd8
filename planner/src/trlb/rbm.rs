//! Running-buffer minimisation (Gao, Feng, Yu, RSS 2021) as TRLB uses it: an order in which
//! objects reach their targets that keeps the number of objects parked in buffers at any
//! moment low, and the to-buffer / to-goal steps it implies.

use crate::budget::{Budget, StopReason};
use crate::cost::CostModel;
use crate::deps::DepGraph;
use crate::geometry::Point;
use crate::hash::FastSet;
use crate::rng::Rng;

/// A fixed-width bit set over a component's vertices.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct Bits(Vec<u64>);

impl Bits {
    fn new(n: usize) -> Self {
        Self(vec![0; n.div_ceil(64).max(1)])
    }
    fn has(&self, i: usize) -> bool {
        self.0[i / 64] >> (i % 64) & 1 == 1
    }
    fn set(&mut self, i: usize) {
        self.0[i / 64] |= 1 << (i % 64);
    }
    fn clear(&mut self, i: usize) {
        self.0[i / 64] &= !(1 << (i % 64));
    }
    fn count(&self) -> usize {
        self.0.iter().map(|w| w.count_ones() as usize).sum()
    }
}

/// Probed at every DFS node: a fast hash ([`crate::hash`]).
type FailedSet = FastSet<Bits>;

/// One step of a primitive plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    /// Global object id.
    pub object: usize,
    /// `true`: to its target; `false`: to a (not yet chosen) buffer.
    pub to_goal: bool,
}

/// Makes the order travel-aware: among the choices the buffer rule leaves open, go to the
/// object nearest the robot. Not part of published TRLB; STRAP's later goal attempts use it.
#[derive(Clone, Copy, Debug)]
pub struct Guide<'a> {
    pub cost: &'a CostModel,
    pub robot: Point,
    pub from: &'a [Point],
    pub target: &'a [Point],
}

struct Dfs<'a> {
    deps: &'a [Bits],
    /// With a guide: (current pose, target) of each component vertex.
    poses: Option<(&'a CostModel, Vec<Point>, Vec<Point>)>,
    k: usize,
    limit: usize,
    failed: FailedSet,
    nodes: usize,
    cap: usize,
    capped: bool,
    budget: &'a Budget,
    stopped: Option<StopReason>,
    order: Vec<usize>,
}

impl Dfs<'_> {
    /// The objects in buffers after `o` goes to its target from `s` with `b` in buffers:
    /// `(B ∪ (deps(o) \ S)) \ {o}`.
    fn after(&self, s: &Bits, b: &Bits, o: usize) -> Bits {
        let mut nb = b.clone();
        for (w, (d, sw)) in nb.0.iter_mut().zip(self.deps[o].0.iter().zip(&s.0)) {
            *w |= d & !sw;
        }
        nb.clear(o);
        nb
    }

    /// `self.after(s, b, o).count()`, without building the set, given `nb = b.count()`:
    /// `B` and the dependencies that join it (`deps(o) \ S \ B`, disjoint from `B`), less
    /// `o` itself when it is among them. A dependency set is a few objects, so its words
    /// are counted bit by bit: `count_ones` is a loop of about fifteen operations a word on
    /// the baseline x86-64 this builds for (no `popcnt`), and it was a third of the DFS's
    /// time on the densest tables (perf, generated D = 0.53, n = 100).
    fn after_count(&self, s: &Bits, b: &Bits, nb: usize, o: usize) -> usize {
        let mut joining = 0;
        for (d, (sw, bw)) in self.deps[o].0.iter().zip(s.0.iter().zip(&b.0)) {
            let mut w = d & !sw & !bw;
            while w != 0 {
                w &= w - 1;
                joining += 1;
            }
        }
        // `o` is not at its target (it is a candidate): it is among them when buffered or
        // one of its own dependencies.
        let own = b.has(o) || self.deps[o].has(o);
        nb + joining - usize::from(own)
    }

    /// Can the component be finished from `s` (objects at target) with `b` in buffers,
    /// never exceeding `limit` running buffers? On success `order` holds the moves in
    /// reverse.
    fn go(&mut self, s: &mut Bits, b: &Bits, done: usize, at: Point, rng: &mut Rng) -> bool {
        if done == self.k {
            return true;
        }
        if self.failed.contains(s) {
            return false;
        }
        self.nodes += 1;
        if self.nodes > self.cap {
            self.capped = true;
            return false;
        }
        if self.nodes % 1024 == 0 {
            self.stopped = self.budget.interrupted();
            if self.stopped.is_some() {
                return false;
            }
        }
        // Children with the fewest running buffers first (random among equals): the
        // published code shuffles only, which on large components climbs to needlessly high
        // limits before an order is found.
        let nb_now = b.count();
        // Only the child's buffer count is needed to rank it; its set is built when the
        // search goes there (most children are never visited).
        let mut cands: Vec<(usize, u64, usize)> = Vec::new();
        for o in (0..self.k).filter(|&o| !s.has(o)) {
            let after = self.after_count(s, b, nb_now, o);
            let running = if b.has(o) {
                nb_now.max(after + 1)
            } else {
                nb_now.max(after)
            };
            if running <= self.limit {
                // Travel (as ordered bits of a non-negative f64) or a random key.
                let tie = match &self.poses {
                    Some((cm, from, _)) => cm.tc(at, from[o]).to_bits(),
                    None => rng.next_u64(),
                };
                cands.push((after, tie, o));
            }
        }
        // Equal counts and ties (equal travels) go to the lower vertex.
        cands.sort_unstable();
        for (_, _, o) in cands {
            let nb = self.after(s, b, o);
            s.set(o);
            let next_at = self.poses.as_ref().map_or(at, |(_, _, t)| t[o]);
            if self.go(s, &nb, done + 1, next_at, rng) {
                self.order.push(o);
                return true;
            }
            s.clear(o);
            if self.capped || self.stopped.is_some() {
                return false;
            }
        }
        self.failed.insert(s.clone());
        false
    }
}

/// The order (graph vertices) in which objects go to their targets: components in
/// dependency order, each ordered by a DFS that raises the running-buffer limit from the
/// previous component's until an order exists. A limit whose DFS exceeds `node_cap` nodes is
/// treated as failed; at limit `|component|` the first path always succeeds, so this ends.
///
/// Without a guide, components come in Tarjan's order (or, with `random_components`, in a
/// random order that respects dependencies) and DFS children are tried in random order
/// among equals (published TRLB). With a guide, the next component is the ready one
/// (all its dependencies done) with a member nearest the robot, and DFS ties go to the
/// nearest object.
pub fn goal_order(
    graph: &DepGraph,
    node_cap: usize,
    rng: &mut Rng,
    budget: &Budget,
    guide: Option<Guide<'_>>,
    random_components: bool,
) -> Result<Vec<usize>, StopReason> {
    let mut order = Vec::with_capacity(graph.len());
    let mut limit = 0usize;
    let mut local = vec![usize::MAX; graph.len()];
    let comps = graph.sccs();
    let sequence: Vec<usize> = match guide {
        None if random_components => ready_sequence(graph, &comps, |r| rng.below(r.len())),
        None => (0..comps.len()).collect(),
        Some(g) => nearest_ready_sequence(graph, &comps, g),
    };
    let mut robot = guide.map(|g| g.robot);
    for ci in sequence {
        let comp = &comps[ci];
        if comp.len() == 1 {
            order.push(comp[0]);
            if let (Some(r), Some(g)) = (robot.as_mut(), guide) {
                *r = g.target[graph.objects[comp[0]]];
            }
            continue;
        }
        let k = comp.len();
        for (li, &v) in comp.iter().enumerate() {
            local[v] = li;
        }
        let deps: Vec<Bits> = comp
            .iter()
            .map(|&v| {
                let mut bits = Bits::new(k);
                for &w in &graph.deps[v] {
                    // Dependencies outside the component are already at target.
                    if local[w] != usize::MAX {
                        bits.set(local[w]);
                    }
                }
                bits
            })
            .collect();
        let poses = guide.map(|g| {
            let f = comp.iter().map(|&v| g.from[graph.objects[v]]).collect();
            let t = comp.iter().map(|&v| g.target[graph.objects[v]]).collect();
            (g.cost, f, t)
        });
        loop {
            let mut dfs = Dfs {
                deps: &deps,
                poses: poses.clone(),
                k,
                limit,
                failed: FailedSet::default(),
                nodes: 0,
                cap: node_cap.max(k * 4),
                capped: false,
                budget,
                stopped: None,
                order: Vec::with_capacity(k),
            };
            let mut s = Bits::new(k);
            let at = robot.unwrap_or_default();
            let ok = dfs.go(&mut s, &Bits::new(k), 0, at, rng);
            if let Some(r) = dfs.stopped {
                return Err(r);
            }
            if ok {
                order.extend(dfs.order.iter().rev().map(|&li| comp[li]));
                if let (Some(r), Some(g), Some(&last)) = (robot.as_mut(), guide, dfs.order.first())
                {
                    *r = g.target[graph.objects[comp[last]]];
                }
                break;
            }
            limit += 1;
        }
        for &v in comp {
            local[v] = usize::MAX;
        }
    }
    Ok(order)
}

/// Components in an order that respects dependencies, each next one chosen by `choose`
/// (given the ready components, it returns a position in that slice).
fn ready_sequence(
    graph: &DepGraph,
    comps: &[Vec<usize>],
    mut choose: impl FnMut(&[usize]) -> usize,
) -> Vec<usize> {
    let mut comp_of = vec![0usize; graph.len()];
    for (c, comp) in comps.iter().enumerate() {
        for &v in comp {
            comp_of[v] = c;
        }
    }
    // waiting[c]: dependencies of c in other components; dependents[d]: who waits on d.
    let mut waiting = vec![0usize; comps.len()];
    let mut dependents: Vec<Vec<usize>> = vec![Vec::new(); comps.len()];
    for (c, comp) in comps.iter().enumerate() {
        let mut on: Vec<usize> = comp
            .iter()
            .flat_map(|&v| graph.deps[v].iter().map(|&w| comp_of[w]))
            .filter(|&d| d != c)
            .collect();
        on.sort_unstable();
        on.dedup();
        waiting[c] = on.len();
        for d in on {
            dependents[d].push(c);
        }
    }
    let mut ready: Vec<usize> = (0..comps.len()).filter(|&c| waiting[c] == 0).collect();
    let mut seq = Vec::with_capacity(comps.len());
    while !ready.is_empty() {
        let c = ready.swap_remove(choose(&ready));
        seq.push(c);
        for &d in &dependents[c] {
            waiting[d] -= 1;
            if waiting[d] == 0 {
                ready.push(d);
            }
        }
    }
    seq
}

/// Components in dependency order, greedily nearest to the robot.
fn nearest_ready_sequence(graph: &DepGraph, comps: &[Vec<usize>], g: Guide<'_>) -> Vec<usize> {
    let mut robot = g.robot;
    ready_sequence(graph, comps, |ready| {
        let dist = |c: usize| {
            comps[c]
                .iter()
                .map(|&v| g.cost.tc(robot, g.from[graph.objects[v]]))
                .fold(f64::INFINITY, f64::min)
        };
        let (pos, c) = ready
            .iter()
            .enumerate()
            .map(|(i, &c)| (i, c, dist(c)))
            .min_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)))
            .map(|(i, c, _)| (i, c))
            .expect("ready is not empty");
        // The robot ends near the component's targets; the last one is unknown before the
        // DFS, so take the member target nearest to where it starts.
        robot = comps[c]
            .iter()
            .map(|&v| g.target[graph.objects[v]])
            .min_by(|a, b| g.cost.tc(robot, *a).total_cmp(&g.cost.tc(robot, *b)))
            .unwrap_or(robot);
        pos
    })
}

/// Turns a goal order into steps: before an object goes to its target, each of its
/// dependencies still at its original pose goes to a buffer.
pub fn steps_from_order(graph: &DepGraph, order: &[usize]) -> Vec<Step> {
    #[derive(Clone, Copy, PartialEq)]
    enum At {
        Origin,
        Buffer,
        Target,
    }
    let mut at = vec![At::Origin; graph.len()];
    let mut steps = Vec::with_capacity(order.len() + 4);
    for &v in order {
        for &d in &graph.deps[v] {
            if at[d] == At::Origin {
                at[d] = At::Buffer;
                steps.push(Step {
                    object: graph.objects[d],
                    to_goal: false,
                });
            }
        }
        at[v] = At::Target;
        steps.push(Step {
            object: graph.objects[v],
            to_goal: true,
        });
    }
    steps
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(deps: Vec<Vec<usize>>) -> DepGraph {
        DepGraph {
            objects: (0..deps.len()).collect(),
            deps,
        }
    }

    fn max_running(steps: &[Step]) -> usize {
        let mut inbuf = 0usize;
        let mut best = 0;
        let mut buffered = std::collections::HashSet::new();
        for s in steps {
            if s.to_goal {
                if buffered.remove(&s.object) {
                    inbuf -= 1;
                }
            } else {
                buffered.insert(s.object);
                inbuf += 1;
                best = best.max(inbuf);
            }
        }
        best
    }

    #[test]
    fn chain_needs_no_buffer_and_cycle_needs_one() {
        let mut rng = Rng::seed_from_u64(0);
        let b = Budget::unlimited();
        // 0 -> 1 -> 2: 2 goes first, then 1, then 0; nothing buffered.
        let g = graph(vec![vec![1], vec![2], vec![]]);
        let o = goal_order(&g, 1000, &mut rng, &b, None, false).unwrap();
        assert_eq!(o, vec![2, 1, 0]);
        assert_eq!(max_running(&steps_from_order(&g, &o)), 0);
        // A 3-cycle needs exactly one buffer.
        let g = graph(vec![vec![1], vec![2], vec![0]]);
        let o = goal_order(&g, 1000, &mut rng, &b, None, false).unwrap();
        let st = steps_from_order(&g, &o);
        assert_eq!(st.len(), 4);
        assert_eq!(max_running(&st), 1);
    }

    #[test]
    fn finds_the_low_buffer_order_in_a_star() {
        // Hub 0 blocks everyone and everyone blocks 0: moving 0 aside first costs one
        // buffer; any other first move costs more.
        let n = 6;
        let mut deps = vec![(1..n).collect::<Vec<_>>()];
        deps.extend((1..n).map(|_| vec![0]));
        let g = graph(deps);
        let mut rng = Rng::seed_from_u64(5);
        let o = goal_order(&g, 10_000, &mut rng, &Budget::unlimited(), None, false).unwrap();
        assert_eq!(max_running(&steps_from_order(&g, &o)), 1);
    }

    /// The count without the set is the set's count: random dependency sets (sparse and
    /// dense, self-dependencies too) over 1-3 words, random done and buffered sets.
    #[test]
    fn the_childs_buffer_count_is_its_sets_count() {
        let mut rng = Rng::seed_from_u64(11);
        let budget = Budget::unlimited();
        for k in [3, 64, 65, 150] {
            for density in [0.02, 0.3, 0.9] {
                let deps: Vec<Bits> = (0..k)
                    .map(|_| {
                        let mut d = Bits::new(k);
                        (0..k)
                            .filter(|_| rng.range(0.0, 1.0) < density)
                            .for_each(|j| d.set(j));
                        d
                    })
                    .collect();
                let dfs = Dfs {
                    deps: &deps,
                    poses: None,
                    k,
                    limit: k,
                    failed: FailedSet::default(),
                    nodes: 0,
                    cap: 0,
                    capped: false,
                    budget: &budget,
                    stopped: None,
                    order: Vec::new(),
                };
                for _ in 0..50 {
                    let (mut s, mut b) = (Bits::new(k), Bits::new(k));
                    for j in 0..k {
                        match rng.below(3) {
                            0 => s.set(j),
                            1 => b.set(j),
                            _ => {}
                        }
                    }
                    for o in (0..k).filter(|&o| !s.has(o)) {
                        let want = dfs.after(&s, &b, o).count();
                        assert_eq!(dfs.after_count(&s, &b, b.count(), o), want, "k {k}, o {o}");
                    }
                }
            }
        }
    }
}
