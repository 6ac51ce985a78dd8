//! The plan validator: replays a plan on the problem and reports the first violation.
//!
//! Every planner test runs every plan through [`validate`]. It shares nothing with the
//! planners except the problem and the cost model, so a planner bug cannot hide behind a
//! validator that makes the same mistake. Collisions use `2R` with a float tolerance of
//! [`COLLISION_TOL`]: the planners keep a margin above that.

use crate::geometry::Point;
use crate::plan::Plan;
use crate::problem::Problem;
use thiserror::Error;

/// Disks whose centres are at least `2R - COLLISION_TOL` apart do not collide.
pub const COLLISION_TOL: f64 = 1e-9;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum Violation {
    #[error("action {index}: unknown object {object} (the problem has {n} objects)")]
    UnknownObject {
        index: usize,
        object: usize,
        n: usize,
    },
    #[error("action {index}: non-finite coordinate in pick {pick} or place {place}")]
    NotFinite {
        index: usize,
        pick: Point,
        place: Point,
    },
    #[error("action {index}: object {object} is picked at {pick} but lies at {actual}")]
    PickMismatch {
        index: usize,
        object: usize,
        pick: Point,
        actual: Point,
    },
    #[error("action {index}: object {object} placed at {place} is not wholly on the table")]
    PlaceOffTable {
        index: usize,
        object: usize,
        place: Point,
    },
    #[error(
        "action {index}: object {object} placed at {place} collides with object {other} at {other_pos} ({dist:.6} < 2R = {min:.6})"
    )]
    Collision {
        index: usize,
        object: usize,
        place: Point,
        other: usize,
        other_pos: Point,
        dist: f64,
        min: f64,
    },
    #[error("after the plan, object {object} is at {actual}, not at its goal {goal}")]
    NotAtGoal {
        object: usize,
        actual: Point,
        goal: Point,
    },
    #[error("reported cost {reported} differs from the recomputed cost {recomputed}")]
    CostMismatch { reported: f64, recomputed: f64 },
    #[error("{0}")]
    Stand(String),
    #[error(
        "action {index}: the {what} {point} is {dist:.6} from its stand ({sx}, {sy}), beyond robot.reach = {reach}"
    )]
    OutOfReach {
        index: usize,
        what: &'static str,
        point: Point,
        sx: f64,
        sy: f64,
        dist: f64,
        reach: f64,
    },
}

/// Replays `plan` from the problem's start; `Ok(recomputed cost)` when every rule holds.
pub fn validate(problem: &Problem, plan: &Plan) -> Result<f64, Violation> {
    let scene = problem.scene();
    let n = problem.len();
    let mut cur: Vec<Point> = problem.start().to_vec();
    let min = 2.0 * scene.radius;
    let r = scene.radius;
    let (w, h) = (scene.table.width, scene.table.height);
    for (index, a) in plan.actions.iter().enumerate() {
        if a.object >= n {
            return Err(Violation::UnknownObject {
                index,
                object: a.object,
                n,
            });
        }
        if !a.pick.is_finite() || !a.place.is_finite() {
            return Err(Violation::NotFinite {
                index,
                pick: a.pick,
                place: a.place,
            });
        }
        let actual = cur[a.object];
        if !actual.same_place(a.pick) {
            return Err(Violation::PickMismatch {
                index,
                object: a.object,
                pick: a.pick,
                actual,
            });
        }
        let p = a.place;
        let tol = COLLISION_TOL;
        if p.x < r - tol || p.x > w - r + tol || p.y < r - tol || p.y > h - r + tol {
            return Err(Violation::PlaceOffTable {
                index,
                object: a.object,
                place: p,
            });
        }
        for (other, q) in cur.iter().enumerate() {
            if other == a.object {
                continue;
            }
            let dist = p.dist(*q);
            if dist < min - tol {
                return Err(Violation::Collision {
                    index,
                    object: a.object,
                    place: p,
                    other,
                    other_pos: *q,
                    dist,
                    min,
                });
            }
        }
        cur[a.object] = p;
    }
    for (object, (actual, goal)) in cur.iter().zip(problem.goal()).enumerate() {
        if !actual.same_place(*goal) {
            return Err(Violation::NotAtGoal {
                object,
                actual: *actual,
                goal: *goal,
            });
        }
    }
    if let Some(reach) = problem.reach() {
        // The reach model: every pick and place within reach of the stand the plan says
        // it is done from, stands on the perimeter, the walk through them.
        let tol = rearrange_types::table::slack(&scene.table);
        for (index, a) in plan.actions.iter().enumerate() {
            for (what, point, stand) in [
                ("pick", a.pick, a.pick_from),
                ("place", a.place, a.place_from),
            ] {
                let Some(s) = stand else {
                    return Err(Violation::Stand(format!(
                        "action {index}: no {what}_from (the robot has a reach)"
                    )));
                };
                let dist = point.dist(Point::new(s.x, s.y));
                // NaN (a non-finite stand) counts as out of reach.
                if dist.is_nan() || dist > reach + tol {
                    return Err(Violation::OutOfReach {
                        index,
                        what,
                        point,
                        sx: s.x,
                        sy: s.y,
                        dist,
                        reach,
                    });
                }
            }
        }
    }
    let recomputed = problem.plan_cost(&plan.actions).map_err(Violation::Stand)?;
    if !plan.cost.is_finite() || (plan.cost - recomputed).abs() > 1e-6 * recomputed.abs().max(1.0) {
        return Err(Violation::CostMismatch {
            reported: plan.cost,
            recomputed,
        });
    }
    Ok(recomputed)
}
