//! The dependency graph of an arrangement: an edge `i -> j` when `j`'s current pose
//! overlaps `i`'s target, so `j` must leave before `i` can arrive. TRLB orders its moves by
//! it; the lower bound counts its cycles ([`CyclePacking`]).

use crate::geometry::Point;
use crate::scene::Scene;

/// Objects not at their target, and for each the objects that must leave their current pose
/// before it can be placed at its target (`deps[i]` holds indices into `objects`).
#[derive(Clone, Debug)]
pub struct DepGraph {
    /// Global object ids of the graph's vertices (those not at target), ascending.
    pub objects: Vec<usize>,
    /// `deps[v]`: vertices whose current pose overlaps vertex `v`'s target.
    pub deps: Vec<Vec<usize>>,
}

impl DepGraph {
    pub fn build(scene: &Scene, from: &[Point], target: &[Point]) -> Self {
        let objects: Vec<usize> = (0..from.len())
            .filter(|&i| !from[i].same_place(target[i]))
            .collect();
        let deps = objects
            .iter()
            .map(|&i| {
                let g = target[i];
                objects
                    .iter()
                    .enumerate()
                    .filter(|&(_, &j)| j != i && scene.overlaps(g, from[j]))
                    .map(|(v, _)| v)
                    .collect()
            })
            .collect();
        Self { objects, deps }
    }

    pub fn len(&self) -> usize {
        self.objects.len()
    }

    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }

    /// Strongly connected components, each a list of vertices, in reverse topological order
    /// of the condensation: a component comes after every component it depends on, so
    /// processing them in this order never buffers an object for another component.
    /// (Tarjan's algorithm, iterative so deep graphs cannot overflow the stack.)
    pub fn sccs(&self) -> Vec<Vec<usize>> {
        let n = self.len();
        const UNSEEN: usize = usize::MAX;
        let mut index = vec![UNSEEN; n];
        let mut low = vec![0usize; n];
        let mut on_stack = vec![false; n];
        let mut stack = Vec::new();
        let mut out = Vec::new();
        let mut next = 0usize;
        let mut call: Vec<(usize, usize)> = Vec::new();
        for root in 0..n {
            if index[root] != UNSEEN {
                continue;
            }
            call.push((root, 0));
            index[root] = next;
            low[root] = next;
            next += 1;
            stack.push(root);
            on_stack[root] = true;
            while let Some(top) = call.last_mut() {
                let v = top.0;
                if top.1 < self.deps[v].len() {
                    let w = self.deps[v][top.1];
                    top.1 += 1;
                    if index[w] == UNSEEN {
                        index[w] = next;
                        low[w] = next;
                        next += 1;
                        stack.push(w);
                        on_stack[w] = true;
                        call.push((w, 0));
                    } else if on_stack[w] {
                        low[v] = low[v].min(index[w]);
                    }
                } else {
                    call.pop();
                    if let Some(&(u, _)) = call.last() {
                        low[u] = low[u].min(low[v]);
                    }
                    if low[v] == index[v] {
                        let mut comp = Vec::new();
                        loop {
                            let w = stack.pop().expect("tarjan stack");
                            on_stack[w] = false;
                            comp.push(w);
                            if w == v {
                                break;
                            }
                        }
                        comp.sort_unstable();
                        out.push(comp);
                    }
                }
            }
        }
        out
    }
}

/// Vertex-disjoint cycles of a dependency graph, by global object id. In a cycle, the first
/// of its objects to move finds its target taken by the next one, which has not moved yet,
/// so it goes elsewhere and must move again: every plan makes at least one action beyond
/// one per object for each of these cycles (they share no object, so the extra actions are
/// distinct). Found greedily (the shortest cycle through each vertex in turn, among the
/// vertices no earlier cycle took), so `count` is a packing, not always the largest one,
/// which is all a lower bound needs.
#[derive(Clone, Debug)]
pub struct CyclePacking {
    pub count: usize,
    /// Per object: whether a packed cycle holds it.
    member: Vec<bool>,
}

impl CyclePacking {
    pub fn of(scene: &Scene, from: &[Point], target: &[Point]) -> Self {
        let graph = DepGraph::build(scene, from, target);
        let mut member = vec![false; from.len()];
        let mut count = 0;
        for cycle in graph.disjoint_cycles() {
            count += 1;
            for v in cycle {
                member[graph.objects[v]] = true;
            }
        }
        Self { count, member }
    }

    /// The packing's count after one move of object `k`: the cycles without `k` keep every
    /// edge (an edge depends only on its head's pose, and targets do not move), so at most
    /// the one holding `k` is lost; cycles the move creates are not counted.
    pub fn after_moving(&self, k: usize) -> usize {
        self.count - usize::from(self.member.get(k).copied().unwrap_or(false))
    }
}

impl DepGraph {
    /// Vertex-disjoint cycles, each a list of vertices: for each vertex in ascending order
    /// not yet taken, the shortest cycle through it among the vertices not taken (breadth
    /// first, successors in the order `deps` lists them).
    pub fn disjoint_cycles(&self) -> Vec<Vec<usize>> {
        let n = self.len();
        let mut taken = vec![false; n];
        let mut out = Vec::new();
        let mut parent = vec![usize::MAX; n];
        let mut queue = std::collections::VecDeque::new();
        for v in 0..n {
            if taken[v] {
                continue;
            }
            parent.fill(usize::MAX);
            queue.clear();
            queue.push_back(v);
            let mut closing = None;
            'bfs: while let Some(u) = queue.pop_front() {
                for &w in &self.deps[u] {
                    if taken[w] {
                        continue;
                    }
                    if w == v {
                        closing = Some(u);
                        break 'bfs;
                    }
                    if parent[w] == usize::MAX {
                        parent[w] = u;
                        queue.push_back(w);
                    }
                }
            }
            let Some(mut u) = closing else { continue };
            let mut cycle = vec![u];
            while u != v {
                u = parent[u];
                cycle.push(u);
            }
            for &c in &cycle {
                taken[c] = true;
            }
            out.push(cycle);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Table;

    #[test]
    fn sccs_come_after_their_dependencies() {
        // Hand-built graph: 0 -> 1 -> 2 -> 1, 3 -> 0.
        let g = DepGraph {
            objects: vec![0, 1, 2, 3],
            deps: vec![vec![1], vec![2], vec![1], vec![0]],
        };
        let sccs = g.sccs();
        assert_eq!(sccs, vec![vec![1, 2], vec![0], vec![3]]);
    }

    #[test]
    fn swap_is_a_two_cycle() {
        let scene = Scene::new(
            Table {
                width: 100.0,
                height: 100.0,
            },
            10.0,
        );
        let a = Point::new(20.0, 50.0);
        let b = Point::new(45.0, 50.0);
        let g = DepGraph::build(&scene, &[a, b], &[b, a]);
        assert_eq!(g.deps, vec![vec![1], vec![0]]);
        assert_eq!(g.sccs().len(), 1);
        assert_eq!(g.disjoint_cycles().len(), 1);
        let packing = CyclePacking::of(&scene, &[a, b], &[b, a]);
        assert_eq!(
            (
                packing.count,
                packing.after_moving(0),
                packing.after_moving(1)
            ),
            (1, 0, 0)
        );
    }

    #[test]
    fn disjoint_cycles_share_no_vertex() {
        // Two cycles through 0 (0 -> 1 -> 0 and 0 -> 2 -> 3 -> 0) and one apart (4 <-> 5):
        // a packing holds one of the first two and the third.
        let g = DepGraph {
            objects: (0..6).collect(),
            deps: vec![vec![2, 1], vec![0], vec![3], vec![0], vec![5], vec![4]],
        };
        let cycles = g.disjoint_cycles();
        assert_eq!(cycles.len(), 2, "{cycles:?}");
        let mut seen: Vec<usize> = cycles.concat();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(
            seen.len(),
            cycles.concat().len(),
            "{cycles:?} share a vertex"
        );
        for c in &cycles {
            // Each is a cycle: every vertex's successor in the list is one of its deps.
            for (i, &v) in c.iter().enumerate() {
                let next = c[(i + c.len() - 1) % c.len()];
                assert!(g.deps[v].contains(&next), "{c:?}");
            }
        }
    }
}
