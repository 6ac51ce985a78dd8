//! Perception that flickers: a filter between the robot's raw observations and the machine.
//!
//! A detector misses an object now and then and now and then reports one that is not there.
//! Taking each observation at its word would turn a single missed detection into "the object
//! was moved" (a replan, and the plan's belief thrown away) and a single false detection into
//! an obstacle the planner routes around. So the filter keeps a track per object:
//!
//! * an object it knows (named in the task, or confirmed earlier) that is missing from an
//!   observation is kept at its last seen position until it has been missing from
//!   `perception.missing_in_a_row` observations in a row; then it is taken as gone. Seen
//!   anywhere, it is where it is seen: a far-away sighting is a move, not a flicker;
//! * an object it does not know is ignored until it has been seen in
//!   `perception.confirm_after` observations in a row; then it is known, and the planner
//!   treats it as an obstacle (a non-task object keeps its pose as goal, `World::problem`);
//! * a known object the bridge says was out of its camera's view or hidden behind something
//!   (`Observation::unseen`, from a bridge that models its camera) is neither seen nor
//!   missed: it keeps its position and its run of misses, and is looked for. Only a miss
//!   where the object's place was in view and unobstructed (`not_there`), or any miss from a
//!   bridge that does not say, counts towards gone;
//! * the object in the gripper has no track (it is not on the table); the executor tells
//!   the filter where it put an object down ([`Tracker::placed`]), so a missed detection
//!   right after a place is held at the place, not at the pick.
//!
//! The filter is pure and deterministic: the same observations give the same output. The
//! machine turns its [`Note`]s into events and decides when to look again.

use protocol::Xy;
use protocol::robot::{Observation, ObservedObject, UnseenWhy};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// `[perception]` in the config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// A known object missing from this many observations in a row is taken as gone;
    /// before that it is kept at its last seen position. 1 = believe every observation.
    pub missing_in_a_row: u32,
    /// An object the task does not name is taken as real (an obstacle) once seen in this
    /// many observations in a row; before that it is ignored. 1 = believe every
    /// observation.
    pub confirm_after: u32,
    /// A placement is judged by the mean of up to this many sightings from the stand it was
    /// made from (more are taken only while the mean is off).
    pub placement_looks: u32,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        // One flicker is absorbed, two in a row are believed: a real change costs at most one
        // extra look, a one-off false or missed detection costs nothing.
        Self {
            missing_in_a_row: 3,
            confirm_after: 2,
            placement_looks: 3,
        }
    }
}

/// What the filter did with one observation, object by object.
#[derive(Clone, Debug, PartialEq)]
pub enum Note {
    /// A known object not seen: kept at its last position (`in_a_row` misses so far).
    HeldOver { name: String, in_a_row: u32 },
    /// A known object missing `in_a_row` times: dropped, taken as gone.
    Gone { name: String, in_a_row: u32 },
    /// A known object the bridge could not see (out of view, or hidden): kept at its last
    /// position, its misses not counted.
    Unseen { name: String, why: UnseenWhy },
    /// A known object not seen, believed where another object is seen now: dropped.
    Displaced { name: String, by: String },
    /// An unknown object seen `seen` times in a row: ignored for now.
    Ignored { name: String, seen: u32 },
    /// An unknown object seen often enough: known from now on.
    Confirmed { name: String },
}

/// The distance between two points on the table (m).
pub fn dist(a: Xy, b: Xy) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// One object's track.
#[derive(Clone, Debug)]
struct Track {
    position: Xy,
    missed: u32,
}

/// The filter's memory across the observations of one task.
#[derive(Clone, Debug, Default)]
pub struct Tracker {
    cfg: PerceptionConfig,
    /// Names the task gives goals: known from the first sighting.
    expected: BTreeSet<String>,
    known: BTreeMap<String, Track>,
    /// Unknown objects seen in the last observation: their position and run of sightings.
    candidates: BTreeMap<String, (Xy, u32)>,
    /// Two objects' centres closer than this overlap (2R): a belief of one where another is
    /// seen now is wrong. 0 = not checked.
    footprint: f64,
}

/// A filtered observation and what the filter did.
#[derive(Clone, Debug)]
pub struct Filtered {
    pub obs: Observation,
    pub notes: Vec<Note>,
}

impl Filtered {
    /// An unknown object is waiting for confirmation: looking again decides it.
    pub fn pending(&self) -> bool {
        self.notes.iter().any(|n| matches!(n, Note::Ignored { .. }))
    }

    /// `name` is in the output only because it was seen before (not in this observation).
    pub fn held_over(&self, name: &str) -> bool {
        self.notes.iter().any(|n| {
            matches!(n, Note::HeldOver { name: m, .. } | Note::Unseen { name: m, .. }
                if m == name)
        })
    }

    /// The objects in the output only because they were seen before.
    pub fn held_over_names(&self) -> Vec<String> {
        self.notes
            .iter()
            .filter_map(|n| match n {
                Note::HeldOver { name, .. } | Note::Unseen { name, .. } => Some(name.clone()),
                _ => None,
            })
            .collect()
    }
}

impl Tracker {
    /// A fresh filter for a task naming `expected` objects.
    pub fn new(cfg: PerceptionConfig, expected: impl IntoIterator<Item = String>) -> Self {
        Self {
            cfg,
            expected: expected.into_iter().collect(),
            known: BTreeMap::new(),
            candidates: BTreeMap::new(),
            footprint: 0.0,
        }
    }

    /// Objects are disks of this radius (m): an object believed where another is seen now
    /// (their centres closer than twice it, less `slack` for perception noise) is not
    /// there; it is dropped from the belief (`Note::Displaced`).
    pub fn with_radius(mut self, radius: f64, slack: f64) -> Self {
        self.footprint = (2.0 * radius - slack).max(0.0);
        self
    }

    /// Where the filter believes each known object is (sorted by name): what a look is
    /// asked to account for.
    pub fn believed(&self) -> Vec<ObservedObject> {
        self.known
            .iter()
            .map(|(name, t)| ObservedObject {
                name: name.clone(),
                position: t.position,
            })
            .collect()
    }

    /// The objects the task names that the filter has no position for (never seen, or
    /// taken as gone), sorted: what a search looks for.
    pub fn unlocated(&self) -> Vec<String> {
        self.expected
            .iter()
            .filter(|n| !self.known.contains_key(*n))
            .cloned()
            .collect()
    }

    /// The executor put `name` down at `at`: that is its position until seen otherwise.
    pub fn placed(&mut self, name: &str, at: Xy) {
        self.known.insert(
            name.to_string(),
            Track {
                position: at,
                missed: 0,
            },
        );
        self.candidates.remove(name);
    }

    /// Filters one raw observation. Objects come out sorted by name.
    pub fn update(&mut self, raw: &Observation) -> Filtered {
        let mut notes = Vec::new();
        let held = raw.holding.as_deref();
        if let Some(h) = held {
            self.known.remove(h);
            self.candidates.remove(h);
        }
        let seen: BTreeMap<&str, Xy> = raw
            .objects
            .iter()
            .filter(|o| Some(o.name.as_str()) != held)
            .map(|o| (o.name.as_str(), o.position))
            .collect();
        let mut out: BTreeMap<String, Xy> = BTreeMap::new();
        let mut candidates = BTreeMap::new();
        for (&name, &p) in &seen {
            let known = self.expected.contains(name) || self.known.contains_key(name);
            let run = self.candidates.get(name).map_or(0, |c| c.1) + 1;
            if !known && run < self.cfg.confirm_after.max(1) {
                candidates.insert(name.to_string(), (p, run));
                notes.push(Note::Ignored {
                    name: name.to_string(),
                    seen: run,
                });
                continue;
            }
            if !known {
                notes.push(Note::Confirmed {
                    name: name.to_string(),
                });
            }
            self.known.insert(
                name.to_string(),
                Track {
                    position: p,
                    missed: 0,
                },
            );
            out.insert(name.to_string(), p);
        }
        // A candidate not seen this time starts again from nothing: "in a row".
        self.candidates = candidates;
        let limit = self.cfg.missing_in_a_row.max(1);
        let unseen: BTreeMap<&str, UnseenWhy> = raw
            .unseen
            .iter()
            .flatten()
            .map(|u| (u.name.as_str(), u.why))
            .collect();
        let mut gone = Vec::new();
        for (name, t) in &mut self.known {
            if seen.contains_key(name.as_str()) {
                continue;
            }
            // Another object seen where this one is believed: two disks cannot overlap, so
            // the belief is wrong (a detector that names by tracking renamed it, or it was
            // moved away and something put in its place).
            if let Some((&by, _)) = seen
                .iter()
                .find(|(_, p)| dist(**p, t.position) < self.footprint)
            {
                gone.push(name.clone());
                notes.push(Note::Displaced {
                    name: name.clone(),
                    by: by.to_string(),
                });
                continue;
            }
            if let Some(&why @ (UnseenWhy::OutOfView | UnseenWhy::Hidden)) =
                unseen.get(name.as_str())
            {
                out.insert(name.clone(), t.position);
                notes.push(Note::Unseen {
                    name: name.clone(),
                    why,
                });
                continue;
            }
            t.missed += 1;
            if t.missed >= limit {
                gone.push(name.clone());
                notes.push(Note::Gone {
                    name: name.clone(),
                    in_a_row: t.missed,
                });
            } else {
                out.insert(name.clone(), t.position);
                notes.push(Note::HeldOver {
                    name: name.clone(),
                    in_a_row: t.missed,
                });
            }
        }
        for n in gone {
            self.known.remove(&n);
        }
        let mut obs = raw.clone();
        obs.objects = out
            .into_iter()
            .map(|(name, position)| ObservedObject { name, position })
            .collect();
        Filtered { obs, notes }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::Pose2;

    fn obs(objects: &[(&str, Xy)], holding: Option<&str>) -> Observation {
        Observation {
            v: protocol::VERSION,
            request_id: String::new(),
            seq: 0,
            header: protocol::Header::map(),
            robot: Pose2::new(0.0, 0.0, 0.0),
            objects: objects
                .iter()
                .map(|(n, p)| ObservedObject {
                    name: n.to_string(),
                    position: *p,
                })
                .collect(),
            holding: holding.map(String::from),
            unseen: None,
        }
    }

    fn names(f: &Filtered) -> Vec<&str> {
        f.obs.objects.iter().map(|o| o.name.as_str()).collect()
    }

    fn tracker() -> Tracker {
        Tracker::new(PerceptionConfig::default(), ["a".into(), "b".into()])
    }

    #[test]
    fn a_missed_object_is_held_at_its_last_position_until_missing_in_a_row() {
        let mut t = tracker();
        t.update(&obs(&[("a", [0.1, 0.1]), ("b", [0.5, 0.5])], None));
        let f = t.update(&obs(&[("a", [0.1, 0.1])], None));
        assert_eq!(names(&f), ["a", "b"]);
        assert_eq!(f.obs.objects[1].position, [0.5, 0.5]);
        assert!(f.held_over("b") && !f.held_over("a"));
        let f = t.update(&obs(&[("a", [0.1, 0.1])], None));
        assert_eq!(names(&f), ["a", "b"], "2 misses of 3: still held");
        let f = t.update(&obs(&[("a", [0.1, 0.1])], None));
        assert_eq!(names(&f), ["a"], "3 in a row: gone");
        assert!(f.notes.contains(&Note::Gone {
            name: "b".into(),
            in_a_row: 3
        }));
    }

    fn said(o: Observation, unseen: &[(&str, UnseenWhy)]) -> Observation {
        Observation {
            unseen: Some(
                unseen
                    .iter()
                    .map(|(n, why)| protocol::robot::Unseen {
                        name: n.to_string(),
                        why: *why,
                    })
                    .collect(),
            ),
            ..o
        }
    }

    #[test]
    fn out_of_view_or_hidden_is_no_miss_and_not_there_is_one() {
        let mut t = tracker();
        t.update(&obs(&[("a", [0.1, 0.1]), ("b", [0.5, 0.5])], None));
        for why in [UnseenWhy::OutOfView, UnseenWhy::Hidden].repeat(3) {
            let f = t.update(&said(obs(&[("a", [0.1, 0.1])], None), &[("b", why)]));
            assert_eq!(names(&f), ["a", "b"], "{why:?}: kept");
            assert_eq!(f.obs.objects[1].position, [0.5, 0.5]);
            assert!(f.held_over("b"));
            assert_eq!(
                f.notes,
                [Note::Unseen {
                    name: "b".into(),
                    why
                }]
            );
        }
        // Six looks without it in view counted nothing: three where it should have been
        // seen make it gone.
        for k in 1..=3 {
            let f = t.update(&said(
                obs(&[("a", [0.1, 0.1])], None),
                &[("b", UnseenWhy::NotThere)],
            ));
            assert_eq!(names(&f).len(), if k < 3 { 2 } else { 1 }, "miss {k}");
        }
        assert_eq!(t.unlocated(), ["b"], "a task object gone is looked for");
        assert_eq!(t.believed().len(), 1);
    }

    #[test]
    fn a_task_object_never_seen_is_unlocated_and_a_seen_one_believed_where_seen() {
        let mut t = tracker();
        assert_eq!(t.unlocated(), ["a", "b"]);
        t.update(&obs(&[("a", [0.1, 0.1])], None));
        assert_eq!(t.unlocated(), ["b"]);
        assert_eq!(
            t.believed(),
            [ObservedObject {
                name: "a".into(),
                position: [0.1, 0.1]
            }]
        );
    }

    #[test]
    fn a_sighting_resets_the_run_of_misses_and_moves_the_object() {
        let mut t = tracker();
        t.update(&obs(&[("a", [0.1, 0.1]), ("b", [0.5, 0.5])], None));
        t.update(&obs(&[("a", [0.1, 0.1])], None));
        t.update(&obs(&[("a", [0.1, 0.1])], None));
        let f = t.update(&obs(&[("a", [0.1, 0.1]), ("b", [0.9, 0.2])], None));
        assert_eq!(
            f.obs.objects[1].position,
            [0.9, 0.2],
            "seen elsewhere: moved"
        );
        t.update(&obs(&[("a", [0.1, 0.1])], None));
        let f = t.update(&obs(&[("a", [0.1, 0.1])], None));
        assert_eq!(names(&f), ["a", "b"], "the run started again");
        assert_eq!(f.obs.objects[1].position, [0.9, 0.2]);
    }

    #[test]
    fn an_unknown_object_is_ignored_until_seen_in_a_row() {
        let mut t = tracker();
        let f = t.update(&obs(&[("a", [0.1, 0.1]), ("ghost", [0.3, 0.3])], None));
        assert_eq!(names(&f), ["a"]);
        assert!(f.pending());
        // Not seen in the next: the run restarts.
        let f = t.update(&obs(&[("a", [0.1, 0.1])], None));
        assert!(!f.pending());
        let f = t.update(&obs(&[("ghost", [0.3, 0.3])], None));
        assert!(f.pending(), "seen once in a row again");
        let f = t.update(&obs(&[("ghost", [0.3, 0.3])], None));
        assert_eq!(names(&f), ["a", "ghost"], "confirmed; a held over");
        assert!(f.notes.contains(&Note::Confirmed {
            name: "ghost".into()
        }));
        // Known now: a single miss is held over like any known object.
        let f = t.update(&obs(&[("a", [0.1, 0.1])], None));
        assert!(f.held_over("ghost"));
    }

    #[test]
    fn task_objects_are_known_from_the_first_sighting() {
        let mut t = tracker();
        let f = t.update(&obs(&[("b", [0.2, 0.2])], None));
        assert_eq!(names(&f), ["b"]);
        assert!(
            f.notes.is_empty(),
            "never-seen task objects are not invented"
        );
    }

    #[test]
    fn the_held_object_has_no_track_and_a_place_sets_one() {
        let mut t = tracker();
        t.update(&obs(&[("a", [0.1, 0.1]), ("b", [0.5, 0.5])], None));
        let f = t.update(&obs(&[("b", [0.5, 0.5])], Some("a")));
        assert_eq!(names(&f), ["b"], "a is in the gripper, not held over");
        t.placed("a", [0.7, 0.7]);
        let f = t.update(&obs(&[("b", [0.5, 0.5])], None));
        assert_eq!(f.obs.objects[0].position, [0.7, 0.7]);
        assert!(f.held_over("a"));
    }

    /// A detector that names by tracking can rename an object: `x`, believed at a place
    /// where `a` is seen now, is not there (two disks cannot overlap); far from it, `x` is
    /// only held over.
    #[test]
    fn a_belief_where_another_object_is_seen_is_dropped() {
        let mut t = tracker().with_radius(0.04, 0.01);
        let confirm = |t: &mut Tracker| {
            for _ in 0..2 {
                t.update(&obs(&[("b", [0.5, 0.5]), ("x", [0.1, 0.1])], None));
            }
        };
        confirm(&mut t);
        let f = t.update(&obs(&[("a", [0.105, 0.1]), ("b", [0.5, 0.5])], None));
        assert_eq!(names(&f), ["a", "b"]);
        assert!(
            f.notes
                .iter()
                .any(|n| matches!(n, Note::Displaced { name, by } if name == "x" && by == "a"))
        );
        assert!(t.believed().iter().all(|o| o.name != "x"));
        let mut t = tracker().with_radius(0.04, 0.01);
        confirm(&mut t);
        let f = t.update(&obs(&[("a", [0.3, 0.1]), ("b", [0.5, 0.5])], None));
        assert_eq!(names(&f), ["a", "b", "x"]);
    }

    #[test]
    fn one_in_a_row_believes_every_observation() {
        let cfg = PerceptionConfig {
            missing_in_a_row: 1,
            confirm_after: 1,
            ..PerceptionConfig::default()
        };
        let mut t = Tracker::new(cfg, ["a".into()]);
        t.update(&obs(&[("a", [0.1, 0.1])], None));
        let f = t.update(&obs(&[("x", [0.4, 0.4])], None));
        assert_eq!(names(&f), ["x"]);
    }
}
