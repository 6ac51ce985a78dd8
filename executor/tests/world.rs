//! The executor's side of the reach model (#32): the reach it plans with, where the base
//! stands for a plan's stand, and the fallback to the closest-edge model.

use executor::config::{Config, Stands};
use executor::world::World;
use protocol::operator::{ObjectGoal, Task};
use protocol::robot::{Observation, ObservedObject};
use protocol::{Header, Pose2};

fn observation(objects: &[(&str, [f64; 2])]) -> Observation {
    Observation {
        v: protocol::VERSION,
        request_id: "r".into(),
        seq: 1,
        header: Header::map(),
        robot: Pose2::new(0.6, -0.4, std::f64::consts::FRAC_PI_2),
        objects: objects
            .iter()
            .map(|(n, p)| ObservedObject {
                name: (*n).into(),
                position: *p,
            })
            .collect(),
        holding: None,
        unseen: None,
    }
}

fn task(goals: &[(&str, [f64; 2])]) -> Task {
    Task {
        task_id: "t".into(),
        header: Header::map(),
        goals: goals
            .iter()
            .map(|(n, p)| ObjectGoal {
                name: (*n).into(),
                position: *p,
            })
            .collect(),
    }
}

#[test]
fn the_planners_reach_is_the_arms_disk_less_the_margin_in_planner_units() {
    let cfg = Config::default();
    let w = World::new(cfg.clone());
    let disk = w.reach_disk();
    let r = w.planner_reach().expect("the default plans with the reach");
    let want = (disk.radius - cfg.planning.reach_margin) / cfg.metres_per_unit;
    assert!((r - want).abs() < 1e-9, "{r} != {want}");
    // The demo table's centre, 0.4 m in from the long edges, is within it.
    assert!(r * cfg.metres_per_unit > 0.4, "{disk:?}");
    let mut edge = cfg.clone();
    edge.planning.stands = Stands::ClosestEdge;
    assert_eq!(World::new(edge).planner_reach(), None);
    let mut all = cfg;
    all.planning.reach_margin = 5.0;
    assert_eq!(
        World::new(all).planner_reach(),
        None,
        "a margin past the disk"
    );
}

/// A plan's stand is a point on the perimeter facing in: the base stands `base_radius +
/// clearance` back from it along that heading, on an edge and at a corner.
#[test]
fn a_plans_stand_puts_the_base_off_the_table_facing_in() {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
    let cfg = Config::default();
    let w = World::new(cfg.clone());
    let s = cfg.metres_per_unit;
    let off = cfg.approach.base_radius + cfg.approach.clearance;
    let foot = [0.3, 0.0];
    let b = w
        .stand_point(Pose2::new(foot[0] / s, foot[1] / s, FRAC_PI_2))
        .unwrap();
    let want = cfg.table.to_world([foot[0], -off]);
    assert!(
        (b.x - want[0]).abs() < 1e-9 && (b.y - want[1]).abs() < 1e-9,
        "{b:?}"
    );
    assert!((rearrange_types::wrap_angle(b.yaw - FRAC_PI_2 - cfg.table.corner.yaw)).abs() < 1e-9);
    let c = w.stand_point(Pose2::new(0.0, 0.0, FRAC_PI_4)).unwrap();
    let want = cfg.table.to_world([-off / 2f64.sqrt(), -off / 2f64.sqrt()]);
    assert!(
        (c.x - want[0]).abs() < 1e-9 && (c.y - want[1]).abs() < 1e-9,
        "{c:?}"
    );
    assert_eq!(w.stand_point(Pose2::new(f64::NAN, 0.0, 0.0)), None);
}

/// A scene whose every point some stand reaches is planned with the reach; one with a
/// point no stand reaches (the middle of a table deeper than twice the reach) is planned
/// closest-edge, naming the object.
#[test]
fn a_point_no_stand_reaches_falls_back_to_the_closest_edge_model_naming_it() {
    let cfg = Config::default();
    let w = World::new(cfg.clone());
    let at = |p: [f64; 2]| cfg.table.to_world(p);
    let obs = observation(&[("a", at([0.3, 0.2])), ("b", at([0.9, 0.6]))]);
    let built = w.problem(&obs, &task(&[("a", at([0.6, 0.4]))])).unwrap();
    assert!(built.instance.robot.reach.is_some());
    assert_eq!(built.closest_edge_because, None);
    // A stop is priced with the reach: `stop_cost_m` in planner units.
    let stop = built.instance.robot.stop_cost.expect("a stop cost");
    assert!((stop - cfg.planning.stop_cost_m / cfg.metres_per_unit).abs() < 1e-9);
    assert!(stop > 0.0);
    let mut deep = cfg.clone();
    deep.table.depth = 1.2;
    deep.table.width = 1.2;
    let w = World::new(deep.clone());
    let at = |p: [f64; 2]| deep.table.to_world(p);
    let obs = observation(&[("a", at([0.3, 0.2])), ("mid", at([0.6, 0.6]))]);
    let built = w.problem(&obs, &task(&[("a", at([0.5, 0.2]))])).unwrap();
    assert_eq!(built.instance.robot.reach, None);
    // Closest-edge has no stop cost (the instance would be refused with one).
    assert_eq!(built.instance.robot.stop_cost, None);
    let why = built.closest_edge_because.expect("said why");
    assert!(
        why.contains("`mid`") && why.contains("robot.reach"),
        "{why}"
    );
}

/// An object seen a few millimetres over the table's edge (put down near it, seen from
/// another stand) is pulled onto the table as perception noise, and the scene plans; one
/// seen further over than `tolerances.overlap_noise` is refused, named.
#[test]
fn an_object_seen_just_over_the_edge_is_pulled_onto_the_table() {
    let cfg = Config::default();
    let w = World::new(cfg.clone());
    let at = |p: [f64; 2]| cfg.table.to_world(p);
    let r = cfg.objects.radius;
    let over = at([0.5, cfg.table.depth - r + 0.005]);
    let obs = observation(&[("a", at([0.3, 0.2])), ("b", over)]);
    let goals = task(&[("a", at([0.6, 0.4]))]);
    assert!(
        w.problem(&obs, &goals).is_err(),
        "over the edge: no problem as seen"
    );
    let (fixed, moved) = w.separate(&obs).unwrap();
    assert_eq!(moved, ["b"]);
    let t = cfg.table.to_table(fixed.objects[1].position);
    assert!(
        t[1] <= cfg.table.depth - r && (t[0] - 0.5).abs() < 1e-9,
        "{t:?}"
    );
    assert!(w.problem(&fixed, &goals).is_ok());
    let far = observation(&[
        ("a", at([0.3, 0.2])),
        ("b", at([0.5, cfg.table.depth - r + 0.02])),
    ]);
    let e = w.separate(&far).unwrap_err();
    assert!(
        e.contains("`b`") && e.contains("over the table's edge"),
        "{e}"
    );
}
