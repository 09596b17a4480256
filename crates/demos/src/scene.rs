//! Converting herd-sim's `Scene` into herd-record's `SceneFrame`.

use herd_record::{Pose, SceneFrame, Shape};
use herd_sim::{Scene, ShapeKind};

/// Converts herd-sim's flat list of named shapes into herd-record's [`SceneFrame`] (one
/// entity per shape name, in the `world` frame), as `docs/demo-format.md` describes: boxes
/// become cubes of twice the half extents, spheres and cylinders keep their axes, a capsule
/// becomes a cylinder and two end spheres.
pub fn scene_frame(scene: &Scene) -> SceneFrame {
    let mut frame = SceneFrame::default();
    for shape in &scene.entities {
        let pose = Pose {
            position: shape.translation,
            orientation: shape.rotation,
        };
        let color = shape.color;
        match shape.kind {
            ShapeKind::Box { half_extents } => frame.add(
                &shape.name,
                "world",
                Shape::Cube {
                    pose,
                    size: half_extents.map(|h| 2.0 * h),
                    color,
                },
            ),
            ShapeKind::Sphere { radius } => frame.add(
                &shape.name,
                "world",
                Shape::Sphere {
                    pose,
                    size: [2.0 * radius; 3],
                    color,
                },
            ),
            ShapeKind::Cylinder {
                radius,
                half_height,
            } => frame.add(
                &shape.name,
                "world",
                Shape::Cylinder {
                    pose,
                    size: [2.0 * radius, 2.0 * radius, 2.0 * half_height],
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color,
                },
            ),
            ShapeKind::Capsule {
                radius,
                half_height,
            } => {
                for part in Shape::capsule(pose, radius, half_height, color) {
                    frame.add(&shape.name, "world", part);
                }
            }
        }
    }
    frame
}
