//! A pose chosen near where the travel goes (#33): candidates drawn uniformly in a square
//! around anchor points (the picks and places a pose's travel terms run to), ranked by what
//! they cost, and the cheapest refined by local moves that keep only cheaper valid poses.
//! A pose's cost is a sum of travels to and from its anchors, so the cheap poses lie near
//! them (between them, for a stationary robot; on the edge stretch they share, for a mobile
//! one), where a uniform sampler over the table rarely lands.
//!
//! Used by STRAP's anchored buffers ([`crate::strap`]) and by the buffer visits the local
//! search adds ([`super::parks`]). Every pose returned is `valid`, the poses are pairwise
//! `distinct`, cheapest first, and the draws come only from the generator passed in.
//!
//! For a mobile robot a second family ([`Band`]): its travel to a pose depends only
//! on the pose's closest edge point, so the cost is flat across the band by each stretch of
//! edge and jumps where the closest edge changes; the cheapest clear pose is at the cheapest
//! stretch with any room, often a corner's narrow wedge (Fig. 6, mobile n = 5, seed 1: ORLA*
//! parked an object in the right edge's wedge by the top corner, STRAP's refinement one on
//! the top edge beside it, 12% dearer), which random draws rarely hit. Used by the parks
//! and, with STRAP's `edge_poses`, by Alg. 1 ([`super::refine`]); it draws nothing.

use crate::cost::TravelSum;
use crate::geometry::Point;
use crate::rng::Rng;
use crate::scene::Scene;

/// Local moves per kept candidate, and how often their spread halves.
const REFINE_STEPS: usize = 12;
const HALVE_EVERY: usize = 4;

/// Where to draw and how many: `draws` candidates around `anchors` (one drawn at random
/// for each), each within `spread` of it in `x` and `y`, at most `keep` kept; local moves
/// start at `step` and halve every few moves.
#[derive(Clone, Copy, Debug)]
pub struct Draw<'a> {
    pub anchors: &'a [Point],
    pub spread: f64,
    pub step: f64,
    pub draws: usize,
    pub keep: usize,
}

/// Up to `d.keep` valid, pairwise `distinct` poses near `d.anchors`, each with its `cost`,
/// cheapest first (module docs). Equal costs keep their drawing order.
pub fn near(
    d: Draw<'_>,
    valid: &impl Fn(Point) -> bool,
    cost: &impl Fn(Point) -> f64,
    distinct: &impl Fn(Point, Point) -> bool,
    rng: &mut Rng,
) -> Vec<(f64, Point)> {
    if d.keep == 0 || d.anchors.is_empty() {
        return Vec::new();
    }
    let mut found: Vec<(f64, Point)> = Vec::new();
    for _ in 0..d.draws {
        let a = d.anchors[rng.below(d.anchors.len())];
        let q = Point::new(
            a.x + rng.range(-d.spread, d.spread),
            a.y + rng.range(-d.spread, d.spread),
        );
        if valid(q) {
            found.push((cost(q), q));
        }
    }
    // A stable sort: equal costs keep their drawing order.
    found.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, Point)> = Vec::new();
    for (c, q) in found {
        if out.len() == d.keep {
            break;
        }
        let (c, q) = refine(q, c, d.step, valid, cost, rng);
        if out.iter().all(|&(_, p)| distinct(p, q)) {
            out.push((c, q));
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// Local moves from `q` (cost `c`): each a step of at most `step` (halved every few moves)
/// in a random direction, kept when the pose stays valid and gets cheaper.
fn refine(
    mut q: Point,
    mut c: f64,
    mut step: f64,
    valid: &impl Fn(Point) -> bool,
    cost: &impl Fn(Point) -> f64,
    rng: &mut Rng,
) -> (f64, Point) {
    for i in 0..REFINE_STEPS {
        if i > 0 && i % HALVE_EVERY == 0 {
            step *= 0.5;
        }
        let p = Point::new(q.x + rng.range(-step, step), q.y + rng.range(-step, step));
        if valid(p) {
            let pc = cost(p);
            if pc < c {
                (q, c) = (p, pc);
            }
        }
    }
    (c, q)
}

/// How deep the band along the edges goes, in radii, where the planners use it (Alg. 1's
/// edge poses and the parks).
pub const EDGE_DEPTH: f64 = 4.0;

/// Positions along the edges whose depths [`Band::cheapest`] looks at, at most.
const EDGE_POSITIONS: usize = 8;

/// Positions ranked at first (the cheapest, in order); the rest are sorted only when the
/// walk gets past them, which it rarely does (it ends after about nine).
const RANKED_FIRST: usize = 16;

/// The band along the table's edges (module docs) of one scene, `EDGE_DEPTH` radii deep:
/// poses every `R / 3` along each edge and every `R / 3` inward, from the planners' margin
/// by the edge. Made once per search (its positions and their shallow poses' arcs depend
/// only on the scene) and asked many times ([`Band::cheapest`]): once per park posed, once
/// per buffer and pass of Alg. 1.
#[derive(Clone, Debug)]
pub struct Band {
    scene: Scene,
    /// The margin by the edge (the shallowest depth) and the step.
    lo: f64,
    h: f64,
    depths: usize,
    /// Scan order: bottom, right, top, left, each in the direction of its coordinate;
    /// which edge and how far along it.
    positions: Vec<(usize, f64)>,
    /// Each position's shallowest pose, and that pose's arc ([`crate::scene::Table::arc`]).
    shallow: Vec<Point>,
    arcs: Vec<f64>,
}

impl Band {
    pub fn new(scene: &Scene) -> Self {
        let h = scene.radius / 3.0;
        let lo = scene.radius + scene.margin();
        let depths = ((EDGE_DEPTH * scene.radius - lo) / h).floor().max(0.0) as usize + 1;
        let mut band = Self {
            scene: *scene,
            lo,
            h,
            depths,
            positions: Vec::new(),
            shallow: Vec::new(),
            arcs: Vec::new(),
        };
        let (w, ht) = (scene.table.width, scene.table.height);
        for edge in 0..4 {
            let len = if edge % 2 == 0 { w } else { ht };
            let mut t = lo;
            while t <= len - lo {
                let q = band.pose(edge, t, 0);
                band.positions.push((edge, t));
                band.shallow.push(q);
                band.arcs.push(scene.table.arc(q));
                t += h;
            }
        }
        band
    }

    /// A position's pose at depth step `j`.
    fn pose(&self, edge: usize, t: f64, j: usize) -> Point {
        let d = self.lo + j as f64 * self.h;
        let (w, ht) = (self.scene.table.width, self.scene.table.height);
        match edge {
            0 => Point::new(t, d),
            1 => Point::new(w - d, t),
            2 => Point::new(t, ht - d),
            _ => Point::new(d, t),
        }
    }

    /// Every position's shallow pose costed by `cost`, the same bits as
    /// [`TravelSum::at`] (for the edge walk from the arcs made once,
    /// [`TravelSum::at_arcs`]).
    fn shallow_costs(&self, cost: &TravelSum) -> Vec<f64> {
        cost.at_arcs(&self.scene.table, &self.arcs)
            .unwrap_or_else(|| self.shallow.iter().map(|&q| cost.at(q)).collect())
    }

    /// The cheapest `valid` pose of the band by `cost` (a pose's travel terms), without any
    /// draw. Positions are ranked by the cost of their shallowest pose (for a mobile robot,
    /// the cost of every pose there but near a corner); at the first `EDGE_POSITIONS` that
    /// have a valid pose, and none whose shallowest pose costs no less than the cheapest
    /// valid pose found, the shallowest valid one's own cost is compared. Ties go to the
    /// earlier position.
    pub fn cheapest(
        &self,
        valid: &impl Fn(Point) -> bool,
        cost: &TravelSum,
    ) -> Option<(f64, Point)> {
        let costs = self.shallow_costs(cost);
        // By cost, then scan index: a total order, so a partial selection then sorts give
        // the order a stable sort of all of them by cost gives.
        let by = |a: &u32, b: &u32| {
            costs[*a as usize]
                .total_cmp(&costs[*b as usize])
                .then(a.cmp(b))
        };
        let mut order: Vec<u32> = (0..costs.len() as u32).collect();
        let first = RANKED_FIRST.min(order.len());
        if first < order.len() {
            order.select_nth_unstable_by(first, by);
        }
        order[..first].sort_unstable_by(by);
        let mut k = 0;
        let ranked = std::iter::from_fn(|| {
            if k == first {
                order[first..].sort_unstable_by(by);
            }
            let i = *order.get(k)? as usize;
            k += 1;
            Some((costs[i], i))
        });
        self.walk(ranked, valid, cost)
    }

    /// The walk over positions in the order given (their shallow costs and indices),
    /// cheapest first: [`Band::cheapest`]'s rule.
    fn walk(
        &self,
        ranked: impl Iterator<Item = (f64, usize)>,
        valid: &impl Fn(Point) -> bool,
        cost: &TravelSum,
    ) -> Option<(f64, Point)> {
        let mut best: Option<(f64, Point)> = None;
        let mut seen = 0;
        for (shallow, i) in ranked {
            let (edge, t) = self.positions[i];
            // Past the cheapest found, a position is dearer at every depth but near a corner.
            if seen == EDGE_POSITIONS || best.is_some_and(|b| shallow >= b.0) {
                break;
            }
            let Some(q) = (0..self.depths)
                .map(|j| self.pose(edge, t, j))
                .find(|&q| valid(q))
            else {
                continue;
            };
            seen += 1;
            let c = cost.at(q);
            if best.is_none_or(|b| c < b.0) {
                best = Some((c, q));
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// For a mobile robot the band's answer is the cheapest valid pose of the band: with
    /// the anchors mid-edge (no corner in play) and objects over the cheapest stretch, it
    /// costs what the cheapest valid pose of a fine scan of the whole band costs, and it is
    /// valid. Without room anywhere it is `None`.
    #[test]
    fn the_band_gives_its_cheapest_valid_pose() {
        use crate::RobotModel;
        use crate::cost::CostModel;
        use crate::scene::Table;
        let table = Table {
            width: 1000.0,
            height: 1000.0,
        };
        let scene = Scene::new(table, 40.0);
        let cm = CostModel::for_robot(RobotModel::Mobile, table, 1.0);
        // Travel from the bottom edge's middle and to the right edge's middle.
        let sum = cm.travel_sum(&[Point::new(500.0, 300.0), Point::new(700.0, 500.0)]);
        let cost = |q: Point| sum.at(q);
        for blocked in 0..6 {
            // Objects along the bottom edge from x = 500 on, `blocked` of them.
            let objects: Vec<Point> = (0..blocked)
                .map(|i| Point::new(500.0 + 85.0 * i as f64, 80.0))
                .collect();
            let valid =
                |q: Point| scene.within_margin(q) && scene.clear_among(q, objects.iter().copied());
            let (c, q) = Band::new(&scene).cheapest(&valid, &sum).expect("room");
            assert!(valid(q) && (cost(q) - c).abs() < 1e-9);
            let lo = scene.radius + scene.margin();
            let mut scan = f64::INFINITY;
            for i in 0..=400 {
                for j in 0..=20 {
                    let t = lo + i as f64 * (1000.0 - 2.0 * lo) / 400.0;
                    let d = lo + j as f64 * (160.0 - lo) / 20.0;
                    for q in [Point::new(t, d), Point::new(1000.0 - d, t)] {
                        if valid(q) {
                            scan = scan.min(cost(q));
                        }
                    }
                }
            }
            // The band's grid is R / 3 apart, the scan's finer: within a grid step's walk.
            assert!(
                c <= scan + scene.radius / 3.0 + 1e-9,
                "{blocked}: {c} > {scan}"
            );
        }
        assert!(Band::new(&scene).cheapest(&|_| false, &sum).is_none());
    }

    /// The batch costing and the partial ranking give what costing every position by its
    /// own `TravelSum::at` and a stable sort of them all give: over three tables, both
    /// robots and many anchor sets and obstacles, the very pose and cost (to the bit).
    #[test]
    fn the_band_answers_as_sorting_every_position_does() {
        use crate::RobotModel;
        use crate::cost::CostModel;
        use crate::scene::Table;
        // The reference: each position costed alone and a stable sort, then the same walk.
        fn sorted(
            band: &Band,
            valid: &impl Fn(Point) -> bool,
            cost: &TravelSum,
        ) -> Option<(f64, Point)> {
            let mut ranked: Vec<(f64, usize)> = band
                .positions
                .iter()
                .enumerate()
                .map(|(i, &(edge, t))| (cost.at(band.pose(edge, t, 0)), i))
                .collect();
            ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
            band.walk(ranked.into_iter(), valid, cost)
        }
        let mut rng = Rng::seed_from_u64(11);
        let (mut answered, mut deep) = (0, 0);
        for (w, h, r) in [
            (1000.0, 1000.0, 112.8),
            (1200.0, 800.0, 40.0),
            (600.0, 900.0, 75.0),
        ] {
            let table = Table {
                width: w,
                height: h,
            };
            let scene = Scene::new(table, r);
            let band = Band::new(&scene);
            for robot in [RobotModel::Mobile, RobotModel::Stationary] {
                let cm = CostModel::for_robot(robot, table, 1.0);
                for round in 0..400 {
                    let anchors: Vec<Point> = (0..1 + rng.below(4))
                        .map(|_| scene.sample(&mut rng))
                        .collect();
                    // Some rounds crowd the band, so the walk passes the first ranked.
                    let crowd = if round % 4 == 0 { 60 } else { 12 };
                    let objects: Vec<Point> = (0..rng.below(crowd))
                        .map(|_| scene.sample(&mut rng))
                        .collect();
                    let valid = |q: Point| {
                        scene.within_margin(q) && scene.clear_among(q, objects.iter().copied())
                    };
                    let sum = cm.travel_sum(&anchors);
                    let got = band.cheapest(&valid, &sum);
                    let want = sorted(&band, &valid, &sum);
                    assert_eq!(
                        got.map(|(c, q)| (c.to_bits(), q)),
                        want.map(|(c, q)| (c.to_bits(), q)),
                        "{robot} {w}x{h}: {anchors:?} {objects:?}"
                    );
                    answered += usize::from(got.is_some());
                    // Positions the walk had to look past the first ranked for.
                    let costs = band.shallow_costs(&sum);
                    let mut c = costs.clone();
                    c.sort_by(f64::total_cmp);
                    deep += usize::from(
                        got.is_some_and(|(bc, _)| c.len() > RANKED_FIRST && bc > c[RANKED_FIRST]),
                    );
                }
            }
        }
        assert!(answered > 1500, "{answered}");
        assert!(deep > 10, "{deep} answers past the first ranked positions");
    }

    /// Poses are valid, distinct and cheapest first, and the draws are the generator's: the
    /// same seed gives the same poses.
    #[test]
    fn poses_are_valid_distinct_cheapest_first_and_seeded() {
        let anchors = [Point::new(0.0, 0.0), Point::new(100.0, 0.0)];
        let valid = |q: Point| q.y >= 10.0;
        let cost = |q: Point| q.dist(anchors[0]) + q.dist(anchors[1]);
        let distinct = |a: Point, b: Point| a.dist(b) >= 5.0;
        let d = Draw {
            anchors: &anchors,
            spread: 50.0,
            step: 20.0,
            draws: 32,
            keep: 4,
        };
        let run = |seed| near(d, &valid, &cost, &distinct, &mut Rng::seed_from_u64(seed));
        let got = run(3);
        assert!(!got.is_empty() && got.len() <= 4);
        for (i, &(c, q)) in got.iter().enumerate() {
            assert!(valid(q));
            assert!((cost(q) - c).abs() < 1e-9);
            assert!(got[..i].iter().all(|&(pc, p)| pc <= c && distinct(p, q)));
            // Never below the segment's length, the least any pose can cost.
            assert!(c >= 100.0 - 1e-9);
        }
        assert_eq!(got, run(3));
        assert!(
            near(
                Draw { keep: 0, ..d },
                &valid,
                &cost,
                &distinct,
                &mut Rng::seed_from_u64(3)
            )
            .is_empty()
        );
    }
}
