//! The table in the world frame, base approach poses, and the reach test.
//!
//! Frames: the **world** frame is the map's (x, y on the floor, z up, metres). The
//! **table** frame has its origin at one table corner, x along the table's width, y along
//! its depth, z up from the floor; it is the planner's frame scaled to metres. The
//! **base** frame is the robot's `base_link` (x forward, z up, on the floor).
//!
//! Units: the planner works in its own units (the published benchmark uses a 1000 x 1000
//! table); [`PlannerUnits::metres_per_unit`] maps them to metres, and the planner's table
//! `W x H` must equal this table's `width x depth` after scaling
//! ([`TableGeometry::check_planner_table`]). Planner point `(u, v)` is table-frame point
//! `(u * s, v * s)`.
//!
//! An approach pose for a table point is the point's closest edge point (ties in the order
//! bottom `y = 0`, right, top, left, the planner's edge-walk order), pushed out along the
//! edge's outward normal by base radius + clearance, the base facing the table. The reach
//! test asks the IK for an overhand grasp at table height + object height from that pose.

use crate::kinematics::{GraspTarget, IkError, IkOptions, Joints, Torso, ready_pose};
use crate::model::Chain;
pub use rearrange_types::table::Edge;
use rearrange_types::{Point, Pose2, Table, wrap_angle};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

/// The planner's length unit in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerUnits {
    pub metres_per_unit: f64,
}

/// A rectangular table in the world frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableGeometry {
    /// World pose of the table frame's origin corner (x, y, yaw of the width axis).
    pub corner: Pose2,
    /// Extent along the table frame's x (m).
    pub width: f64,
    /// Extent along the table frame's y (m).
    pub depth: f64,
    /// Height of the top above the floor (m).
    pub height: f64,
}

/// Why a table question could not be answered.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TableError {
    #[error("table {field} must be positive and finite, got {value}")]
    BadSize { field: &'static str, value: f64 },
    #[error("point ({0:.3}, {1:.3}) m (table frame) is not on the {2:.3} x {3:.3} m table")]
    OffTable(f64, f64, f64, f64),
    #[error(
        "planner table {w} x {h} units at {s} m/unit is {sw:.3} x {sh:.3} m, but the table is {tw:.3} x {td:.3} m"
    )]
    UnitMismatch {
        w: f64,
        h: f64,
        s: f64,
        sw: f64,
        sh: f64,
        tw: f64,
        td: f64,
    },
    #[error("cannot grasp at ({x:.3}, {y:.3}) m from base pose {base:?}: {source}")]
    OutOfReach {
        x: f64,
        y: f64,
        base: Pose2,
        #[source]
        source: IkError,
    },
    #[error(
        "no grasp yaw at ({x:.3}, {y:.3}) m from base pose {base:?} clears its surroundings: {reasons}"
    )]
    Blocked {
        x: f64,
        y: f64,
        base: Pose2,
        /// What each reachable yaw would hit.
        reasons: String,
    },
}

/// The grasp yaws, relative to the bearing from the base, in the order they are tried:
/// the bearing, a quarter turn either way (the reach test), then eighth turns, tried only
/// when a reachable yaw was refused for clearance.
pub const GRASP_YAWS: [(f64, &str); 7] = [
    (0.0, "bearing"),
    (PI / 2.0, "quarter_turn"),
    (-PI / 2.0, "quarter_turn"),
    (PI / 4.0, "eighth_turn"),
    (-PI / 4.0, "eighth_turn"),
    (3.0 * PI / 4.0, "eighth_turn"),
    (-3.0 * PI / 4.0, "eighth_turn"),
];

/// How a grasp's yaw was chosen.
#[derive(Clone, Debug, PartialEq)]
pub struct YawChoice {
    /// The rule of [`GRASP_YAWS`] that gave the yaw.
    pub rule: &'static str,
    /// Reachable yaws refused before it, with what they would hit.
    pub refused: Vec<String>,
}

/// How the base stands off the table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Approach {
    /// Base footprint radius (m); the Fetch's costmap uses 0.30.
    pub base_radius: f64,
    /// Gap between the footprint and the table edge (m).
    pub clearance: f64,
}

impl Default for Approach {
    fn default() -> Self {
        Self {
            base_radius: 0.30,
            clearance: 0.05,
        }
    }
}

/// An overhand grasp from a base pose: the pre-grasp above and the grasp itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverhandGrasp {
    pub base: Pose2,
    pub target: GraspTarget,
    pub pregrasp: Joints,
    pub grasp: Joints,
}

impl TableGeometry {
    pub fn check(&self) -> Result<(), TableError> {
        for (field, value) in [
            ("width", self.width),
            ("depth", self.depth),
            ("height", self.height),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(TableError::BadSize { field, value });
            }
        }
        Ok(())
    }

    /// Checks that a planner table of `w x h` units maps onto this table.
    pub fn check_planner_table(&self, w: f64, h: f64, u: PlannerUnits) -> Result<(), TableError> {
        let s = u.metres_per_unit;
        let (sw, sh) = (w * s, h * s);
        if (sw - self.width).abs() > 1e-6 || (sh - self.depth).abs() > 1e-6 {
            return Err(TableError::UnitMismatch {
                w,
                h,
                s,
                sw,
                sh,
                tw: self.width,
                td: self.depth,
            });
        }
        Ok(())
    }

    /// Table-frame (m) to world (m).
    pub fn to_world(&self, p: [f64; 2]) -> [f64; 2] {
        let c = &self.corner;
        let (s, co) = c.yaw.sin_cos();
        [c.x + co * p[0] - s * p[1], c.y + s * p[0] + co * p[1]]
    }

    /// World (m) to table frame (m).
    pub fn to_table(&self, p: [f64; 2]) -> [f64; 2] {
        self.corner.to_local(p)
    }

    /// Planner units to world metres.
    pub fn planner_to_world(&self, p: [f64; 2], u: PlannerUnits) -> [f64; 2] {
        self.to_world([p[0] * u.metres_per_unit, p[1] * u.metres_per_unit])
    }

    /// World metres to planner units.
    pub fn world_to_planner(&self, p: [f64; 2], u: PlannerUnits) -> [f64; 2] {
        let t = self.to_table(p);
        [t[0] / u.metres_per_unit, t[1] / u.metres_per_unit]
    }

    /// The table rectangle in its own frame (m).
    pub fn rectangle(&self) -> Table {
        Table {
            width: self.width,
            height: self.depth,
        }
    }

    /// The closest edge of a table-frame point, by the one closest-edge rule
    /// ([`Table::closest_edge`]: ties bottom, right, top, left).
    pub fn closest_edge(&self, t: [f64; 2]) -> Edge {
        self.rectangle().closest_edge(Point::new(t[0], t[1])).edge
    }

    /// Where the base stands to work on world point `p`: the closest edge point pushed out
    /// by `base_radius + clearance`, facing the table.
    pub fn approach_pose(&self, p: [f64; 2], a: &Approach) -> Result<Pose2, TableError> {
        let t = self.to_table(p);
        if !(t[0] >= -1e-9
            && t[0] <= self.width + 1e-9
            && t[1] >= -1e-9
            && t[1] <= self.depth + 1e-9)
        {
            return Err(TableError::OffTable(t[0], t[1], self.width, self.depth));
        }
        let off = a.base_radius + a.clearance;
        let e = self.rectangle().closest_edge(Point::new(t[0], t[1]));
        let n = e.edge.outward_normal();
        let base_t = [e.point.x + n[0] * off, e.point.y + n[1] * off];
        let w = self.to_world(base_t);
        let yaw = (-n[1]).atan2(-n[0]) + self.corner.yaw;
        Ok(Pose2::new(w[0], w[1], wrap_angle(yaw)))
    }

    /// Where the base stands to work from table-frame point `foot` on the perimeter, facing
    /// table-frame heading `inward`: `base_radius + clearance` back from the foot along the
    /// heading, in the world frame. A stand on an edge faces along the edge's inward normal,
    /// so the base stands straight out from it; at a corner the heading is the diagonal.
    pub fn stand_pose(&self, foot: [f64; 2], inward: f64, a: &Approach) -> Pose2 {
        let off = a.base_radius + a.clearance;
        let b = [foot[0] - off * inward.cos(), foot[1] - off * inward.sin()];
        let w = self.to_world(b);
        Pose2::new(w[0], w[1], wrap_angle(inward + self.corner.yaw))
    }

    /// Where the base may stand to work on world point `p`, best first: the approach pose
    /// ([`TableGeometry::approach_pose`]), then the same edge `shift` metres to either side
    /// (facing the point, kept on the edge), then the foot on the next-closest edge (ties in
    /// the one closest-edge rule's order). Recovery walks down this list when a navigation
    /// fails or the arm cannot reach from where the base arrived.
    pub fn approach_candidates(
        &self,
        p: [f64; 2],
        a: &Approach,
        shift: f64,
    ) -> Result<Vec<Pose2>, TableError> {
        let first = self.approach_pose(p, a)?;
        let t = self.to_table(p);
        let off = a.base_radius + a.clearance;
        let edges = self.rectangle().edges_by_distance(Point::new(t[0], t[1]));
        let stand = |foot: [f64; 2], n: [f64; 2]| {
            let b = self.to_world([foot[0] + n[0] * off, foot[1] + n[1] * off]);
            let yaw = (p[1] - b[1]).atan2(p[0] - b[0]);
            Pose2::new(b[0], b[1], wrap_angle(yaw))
        };
        let mut out = vec![first];
        let e0 = edges[0];
        let n0 = e0.edge.outward_normal();
        // Along the edge: the direction perpendicular to its normal.
        let along = [-n0[1], n0[0]];
        for sgn in [1.0, -1.0] {
            let f = [
                (e0.point.x + sgn * shift * along[0]).clamp(0.0, self.width),
                (e0.point.y + sgn * shift * along[1]).clamp(0.0, self.depth),
            ];
            out.push(stand(f, n0));
        }
        let e1 = edges[1];
        out.push(stand([e1.point.x, e1.point.y], e1.edge.outward_normal()));
        // Shifts clamped at a corner can repeat a pose.
        let mut unique: Vec<Pose2> = Vec::new();
        for c in out {
            if !unique
                .iter()
                .any(|u| (u.x - c.x).hypot(u.y - c.y) < 1e-6 && (u.yaw - c.yaw).abs() < 1e-9)
            {
                unique.push(c);
            }
        }
        Ok(unique)
    }

    /// The distance from `base`'s centre to the table rectangle (m); positive when outside.
    pub fn base_gap(&self, base: &Pose2) -> f64 {
        let t = self.to_table([base.x, base.y]);
        let dx = (-t[0]).max(t[0] - self.width).max(0.0);
        let dy = (-t[1]).max(t[1] - self.depth).max(0.0);
        if dx == 0.0 && dy == 0.0 {
            -t[0].min(self.width - t[0]).min(t[1]).min(self.depth - t[1])
        } else {
            (dx * dx + dy * dy).sqrt()
        }
    }

    /// The grasp target for world point `p` (object top at `object_height` above the table),
    /// in `base`'s frame, with the gripper's z axis along the bearing from the base.
    pub fn grasp_target(&self, base: &Pose2, p: [f64; 2], object_height: f64) -> GraspTarget {
        let l = base.to_local(p);
        GraspTarget {
            position: [l[0], l[1], self.height + object_height],
            yaw: l[1].atan2(l[0]),
        }
    }

    /// The reach test: can an overhand grasp at world point `p` be made from `base`? Tries
    /// the bearing yaw, then the fingers turned by +-pi/2 (a disk can be grasped at any
    /// yaw), each with a pre-grasp `pregrasp_height` above. The forearm is kept above the
    /// table top.
    pub fn overhand_grasp(
        &self,
        chain: &Chain,
        base: &Pose2,
        p: [f64; 2],
        object_height: f64,
        pregrasp_height: f64,
        opts: &IkOptions,
    ) -> Result<OverhandGrasp, TableError> {
        self.overhand_grasp_clear(
            chain,
            base,
            p,
            object_height,
            pregrasp_height,
            opts,
            0,
            &|_| Ok(()),
        )
        .map(|(g, _)| g)
    }

    /// [`TableGeometry::overhand_grasp`] with the yaws tried from the `turn`-th (mod 3) of
    /// bearing, +pi/2, -pi/2 (a retry after a missed grasp comes at the object with the
    /// fingers turned), and every reachable yaw also asked `clear` (the target in the world
    /// frame: `Err` says what the hand would hit); the first yaw that is reachable and clear
    /// wins. When a reachable yaw was refused, the eighth
    /// turns of [`GRASP_YAWS`] are tried too; when none clears, [`TableError::Blocked`]
    /// names what each would hit.
    #[allow(clippy::too_many_arguments)]
    pub fn overhand_grasp_clear(
        &self,
        chain: &Chain,
        base: &Pose2,
        p: [f64; 2],
        object_height: f64,
        pregrasp_height: f64,
        opts: &IkOptions,
        turn: usize,
        clear: &dyn Fn(&GraspTarget) -> Result<(), String>,
    ) -> Result<(OverhandGrasp, YawChoice), TableError> {
        let t0 = self.grasp_target(base, p, object_height);
        let opts = IkOptions {
            min_joint_height: Some(self.height + 0.01),
            ..opts.clone()
        };
        let mut last = None;
        let mut refused = Vec::new();
        for k in 0..GRASP_YAWS.len() {
            // The reach test's three yaws, rotated by `turn`; the eighths after them.
            let (dyaw, rule) = if k < 3 {
                GRASP_YAWS[(k + turn) % 3]
            } else if refused.is_empty() {
                break;
            } else {
                GRASP_YAWS[k]
            };
            let target = GraspTarget {
                yaw: wrap_angle(t0.yaw + dyaw),
                ..t0
            };
            let seed = ready_pose(0.2);
            let pre = match chain.ik(&target.raised(pregrasp_height), Torso::Free, &seed, &opts) {
                Ok(q) => q,
                Err(e) => {
                    last = Some(e);
                    continue;
                }
            };
            // The descent keeps the torso where the pre-grasp put it: a straight, arm-only
            // move down.
            match chain.ik(&target, Torso::Fixed(pre[0]), &pre, &opts) {
                Ok(grasp) => {
                    let world = GraspTarget {
                        position: {
                            let w = base.to_world([target.position[0], target.position[1]]);
                            [w[0], w[1], target.position[2]]
                        },
                        yaw: wrap_angle(base.yaw + target.yaw),
                    };
                    if let Err(why) = clear(&world) {
                        refused.push(format!("{rule} ({:+.2} rad): {why}", dyaw));
                        continue;
                    }
                    let g = OverhandGrasp {
                        base: *base,
                        target,
                        pregrasp: pre,
                        grasp,
                    };
                    return Ok((g, YawChoice { rule, refused }));
                }
                Err(e) => last = Some(e),
            }
        }
        if !refused.is_empty() {
            return Err(TableError::Blocked {
                x: p[0],
                y: p[1],
                base: *base,
                reasons: refused.join("; "),
            });
        }
        Err(TableError::OutOfReach {
            x: p[0],
            y: p[1],
            base: *base,
            source: last.expect("at least one yaw was tried"),
        })
    }

    /// The straight descent of grasp `g`, made `pregrasp_height` above: IK waypoints every
    /// `step` metres or closer, from just below the pre-grasp down to the grasp itself
    /// (the last waypoint is `g.grasp`). The torso stays where the pre-grasp put it and each
    /// waypoint is seeded from the one above, so consecutive waypoints are close in joint
    /// space and the arm follows the vertical line. Reversed, it is the lift.
    pub fn descent(
        &self,
        chain: &Chain,
        g: &OverhandGrasp,
        pregrasp_height: f64,
        step: f64,
        opts: &IkOptions,
    ) -> Result<Vec<Joints>, TableError> {
        let opts = IkOptions {
            min_joint_height: Some(self.height + 0.01),
            ..opts.clone()
        };
        let n = if step > 0.0 && pregrasp_height.is_finite() {
            ((pregrasp_height / step).ceil() as usize).max(1)
        } else {
            1
        };
        let mut out = Vec::with_capacity(n);
        let mut seed = g.pregrasp;
        for k in 1..n {
            let dz = pregrasp_height * (1.0 - k as f64 / n as f64);
            let q = chain
                .ik(
                    &g.target.raised(dz),
                    Torso::Fixed(g.pregrasp[0]),
                    &seed,
                    &opts,
                )
                .map_err(|source| TableError::OutOfReach {
                    x: g.target.position[0],
                    y: g.target.position[1],
                    base: g.base,
                    source,
                })?;
            out.push(q);
            seed = q;
        }
        out.push(g.grasp);
        Ok(out)
    }
}
