//! Pieces the A* searches (STRAP and ORLA*) share, written once.
//!
//! * **Open-list order** ([`best_first`], [`best_first_ord!`]): lower `f` first; ties go to
//!   the larger `g` (the deeper state, closer to a goal), then to the earlier generated
//!   state (lower `seq`), so the pop order never depends on hashing or heap internals. With
//!   a consistent heuristic, a popped state's `g` is optimal within the generated graph.
//! * **Refinement** ([`refine`]): the paper's Alg. 1, which relocates to-buffer placements
//!   of a finished plan to cheaper clear poses without changing its order.

pub mod refine;

use std::cmp::Ordering;

/// The open-list order as a max-heap order on `(f, g, seq)`: lower `f` is greater, then
/// higher `g` (deeper), then lower `seq` (earlier). `f` and `g` are compared with
/// `total_cmp`, so a NaN can never make the order inconsistent.
pub fn best_first(a: (f64, f64, u64), b: (f64, f64, u64)) -> Ordering {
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
                $crate::search::best_first(self.key(), o.key())
            }
        }
    };
}
pub(crate) use best_first_ord;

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
}
