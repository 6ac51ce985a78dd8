//! The dependency graph of one TRLB attempt.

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
    }
}
