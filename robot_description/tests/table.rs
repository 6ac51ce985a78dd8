//! Approach poses, the reach test and planner units.

mod common;
use common::Lcg;
use robot_description::kinematics::IkOptions;
use robot_description::table::Edge;
use robot_description::{Approach, Chain, PlannerUnits, Pose2, TableError, TableGeometry};

fn table() -> TableGeometry {
    // A rotated, displaced table so frame mistakes show.
    TableGeometry {
        corner: Pose2::new(2.0, -1.0, 0.7),
        width: 1.2,
        depth: 0.8,
        height: 0.72,
    }
}

#[test]
fn approach_poses_face_the_table_and_keep_the_base_clear() {
    let t = table();
    let a = Approach::default();
    let mut k = 0u64;
    for i in 0..=12 {
        for j in 0..=8 {
            let tp = [i as f64 * 0.1, j as f64 * 0.1];
            let p = t.to_world(tp);
            let base = t.approach_pose(p, &a).unwrap();
            // Clear of the table by at least the footprint radius plus clearance.
            let gap = t.base_gap(&base);
            assert!(
                gap >= a.base_radius + a.clearance - 1e-9,
                "gap {gap} at {tp:?}"
            );
            // Facing the point: it lies straight ahead.
            let l = base.to_local(p);
            assert!(l[0] > 0.0 && l[1].abs() < 1e-9, "{tp:?} seen at {l:?}");
            // Facing the table: a step forward gets closer to it.
            let step = Pose2::new(
                base.x + 0.1 * base.yaw.cos(),
                base.y + 0.1 * base.yaw.sin(),
                base.yaw,
            );
            assert!(t.base_gap(&step) < gap);
            k += 1;
        }
    }
    assert_eq!(k, 117);
    assert_eq!(t.closest_edge([0.6, 0.1]), Edge::Bottom);
    assert_eq!(t.closest_edge([1.15, 0.4]), Edge::Right);
    assert_eq!(t.closest_edge([0.6, 0.75]), Edge::Top);
    assert_eq!(t.closest_edge([0.02, 0.4]), Edge::Left);
    assert!(matches!(
        t.approach_pose(t.to_world([1.5, 0.4]), &a),
        Err(TableError::OffTable(..))
    ));
}

#[test]
fn overhand_grasps_from_the_approach_pose() {
    let c = Chain::fetch();
    let t = table();
    let a = Approach::default();
    let opts = IkOptions::default();
    for tp in [[0.6, 0.15], [0.3, 0.35], [1.0, 0.6], [0.6, 0.4]] {
        let p = t.to_world(tp);
        let base = t.approach_pose(p, &a).unwrap();
        let g = t
            .overhand_grasp(&c, &base, p, 0.06, 0.10, &opts)
            .unwrap_or_else(|e| panic!("{tp:?}: {e}"));
        assert!(c.within_limits(&g.grasp) && c.within_limits(&g.pregrasp));
        let tip = c.fk(&g.grasp).translation.vector;
        let pre = c.fk(&g.pregrasp).translation.vector;
        assert!((tip.z - (0.72 + 0.06)).abs() < 1e-3);
        assert!((pre.z - tip.z - 0.10).abs() < 1e-3);
        assert!(
            (pre.xy() - tip.xy()).norm() < 1e-3,
            "pre-grasp straight above"
        );
        // The grasp point is the table point, seen from the base.
        let l = base.to_local(p);
        assert!((tip.x - l[0]).abs() < 1e-3 && (tip.y - l[1]).abs() < 1e-3);
        assert_eq!(g.grasp[0], g.pregrasp[0], "descent is arm-only");
    }
    // A point in the middle of a deep table is out of reach from its closest edge.
    let deep = TableGeometry {
        depth: 1.6,
        ..table()
    };
    let p = deep.to_world([0.6, 0.8]);
    let base = deep.approach_pose(p, &a).unwrap();
    assert!(matches!(
        deep.overhand_grasp(&c, &base, p, 0.06, 0.10, &opts),
        Err(TableError::OutOfReach { .. })
    ));
}

/// The descent is a straight vertical line in waypoints at most `step` apart, ending at
/// the grasp, with the torso still and no joint jumping between waypoints.
#[test]
fn the_descent_follows_the_vertical_line_in_small_steps() {
    let c = Chain::fetch();
    let t = table();
    let opts = IkOptions::default();
    for tp in [[0.6, 0.15], [0.3, 0.35], [1.0, 0.6]] {
        let p = t.to_world(tp);
        let base = t.approach_pose(p, &Approach::default()).unwrap();
        let g = t.overhand_grasp(&c, &base, p, 0.06, 0.10, &opts).unwrap();
        let d = t.descent(&c, &g, 0.10, 0.02, &opts).unwrap();
        assert_eq!(d.len(), 5, "{tp:?}: 10 cm in steps of 2 cm");
        assert_eq!(*d.last().unwrap(), g.grasp);
        let top = c.fk(&g.pregrasp).translation.vector;
        let mut prev = (g.pregrasp, top.z);
        for (i, q) in d.iter().enumerate() {
            assert!(c.within_limits(q));
            assert_eq!(q[0], g.pregrasp[0], "{tp:?} waypoint {i}: torso still");
            let tip = c.fk(q).translation.vector;
            assert!(
                (tip.xy() - top.xy()).norm() < 2e-3,
                "{tp:?} waypoint {i} off the line"
            );
            let dz = prev.1 - tip.z;
            assert!((dz - 0.02).abs() < 2e-3, "{tp:?} waypoint {i} steps {dz} m");
            let jump = (0..8).map(|j| (q[j] - prev.0[j]).abs()).fold(0.0, f64::max);
            assert!(jump < 0.3, "{tp:?} waypoint {i}: a joint jumps {jump} rad");
            prev = (*q, tip.z);
        }
    }
    assert_eq!(c.joint_names().len(), 8);
    assert_eq!(c.joint_names()[0], "torso_lift_joint");
}

/// The approach candidates start with the approach pose, then stand beside it on the same
/// edge facing the point, then on the next-closest edge; every one is off the table by the
/// footprint and clearance, and the point is reachable from the first and the shifted ones.
#[test]
fn approach_candidates_walk_along_the_edge_then_to_the_next() {
    let t = table();
    let a = Approach::default();
    let c = Chain::fetch();
    let p = t.to_world([0.3, 0.2]);
    let cands = t.approach_candidates(p, &a, 0.15).unwrap();
    assert_eq!(cands.len(), 4);
    assert_eq!(cands[0], t.approach_pose(p, &a).unwrap());
    for b in &cands {
        assert!(
            (t.base_gap(b) - 0.35).abs() < 1e-9,
            "{b:?} stands 0.35 m off the table"
        );
        let l = b.to_local(p);
        assert!(l[1].abs() < 1e-9 && l[0] > 0.0, "{b:?} faces the point");
    }
    // Same edge (bottom), shifted 15 cm each way; then the left edge (0.3 from it).
    let tb: Vec<[f64; 2]> = cands.iter().map(|b| t.to_table([b.x, b.y])).collect();
    assert!((tb[1][0] - 0.45).abs() < 1e-9 && (tb[2][0] - 0.15).abs() < 1e-9);
    assert!((tb[3][0] + 0.35).abs() < 1e-9 && (tb[3][1] - 0.2).abs() < 1e-9);
    for b in &cands[..3] {
        t.overhand_grasp(&c, b, p, 0.06, 0.10, &IkOptions::default())
            .unwrap_or_else(|e| panic!("{b:?}: {e}"));
    }
}

#[test]
fn planner_units_map_to_metres_and_back() {
    let t = table();
    let u = PlannerUnits {
        metres_per_unit: 0.001,
    };
    t.check_planner_table(1200.0, 800.0, u).unwrap();
    let e = t.check_planner_table(1000.0, 1000.0, u).unwrap_err();
    assert!(e.to_string().contains("1000 x 1000 units"), "{e}");
    let w = t.planner_to_world([300.0, 200.0], u);
    let back = t.world_to_planner(w, u);
    assert!((back[0] - 300.0).abs() < 1e-9 && (back[1] - 200.0).abs() < 1e-9);
    let direct = t.to_world([0.3, 0.2]);
    assert!((w[0] - direct[0]).abs() < 1e-12 && (w[1] - direct[1]).abs() < 1e-12);
    let bad = TableGeometry {
        height: f64::NAN,
        ..t
    };
    assert!(matches!(
        bad.check(),
        Err(TableError::BadSize {
            field: "height",
            ..
        })
    ));
}

#[test]
fn the_clearance_filter_picks_the_first_clear_yaw_in_order() {
    let c = Chain::fetch();
    let t = table();
    let opts = IkOptions::default();
    let p = t.to_world([0.6, 0.15]);
    let base = t.approach_pose(p, &Approach::default()).unwrap();
    let bearing = {
        let l = base.to_local(p);
        base.yaw + l[1].atan2(l[0])
    };
    let turn = |w: f64| rearrange_types::wrap_angle(w - bearing).abs();
    // Refuse the bearing: the next yaw in order is a quarter turn, and the refusal is kept.
    let refuse_bearing = |g: &robot_description::GraspTarget| {
        if turn(g.yaw) < 1e-6 {
            Err("fingers on `n`".to_string())
        } else {
            Ok(())
        }
    };
    let (g, choice) = t
        .overhand_grasp_clear(&c, &base, p, 0.06, 0.10, &opts, 0, &refuse_bearing)
        .unwrap();
    assert_eq!(choice.rule, "quarter_turn");
    assert_eq!(choice.refused.len(), 1);
    assert!(choice.refused[0].contains("fingers on `n`"));
    assert!((turn(base.yaw + g.target.yaw) - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
    // Refuse everything but the eighth turns: they are tried once a reachable yaw was refused.
    let eighths_only = |g: &robot_description::GraspTarget| {
        let d = turn(g.yaw);
        if (d - std::f64::consts::FRAC_PI_4).abs() < 1e-6
            || (d - 0.75 * std::f64::consts::PI).abs() < 1e-6
        {
            Ok(())
        } else {
            Err("blocked".to_string())
        }
    };
    let (_, choice) = t
        .overhand_grasp_clear(&c, &base, p, 0.06, 0.10, &opts, 0, &eighths_only)
        .unwrap();
    assert_eq!(choice.rule, "eighth_turn");
    // Refuse everything: blocked, with every reachable yaw's reason.
    let e = t
        .overhand_grasp_clear(&c, &base, p, 0.06, 0.10, &opts, 0, &|_| Err("no".into()))
        .unwrap_err();
    let TableError::Blocked { reasons, .. } = e else {
        panic!("{e}");
    };
    assert!(reasons.matches("no").count() >= 3, "{reasons}");
}

/// The planner's reach disk (#32) from a stand's foot: every table point within it (an
/// object's radius in from the edges) takes an overhand grasp from the base standing there,
/// on an edge and at a corner, at random points between the probes the disk was measured
/// on; the disk lies inside the reach map's annulus for the same grasp height; and the
/// refusal that limits it is a real one.
#[test]
fn the_reach_disk_is_inside_what_the_arm_reaches_from_a_stand() {
    use robot_description::reach::{ReachMap, reach_disk};
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
    let chain = Chain::fetch();
    let a = Approach::default();
    let (h, obj, pre, min_depth) = (0.72, 0.06, 0.10, 0.04);
    let t0 = std::time::Instant::now();
    let d = reach_disk(&chain, h, obj, pre, min_depth, &a);
    eprintln!("{d:?} {:?}", t0.elapsed());
    // Under 0.6 m, as the mock's test of picks at the planner's reach expects
    // (bridges/tests/test_world_faults.py, with the executor's joints from
    // bridges/tests/fixtures/arm_motions.json).
    assert!(d.radius > 0.3 && d.radius < 0.6, "{d:?}");
    let table = TableGeometry {
        corner: Pose2::new(0.0, 0.0, 0.0),
        width: 4.0,
        depth: 4.0,
        height: h,
    };
    let opts = IkOptions::default();
    let bearings: Vec<f64> = (-40..=40).map(|k| k as f64 * 0.05).collect();
    let map = ReachMap::build(&chain, chain.limits(0).1, h + obj, &bearings);
    let mut u = Lcg(32);
    let r = d.radius - 0.01;
    for (what, foot, inward) in [
        ("edge", [2.0, 0.0], FRAC_PI_2),
        ("corner", [0.0, 0.0], FRAC_PI_4),
    ] {
        let base = table.stand_pose(foot, inward, &a);
        let mut checked = 0;
        while checked < 60 {
            let p = [foot[0] + r * (2.0 * u.f64() - 1.0), r * u.f64()];
            let local = [p[0] - foot[0], p[1] - foot[1]];
            let inside = local[0].hypot(local[1]) <= r
                && p[1] >= min_depth
                && (what == "edge" || p[0] >= min_depth);
            if !inside {
                continue;
            }
            checked += 1;
            table
                .overhand_grasp(&chain, &base, p, obj, pre, &opts)
                .unwrap_or_else(|e| panic!("{what}: {p:?} within the disk refused: {e}"));
            let b = base.to_local(p);
            assert!(
                map.contains(b[0], b[1]),
                "{what}: {p:?} outside the reach map"
            );
        }
    }
    // The limiting point is refused from its stand.
    let (what, lp) = d.limited_by;
    let (foot, inward) = if what == "edge" {
        ([2.0, 0.0], FRAC_PI_2)
    } else {
        ([0.0, 0.0], FRAC_PI_4)
    };
    let base = table.stand_pose(foot, inward, &a);
    let p = [foot[0] + lp[0], foot[1] + lp[1]];
    assert!(
        table
            .overhand_grasp(&chain, &base, p, obj, pre, &opts)
            .is_err(),
        "{d:?}"
    );
}
