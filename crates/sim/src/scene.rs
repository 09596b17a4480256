//! A plain-data description of what is in the world, for recordings (Foxglove
//! `SceneUpdate`s are built from it by herd-record) and for the PNG renderer.

use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::world::{World, v3};

/// Geometry of a shape, in its own frame. Lengths in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ShapeKind {
    /// A box centred on the frame origin.
    Box {
        /// Half extents along the body's local axes, metres.
        half_extents: [f64; 3],
    },
    /// A cylinder about the frame's z axis, centred on the origin.
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Half length along the local z axis, metres.
        half_height: f64,
    },
    /// A sphere centred on the origin.
    Sphere {
        /// Radius, metres.
        radius: f64,
    },
    /// A capsule about the frame's z axis: a segment of length `2 half_height` swept by
    /// `radius`.
    Capsule {
        /// Radius of the rounded ends and the shaft, metres.
        radius: f64,
        /// Half length of the straight shaft along local z (without the caps), metres.
        half_height: f64,
    },
}

/// One shape with its world pose and colour.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneShape {
    /// What it belongs to: the URDF link name, `table`, `floor`, `object_<i>` or `goal_<i>`.
    pub name: String,
    /// The shape and its dimensions.
    pub kind: ShapeKind,
    /// World position, m.
    pub translation: [f64; 3],
    /// World orientation as a quaternion (x, y, z, w).
    pub rotation: [f64; 4],
    /// RGBA in [0, 1].
    pub color: [f32; 4],
}

/// Every shape of the world at one instant (one entry per collider, grouped by `name`).
///
/// Mapping to herd-record's `SceneFrame` (Foxglove primitives take full sizes): a
/// [`ShapeKind::Box`] is a cube of size `2 half_extents`; a [`ShapeKind::Cylinder`] a
/// cylinder of size `(2 r, 2 r, 2 half_height)` with both scales 1, axis along local z as
/// here; a [`ShapeKind::Sphere`] a sphere of size `2 r`; a [`ShapeKind::Capsule`] a cylinder
/// plus two spheres at `±half_height` along local z. Poses are world poses (frame `world`).
/// The Panda URDF uses boxes and cylinders only.
/// Serialises to JSON as
/// `{"entities": [{"name", "kind": {"type": "box" | "cylinder" | "sphere" | "capsule", ..},
/// "translation", "rotation", "color"}]}`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Scene {
    /// Every shape of the world at this instant, arm links, fingers, table and objects.
    pub entities: Vec<SceneShape>,
}

const LINK: [f32; 4] = [0.85, 0.85, 0.88, 1.0];
const FINGER: [f32; 4] = [0.25, 0.25, 0.28, 1.0];
const TABLE: [f32; 4] = [0.6, 0.45, 0.3, 1.0];
const FLOOR: [f32; 4] = [0.35, 0.35, 0.35, 1.0];
const OBJECTS: [[f32; 4]; 6] = [
    [0.9, 0.2, 0.2, 1.0],
    [0.2, 0.4, 0.9, 1.0],
    [0.2, 0.75, 0.3, 1.0],
    [0.95, 0.75, 0.1, 1.0],
    [0.6, 0.3, 0.8, 1.0],
    [0.1, 0.75, 0.8, 1.0],
];

fn quat(q: Rotation) -> [f64; 4] {
    [q.x as f64, q.y as f64, q.z as f64, q.w as f64]
}

fn shape_of(collider: &Collider, body: &RigidBody) -> Option<(ShapeKind, Pose)> {
    // From the body pose: a collider's own world pose is only synchronised by the next
    // physics step (after a reset or a restore it may be stale).
    let pose = match collider.position_wrt_parent() {
        Some(local) => *body.position() * *local,
        None => *collider.position(),
    };
    let shape = collider.shape();
    // rapier's cylinders and the loader's capsules: cylinders are about local y, turned to z.
    let y_to_z = Rotation::from_rotation_x(-std::f32::consts::FRAC_PI_2);
    if let Some(c) = shape.as_cuboid() {
        Some((
            ShapeKind::Box {
                half_extents: v3(c.half_extents),
            },
            pose,
        ))
    } else if let Some(c) = shape.as_cylinder() {
        let p = Pose::from_parts(pose.translation, pose.rotation * y_to_z);
        Some((
            ShapeKind::Cylinder {
                radius: c.radius as f64,
                half_height: c.half_height as f64,
            },
            p,
        ))
    } else if let Some(b) = shape.as_ball() {
        Some((
            ShapeKind::Sphere {
                radius: b.radius as f64,
            },
            pose,
        ))
    } else if let Some(c) = shape.as_capsule() {
        // Express the capsule in a frame centred on its segment with z along it.
        let a = c.segment.a;
        let b = c.segment.b;
        let centre = pose.transform_point((a + b) * 0.5);
        let axis = pose.rotation * (b - a).normalize_or_zero();
        let rotation = Rotation::from_rotation_arc(
            Vector::Z,
            if axis == Vector::ZERO {
                Vector::Z
            } else {
                axis
            },
        );
        Some((
            ShapeKind::Capsule {
                radius: c.radius as f64,
                half_height: (0.5 * (b - a).length()) as f64,
            },
            Pose::from_parts(centre, rotation),
        ))
    } else {
        None
    }
}

pub(crate) fn scene_of(world: &World, desired_goal: &[f64], threshold: f64) -> Scene {
    let mut entities = Vec::new();
    let physics = &world.physics;
    let mut push = |name: String, handle: RigidBodyHandle, color: [f32; 4]| {
        if let Some(body) = physics.bodies.get(handle) {
            for &c in body.colliders() {
                if let Some((kind, pose)) = physics.colliders.get(c).and_then(|c| shape_of(c, body))
                {
                    entities.push(SceneShape {
                        name: name.clone(),
                        kind,
                        translation: v3(pose.translation),
                        rotation: quat(pose.rotation),
                        color,
                    });
                }
            }
        }
    };
    for (name, handle) in &world.arm.link_bodies {
        let finger = name.contains("finger");
        push(name.clone(), *handle, if finger { FINGER } else { LINK });
    }
    push("table".into(), world.table, TABLE);
    for (i, &h) in world.objects.iter().enumerate() {
        push(format!("object_{i}"), h, OBJECTS[i % OBJECTS.len()]);
    }
    let floor = physics
        .bodies
        .iter()
        .find(|(h, b)| *h != world.table && b.is_fixed() && b.translation().z < 0.0)
        .map(|(h, _)| h);
    if let Some(floor) = floor {
        push("floor".into(), floor, FLOOR);
    }
    for (i, g) in desired_goal.chunks_exact(3).enumerate() {
        let mut color = OBJECTS[i % OBJECTS.len()];
        color[3] = 0.5;
        entities.push(SceneShape {
            name: format!("goal_{i}"),
            kind: ShapeKind::Sphere {
                radius: threshold.min(0.05) * 0.5,
            },
            translation: [g[0], g[1], g[2]],
            rotation: [0.0, 0.0, 0.0, 1.0],
            color,
        });
    }
    Scene { entities }
}
