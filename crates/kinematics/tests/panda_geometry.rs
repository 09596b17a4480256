//! The collision shapes of `crates/sim/robots/panda.urdf` do not interpenetrate where the
//! simulator keeps contacts on: no two links that are not joined by a joint (after the
//! mass-less flange is folded into link7) overlap at the ready pose or at the IK solutions over
//! the tested workspace, and no link but the base dips below the table plane (z = 0, the base's
//! height). Overlap is detected soundly: points sampled inside one shape are tested for
//! containment in the other (no false alarms; very thin overlaps could be missed).

use std::path::PathBuf;

use herd_kinematics::{Chain, IkSettings, IkSolver, IkTarget, Pose};
use urdf_rs::Geometry;

const READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

fn urdf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../sim/robots/panda.urdf")
}

/// A collision primitive placed in its link frame.
struct Shape {
    link: String,
    origin: Pose,
    geometry: Geometry,
}

fn shapes() -> Vec<Shape> {
    let robot = urdf_rs::read_file(urdf_path()).unwrap();
    let mut shapes = Vec::new();
    for link in &robot.links {
        for collision in &link.collision {
            shapes.push(Shape {
                link: link.name.clone(),
                origin: Pose::from_xyz_rpy(*collision.origin.xyz, *collision.origin.rpy),
                geometry: collision.geometry.clone(),
            });
        }
    }
    shapes
}

/// Points inside a shape, in the shape's own frame.
fn interior_points(geometry: &Geometry) -> Vec<[f64; 3]> {
    let steps = 6;
    let fraction = |k: usize| (k as f64 + 0.5) / steps as f64 * 2.0 - 1.0; // in (-1, 1)
    let mut points = Vec::new();
    match geometry {
        Geometry::Box { size } => {
            for i in 0..steps {
                for j in 0..steps {
                    for k in 0..steps {
                        points.push([
                            0.5 * size[0] * fraction(i),
                            0.5 * size[1] * fraction(j),
                            0.5 * size[2] * fraction(k),
                        ]);
                    }
                }
            }
        }
        Geometry::Cylinder { radius, length } => {
            for i in 0..steps {
                for j in 0..steps {
                    for k in 0..steps {
                        let (x, y) = (radius * fraction(i), radius * fraction(j));
                        if x * x + y * y < radius * radius {
                            points.push([x, y, 0.5 * length * fraction(k)]);
                        }
                    }
                }
            }
        }
        other => panic!("unexpected shape in panda.urdf: {other:?}"),
    }
    points
}

fn contains(geometry: &Geometry, point: [f64; 3]) -> bool {
    match geometry {
        Geometry::Box { size } => (0..3).all(|a| point[a].abs() < 0.5 * size[a]),
        Geometry::Cylinder { radius, length } => {
            point[0].powi(2) + point[1].powi(2) < radius * radius && point[2].abs() < 0.5 * length
        }
        _ => false,
    }
}

/// Pose in the base frame of every link with shapes, for arm posture `q` and finger opening
/// `finger` (each finger's joint value).
fn link_frames(
    arm: &Chain,
    left: &Chain,
    right: &Chain,
    q: &[f64],
    finger: f64,
) -> Vec<(String, Pose)> {
    let mut frames = arm.link_poses(q);
    let hand = frames
        .iter()
        .find(|(name, _)| name == "panda_hand")
        .map(|(_, pose)| *pose)
        .unwrap();
    frames.push((
        "panda_leftfinger".into(),
        hand.compose(&left.forward(&[finger])),
    ));
    frames.push((
        "panda_rightfinger".into(),
        hand.compose(&right.forward(&[finger])),
    ));
    frames
}

/// Pairs the simulator keeps contacts between: not joined by a joint once the empty flange
/// (`panda_link8`) is folded into link7, and not the two fingers (their pads touch when
/// closed; the simulator disables that pair too).
fn contacts_enabled(a: &str, b: &str) -> bool {
    let order = [
        "panda_link0",
        "panda_link1",
        "panda_link2",
        "panda_link3",
        "panda_link4",
        "panda_link5",
        "panda_link6",
        "panda_link7",
        "panda_hand",
    ];
    let index = |name: &str| order.iter().position(|n| *n == name);
    let finger = |name: &str| name.ends_with("finger");
    match (index(a), index(b)) {
        (Some(i), Some(j)) => i.abs_diff(j) > 1,
        (Some(i), None) | (None, Some(i)) => order[i] != "panda_hand",
        (None, None) => !(finger(a) && finger(b)),
    }
}

fn overlaps(shapes: &[Shape], frames: &[(String, Pose)]) -> Vec<String> {
    let frame = |link: &str| {
        frames
            .iter()
            .find(|(name, _)| name == link)
            .map(|(_, p)| *p)
    };
    let mut found = Vec::new();
    for (i, a) in shapes.iter().enumerate() {
        let pose_a = frame(&a.link).unwrap().compose(&a.origin);
        for point in interior_points(&a.geometry) {
            let world = pose_a.transform_point(point);
            if a.link != "panda_link0" && world[2] < 0.0 {
                found.push(format!("{} below the table at {world:?}", a.link));
                break;
            }
        }
        for b in &shapes[i + 1..] {
            if a.link == b.link || !contacts_enabled(&a.link, &b.link) {
                continue;
            }
            let in_b = frame(&b.link).unwrap().compose(&b.origin).inverse();
            if interior_points(&a.geometry).into_iter().any(|point| {
                contains(
                    &b.geometry,
                    in_b.transform_point(pose_a.transform_point(point)),
                )
            }) {
                found.push(format!("{} overlaps {}", a.link, b.link));
            }
        }
    }
    found
}

#[test]
fn no_shapes_interpenetrate_over_the_workspace() {
    let path = urdf_path();
    let arm = Chain::from_urdf_file(&path, "panda_link0", "panda_tcp").unwrap();
    let left = Chain::from_urdf_file(&path, "panda_hand", "panda_leftfinger").unwrap();
    let right = Chain::from_urdf_file(&path, "panda_hand", "panda_rightfinger").unwrap();
    let shapes = shapes();
    assert!(shapes.len() >= 12);
    // The check itself can fail: some random postures within the joint limits do collide
    // (e.g. the hand folded back onto the forearm or the base).
    let mut state = 1u64;
    let mut uniform = |low: f64, high: f64| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        low + (high - low) * ((state >> 11) as f64 / (1u64 << 53) as f64)
    };
    let (mut self_colliding, mut below_table) = (0, 0);
    for _ in 0..100 {
        let q: Vec<f64> = arm
            .limits()
            .iter()
            .map(|l| uniform(l.lower, l.upper))
            .collect();
        let found = overlaps(&shapes, &link_frames(&arm, &left, &right, &q, 0.02));
        self_colliding += usize::from(found.iter().any(|f| f.contains("overlaps")));
        below_table += usize::from(found.iter().any(|f| f.contains("below")));
    }
    eprintln!(
        "of 100 random postures, {self_colliding} collide with themselves, {below_table} dip below the table"
    );
    assert!(self_colliding > 0 && below_table > 0);

    let mut solver = IkSolver::new(
        arm.clone(),
        IkSettings {
            rest_posture: Some(READY.to_vec()),
            ..IkSettings::default()
        },
    );
    let mut postures = vec![READY.to_vec()];
    let per_axis = 4;
    for i in 0..per_axis {
        for j in 0..per_axis {
            for k in 0..per_axis {
                let f = |n: usize, low: f64, high: f64| {
                    low + (high - low) * n as f64 / (per_axis - 1) as f64
                };
                let target =
                    IkTarget::tool_down([f(i, 0.35, 0.65), f(j, -0.2, 0.2), f(k, 0.02, 0.45)]);
                postures.push(solver.solve(&READY, &target).unwrap().q);
            }
        }
    }
    for q in &postures {
        for finger in [0.0, 0.04] {
            let found = overlaps(&shapes, &link_frames(&arm, &left, &right, q, finger));
            assert!(found.is_empty(), "q {q:?}, fingers {finger}: {found:?}");
        }
    }
}
