//! Properties of the travel models and of the lower bound.

use planner::cost::{ChildHeuristic, CostModel, EdgeWalk, TravelCost};
use planner::plan::Action;
use planner::scene::Table;
use planner::{Point, RobotModel};
use proptest::prelude::*;

const W: f64 = 1000.0;
const H: f64 = 600.0;

fn pt() -> impl Strategy<Value = Point> {
    (0.0..=W, 0.0..=H).prop_map(|(x, y)| Point::new(x, y))
}

fn models() -> [CostModel; 2] {
    let t = Table {
        width: W,
        height: H,
    };
    [
        CostModel::for_robot(RobotModel::Stationary, t, 1.0),
        CostModel::for_robot(RobotModel::Mobile, t, 1.0),
    ]
}

proptest! {
    /// STRAP's per-child heuristic is the child's bound (Eq. A.2, and the transit bound),
    /// for moves to goals and to buffers alike, with some objects already at goal.
    #[test]
    fn child_heuristic_equals_the_full_one(
        arr in prop::collection::vec(pt(), 1..12),
        goal_seed in prop::collection::vec(pt(), 12),
        done in prop::collection::vec(any::<bool>(), 12),
        k_raw in 0usize..12,
        place in pt(),
        to_goal in any::<bool>(),
    ) {
        let n = arr.len();
        // Some objects start at their goal.
        let goal: Vec<Point> = (0..n).map(|j| if done[j] { arr[j] } else { goal_seed[j] }).collect();
        let k = k_raw % n;
        let place = if to_goal { goal[k] } else { place };
        for m in models() {
            let mut child = arr.clone();
            child[k] = place;
            // Eq. A.2 itself (no transit), and the transit bound at a radius of 20.
            let fast = ChildHeuristic::new(m, &arr, &goal, 0.0).child(k, place);
            let full = m.heuristic(place, &child, &goal);
            prop_assert!((fast - full).abs() <= 1e-6 * full.max(1.0), "{fast} vs {full}");
            let fast = ChildHeuristic::new(m, &arr, &goal, m.transit_per_object(20.0))
                .child(k, place);
            let full = m.transit_bound(place, &child, &goal, 20.0);
            prop_assert!((fast - full).abs() <= 1e-6 * full.max(1.0), "{fast} vs {full}");
        }
    }

    #[test]
    fn symmetric_and_zero_on_self(a in pt(), b in pt()) {
        for m in models() {
            prop_assert!((m.tc(a, b) - m.tc(b, a)).abs() < 1e-9);
            prop_assert!(m.tc(a, a).abs() < 1e-12);
            prop_assert!(m.tc(a, b) >= 0.0);
        }
    }

    #[test]
    fn triangle_inequality(a in pt(), b in pt(), c in pt()) {
        for m in models() {
            prop_assert!(m.tc(a, c) <= m.tc(a, b) + m.tc(b, c) + 1e-9);
        }
    }

    #[test]
    fn mobile_never_above_half_perimeter(a in pt(), b in pt()) {
        let m = EdgeWalk { table: Table { width: W, height: H } };
        prop_assert!(m.travel(a, b) <= W + H + 1e-9);
    }

    #[test]
    fn mobile_walks_between_closest_edge_points(a in pt()) {
        let m = EdgeWalk { table: Table { width: W, height: H } };
        let e = m.edge_point(a);
        let to_edge = a.y.min(H - a.y).min(a.x).min(W - a.x);
        prop_assert!((a.dist(e) - to_edge).abs() < 1e-9);
        prop_assert!(m.travel(a, e).abs() < 1e-9);
    }

    #[test]
    fn heuristic_never_overestimates_a_random_plan(
        starts in proptest::collection::vec(pt(), 1..6),
        goals in proptest::collection::vec(pt(), 6),
        buffers in proptest::collection::vec(pt(), 6),
        robot in pt(),
        order_seed in 0u64..1000,
    ) {
        // Any plan that brings every object to its goal (collisions aside, since the bound
        // only uses travel) costs at least the heuristic.
        let n = starts.len();
        let goals = &goals[..n];
        let mut idx: Vec<usize> = (0..n).collect();
        planner::rng::Rng::seed_from_u64(order_seed).shuffle(&mut idx);
        let mut actions = Vec::new();
        for (k, &i) in idx.iter().enumerate() {
            if k % 2 == 0 {
                actions.push(Action::new(i, starts[i], buffers[i]));
                actions.push(Action::new(i, buffers[i], goals[i]));
            } else {
                actions.push(Action::new(i, starts[i], goals[i]));
            }
        }
        for m in models() {
            let h = m.heuristic(robot, &starts, goals);
            prop_assert!(h <= m.plan_cost(robot, &actions) + 1e-9);
        }
    }
}

#[test]
fn mobile_goes_the_short_way_round() {
    let m = EdgeWalk {
        table: Table {
            width: W,
            height: H,
        },
    };
    // Near the (0,0) corner on the bottom and on the left edge: short way is round the corner.
    let a = Point::new(10.0, 1.0);
    let b = Point::new(1.0, 10.0);
    assert!((m.travel(a, b) - 20.0).abs() < 1e-9);
    // Opposite mid-points of the long sides: half the perimeter either way.
    let c = Point::new(500.0, 0.0);
    let d = Point::new(500.0, H);
    assert!((m.travel(c, d) - (W + H)).abs() < 1e-9);
}

#[test]
fn plan_cost_follows_eq_a1() {
    let m = models()[0];
    let r = Point::new(0.0, 0.0);
    let acts = [
        Action::new(0, Point::new(3.0, 4.0), Point::new(3.0, 0.0)),
        Action::new(1, Point::new(6.0, 0.0), Point::new(6.0, 8.0)),
    ];
    // MC*2 + |r->p1| 5 + |p1->q1| 4 + |q1->p2| 3 + |p2->q2| 8, no return.
    assert!((m.plan_cost(r, &acts) - (2.0 + 5.0 + 4.0 + 3.0 + 8.0)).abs() < 1e-12);
}
