//! Reach report: from a base pose at a table edge, how far into the table the robot can
//! make an overhand grasp, torso down and raised.
//!
//! `cargo run --release -p robot_description --example reach [-- TABLE_HEIGHT OBJECT_HEIGHT]`
//! (defaults 0.72 m and 0.06 m). The base stands at the default approach setback (base radius
//! 0.30 m + clearance 0.05 m) facing the table; the report walks straight in from the edge
//! in 5 mm steps, and across at a few depths, asking the full reach test (pre-grasp 0.10 m
//! above, forearm above the table) with the torso held down, held raised, and free.

use robot_description::kinematics::{GraspTarget, IkOptions, Torso, ready_pose};
use robot_description::{Approach, Chain, Pose2, TableGeometry};

fn main() {
    let mut args = std::env::args().skip(1);
    let table_h: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(0.72);
    let obj_h: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(0.06);
    let chain = Chain::fetch();
    let a = Approach::default();
    let table = TableGeometry {
        corner: Pose2::new(0.0, 0.0, 0.0),
        width: 2.0,
        depth: 2.0,
        height: table_h,
    };
    let edge = [1.0, 0.0];
    let base = table
        .approach_pose(edge, &a)
        .expect("edge point is on the table");
    let (tlo, thi) = chain.limits(0);
    println!(
        "Fetch-class reach, table top {table_h:.3} m, object top {:.3} m, base {:.2} m from the edge facing it\n",
        table_h + obj_h,
        a.base_radius + a.clearance
    );
    println!(
        "| torso | max depth into table straight ahead (m) | lateral half-width at 0.10 / 0.20 / 0.30 m depth (m) |"
    );
    println!("|---|---|---|");
    let opts = IkOptions {
        min_joint_height: Some(table_h + 0.01),
        ..IkOptions::default()
    };
    let grasp_ok = |torso: Torso, p: [f64; 2]| -> bool {
        let t = table.grasp_target(&base, p, obj_h);
        let seed = ready_pose(match torso {
            Torso::Fixed(h) => h,
            Torso::Free => 0.2,
        });
        let Ok(pre) = chain.ik(&t.raised(0.10), torso, &seed, &opts) else {
            return false;
        };
        chain.ik(&t, Torso::Fixed(pre[0]), &pre, &opts).is_ok()
            || [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2]
                .iter()
                .any(|d| {
                    let t2 = GraspTarget {
                        yaw: t.yaw + d,
                        ..t
                    };
                    chain.ik(&t2, torso, &pre, &opts).is_ok()
                })
    };
    for (label, torso) in [
        (format!("down ({tlo:.3} m)"), Torso::Fixed(tlo)),
        (format!("raised ({thi:.3} m)"), Torso::Fixed(thi)),
        ("free".to_string(), Torso::Free),
    ] {
        let mut depth = 0.0;
        let mut d = 0.0;
        while d < 1.0 {
            if grasp_ok(torso, [edge[0], d]) {
                depth = d;
            } else if d > 0.05 {
                break;
            }
            d += 0.005;
        }
        let widths: Vec<String> = [0.10, 0.20, 0.30]
            .iter()
            .map(|&dd| {
                let mut w = 0.0;
                let mut x = 0.0;
                while x < 1.0 && grasp_ok(torso, [edge[0] + x, dd]) {
                    w = x;
                    x += 0.01;
                }
                if grasp_ok(torso, [edge[0], dd]) {
                    format!("{w:.2}")
                } else {
                    "-".into()
                }
            })
            .collect();
        println!("| {label} | {depth:.3} | {} |", widths.join(" / "));
    }
    println!(
        "\nA table point needs a base stop whose reach covers it: with the torso free, points up to the\n\
         depth above from an edge are reachable from the closest-edge stop; deeper points need a\n\
         smaller table (the demo's table is sized from this report)."
    );
}
