//! Lazy buffer allocation: buffer poses are chosen only once the step order is fixed.
//!
//! A buffer must stay clear of everything that occupies the table while it is occupied:
//! objects resting where they were when it was created, targets reached while it is alive,
//! and other buffers alive at the same time. The steps are walked in order and each buffer
//! collects those obstacles as they appear. A new buffer is sampled against the table as it
//! is; when a later target lands on a live buffer, the buffer is moved, retroactively, to a
//! pose that is clear of everything it has collected so far (its pose is only fixed once the
//! object leaves it). When a buffer cannot be served, other live buffers are moved to make
//! room, up to `rounds` times; if that fails the attempt is cut before this step, and the
//! prefix is a valid partial plan whose reached arrangement the search can start from.

use super::rbm::Step;
use super::{Attempt, TrlbConfig};
use crate::budget::{Budget, StopReason};
use crate::cost::CostModel;
use crate::geometry::Point;
use crate::plan::Action;
use crate::rng::Rng;
use crate::scene::Scene;

struct Buffer {
    from_step: usize,
    /// Step at which the object leaves (`usize::MAX` while it is still there).
    until_step: usize,
    /// Fixed poses collected during the lifetime so far (other buffers excluded).
    fixed: Vec<Point>,
    /// `None` while a new buffer is being served for the first time: it constrains no other
    /// buffer yet, so the repairs may move others to make room for it.
    pose: Option<Point>,
    /// Where its object was picked from and where it goes when it leaves: the ends of the
    /// travel the buffer adds (travel-aware serving).
    pick: Point,
    goal: Point,
}

struct Alloc<'a> {
    scene: &'a Scene,
    cfg: &'a TrlbConfig,
    buffers: Vec<Buffer>,
    /// Travel-aware serving (a STRAP goal attempt's): of the round's samples, half drawn
    /// near the buffer's pick, its goal and their midpoint, the valid one adding the least
    /// travel (`tc(pick, b) + tc(b, goal)`) is taken, not the first valid one. `None`: TRLB's
    /// first fit, its plans unchanged.
    travel: Option<&'a CostModel>,
}

impl Alloc<'_> {
    fn live(&self, b: usize) -> bool {
        self.buffers[b].until_step == usize::MAX
    }

    /// What buffer `b` must stay clear of: its fixed poses and the poses of every other
    /// buffer whose lifetime overlaps `b`'s (one that is being served has none yet).
    fn obstacles(&self, b: usize) -> impl Iterator<Item = Point> + '_ {
        let me = &self.buffers[b];
        me.fixed.iter().copied().chain(
            self.buffers
                .iter()
                .enumerate()
                .filter(move |&(o, other)| o != b && other.until_step > me.from_step)
                .filter_map(|(_, other)| other.pose),
        )
    }

    /// Is `p` a valid pose for buffer `b`: clear of its [`Alloc::obstacles`]?
    fn valid_for(&self, b: usize, p: Point) -> bool {
        self.scene.clear_among(p, self.obstacles(b))
    }

    /// Tries to give buffer `b` a valid pose (keeping the current one if it is valid).
    fn serve(&mut self, b: usize, rng: &mut Rng) -> bool {
        if self.buffers[b].pose.is_some_and(|p| self.valid_for(b, p)) {
            return true;
        }
        if let Some(cm) = self.travel {
            return self.serve_by_travel(b, cm, rng);
        }
        for _ in 0..self.cfg.samples_per_round {
            let p = self.scene.sample(rng);
            if self.valid_for(b, p) {
                self.buffers[b].pose = Some(p);
                return true;
            }
        }
        false
    }

    /// [`Alloc::serve`] by travel: the round's samples (even ones uniform, odd ones within
    /// `4R` of the pick, the goal or their midpoint), the valid one adding the least travel.
    fn serve_by_travel(&mut self, b: usize, cm: &CostModel, rng: &mut Rng) -> bool {
        let (pick, goal) = (self.buffers[b].pick, self.buffers[b].goal);
        let mid = Point::new(0.5 * (pick.x + goal.x), 0.5 * (pick.y + goal.y));
        let spread = 4.0 * self.scene.radius;
        let mut best: Option<(f64, Point)> = None;
        for s in 0..self.cfg.samples_per_round {
            let p = if s % 2 == 0 {
                self.scene.sample(rng)
            } else {
                let a = [pick, goal, mid][rng.below(3)];
                Point::new(
                    a.x + rng.range(-spread, spread),
                    a.y + rng.range(-spread, spread),
                )
            };
            if !self.scene.within_margin(p) || !self.valid_for(b, p) {
                continue;
            }
            let c = cm.tc(pick, p) + cm.tc(p, goal);
            if best.is_none_or(|(bc, _)| c < bc) {
                best = Some((c, p));
            }
        }
        match best {
            Some((_, p)) => {
                self.buffers[b].pose = Some(p);
                true
            }
            None => false,
        }
    }

    /// Stratified fallback for dense tables: every point of [`Scene::lattice`] with a
    /// random offset is tried, and one valid point is taken at random.
    fn scan(&mut self, b: usize, rng: &mut Rng) -> bool {
        let h = self.scene.radius / 3.0;
        let (ox, oy) = (rng.range(0.0, h), rng.range(0.0, h));
        // The lattice's points `valid_for(b, _)` accepts, in its order.
        let obstacles: Vec<Point> = self.obstacles(b).collect();
        let found = self.scene.clear_lattice(ox, oy, &obstacles);
        if found.is_empty() {
            return false;
        }
        self.buffers[b].pose = Some(found[rng.below(found.len())]);
        true
    }

    /// Serves buffer `b`: uniform samples, then the lattice scan, then up to `rounds`
    /// rounds that each move one other live buffer (chosen at random) to make room.
    fn serve_with_repairs(&mut self, b: usize, rng: &mut Rng) -> bool {
        if self.serve(b, rng) || self.scan(b, rng) {
            return true;
        }
        for _ in 0..self.cfg.rounds {
            if self.serve(b, rng) {
                return true;
            }
            let others: Vec<usize> = (0..self.buffers.len())
                .filter(|&o| o != b && self.live(o))
                .collect();
            if others.is_empty() {
                continue;
            }
            let v = others[rng.below(others.len())];
            let keep = self.buffers[v].pose;
            for _ in 0..self.cfg.samples_per_round {
                let p = self.scene.sample(rng);
                if keep.is_none_or(|k| p.dist2(k) > 0.0) && self.valid_for(v, p) {
                    self.buffers[v].pose = Some(p);
                    break;
                }
            }
        }
        false
    }
}

/// Allocates buffer poses for `steps` (from `from` towards `target`) and returns the valid
/// prefix of actions, complete when every step was served; with `travel`, each buffer is
/// served by the travel it adds (`Alloc::travel`).
#[allow(clippy::too_many_arguments)]
pub fn allocate(
    scene: &Scene,
    from: &[Point],
    target: &[Point],
    steps: &[Step],
    cfg: &TrlbConfig,
    rng: &mut Rng,
    budget: &Budget,
    travel: Option<&CostModel>,
) -> Result<Attempt, StopReason> {
    let n = from.len();
    let mut pos = from.to_vec();
    // Buffer index of each object while it sits in one.
    let mut in_buffer: Vec<Option<usize>> = vec![None; n];
    let mut buffer_of_step = vec![usize::MAX; steps.len()];
    let mut al = Alloc {
        scene,
        cfg,
        buffers: Vec::new(),
        travel,
    };
    let mut cut = steps.len();
    for (i, s) in steps.iter().enumerate() {
        if i % 16 == 0
            && let Some(r) = budget.interrupted()
        {
            return Err(r);
        }
        let o = s.object;
        if s.to_goal {
            if let Some(b) = in_buffer[o].take() {
                al.buffers[b].until_step = i;
            }
            let g = target[o];
            let mut hit = Vec::new();
            for b in 0..al.buffers.len() {
                if al.live(b) {
                    al.buffers[b].fixed.push(g);
                    if al.buffers[b].pose.is_none_or(|p| !scene.well_clear(p, g)) {
                        hit.push(b);
                    }
                }
            }
            rng.shuffle(&mut hit);
            if !hit.into_iter().all(|b| al.serve_with_repairs(b, rng)) {
                cut = i;
                break;
            }
            pos[o] = g;
        } else {
            let fixed: Vec<Point> = (0..n)
                .filter(|&j| j != o && in_buffer[j].is_none())
                .map(|j| pos[j])
                .collect();
            let b = al.buffers.len();
            al.buffers.push(Buffer {
                from_step: i,
                until_step: usize::MAX,
                fixed,
                pose: None,
                pick: pos[o],
                goal: target[o],
            });
            if !al.serve_with_repairs(b, rng) {
                al.buffers.pop();
                cut = i;
                break;
            }
            in_buffer[o] = Some(b);
            buffer_of_step[i] = b;
        }
    }
    // Emit actions with the final buffer poses (repairs may have moved earlier ones; every
    // buffer of the prefix was served, so has one).
    let mut cur = from.to_vec();
    let mut actions = Vec::with_capacity(cut);
    for (i, s) in steps[..cut].iter().enumerate() {
        let place = if s.to_goal {
            target[s.object]
        } else {
            match al.buffers[buffer_of_step[i]].pose {
                Some(p) => p,
                None => break,
            }
        };
        actions.push(Action::new(s.object, cur[s.object], place));
        cur[s.object] = place;
    }
    Ok(Attempt {
        complete: actions.len() == steps.len(),
        actions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Table;

    /// A new buffer that fits only once another live buffer moves: a strip of table one
    /// disk deep, the old buffer in the middle, the new one kept out of both ends by poses
    /// it must clear. Before the fix the new buffer's unset pose (NaN) made every move of
    /// the old one invalid, so no repair could ever succeed.
    #[test]
    fn a_repair_moves_another_buffer_to_make_room_for_a_new_one() {
        let scene = Scene::new(
            Table {
                width: 6.2,
                height: 2.01,
            },
            1.0,
        );
        let cfg = TrlbConfig::default();
        let mut al = Alloc {
            scene: &scene,
            cfg: &cfg,
            buffers: vec![
                Buffer {
                    from_step: 0,
                    until_step: usize::MAX,
                    fixed: vec![],
                    pose: Some(Point::new(3.1, 1.005)),
                    pick: Point::new(3.1, 1.005),
                    goal: Point::new(3.1, 1.005),
                },
                Buffer {
                    from_step: 1,
                    until_step: usize::MAX,
                    fixed: vec![Point::new(0.0, 1.005), Point::new(6.2, 1.005)],
                    pose: None,
                    pick: Point::new(1.0, 1.005),
                    goal: Point::new(5.0, 1.005),
                },
            ],
            travel: None,
        };
        for seed in 0..20 {
            let mut rng = Rng::seed_from_u64(seed);
            let (old, new) = (al.buffers[0].pose, al.buffers[1].pose);
            assert!(
                al.serve_with_repairs(1, &mut rng),
                "seed {seed}: not served"
            );
            let (a, b) = (al.buffers[0].pose.unwrap(), al.buffers[1].pose.unwrap());
            assert!(scene.well_clear(a, b), "seed {seed}: {a:?} {b:?}");
            assert!(al.valid_for(1, b) && al.valid_for(0, a));
            al.buffers[0].pose = old;
            al.buffers[1].pose = new;
        }
    }
}
