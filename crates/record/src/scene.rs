//! Scene frames handed over by the simulator, and their `foxglove.SceneUpdate` JSON form.
//!
//! The simulator converts its world into a [`SceneFrame`] (plain data, serde-serialisable);
//! this module maps it onto Foxglove's `foxglove.SceneUpdate` JSON schema so the 3D panel
//! can play an episode. Only cubes, spheres and cylinders are produced; the other primitive
//! lists of a `SceneEntity` are written empty.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// Schema name the Foxglove 3D panel recognises.
pub const SCENE_SCHEMA_NAME: &str = "foxglove.SceneUpdate";

/// A rigid pose: position in metres and orientation as a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (x, y, z) in the world frame, metres.
    pub position: [f64; 3],
    /// Orientation as a unit quaternion (x, y, z, w).
    pub orientation: [f64; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Pose {
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
        }
    }
}

/// A primitive shape; `color` is RGBA in `[0, 1]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A box centred on `pose`, with edge lengths `size` along its local axes.
    Cube {
        /// Centre and orientation.
        pose: Pose,
        /// Edge lengths along the local axes, metres.
        size: [f64; 3],
        /// RGBA colour.
        color: [f32; 4],
    },
    /// An ellipsoid centred on `pose`, with diameters `size`.
    Sphere {
        /// Centre and orientation.
        pose: Pose,
        /// Diameters along the local axes, metres.
        size: [f64; 3],
        /// RGBA colour.
        color: [f32; 4],
    },
    /// A cylinder (or cone) centred on `pose` with its axis along local z; `size` is the
    /// bounding box (diameter x, diameter y, height); the scales are the top and bottom
    /// face diameters relative to it (1 for a plain cylinder).
    Cylinder {
        /// Centre and orientation (axis along local z).
        pose: Pose,
        /// Bounding box (diameter x, diameter y, height), metres.
        size: [f64; 3],
        /// Bottom face diameter relative to `size`.
        bottom_scale: f64,
        /// Top face diameter relative to `size`.
        top_scale: f64,
        /// RGBA colour.
        color: [f32; 4],
    },
}

/// One visual entity (a link, a block, the goal marker) and its shapes, all in `frame_id`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneEntity {
    /// Stable identifier; a later frame's entity with the same id replaces it.
    pub id: String,
    /// Frame the poses are expressed in (the simulator's world frame, e.g. `world`).
    pub frame_id: String,
    /// The entity's shapes, in the world frame.
    pub shapes: Vec<Shape>,
}

/// The scene at one state of an episode.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SceneFrame {
    /// Every entity of the scene at this instant.
    pub entities: Vec<SceneEntity>,
}

impl Pose {
    /// `local` (a point in this pose's frame) in the parent frame.
    pub fn transform_point(&self, local: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = self.orientation;
        let u = [x, y, z];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        // v' = v + 2 w (u x v) + 2 u x (u x v), for a unit quaternion (u, w).
        let uv = cross(u, local);
        let uuv = cross(u, uv);
        let mut out = [0.0; 3];
        for i in 0..3 {
            out[i] = self.position[i] + local[i] + 2.0 * (w * uv[i] + uuv[i]);
        }
        out
    }
}

impl Shape {
    /// A capsule about the local z axis of `pose` (Foxglove has no capsule primitive): a
    /// cylinder of height `2 half_height` and two spheres of `radius` capping it.
    pub fn capsule(pose: Pose, radius: f64, half_height: f64, color: [f32; 4]) -> [Shape; 3] {
        let diameter = 2.0 * radius;
        let cap = |z: f64| Shape::Sphere {
            pose: Pose {
                position: pose.transform_point([0.0, 0.0, z]),
                orientation: pose.orientation,
            },
            size: [diameter; 3],
            color,
        };
        [
            Shape::Cylinder {
                pose,
                size: [diameter, diameter, 2.0 * half_height],
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            },
            cap(half_height),
            cap(-half_height),
        ]
    }
}

impl SceneFrame {
    /// Adds `shape` to the entity `id` (created in `frame_id` at the end of the list if it
    /// does not exist yet), so a flat list of named shapes becomes one entity per name.
    pub fn add(&mut self, id: &str, frame_id: &str, shape: Shape) {
        match self.entities.iter_mut().find(|e| e.id == id) {
            Some(entity) => entity.shapes.push(shape),
            None => self.entities.push(SceneEntity {
                id: id.to_string(),
                frame_id: frame_id.to_string(),
                shapes: vec![shape],
            }),
        }
    }
}

// ---- Foxglove's JSON shapes -------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct FoxgloveTime {
    sec: u32,
    nsec: u32,
}

impl FoxgloveTime {
    fn from_ns(ns: u64) -> Self {
        FoxgloveTime {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct FoxgloveDuration {
    sec: i32,
    nsec: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct FoxglovePose {
    position: Vector3,
    orientation: Quaternion,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Color {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct BoxPrimitive {
    pose: FoxglovePose,
    size: Vector3,
    color: Color,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CylinderPrimitive {
    pose: FoxglovePose,
    size: Vector3,
    bottom_scale: f64,
    top_scale: f64,
    color: Color,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct KeyValuePair {
    key: String,
    value: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct FoxgloveEntity {
    timestamp: FoxgloveTime,
    frame_id: String,
    id: String,
    lifetime: FoxgloveDuration,
    frame_locked: bool,
    metadata: Vec<KeyValuePair>,
    arrows: Vec<Value>,
    cubes: Vec<BoxPrimitive>,
    spheres: Vec<BoxPrimitive>,
    cylinders: Vec<CylinderPrimitive>,
    lines: Vec<Value>,
    triangles: Vec<Value>,
    texts: Vec<Value>,
    models: Vec<Value>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct EntityDeletion {
    timestamp: FoxgloveTime,
    /// 0 = MATCHING_ID, 1 = ALL.
    #[serde(rename = "type")]
    kind: u8,
    id: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct SceneUpdate {
    deletions: Vec<EntityDeletion>,
    entities: Vec<FoxgloveEntity>,
}

fn pose_to_foxglove(pose: &Pose) -> FoxglovePose {
    let [x, y, z] = pose.position;
    let [qx, qy, qz, qw] = pose.orientation;
    FoxglovePose {
        position: Vector3 { x, y, z },
        orientation: Quaternion {
            x: qx,
            y: qy,
            z: qz,
            w: qw,
        },
    }
}

fn pose_from_foxglove(pose: &FoxglovePose) -> Pose {
    let p = pose.position;
    let q = pose.orientation;
    Pose {
        position: [p.x, p.y, p.z],
        orientation: [q.x, q.y, q.z, q.w],
    }
}

fn vector(size: &[f64; 3]) -> Vector3 {
    Vector3 {
        x: size[0],
        y: size[1],
        z: size[2],
    }
}

fn color_to_foxglove(color: &[f32; 4]) -> Color {
    Color {
        r: color[0] as f64,
        g: color[1] as f64,
        b: color[2] as f64,
        a: color[3] as f64,
    }
}

fn color_from_foxglove(color: &Color) -> [f32; 4] {
    [
        color.r as f32,
        color.g as f32,
        color.b as f32,
        color.a as f32,
    ]
}

impl SceneUpdate {
    /// The update showing `frame` at `time_ns`; `clear_first` adds an ALL deletion (used on
    /// the first frame of each episode so entities of the previous episode disappear).
    pub(crate) fn from_frame(frame: &SceneFrame, time_ns: u64, clear_first: bool) -> Self {
        let timestamp = FoxgloveTime::from_ns(time_ns);
        let deletions = if clear_first {
            vec![EntityDeletion {
                timestamp,
                kind: 1,
                id: String::new(),
            }]
        } else {
            Vec::new()
        };
        let entities = frame
            .entities
            .iter()
            .map(|entity| {
                let mut out = FoxgloveEntity {
                    timestamp,
                    frame_id: entity.frame_id.clone(),
                    id: entity.id.clone(),
                    lifetime: FoxgloveDuration { sec: 0, nsec: 0 },
                    frame_locked: false,
                    metadata: Vec::new(),
                    arrows: Vec::new(),
                    cubes: Vec::new(),
                    spheres: Vec::new(),
                    cylinders: Vec::new(),
                    lines: Vec::new(),
                    triangles: Vec::new(),
                    texts: Vec::new(),
                    models: Vec::new(),
                };
                for shape in &entity.shapes {
                    match shape {
                        Shape::Cube { pose, size, color } => out.cubes.push(BoxPrimitive {
                            pose: pose_to_foxglove(pose),
                            size: vector(size),
                            color: color_to_foxglove(color),
                        }),
                        Shape::Sphere { pose, size, color } => out.spheres.push(BoxPrimitive {
                            pose: pose_to_foxglove(pose),
                            size: vector(size),
                            color: color_to_foxglove(color),
                        }),
                        Shape::Cylinder {
                            pose,
                            size,
                            bottom_scale,
                            top_scale,
                            color,
                        } => out.cylinders.push(CylinderPrimitive {
                            pose: pose_to_foxglove(pose),
                            size: vector(size),
                            bottom_scale: *bottom_scale,
                            top_scale: *top_scale,
                            color: color_to_foxglove(color),
                        }),
                    }
                }
                out
            })
            .collect();
        SceneUpdate {
            deletions,
            entities,
        }
    }

    /// Back to a frame; shapes come back grouped cubes, spheres, cylinders (the order the
    /// writer stores them in), so writing the frame again gives the same bytes.
    pub(crate) fn to_frame(&self) -> SceneFrame {
        let entities = self
            .entities
            .iter()
            .map(|entity| {
                let mut shapes = Vec::new();
                for cube in &entity.cubes {
                    shapes.push(Shape::Cube {
                        pose: pose_from_foxglove(&cube.pose),
                        size: [cube.size.x, cube.size.y, cube.size.z],
                        color: color_from_foxglove(&cube.color),
                    });
                }
                for sphere in &entity.spheres {
                    shapes.push(Shape::Sphere {
                        pose: pose_from_foxglove(&sphere.pose),
                        size: [sphere.size.x, sphere.size.y, sphere.size.z],
                        color: color_from_foxglove(&sphere.color),
                    });
                }
                for cylinder in &entity.cylinders {
                    shapes.push(Shape::Cylinder {
                        pose: pose_from_foxglove(&cylinder.pose),
                        size: [cylinder.size.x, cylinder.size.y, cylinder.size.z],
                        bottom_scale: cylinder.bottom_scale,
                        top_scale: cylinder.top_scale,
                        color: color_from_foxglove(&cylinder.color),
                    });
                }
                SceneEntity {
                    id: entity.id.clone(),
                    frame_id: entity.frame_id.clone(),
                    shapes,
                }
            })
            .collect();
        SceneFrame { entities }
    }
}

// ---- the schema, written out for the subset we produce ---------------------------------

fn object(title: &str, properties: Value, required: &[&str]) -> Value {
    json!({"title": title, "type": "object", "properties": properties, "required": required})
}

fn vector3_schema() -> Value {
    object(
        "foxglove.Vector3",
        json!({"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}),
        &["x", "y", "z"],
    )
}

fn quaternion_schema() -> Value {
    object(
        "foxglove.Quaternion",
        json!({"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}),
        &["x", "y", "z", "w"],
    )
}

fn pose_schema() -> Value {
    object(
        "foxglove.Pose",
        json!({"position": vector3_schema(), "orientation": quaternion_schema()}),
        &["position", "orientation"],
    )
}

fn color_schema() -> Value {
    object(
        "foxglove.Color",
        json!({"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}),
        &["r", "g", "b", "a"],
    )
}

fn time_schema(title: &str, signed_sec: bool) -> Value {
    let sec = if signed_sec {
        json!({"type": "integer"})
    } else {
        json!({"type": "integer", "minimum": 0})
    };
    json!({
        "title": title,
        "type": "object",
        "properties": {"sec": sec, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
        "required": ["sec", "nsec"]
    })
}

fn array_of(items: Value) -> Value {
    json!({"type": "array", "items": items})
}

fn box_primitive_schema(title: &str) -> Value {
    object(
        title,
        json!({"pose": pose_schema(), "size": vector3_schema(), "color": color_schema()}),
        &["pose", "size", "color"],
    )
}

/// JSON schema (encoding `jsonschema`) of the `foxglove.SceneUpdate` messages this crate
/// writes: Foxglove's field names and required lists; cubes, spheres and cylinders fully
/// described, the primitive lists we leave empty typed as arrays of objects.
pub(crate) fn scene_update_schema() -> Value {
    let entity = object(
        "foxglove.SceneEntity",
        json!({
            "timestamp": time_schema("time", false),
            "frame_id": {"type": "string"},
            "id": {"type": "string"},
            "lifetime": time_schema("duration", true),
            "frame_locked": {"type": "boolean"},
            "metadata": array_of(object(
                "foxglove.KeyValuePair",
                json!({"key": {"type": "string"}, "value": {"type": "string"}}),
                &["key", "value"],
            )),
            "arrows": array_of(json!({"type": "object"})),
            "cubes": array_of(box_primitive_schema("foxglove.CubePrimitive")),
            "spheres": array_of(box_primitive_schema("foxglove.SpherePrimitive")),
            "cylinders": array_of(object(
                "foxglove.CylinderPrimitive",
                json!({
                    "pose": pose_schema(),
                    "size": vector3_schema(),
                    "bottom_scale": {"type": "number"},
                    "top_scale": {"type": "number"},
                    "color": color_schema()
                }),
                &["pose", "size", "bottom_scale", "top_scale", "color"],
            )),
            "lines": array_of(json!({"type": "object"})),
            "triangles": array_of(json!({"type": "object"})),
            "texts": array_of(json!({"type": "object"})),
            "models": array_of(json!({"type": "object"}))
        }),
        &[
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
        ],
    );
    let deletion = object(
        "foxglove.SceneEntityDeletion",
        json!({
            "timestamp": time_schema("time", false),
            "type": {"title": "foxglove.SceneEntityDeletionType", "oneOf": [
                {"title": "MATCHING_ID", "const": 0},
                {"title": "ALL", "const": 1}
            ]},
            "id": {"type": "string"}
        }),
        &["timestamp", "type", "id"],
    );
    let mut schema = object(
        SCENE_SCHEMA_NAME,
        json!({"deletions": array_of(deletion), "entities": array_of(entity)}),
        &["deletions", "entities"],
    );
    schema["description"] = json!("An update to the entities displayed in a 3D scene");
    schema
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small validator for the subset of JSON Schema used above: `type`, `properties`,
    /// `required`, `items`, `minimum`/`maximum` and `oneOf` of `const`s. It also refuses
    /// properties the schema does not name, so a misspelt field fails.
    fn validate(value: &Value, schema: &Value, at: &str) -> Result<(), String> {
        if let Some(options) = schema.get("oneOf") {
            let ok = options
                .as_array()
                .unwrap()
                .iter()
                .any(|o| o.get("const") == Some(value));
            return if ok {
                Ok(())
            } else {
                Err(format!("{at}: {value} matches no oneOf"))
            };
        }
        let kind = schema.get("type").and_then(Value::as_str);
        match kind {
            Some("object") => {
                let map = value.as_object().ok_or(format!("{at}: not an object"))?;
                let empty = serde_json::Map::new();
                let properties = schema
                    .get("properties")
                    .and_then(Value::as_object)
                    .unwrap_or(&empty);
                for required in schema
                    .get("required")
                    .and_then(Value::as_array)
                    .into_iter()
                    .flatten()
                {
                    let key = required.as_str().unwrap();
                    if !map.contains_key(key) {
                        return Err(format!("{at}: required `{key}` missing"));
                    }
                }
                for (key, item) in map {
                    if !properties.is_empty() {
                        let sub = properties
                            .get(key)
                            .ok_or(format!("{at}: unknown field `{key}`"))?;
                        validate(item, sub, &format!("{at}.{key}"))?;
                    }
                }
            }
            Some("array") => {
                let items = value.as_array().ok_or(format!("{at}: not an array"))?;
                for (i, item) in items.iter().enumerate() {
                    validate(item, &schema["items"], &format!("{at}[{i}]"))?;
                }
            }
            Some("number") => {
                value.as_f64().ok_or(format!("{at}: not a number"))?;
            }
            Some("integer") => {
                let n = value.as_i64().ok_or(format!("{at}: not an integer"))?;
                if let Some(min) = schema.get("minimum").and_then(Value::as_i64)
                    && n < min
                {
                    return Err(format!("{at}: {n} < {min}"));
                }
                if let Some(max) = schema.get("maximum").and_then(Value::as_i64)
                    && n > max
                {
                    return Err(format!("{at}: {n} > {max}"));
                }
            }
            Some("string") => {
                value.as_str().ok_or(format!("{at}: not a string"))?;
            }
            Some("boolean") => {
                value.as_bool().ok_or(format!("{at}: not a boolean"))?;
            }
            _ => {}
        }
        Ok(())
    }

    fn sample_frame() -> SceneFrame {
        SceneFrame {
            entities: vec![
                SceneEntity {
                    id: "table".into(),
                    frame_id: "world".into(),
                    shapes: vec![Shape::Cube {
                        pose: Pose {
                            position: [1.3, 0.75, 0.2],
                            orientation: [0.0, 0.0, 0.0, 1.0],
                        },
                        size: [0.7, 1.0, 0.4],
                        color: [0.6, 0.5, 0.4, 1.0],
                    }],
                },
                SceneEntity {
                    id: "link3".into(),
                    frame_id: "world".into(),
                    shapes: vec![
                        Shape::Cube {
                            pose: Pose::default(),
                            size: [0.05; 3],
                            color: [1.0, 0.0, 0.0, 1.0],
                        },
                        Shape::Sphere {
                            pose: Pose::default(),
                            size: [0.02; 3],
                            color: [0.0, 1.0, 0.0, 0.5],
                        },
                        Shape::Cylinder {
                            pose: Pose {
                                position: [0.1, 0.2, 0.3],
                                orientation: [0.0, 0.6, 0.0, 0.8],
                            },
                            size: [0.1, 0.1, 0.3],
                            bottom_scale: 1.0,
                            top_scale: 1.0,
                            color: [0.9, 0.9, 0.9, 1.0],
                        },
                    ],
                },
            ],
        }
    }

    #[test]
    fn scene_update_json_validates_against_schema() {
        let update = SceneUpdate::from_frame(&sample_frame(), 1_500_000_000, true);
        let value = serde_json::to_value(&update).unwrap();
        validate(&value, &scene_update_schema(), "SceneUpdate").unwrap();
        // The timestamp splits into seconds and nanoseconds.
        assert_eq!(
            value["entities"][0]["timestamp"],
            json!({"sec": 1, "nsec": 500_000_000})
        );
        assert_eq!(value["deletions"][0]["type"], json!(1));
        // Foxglove's field names for SceneEntity, all present.
        let entity = value["entities"][1].as_object().unwrap();
        let mut keys: Vec<&str> = entity.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "arrows",
                "cubes",
                "cylinders",
                "frame_id",
                "frame_locked",
                "id",
                "lifetime",
                "lines",
                "metadata",
                "models",
                "spheres",
                "texts",
                "timestamp",
                "triangles"
            ]
        );
        assert_eq!(
            value["entities"][1]["cylinders"][0]["pose"]["orientation"]["w"],
            json!(0.8)
        );
    }

    #[test]
    fn misspelt_field_fails_the_validator() {
        let update = SceneUpdate::from_frame(&sample_frame(), 0, false);
        let mut value = serde_json::to_value(&update).unwrap();
        let cube = value["entities"][0]["cubes"][0].as_object_mut().unwrap();
        let size = cube.remove("size").unwrap();
        cube.insert("scale".into(), size);
        assert!(validate(&value, &scene_update_schema(), "SceneUpdate").is_err());
    }

    #[test]
    fn capsule_caps_sit_on_the_rotated_axis() {
        // A quarter turn about y takes local z to world x.
        let half = std::f64::consts::FRAC_1_SQRT_2;
        let pose = Pose {
            position: [1.0, 2.0, 3.0],
            orientation: [0.0, half, 0.0, half],
        };
        let [cylinder, top, bottom] = Shape::capsule(pose, 0.05, 0.2, [1.0; 4]);
        assert!(matches!(cylinder, Shape::Cylinder { size, .. } if size == [0.1, 0.1, 0.4]));
        let centre = |shape: &Shape| match shape {
            Shape::Sphere { pose, .. } => pose.position,
            _ => panic!("cap is not a sphere"),
        };
        for (cap, sign) in [(&top, 1.0), (&bottom, -1.0)] {
            let p = centre(cap);
            let expected = [1.0 + sign * 0.2, 2.0, 3.0];
            for i in 0..3 {
                assert!((p[i] - expected[i]).abs() < 1e-12, "{p:?} vs {expected:?}");
            }
        }
    }

    #[test]
    fn add_groups_named_shapes_into_entities() {
        let mut frame = SceneFrame::default();
        let cube = Shape::Cube {
            pose: Pose::default(),
            size: [0.1; 3],
            color: [1.0; 4],
        };
        frame.add("link1", "world", cube.clone());
        frame.add("table", "world", cube.clone());
        frame.add("link1", "world", cube.clone());
        assert_eq!(frame.entities.len(), 2);
        assert_eq!(frame.entities[0].id, "link1");
        assert_eq!(frame.entities[0].shapes.len(), 2);
        assert_eq!(frame.entities[1].shapes, vec![cube]);
    }

    #[test]
    fn frame_round_trips_through_scene_update() {
        let frame = sample_frame();
        let update = SceneUpdate::from_frame(&frame, 42, false);
        let text = serde_json::to_string(&update).unwrap();
        let back: SceneUpdate = serde_json::from_str(&text).unwrap();
        assert_eq!(back.to_frame(), frame);
    }
}
