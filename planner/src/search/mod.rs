//! Pieces the tree searches (STRAP, ORLA* and MCTS) share, written once.
//!
//! * **Open list** ([`OpenList`]): a best-first queue that numbers its entries itself.
//!   Lower `f` first; ties go to the larger `g` (the deeper state, closer to a goal), then
//!   to the earlier pushed entry (lower sequence number), so the pop order never depends on
//!   hashing or heap internals ([`best_first`]). With a consistent heuristic, a popped
//!   state's `g` is optimal within the generated graph.
//! * **Search tree** ([`ancestors`], [`path_to`]): nodes kept in a `Vec`, each knowing its
//!   parent's index and the edge (action, move) that made it; the path to a node is read
//!   back from the parent pointers, root first.
//! * **Refinement** ([`refine`]): the paper's Alg. 1, which relocates to-buffer placements
//!   of a finished plan to cheaper clear poses without changing its order.

pub mod parks;
pub mod poses;
pub mod refine;
pub mod reorder;

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The open-list order as a max-heap order on `(f, g, seq)`: lower `f` is greater, then
/// higher `g` (deeper), then lower `seq` (earlier). `f` and `g` are compared with
/// `total_cmp`, so a NaN can never make the order inconsistent.
pub fn best_first(a: (f64, f64, u64), b: (f64, f64, u64)) -> Ordering {
    b.0.total_cmp(&a.0)
        .then(a.1.total_cmp(&b.1))
        .then(b.2.cmp(&a.2))
}

/// An entry of an [`OpenList`]: the queued item with its `f` and `g`.
#[derive(Clone, Copy, Debug)]
pub struct Entry<T> {
    pub f: f64,
    pub g: f64,
    /// Push order: the last tie-break.
    seq: u64,
    pub item: T,
}

impl<T> Entry<T> {
    fn key(&self) -> (f64, f64, u64) {
        (self.f, self.g, self.seq)
    }
}

impl<T> PartialEq for Entry<T> {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl<T> Eq for Entry<T> {}
impl<T> PartialOrd for Entry<T> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl<T> Ord for Entry<T> {
    fn cmp(&self, o: &Self) -> Ordering {
        best_first(self.key(), o.key())
    }
}

/// The open list of a best-first search: pops the lowest `f`, ties broken as
/// [`best_first`] says. Each push takes the next sequence number, so two searches that
/// push the same entries in the same order pop them in the same order.
#[derive(Debug)]
pub struct OpenList<T> {
    heap: BinaryHeap<Entry<T>>,
    pushed: u64,
}

impl<T> Default for OpenList<T> {
    fn default() -> Self {
        Self {
            heap: BinaryHeap::new(),
            pushed: 0,
        }
    }
}

impl<T> OpenList<T> {
    pub fn push(&mut self, f: f64, g: f64, item: T) {
        let seq = self.pushed;
        self.pushed += 1;
        self.heap.push(Entry { f, g, seq, item });
    }

    /// The best entry, removed.
    pub fn pop(&mut self) -> Option<Entry<T>> {
        self.heap.pop()
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    /// Keeps only the entries `keep` accepts (e.g. those a new incumbent's bound does not
    /// prune) and returns the others.
    pub fn prune(&mut self, keep: impl Fn(&Entry<T>) -> bool) -> Vec<Entry<T>> {
        let (kept, gone) = std::mem::take(&mut self.heap)
            .into_vec()
            .into_iter()
            .partition(keep);
        self.heap = BinaryHeap::from(kept);
        gone
    }

    /// Keeps the `n` best entries and returns the others (O(len) selection and heap
    /// rebuild: a memory valve costs about one pass over the list).
    pub fn keep_best(&mut self, n: usize) -> Vec<Entry<T>> {
        let mut v = std::mem::take(&mut self.heap).into_vec();
        if n >= v.len() {
            self.heap = v.into();
            return Vec::new();
        }
        // Descending by `Ord` puts the best entries first.
        v.select_nth_unstable_by(n, |a, b| b.cmp(a));
        let gone = v.split_off(n);
        self.heap = v.into();
        gone
    }
}

/// The nodes from `i` up to the root's child, each with the edge that made it: `(node,
/// edge)` pairs, deepest first. `link(j)` is node `j`'s parent and edge, `None` at the
/// root.
pub fn ancestors<E>(
    i: usize,
    link: impl Fn(usize) -> Option<(usize, E)>,
) -> impl Iterator<Item = (usize, E)> {
    let mut at = Some(i);
    std::iter::from_fn(move || {
        let j = at?;
        let (parent, edge) = link(j)?;
        at = Some(parent);
        Some((j, edge))
    })
}

/// The edges from the root to node `i`, root first.
pub fn path_to<E>(i: usize, link: impl Fn(usize) -> Option<(usize, E)>) -> Vec<E> {
    let mut v: Vec<E> = ancestors(i, link).map(|(_, e)| e).collect();
    v.reverse();
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lower_f_then_deeper_then_earlier() {
        let mut v = vec![(2.0, 1.0, 0), (1.0, 0.0, 5), (1.0, 0.5, 9), (1.0, 0.5, 3)];
        // A max-heap pops the greatest; sort descending to see the pop order.
        v.sort_by(|a, b| best_first(*b, *a));
        assert_eq!(
            v,
            vec![(1.0, 0.5, 3), (1.0, 0.5, 9), (1.0, 0.0, 5), (2.0, 1.0, 0)]
        );
    }

    #[test]
    fn the_open_list_numbers_its_pushes() {
        let mut open = OpenList::default();
        for (f, g, name) in [
            (1.0, 0.5, 'a'),
            (0.5, 0.0, 'b'),
            (1.0, 0.5, 'c'),
            (1.0, 0.7, 'd'),
        ] {
            open.push(f, g, name);
        }
        // Equal (f, g): the earlier push first.
        let order: Vec<char> = std::iter::from_fn(|| open.pop().map(|e| e.item)).collect();
        assert_eq!(order, vec!['b', 'd', 'a', 'c']);
    }

    #[test]
    fn keep_best_drops_the_worst() {
        let mut open = OpenList::default();
        for (i, f) in [5.0, 1.0, 4.0, 2.0, 3.0].into_iter().enumerate() {
            open.push(f, 0.0, i);
        }
        let mut gone: Vec<usize> = open.keep_best(2).into_iter().map(|e| e.item).collect();
        gone.sort();
        assert_eq!(gone, vec![0, 2, 4]);
        assert_eq!(open.pop().map(|e| e.item), Some(1));
        assert_eq!(open.pop().map(|e| e.item), Some(3));
        assert!(open.is_empty());
        assert!(open.keep_best(3).is_empty());
        open.push(7.0, 0.0, 7);
        open.push(6.0, 0.0, 6);
        let gone: Vec<usize> = open
            .prune(|e| e.f < 6.5)
            .into_iter()
            .map(|e| e.item)
            .collect();
        assert_eq!(gone, vec![7]);
        assert_eq!(open.len(), 1);
    }

    #[test]
    fn paths_read_back_from_parent_pointers() {
        // 0 <- 1 (edge 'x') <- 2 ('y') <- 3 ('z'); 4 hangs off 1 ('w').
        let links = [
            None,
            Some((0, 'x')),
            Some((1, 'y')),
            Some((2, 'z')),
            Some((1, 'w')),
        ];
        let link = |j: usize| links[j];
        assert_eq!(path_to(3, link), vec!['x', 'y', 'z']);
        assert_eq!(path_to(4, link), vec!['x', 'w']);
        assert!(path_to(0, link).is_empty());
        let up: Vec<(usize, char)> = ancestors(3, link).take_while(|&(j, _)| j != 1).collect();
        assert_eq!(up, vec![(3, 'z'), (2, 'y')]);
    }
}
