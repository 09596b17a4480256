//! A still picture of a [`Scene`]: front (x–z) and top (x–y) orthographic views side by side,
//! shapes filled as the convex hulls of their projected outlines, far shapes drawn first.

use std::path::Path;

use herd_kinematics::vec3::cross;
use plotters::prelude::*;

use crate::{Scene, SceneShape, ShapeKind, SimError};

/// Pixels per metre.
const SCALE: f64 = 400.0;
/// Width and height of each view in pixels.
const VIEW: (u32, u32) = (640, 480);

fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, w] = q;
    // v + 2 w (u × v) + 2 u × (u × v), with u = (x, y, z).
    let u = [x, y, z];
    let c1 = cross(u, v);
    let c2 = cross(u, c1);
    [0, 1, 2].map(|k| v[k] + 2.0 * w * c1[k] + 2.0 * c2[k])
}

/// Points on the shape's surface, world frame.
fn outline(shape: &SceneShape) -> Vec<[f64; 3]> {
    let mut local = Vec::new();
    let ring = |r: f64, z: f64, out: &mut Vec<[f64; 3]>| {
        for i in 0..16 {
            let a = i as f64 * std::f64::consts::TAU / 16.0;
            out.push([r * a.cos(), r * a.sin(), z]);
        }
    };
    match shape.kind {
        ShapeKind::Box { half_extents: h } => {
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        local.push([sx * h[0], sy * h[1], sz * h[2]]);
                    }
                }
            }
        }
        ShapeKind::Cylinder {
            radius,
            half_height,
        } => {
            ring(radius, -half_height, &mut local);
            ring(radius, half_height, &mut local);
        }
        ShapeKind::Capsule {
            radius,
            half_height,
        } => {
            for z in [
                -half_height - radius,
                -half_height,
                half_height,
                half_height + radius,
            ] {
                let r = if z.abs() > half_height {
                    radius * 0.5
                } else {
                    radius
                };
                ring(r, z, &mut local);
            }
        }
        ShapeKind::Sphere { radius } => {
            for z in [-0.7, 0.0, 0.7] {
                ring(radius * (1.0f64 - z * z).sqrt(), radius * z, &mut local);
            }
            local.push([0.0, 0.0, radius]);
            local.push([0.0, 0.0, -radius]);
        }
    }
    local
        .into_iter()
        .map(|p| {
            let r = rotate(shape.rotation, p);
            [0, 1, 2].map(|k| r[k] + shape.translation[k])
        })
        .collect()
}

/// Convex hull (monotone chain) of 2-D points.
fn hull(mut points: Vec<(i32, i32)>) -> Vec<(i32, i32)> {
    points.sort_unstable();
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let turn = |o: (i32, i32), a: (i32, i32), b: (i32, i32)| {
        (a.0 - o.0) as i64 * (b.1 - o.1) as i64 - (a.1 - o.1) as i64 * (b.0 - o.0) as i64
    };
    let mut lower: Vec<(i32, i32)> = Vec::new();
    for &p in &points {
        while lower.len() >= 2 && turn(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<(i32, i32)> = Vec::new();
    for &p in points.iter().rev() {
        while upper.len() >= 2 && turn(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Which world axes a view shows (horizontal, vertical, depth toward the viewer), and the
/// world point at the view's centre.
struct View {
    horizontal: usize,
    vertical: usize,
    depth: usize,
    depth_sign: f64,
    centre: [f64; 2],
}

fn draw_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    scene: &Scene,
    view: &View,
) -> Result<(), String> {
    area.fill(&RGBColor(245, 245, 250))
        .map_err(|e| e.to_string())?;
    let (w, h) = area.dim_in_pixel();
    let project = |p: [f64; 3]| -> (i32, i32) {
        let x = (p[view.horizontal] - view.centre[0]) * SCALE + w as f64 / 2.0;
        let y = h as f64 / 2.0 - (p[view.vertical] - view.centre[1]) * SCALE;
        (x.round() as i32, y.round() as i32)
    };
    let mut shapes: Vec<(f64, &SceneShape, Vec<[f64; 3]>)> = scene
        .entities
        .iter()
        .map(|s| {
            let points = outline(s);
            let depth = points
                .iter()
                .map(|p| p[view.depth] * view.depth_sign)
                .fold(f64::MIN, f64::max);
            (depth, s, points)
        })
        .collect();
    shapes.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, shape, points) in shapes {
        let polygon = hull(points.into_iter().map(project).collect());
        let [r, g, b, a] = shape.color.map(|c| (c.clamp(0.0, 1.0) * 255.0) as u8);
        let fill = RGBColor(r, g, b).mix(a as f64 / 255.0).filled();
        area.draw(&Polygon::new(polygon.clone(), fill))
            .map_err(|e| e.to_string())?;
        let mut closed = polygon;
        if let Some(&first) = closed.first() {
            closed.push(first);
        }
        area.draw(&PathElement::new(closed, RGBColor(60, 60, 70).mix(0.6)))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Writes `scene` as a PNG at `path`: front view (looking along +y... from -y, x right, z up)
/// on the left, top view (x right, y up) on the right.
pub fn render_png(scene: &Scene, path: &Path) -> Result<(), SimError> {
    let err = |message: String| SimError::Render {
        path: path.to_path_buf(),
        message,
    };
    let root = BitMapBackend::new(path, (VIEW.0 * 2, VIEW.1)).into_drawing_area();
    let (front, top) = root.split_horizontally(VIEW.0);
    // Front: seen from -y, so larger y is farther away (drawn first).
    draw_view(
        &front,
        scene,
        &View {
            horizontal: 0,
            vertical: 2,
            depth: 1,
            depth_sign: -1.0,
            centre: [0.45, 0.55],
        },
    )
    .map_err(err)?;
    draw_view(
        &top,
        scene,
        &View {
            horizontal: 0,
            vertical: 1,
            depth: 2,
            depth_sign: 1.0,
            centre: [0.45, 0.0],
        },
    )
    .map_err(err)?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}
