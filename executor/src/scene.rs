//! What a viewer draws of a task (#35): the wire lines its recording sees
//! ([`crate::recording`]), folded into Foxglove's well-known scene and transform messages,
//! so that Foxglove's 3D panel shows the run without a layout of ours.
//!
//! Topics, all in the `map` frame:
//! * `/scene/table`: the table top (a cube), once when the file opens.
//! * `/scene/goals`: each goal of the submitted task as a flat disk with the object's name.
//! * `/scene/observed`: the objects of each look, named, where the robot saw them.
//! * `/scene/believed`: where the executor believes them as each action starts (the
//!   status's `believed`), fainter; deleted when a round ends.
//! * `/scene/plan`: the plan still to run (the status's `plan`): a line through each
//!   action's pick and place, the remaining cost as text and in the entity's metadata.
//! * `/tf`: `map -> base_link` from each look and from the bridge's feedback, `map ->
//!   arm_target` (at the top of an object) from each pick and place goal.
//!
//! The messages are ours, written to Foxglove's field names and layouts (`foxglove.
//! SceneUpdate`, `foxglove.FrameTransforms`); their JSON Schemas are derived from these
//! types, so a schema cannot drift from what is written. Primitive kinds this stack never
//! draws (arrows, spheres, triangles, models) are written as empty lists, as Foxglove's
//! own JSON encoder writes them.

use crate::wirelog::{Dir, Entry};
use protocol::operator::{ObjectAt, OperatorCommand, PlanAhead, Status};
use protocol::robot::{ActionGoal, Command, Observation};
use robot_description::TableGeometry;
use schemars::JsonSchema;
use serde::Serialize;

/// A point in time (or a duration: an entity's lifetime), as Foxglove's `time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, JsonSchema)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    /// Wall-clock seconds since the Unix epoch.
    pub fn from_seconds(s: f64) -> Self {
        let s = s.max(0.0);
        let sec = s.floor();
        Self {
            sec: sec.min(f64::from(u32::MAX)) as u32,
            nsec: (((s - sec) * 1e9).round() as u32).min(999_999_999),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, JsonSchema)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, JsonSchema)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Quaternion {
    /// A turn of `yaw` about z.
    pub fn yaw(yaw: f64) -> Self {
        let (s, c) = (yaw / 2.0).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, JsonSchema)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl Pose {
    fn at(x: f64, y: f64, z: f64) -> Self {
        Self {
            position: Vector3 { x, y, z },
            orientation: Quaternion::yaw(0.0),
        }
    }
}

/// RGBA, each 0..1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, JsonSchema)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

const TABLE: Color = rgba(0.85, 0.78, 0.64, 1.0);
const OBSERVED: Color = rgba(0.29, 0.47, 0.76, 1.0);
const BELIEVED: Color = rgba(0.95, 0.6, 0.2, 0.45);
const GOAL: Color = rgba(0.2, 0.65, 0.45, 0.6);
const PLAN: Color = rgba(0.8, 0.2, 0.2, 1.0);
const LABEL: Color = rgba(0.1, 0.1, 0.1, 1.0);

#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct KeyValuePair {
    pub key: String,
    pub value: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct CubePrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct CylinderPrimitive {
    pub pose: Pose,
    /// Diameters in x and y, height in z.
    pub size: Vector3,
    pub bottom_scale: f64,
    pub top_scale: f64,
    pub color: Color,
}

/// Foxglove's line types: `LINE_STRIP` 0, `LINE_LOOP` 1, `LINE_LIST` 2.
pub const LINE_STRIP: u8 = 0;

#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct LinePrimitive {
    #[serde(rename = "type")]
    pub kind: u8,
    pub pose: Pose,
    pub thickness: f64,
    pub scale_invariant: bool,
    pub points: Vec<Vector3>,
    pub color: Color,
    pub colors: Vec<Color>,
    pub indices: Vec<u32>,
}

#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct TextPrimitive {
    pub pose: Pose,
    pub billboard: bool,
    pub font_size: f64,
    pub scale_invariant: bool,
    pub color: Color,
    pub text: String,
}

/// A kind of primitive never drawn here: always an empty list.
type Unused = Vec<serde_json::Value>;

#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct SceneEntity {
    pub timestamp: Time,
    pub frame_id: String,
    pub id: String,
    /// Zero: until replaced or deleted.
    pub lifetime: Time,
    pub frame_locked: bool,
    pub metadata: Vec<KeyValuePair>,
    pub arrows: Unused,
    pub cubes: Vec<CubePrimitive>,
    pub spheres: Unused,
    pub cylinders: Vec<CylinderPrimitive>,
    pub lines: Vec<LinePrimitive>,
    pub triangles: Unused,
    pub texts: Vec<TextPrimitive>,
    pub models: Unused,
}

impl SceneEntity {
    fn new(id: &str, at: Time) -> Self {
        Self {
            timestamp: at,
            frame_id: protocol::MAP_FRAME.into(),
            id: id.into(),
            lifetime: Time::default(),
            frame_locked: false,
            metadata: vec![],
            arrows: vec![],
            cubes: vec![],
            spheres: vec![],
            cylinders: vec![],
            lines: vec![],
            triangles: vec![],
            texts: vec![],
            models: vec![],
        }
    }
}

/// Deletion of the entity `id` (`type` 0: matching id).
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct SceneEntityDeletion {
    pub timestamp: Time,
    #[serde(rename = "type")]
    pub kind: u8,
    pub id: String,
}

/// Foxglove's `foxglove.SceneUpdate`.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct SceneUpdate {
    pub deletions: Vec<SceneEntityDeletion>,
    pub entities: Vec<SceneEntity>,
}

#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct FrameTransform {
    pub timestamp: Time,
    pub parent_frame_id: String,
    pub child_frame_id: String,
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// Foxglove's `foxglove.FrameTransforms`.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct FrameTransforms {
    pub transforms: Vec<FrameTransform>,
}

/// The JSON Schema of `T`, self-contained (no `$ref`), titled `title`.
pub fn schema<T: JsonSchema>(title: &str) -> String {
    let mut settings = schemars::generate::SchemaSettings::draft07();
    settings.inline_subschemas = true;
    let mut s = settings.into_generator().into_root_schema_for::<T>();
    s.insert("title".into(), title.into());
    s.remove("$schema");
    serde_json::Value::from(s).to_string()
}

/// One message for a topic: a scene update or transforms.
#[derive(Clone, Debug, PartialEq)]
pub enum Drawn {
    Scene(&'static str, SceneUpdate),
    Transforms(FrameTransforms),
}

/// Every scene topic, in the order the file declares them.
pub const SCENE_TOPICS: [&str; 5] = [
    "/scene/table",
    "/scene/goals",
    "/scene/observed",
    "/scene/believed",
    "/scene/plan",
];
/// The transforms' topic.
pub const TF_TOPIC: &str = "/tf";

/// What the scene is drawn with: the table and the objects' size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneConfig {
    pub table: TableGeometry,
    /// Objects' footprint radius and height above the table (m).
    pub radius: f64,
    pub height: f64,
}

/// The fold: remembers what it last drew of the plan and the belief, so a status that
/// repeats them draws nothing new.
#[derive(Debug)]
pub struct Scene {
    cfg: SceneConfig,
    plan: Option<PlanAhead>,
    believed: Option<Vec<ObjectAt>>,
}

impl Scene {
    pub fn new(cfg: SceneConfig) -> Self {
        Self {
            cfg,
            plan: None,
            believed: None,
        }
    }

    /// The table top, drawn once per file.
    pub fn table(&self, at: Time) -> Drawn {
        let t = &self.cfg.table;
        let [cx, cy] = t.to_world([t.width / 2.0, t.depth / 2.0]);
        let thick = 0.03;
        let mut e = SceneEntity::new("table", at);
        e.cubes.push(CubePrimitive {
            pose: Pose {
                position: Vector3 {
                    x: cx,
                    y: cy,
                    z: t.height - thick / 2.0,
                },
                orientation: Quaternion::yaw(t.corner.yaw),
            },
            size: Vector3 {
                x: t.width,
                y: t.depth,
                z: thick,
            },
            color: TABLE,
        });
        update("/scene/table", e)
    }

    /// What wire line `e` draws, if anything.
    pub fn draw(&mut self, e: &Entry) -> Vec<Drawn> {
        let at = Time::from_seconds(e.wall.unwrap_or(e.t));
        let tail = e.key.splitn(3, '/').nth(2).unwrap_or("");
        match (e.dir, tail) {
            (Dir::In, "executor/command") => parse::<OperatorCommand>(e)
                .and_then(|c| match c.command {
                    protocol::operator::OpCommand::Submit { task } => Some(task),
                    _ => None,
                })
                .map(|task| {
                    let goals: Vec<_> = task.goals.iter().map(|g| (&g.name, g.position)).collect();
                    vec![self.objects("/scene/goals", "goals", at, &goals, GOAL, 0.004)]
                })
                .unwrap_or_default(),
            (Dir::In, "robot/observe") => parse::<Observation>(e)
                .map(|o| {
                    let seen: Vec<_> = o.objects.iter().map(|x| (&x.name, x.position)).collect();
                    vec![
                        self.objects("/scene/observed", "observed", at, &seen, OBSERVED, 1.0),
                        base(at, o.robot),
                    ]
                })
                .unwrap_or_default(),
            (Dir::Out, "robot/action/goal") => parse::<ActionGoal>(e)
                .and_then(|g| match g.command {
                    Command::Pick { position, .. } | Command::Place { position, .. } => {
                        let z = self.cfg.table.height + self.cfg.height;
                        Some(vec![transform(at, "arm_target", position, z, 0.0)])
                    }
                    Command::Navigate { .. } => None,
                })
                .unwrap_or_default(),
            (Dir::Out, "executor/status") => parse::<Status>(e)
                .map(|s| self.status(at, &s))
                .unwrap_or_default(),
            _ => vec![],
        }
    }

    fn status(&mut self, at: Time, s: &Status) -> Vec<Drawn> {
        let mut out = vec![];
        if let Some(p) = &s.progress {
            out.push(base(at, p.robot));
        }
        if s.believed != self.believed {
            self.believed.clone_from(&s.believed);
            out.push(match &s.believed {
                Some(b) => {
                    let b: Vec<_> = b.iter().map(|o| (&o.name, o.position)).collect();
                    self.objects("/scene/believed", "believed", at, &b, BELIEVED, 1.0)
                }
                None => delete("/scene/believed", "believed", at),
            });
        }
        if s.plan != self.plan {
            self.plan.clone_from(&s.plan);
            out.push(match &s.plan {
                Some(p) => self.plan(at, p),
                None => delete("/scene/plan", "plan", at),
            });
        }
        out
    }

    /// Named objects as cylinders (`tall` of the objects' height) with labels above.
    fn objects(
        &self,
        topic: &'static str,
        id: &str,
        at: Time,
        objects: &[(&String, [f64; 2])],
        color: Color,
        tall: f64,
    ) -> Drawn {
        let (r, h, top) = (
            self.cfg.radius,
            self.cfg.height * tall,
            self.cfg.table.height,
        );
        let mut e = SceneEntity::new(id, at);
        for (name, [x, y]) in objects {
            e.cylinders.push(CylinderPrimitive {
                pose: Pose::at(*x, *y, top + h / 2.0),
                size: Vector3 {
                    x: 2.0 * r,
                    y: 2.0 * r,
                    z: h,
                },
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            });
            e.texts
                .push(label(*x, *y, top + self.cfg.height + 0.03, name));
        }
        update(topic, e)
    }

    fn plan(&self, at: Time, p: &PlanAhead) -> Drawn {
        let z = self.cfg.table.height + self.cfg.height + 0.01;
        let mut e = SceneEntity::new("plan", at);
        e.lines.push(LinePrimitive {
            kind: LINE_STRIP,
            pose: Pose::at(0.0, 0.0, 0.0),
            thickness: 0.01,
            scale_invariant: false,
            points: p
                .actions
                .iter()
                .flat_map(|a| [a.pick, a.place])
                .map(|[x, y]| Vector3 { x, y, z })
                .collect(),
            color: PLAN,
            colors: vec![],
            indices: vec![],
        });
        if let Some(first) = p.actions.first() {
            let text = format!(
                "plan {}: {} actions, remaining cost {:.0}",
                p.plan_id,
                p.actions.len(),
                p.remaining_cost
            );
            e.texts
                .push(label(first.pick[0], first.pick[1], z + 0.08, &text));
        }
        e.metadata = vec![
            kv("plan_id", p.plan_id.to_string()),
            kv("remaining_cost", p.remaining_cost.to_string()),
            kv("actions", p.actions.len().to_string()),
        ];
        update("/scene/plan", e)
    }
}

fn parse<T: serde::de::DeserializeOwned>(e: &Entry) -> Option<T> {
    serde_json::from_value(e.msg.clone()).ok()
}

fn kv(key: &str, value: String) -> KeyValuePair {
    KeyValuePair {
        key: key.into(),
        value,
    }
}

fn label(x: f64, y: f64, z: f64, text: &str) -> TextPrimitive {
    TextPrimitive {
        pose: Pose::at(x, y, z),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: LABEL,
        text: text.into(),
    }
}

fn update(topic: &'static str, e: SceneEntity) -> Drawn {
    Drawn::Scene(
        topic,
        SceneUpdate {
            deletions: vec![],
            entities: vec![e],
        },
    )
}

fn delete(topic: &'static str, id: &str, at: Time) -> Drawn {
    Drawn::Scene(
        topic,
        SceneUpdate {
            deletions: vec![SceneEntityDeletion {
                timestamp: at,
                kind: 0,
                id: id.into(),
            }],
            entities: vec![],
        },
    )
}

fn transform(at: Time, child: &str, [x, y]: [f64; 2], z: f64, yaw: f64) -> Drawn {
    Drawn::Transforms(FrameTransforms {
        transforms: vec![FrameTransform {
            timestamp: at,
            parent_frame_id: protocol::MAP_FRAME.into(),
            child_frame_id: child.into(),
            translation: Vector3 { x, y, z },
            rotation: Quaternion::yaw(yaw),
        }],
    })
}

fn base(at: Time, p: rearrange_types::Pose2) -> Drawn {
    transform(at, "base_link", [p.x, p.y], 0.0, p.yaw)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_splits_seconds_and_nanoseconds() {
        assert_eq!(
            Time::from_seconds(12.25),
            Time {
                sec: 12,
                nsec: 250_000_000
            }
        );
        assert_eq!(Time::from_seconds(-3.0), Time::default());
    }

    #[test]
    fn a_yaw_quaternion_turns_about_z() {
        let q = Quaternion::yaw(std::f64::consts::PI);
        assert!(q.z > 0.999_999 && q.w.abs() < 1e-9, "{q:?}");
    }

    #[test]
    fn the_schemas_are_self_contained_and_name_foxglove_s_fields() {
        let s: serde_json::Value =
            serde_json::from_str(&schema::<SceneUpdate>("foxglove.SceneUpdate")).unwrap();
        assert_eq!(s["title"], "foxglove.SceneUpdate");
        let text = s.to_string();
        assert!(!text.contains("$ref"), "{text}");
        let entity = &s["properties"]["entities"]["items"]["properties"];
        for field in [
            "timestamp",
            "frame_id",
            "id",
            "lifetime",
            "frame_locked",
            "metadata",
            "arrows",
            "cubes",
            "spheres",
            "cylinders",
            "lines",
            "triangles",
            "texts",
            "models",
        ] {
            assert!(entity.get(field).is_some(), "no {field} in {entity}");
        }
        assert!(entity["lines"]["items"]["properties"].get("type").is_some());
        let t: serde_json::Value =
            serde_json::from_str(&schema::<FrameTransforms>("foxglove.FrameTransforms")).unwrap();
        let tf = &t["properties"]["transforms"]["items"]["properties"];
        for field in [
            "timestamp",
            "parent_frame_id",
            "child_frame_id",
            "translation",
            "rotation",
        ] {
            assert!(tf.get(field).is_some(), "no {field} in {tf}");
        }
    }
}
