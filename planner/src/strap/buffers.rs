//! Buffers where they pay (#33): beside the paper's uniform samples, STRAP proposes for an
//! object whose goal is blocked a few buffer poses drawn around the travel's anchor points
//! (where it is picked, its goal, where the robot stands, and the midpoint of its pick and
//! goal), ranked by the travel the buffer adds (`tc(pick, b) + tc(b, goal)`: in from the
//! pick, and out to the goal when the object leaves), and refined by local moves that keep
//! only cheaper clear poses, as ORLA*'s allocation does for a segment's buffers. The paper's
//! sampler draws a buffer anywhere on the table, and its A* needs many expansions to find
//! the cheap ones; these children are there from the first expansion.
//!
//! A proposed buffer also keeps off the goals of the other objects not yet at theirs: one
//! parked on a goal must leave it again before that object can go there, a dependency the
//! uniform sampler may create but these would create by design (the anchors are goals).
//!
//! The contract: every pose returned is a valid buffer for the state (on the table with the
//! margin, within reach, `2R + margin` clear of every other object), off every other
//! pending goal (the strict `2R` rule), the poses are pairwise
//! well clear (distinct children), cheapest first; the draws come from their own generator,
//! so turning them off leaves the paper's samples (and its plans) exactly as they were.

use crate::cost::CostModel;
use crate::geometry::Point;
use crate::rng::Rng;
use crate::scene::Scene;
use crate::search::poses;

/// Draws per object and expansion at most: the ranking needs a few candidates near each
/// anchor, not the `n` draws a uniform sampler needs to cover the table (at `n = 100` those
/// made each expansion twice as dear and the 2 s plans dearer).
pub const DRAWS: usize = 16;

/// Up to `keep` buffer poses for object `k` of `arr` (its goal `goals[k]` blocked), from
/// `draws` draws around the anchors and their refinement (module docs), cheapest first.
#[allow(clippy::too_many_arguments)]
pub fn anchored(
    scene: &Scene,
    cm: &CostModel,
    arr: &[Point],
    goals: &[Point],
    k: usize,
    robot: Point,
    draws: usize,
    keep: usize,
    rng: &mut Rng,
) -> Vec<Point> {
    if keep == 0 {
        return Vec::new();
    }
    let (pick, goal) = (arr[k], goals[k]);
    let others = || (0..arr.len()).filter(move |&j| j != k);
    let valid = |q: Point| {
        scene.within_margin(q)
            && scene.clear_among(q, others().map(|j| arr[j]))
            && scene.free_among(
                q,
                others()
                    .filter(|&j| !arr[j].same_place(goals[j]))
                    .map(|j| goals[j]),
            )
    };
    let sum = cm.travel_sum(&[pick, goal]);
    let added = |q: Point| sum.at(q);
    let mid = Point::new(0.5 * (pick.x + goal.x), 0.5 * (pick.y + goal.y));
    let anchors = [pick, goal, robot, mid];
    let d = poses::Draw {
        anchors: &anchors,
        spread: 4.0 * scene.radius,
        step: 2.0 * scene.radius,
        draws,
        keep,
    };
    let distinct = |p: Point, q: Point| scene.well_clear(p, q);
    poses::near(d, &valid, &added, &distinct, rng)
        .into_iter()
        .map(|(_, q)| q)
        .collect()
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotModel;
    use crate::scene::Table;

    fn scene() -> (Scene, CostModel) {
        let table = Table {
            width: 1000.0,
            height: 1000.0,
        };
        let s = Scene::new(table, 40.0);
        (s, CostModel::for_robot(RobotModel::Stationary, table, 1.0))
    }

    /// Object 0 at (200, 500) must go to (800, 500), where object 1 stands; object 1's goal
    /// is (500, 500), halfway.
    fn blocked() -> (Vec<Point>, Vec<Point>) {
        (
            vec![Point::new(200.0, 500.0), Point::new(800.0, 500.0)],
            vec![Point::new(800.0, 500.0), Point::new(500.0, 500.0)],
        )
    }

    #[test]
    fn every_pose_is_a_valid_buffer_distinct_and_cheapest_first() {
        let (s, cm) = scene();
        let (arr, goals) = blocked();
        let goal = goals[0];
        for seed in 0..50 {
            let mut rng = Rng::seed_from_u64(seed);
            let got = anchored(
                &s,
                &cm,
                &arr,
                &goals,
                0,
                Point::new(500.0, 0.0),
                20,
                3,
                &mut rng,
            );
            assert!(
                !got.is_empty(),
                "seed {seed}: no buffer on an almost empty table"
            );
            let cost = |q: Point| cm.tc(arr[0], q) + cm.tc(q, goal);
            for (i, q) in got.iter().enumerate() {
                assert!(
                    s.within_margin(*q) && s.well_clear(*q, arr[1]),
                    "seed {seed}: {q:?}"
                );
                for p in &got[..i] {
                    assert!(s.well_clear(*p, *q), "seed {seed}: {p:?} and {q:?}");
                    assert!(cost(*p) <= cost(*q), "seed {seed}: not cheapest first");
                }
            }
        }
    }

    #[test]
    fn anchored_buffers_add_less_travel_than_uniform_ones() {
        // The cheapest of n uniform samples against the cheapest anchored one, over seeds:
        // the anchored one adds little beyond the straight pick-to-goal travel (600).
        let (s, cm) = scene();
        let (arr, goals) = blocked();
        let goal = goals[0];
        let (mut uniform, mut near) = (0.0, 0.0);
        for seed in 0..50 {
            let mut rng = Rng::seed_from_u64(seed);
            let cost = |q: Point| cm.tc(arr[0], q) + cm.tc(q, goal);
            let u = (0..10)
                .map(|_| s.sample(&mut rng))
                .filter(|q| s.within_margin(*q) && s.well_clear(*q, arr[1]))
                .filter(|q| !s.overlaps(*q, goals[1]))
                .map(cost)
                .fold(f64::INFINITY, f64::min);
            let a = anchored(
                &s,
                &cm,
                &arr,
                &goals,
                0,
                Point::new(500.0, 0.0),
                10,
                1,
                &mut rng,
            );
            uniform += u;
            near += cost(a[0]);
        }
        assert!(near / 50.0 < 620.0, "anchored mean {}", near / 50.0);
        assert!(near < uniform, "anchored {near} against uniform {uniform}");
    }

    #[test]
    fn nothing_is_drawn_when_none_is_kept() {
        let (s, cm) = scene();
        let (arr, goals) = blocked();
        let mut rng = Rng::seed_from_u64(3);
        let before = rng.clone().f64();
        assert!(
            anchored(
                &s,
                &cm,
                &arr,
                &goals,
                0,
                Point::new(0.0, 0.0),
                10,
                0,
                &mut rng
            )
            .is_empty()
        );
        assert_eq!(rng.f64(), before);
    }
}
