//! Arm commands as the executor resolves them, for the bridges' own tests
//! (`examples/write_arm_fixtures.rs` writes them; `tests/arm_fixtures.rs` keeps the file
//! current).
//!
//! The mock bridge grasps where the commanded joints put its gripper, so its tests need
//! joints a Fetch's arm takes for the base poses they drive to. The cases are those tests'
//! own: the default table and configuration, the mock's two objects, the bases the tests
//! send the robot to.

use crate::config::Config;
use crate::world::World;
use protocol::robot::ObservedObject;
use protocol::{Pose2, Xy};
use serde_json::json;

/// One command the mock's tests send: from `base`, `pick` or place `object` at `at`, with
/// the objects `seen` on the table (their clearance picks the grasp's yaw).
struct Case {
    /// The base's (x, y), facing [`FACING`].
    base: (f64, f64),
    pick: bool,
    object: &'static str,
    at: Xy,
    seen: &'static [(&'static str, Xy)],
}

/// A case resolved: base, pick (else place), object, where, what is on the table.
type Job = (Pose2, bool, &'static str, Xy, Vec<(&'static str, Xy)>);

/// The yaw the mock's tests give a base goal: facing the table from its bottom edge (they
/// send 1.5707963, a few 1e-8 rad off, a few 1e-8 m at the gripper).
const FACING: f64 = std::f64::consts::FRAC_PI_2;

const CASES: &[Case] = &[
    // The mock's default world: a at (0.3, 0.2), b at (0.9, 0.2), the base at (0.6, -0.35).
    Case {
        base: (0.3, -0.35),
        pick: true,
        object: "a",
        at: [0.3, 0.2],
        seen: &[("a", [0.3, 0.2]), ("b", [0.9, 0.2])],
    },
    Case {
        base: (0.3, -0.35),
        pick: false,
        object: "a",
        at: [0.4, 0.3],
        seen: &[("b", [0.9, 0.2])],
    },
    Case {
        base: (0.3, -0.35),
        pick: false,
        object: "a",
        at: [0.5, 0.2],
        seen: &[("b", [0.9, 0.2])],
    },
    Case {
        base: (0.9, -0.35),
        pick: true,
        object: "b",
        at: [0.9, 0.2],
        seen: &[("b", [0.9, 0.2])],
    },
    Case {
        base: (0.9, -0.35),
        pick: false,
        object: "b",
        at: [0.8, 0.3],
        seen: &[],
    },
    // The look test's world: b at (0.6, 0.5), picked from where the mock starts.
    Case {
        base: (0.6, -0.35),
        pick: true,
        object: "a",
        at: [0.3, 0.2],
        seen: &[("a", [0.3, 0.2]), ("b", [0.6, 0.5])],
    },
];

/// A stand's foot on the default table (table frame, m) and the heading the base faces
/// there: the middle of the bottom edge, and two opposite corners (facing the diagonal).
const FEET: [([f64; 2], f64); 3] = [
    ([0.6, 0.0], std::f64::consts::FRAC_PI_2),
    ([0.0, 0.0], std::f64::consts::FRAC_PI_4),
    ([1.2, 0.8], -3.0 * std::f64::consts::FRAC_PI_4),
];

/// The fixture file's text: every case's command and the tip its descent ends at; then,
/// under `stands`, picks from each of [`FEET`]' stands at points the planner's reach (the
/// reach disk less `planning.reach_margin`) says that stand reaches, on the disk's rim every
/// 15 degrees where an object fits on the table, so the mock's tests can check that its arm
/// takes an object wherever the planner sends it.
pub fn arm_motions() -> Result<String, String> {
    let cfg = Config::default();
    let gripper = cfg.gripper.clone();
    let world = World::new(cfg);
    // A job's command and the tip (world m) its descent ends at.
    let entry = |(base, pick, object, at, seen): Job| -> Result<serde_json::Value, String> {
        let seen: Vec<ObservedObject> = seen
            .iter()
            .map(|(n, p)| ObservedObject {
                name: (*n).into(),
                position: *p,
            })
            .collect();
        let (m, _, _) = world
            .manipulation(&base, object, at, 0, &seen, pick)
            .map_err(|e| {
                let what = if pick { "pick" } else { "place" };
                format!("{what} {object} at {at:?} from {base:?}: {}", e.0)
            })?;
        let last = m.descent.last().ok_or("a descent with no waypoints")?;
        let tip = world
            .chain
            .fk(&robot_description::Joints::from_column_slice(last))
            .translation
            .vector;
        let [x, y] = base.to_world([tip.x, tip.y]);
        let command = m.command(pick, gripper.goal(pick));
        Ok(json!({"base": base, "command": command, "tip": [x, y, tip.z]}))
    };
    let motions = CASES
        .iter()
        .map(|c| {
            let base = Pose2::new(c.base.0, c.base.1, FACING);
            entry((base, c.pick, c.object, c.at, c.seen.to_vec()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let reach = world.reach_disk().radius - world.cfg.planning.reach_margin;
    let (t, r_obj) = (&world.cfg.table, world.cfg.objects.radius);
    let mut stand_jobs: Vec<Job> = Vec::new();
    for (foot, inward) in FEET {
        let base = t.stand_pose(foot, inward, &world.cfg.approach);
        for k in -6..=6 {
            let th = inward + f64::from(k) * 15f64.to_radians();
            let p = [foot[0] + reach * th.cos(), foot[1] + reach * th.sin()];
            let fits = (r_obj..=t.width - r_obj).contains(&p[0])
                && (r_obj..=t.depth - r_obj).contains(&p[1]);
            if fits {
                let at = t.to_world(p);
                stand_jobs.push((base, true, "s", at, vec![("s", at)]));
            }
        }
    }
    let at_stands = stand_jobs
        .into_iter()
        .map(entry)
        .collect::<Result<Vec<_>, _>>()?;
    let doc = json!({
        "about": "written by `cargo run -p executor --example write_arm_fixtures`; \
                  the executor's pick and place commands for bridges/tests/test_mock.py, \
                  with the gripper's tip (world m) after each descent; `stands`: picks \
                  from stands at the planner's reach (`reach`, m from the stand's foot)",
        "motions": motions,
        "reach": reach,
        "stands": at_stands,
    });
    serde_json::to_string_pretty(&doc)
        .map(|t| t + "\n")
        .map_err(|e| e.to_string())
}
