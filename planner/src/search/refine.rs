//! Plan refinement, the paper's Alg. 1.
//!
//! Each to-buffer placement is an open choice: the object sits there from its to-buffer
//! action `t` until the next action `i` that moves it. The pose only enters four travel
//! terms: carrying it in from `p1` (the to-buffer action's pick), going on to `p3` (the next
//! action's pick), coming back from `p2` (the previous action's place) and carrying it out
//! to `p4` (action `i`'s place). When `i = t + 1` the two middle terms are one empty move.
//! A pass relocates each buffer, in plan order, to the sampled pose clear of everything
//! present during its interval that minimises those terms, keeping the old pose unless the
//! new one is strictly cheaper, so no pass can raise the cost. Passes repeat until a pass
//! improves nothing (or 32 passes). Candidates are uniform samples plus samples near the
//! four points, where the cheap poses are.

use super::poses;
use crate::cost::CostModel;
use crate::geometry::Point;
use crate::plan::Action;
use crate::problem::Problem;
use crate::rng::Rng;

const MAX_PASSES: usize = 32;

fn local_cost(
    cm: &CostModel,
    b: Point,
    p1: Point,
    p2: Point,
    p3: Point,
    p4: Point,
    adjacent: bool,
) -> f64 {
    if adjacent {
        cm.tc(p1, b) + cm.tc(b, p4)
    } else {
        cm.tc(p1, b) + cm.tc(b, p3) + cm.tc(p2, b) + cm.tc(b, p4)
    }
}

/// Returns a plan with the same objects and order whose buffer poses are relocated; its
/// cost is never above the input's. With `edges` (the problem's band along the edges), for
/// a mobile robot, each buffer's candidates also hold the band's cheapest clear pose
/// ([`super::poses::Band`], no draws: without it the passes draw exactly as the paper's
/// Alg. 1 here always has).
pub fn refine(
    problem: &Problem,
    actions: &[Action],
    samples: usize,
    edges: Option<&poses::Band>,
    rng: &mut Rng,
) -> Vec<Action> {
    let band = edges.filter(|_| problem.cost_model().walks_edges());
    let scene = problem.scene();
    let cm = problem.cost_model();
    let mut acts = actions.to_vec();
    let m = acts.len();
    for _ in 0..MAX_PASSES {
        let mut improved = false;
        let mut last: Vec<Option<usize>> = vec![None; problem.len()];
        let mut arr = problem.start().to_vec();
        for i in 0..m {
            let k = acts[i].object;
            if let Some(t) = last[k] {
                // Obstacles: everything else on the table from t to i. `arr` is the
                // arrangement before action i, so objects not moved in (t, i) are in it; the
                // poses they held at t and left during (t, i) are the picks of those moves.
                let mut obstacles: Vec<Point> =
                    (0..arr.len()).filter(|&j| j != k).map(|j| arr[j]).collect();
                obstacles.extend(acts[t + 1..i].iter().map(|a| a.pick));
                let adjacent = t + 1 == i;
                let p1 = acts[t].pick;
                let p4 = acts[i].place;
                let (p2, p3) = if adjacent {
                    (p1, p4)
                } else {
                    (acts[i - 1].place, acts[t + 1].pick)
                };
                let here = acts[t].place;
                let mut best = (local_cost(&cm, here, p1, p2, p3, p4, adjacent), here);
                let anchors = [p1, p2, p3, p4];
                for s in 0..samples {
                    let q = if s % 2 == 0 {
                        scene.sample(rng)
                    } else {
                        let a = anchors[rng.below(4)];
                        let spread = 4.0 * scene.radius;
                        Point::new(
                            a.x + rng.range(-spread, spread),
                            a.y + rng.range(-spread, spread),
                        )
                    };
                    if !scene.within_margin(q) || !scene.clear_among(q, obstacles.iter().copied()) {
                        continue;
                    }
                    let c = local_cost(&cm, q, p1, p2, p3, p4, adjacent);
                    if c < best.0 - 1e-9 {
                        best = (c, q);
                    }
                }
                if let Some(band) = band {
                    let clear = |q: Point| {
                        scene.within_margin(q) && scene.clear_among(q, obstacles.iter().copied())
                    };
                    let sum = if adjacent {
                        cm.travel_sum(&[p1, p4])
                    } else {
                        cm.travel_sum(&[p1, p3, p2, p4])
                    };
                    if let Some((c, q)) = band.cheapest(&clear, &sum)
                        && c < best.0 - 1e-9
                    {
                        best = (c, q);
                    }
                }
                if best.1 != here {
                    acts[t].place = best.1;
                    acts[i].pick = best.1;
                    improved = true;
                }
            }
            last[k] = Some(i);
            arr[k] = acts[i].place;
        }
        if !improved {
            break;
        }
    }
    acts
}
