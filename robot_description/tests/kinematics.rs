//! FK against the published figures, IK against FK, the reach map against the IK and its far
//! edge against the published arm lengths.

use robot_description::kinematics::{GraspTarget, IkError, IkOptions, Joints, Torso, ready_pose};
mod common;
use common::Lcg;
use robot_description::{Chain, ReachMap};

const MM: f64 = 1e-3;

fn chain() -> Chain {
    Chain::fetch()
}

/// Tiny seeded generator for test targets.
fn check_answer(c: &Chain, t: &GraspTarget, q: &Joints) {
    assert!(c.within_limits(q), "joint limits violated: {q:?}");
    let tip = c.fk(q);
    let goal = t.pose();
    let dp = (tip.translation.vector - goal.translation.vector).norm();
    let dr = tip.rotation.angle_to(&goal.rotation).to_degrees();
    assert!(dp <= MM, "position error {dp} m for {t:?}");
    assert!(dr <= 0.5, "rotation error {dr} deg for {t:?}");
}

#[test]
fn zero_pose_matches_the_published_figures() {
    let c = chain();
    let p = c.fk(&Joints::zeros()).translation.vector;
    assert!(
        (p.x - 1.128).abs() < MM && p.y.abs() < MM && (p.z - 0.786).abs() < MM,
        "{p}"
    );
    let mut up = Joints::zeros();
    up[0] = c.limits(0).1;
    let p = c.fk(&up).translation.vector;
    assert!((p.z - 1.172).abs() < MM, "torso raised: {p}");
}

#[test]
fn jacobian_matches_finite_differences() {
    let c = chain();
    let q = ready_pose(0.1);
    let (jac, tip) = c.jacobian(&q);
    for d in 0..8 {
        let mut q2 = q;
        q2[d] += 1e-6;
        let t2 = c.fk(&q2);
        let num = (t2.translation.vector - tip.translation.vector) / 1e-6;
        for r in 0..3 {
            assert!((jac[(r, d)] - num[r]).abs() < 1e-4, "joint {d} row {r}");
        }
    }
}

fn map(c: &Chain, torso: f64, z: f64) -> ReachMap {
    let bearings: Vec<f64> = (-6..=6).map(|k| k as f64 * 0.2).collect();
    ReachMap::build(c, torso, z, &bearings)
}

#[test]
fn ik_answers_reproduce_their_targets_and_respect_limits() {
    let c = chain();
    let torso = 0.2;
    let z = 0.80;
    let m = map(&c, torso, z);
    let mut rng = Lcg(7);
    let mut solved = 0;
    while solved < 25 {
        let th = -1.1 + 2.2 * rng.f64();
        let Some((lo, hi)) = m.interval_at(th) else {
            continue;
        };
        if hi - lo < 0.08 {
            continue;
        }
        let r = lo + 0.03 + (hi - lo - 0.06) * rng.f64();
        let t = GraspTarget {
            position: [m.pan_axis[0] + r * th.cos(), r * th.sin(), z],
            yaw: th + (rng.f64() - 0.5) * 0.6,
        };
        let q = c
            .ik(
                &t,
                Torso::Fixed(torso),
                &ready_pose(torso),
                &IkOptions::default(),
            )
            .unwrap_or_else(|e| panic!("inside the map but refused: {e}"));
        assert_eq!(q[0], torso, "a fixed torso stays fixed");
        check_answer(&c, &t, &q);
        // With a free torso too.
        let q = c
            .ik(&t, Torso::Free, &ready_pose(0.1), &IkOptions::default())
            .unwrap();
        check_answer(&c, &t, &q);
        solved += 1;
    }
}

#[test]
fn reach_map_boundary_agrees_with_ik() {
    let c = chain();
    for torso in [0.0, 0.38] {
        let m = map(&c, torso, 0.80);
        assert!(m.r_max.iter().filter(|&&r| r > 0.0).count() >= 9, "{m:?}");
        for (i, &th) in m.bearings.iter().enumerate() {
            let (lo, rm) = (m.r_min[i], m.r_max[i]);
            if rm == 0.0 {
                continue;
            }
            let at = |r: f64| GraspTarget {
                position: [m.pan_axis[0] + r * th.cos(), r * th.sin(), m.z],
                yaw: th,
            };
            let inside = at(rm - 0.01);
            let q = c
                .ik(
                    &inside,
                    Torso::Fixed(torso),
                    &ready_pose(torso),
                    &IkOptions::default(),
                )
                .unwrap();
            check_answer(&c, &inside, &q);
            let beyond = at(rm + 0.02);
            if lo > 0.12 {
                // Too close in is refused as well.
                let close = at(lo - 0.02);
                assert!(!m.contains(close.position[0], close.position[1]));
                assert!(
                    c.ik(
                        &close,
                        Torso::Fixed(torso),
                        &ready_pose(torso),
                        &IkOptions::default()
                    )
                    .is_err()
                );
            }
            assert!(!m.contains(beyond.position[0], beyond.position[1]));
            match c.ik(
                &beyond,
                Torso::Fixed(torso),
                &ready_pose(torso),
                &IkOptions::default(),
            ) {
                Err(IkError::Unreachable { pos_err, .. }) => assert!(pos_err > 1e-4),
                other => panic!("beyond the map at bearing {th} but IK said {other:?}"),
            }
        }
    }
}

#[test]
fn far_and_bad_targets_are_refused() {
    let c = chain();
    let t = GraspTarget {
        position: [2.0, 0.0, 0.8],
        yaw: 0.0,
    };
    assert!(matches!(
        c.ik(&t, Torso::Free, &ready_pose(0.1), &IkOptions::default()),
        Err(IkError::Unreachable { .. })
    ));
    let nan = GraspTarget {
        position: [f64::NAN, 0.0, 0.8],
        yaw: 0.0,
    };
    assert!(matches!(
        c.ik(&nan, Torso::Free, &ready_pose(0.1), &IkOptions::default()),
        Err(IkError::NotFinite(_))
    ));
    let near = GraspTarget {
        position: [0.7, 0.0, 0.8],
        yaw: 0.0,
    };
    assert!(matches!(
        c.ik(
            &near,
            Torso::Fixed(0.5),
            &ready_pose(0.1),
            &IkOptions::default()
        ),
        Err(IkError::TorsoOutOfRange(..))
    ));
}

#[test]
fn same_seed_same_answer() {
    let c = chain();
    let t = GraspTarget {
        position: [0.65, 0.2, 0.85],
        yaw: 0.3,
    };
    let a = c
        .ik(&t, Torso::Free, &Joints::zeros(), &IkOptions::default())
        .unwrap();
    let b = c
        .ik(&t, Torso::Free, &Joints::zeros(), &IkOptions::default())
        .unwrap();
    assert_eq!(a, b);
}

/// The far edge of the reach map against the arm's published lengths, not against the IK
/// that built it (`fetch-robot.md`, the joint table): with the gripper pointing straight
/// down, the wrist-flex joint stands 0.1385 + 0.16645 m above the grasp; the shoulder-lift
/// joint is 0.117 m out from the pan axis, at 0.3774 + 0.3486 + 0.06 m plus the torso; the
/// upper arm (0.219 + 0.133 m) and forearm (0.197 + 0.1245 m) stretched out in line reach
/// farthest. So the farthest radius at grasp height `z` is
/// `0.117 + sqrt(L^2 - dz^2)`, `L = 0.6735`, on every bearing the pan reaches.
#[test]
fn reach_map_far_edge_matches_the_published_arm_lengths() {
    const WRIST_ABOVE_TIP: f64 = 0.1385 + 0.16645;
    const SHOULDER_OUT: f64 = 0.117;
    const SHOULDER_UP: f64 = 0.3774 + 0.3486 + 0.06;
    const ARM: f64 = 0.219 + 0.133 + 0.197 + 0.1245;
    let c = chain();
    for (torso, z) in [(0.0, 0.80), (0.38, 0.80), (0.2, 0.70), (0.38, 1.0)] {
        let m = map(&c, torso, z);
        let dz = z + WRIST_ABOVE_TIP - (SHOULDER_UP + torso);
        let far = SHOULDER_OUT + (ARM * ARM - dz * dz).sqrt();
        for (&th, &r) in m.bearings.iter().zip(&m.r_max) {
            // Beyond `far` only by what the IK accepts as reached (1 mm); short of it by at
            // most the bisection's 1 mm and the IK's convergence at the stretched-out
            // singularity (measured: 0.2-0.4 mm).
            assert!(
                (far - 2e-3..=far + MM).contains(&r),
                "torso {torso} z {z} bearing {th:.1}: map {r:.4} m, the lengths give {far:.4} m"
            );
        }
    }
}
