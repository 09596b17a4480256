//! Collision avoidance in the Cartesian controller: the links of the arm kept off the table and
//! off each other by the IK, from parry3d distance queries between the links' collision shapes
//! at the commanded posture (docs/arm.md, "Collision-aware IK").
//!
//! Every control step the shapes are placed at the posture the controller is about to step
//! from; each pair closer than the influence distance becomes a
//! [`herd_kinematics::IkConstraint`] (its closest points, its normal and its signed distance),
//! and the QP step keeps the distance above the margin with a velocity damper. Pairs farther
//! than the influence distance cost one bounding-sphere test.

use herd_kinematics::{Chain, IkConstraint, Pose as Frame};
use parry3d::math::{Matrix, Pose, Rotation, Vector};
use parry3d::query;
use parry3d::shape::SharedShape;

use crate::world::World;

/// One collision shape of a link of the chain.
#[derive(Clone)]
struct LinkShape {
    /// Link index in the chain ([`Chain::link_count`]).
    link: usize,
    /// The shape's pose in the link's frame.
    local: Pose,
    shape: SharedShape,
    /// Bounding sphere in the shape's own frame: centre and radius.
    centre: Vector,
    radius: f32,
}

/// The closest pair of bodies the avoidance watches, at one posture
/// ([`crate::ArmEnv::collision_clearance`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Clearance {
    /// Signed distance between the two shapes (m; negative: they overlap by that depth).
    pub distance: f64,
    /// The link of the chain (its URDF name).
    pub link: String,
    /// The other body: another link's URDF name, or `"table"`.
    pub other: String,
}

/// The arm's collision shapes, the pairs watched, and the scratch of the per-step queries.
#[derive(Clone)]
pub(crate) struct CollisionModel {
    shapes: Vec<LinkShape>,
    /// Shape index pairs checked against each other: links that are not neighbours among the
    /// links with shapes (a link and its parent touch at their joint by design).
    pairs: Vec<(usize, usize)>,
    /// Shapes checked against the table: those of every moving link.
    table_shapes: Vec<usize>,
    /// The table top's cuboid and its pose in the chain's base frame.
    table: (Pose, SharedShape),
    /// URDF names of the chain's links, by link index.
    link_names: Vec<String>,
    frames: Vec<Frame>,
    placed: Vec<Pose>,
    constraints: Vec<IkConstraint>,
}

pub(crate) fn to_parry(frame: &Frame) -> Pose {
    let r = &frame.rotation;
    let column = |c: usize| Vector::new(r[0][c] as f32, r[1][c] as f32, r[2][c] as f32);
    let rotation = Rotation::from_mat3(&Matrix::from_cols(column(0), column(1), column(2)));
    let t = frame.translation;
    Pose::from_parts(
        Vector::new(t[0] as f32, t[1] as f32, t[2] as f32),
        rotation.normalize(),
    )
}

fn to_f64(v: Vector) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

impl CollisionModel {
    /// The collision shapes of the chain's links as the physics world holds them (the URDF's
    /// `<collision>` elements after rapier's loader), and the table of `world`, in the frame of
    /// the chain's base, which sits at `base` in the world.
    pub fn new(chain: &Chain, world: &World, base: [f64; 3]) -> CollisionModel {
        let physics = &world.physics;
        let mut shapes = Vec::new();
        for (name, body) in &world.arm.link_bodies {
            let Some(link) = chain.link_index(name) else {
                continue;
            };
            for &handle in physics.bodies[*body].colliders() {
                let collider = &physics.colliders[handle];
                let local = collider.position_wrt_parent().copied().unwrap_or_default();
                let shape = collider.shared_shape().clone();
                let sphere = shape.compute_local_bounding_sphere();
                shapes.push(LinkShape {
                    link,
                    local,
                    centre: sphere.center(),
                    radius: sphere.radius(),
                    shape,
                });
            }
        }
        shapes.sort_by_key(|s| s.link);
        // Rank of each link among the links with shapes: neighbours in that order are a link
        // and its parent once the empty links in between are skipped.
        let mut with_shapes: Vec<usize> = shapes.iter().map(|s| s.link).collect();
        with_shapes.dedup();
        let rank = |link: usize| with_shapes.iter().position(|&l| l == link).unwrap_or(0);
        let mut pairs = Vec::new();
        for a in 0..shapes.len() {
            for b in a + 1..shapes.len() {
                if rank(shapes[b].link) >= rank(shapes[a].link) + 2 {
                    pairs.push((a, b));
                }
            }
        }
        // The base link does not move: its distance to the table is what the robot file makes
        // it, not something the IK can change.
        let table_shapes = (0..shapes.len()).filter(|&i| shapes[i].link > 0).collect();
        let table_collider = physics.bodies[world.table].colliders()[0];
        let table_collider = &physics.colliders[table_collider];
        let mut table_pose = *table_collider.position();
        table_pose.translation -= Vector::new(base[0] as f32, base[1] as f32, base[2] as f32);
        let mut link_names = vec![chain.base_link().to_string()];
        link_names.extend(
            chain
                .link_poses(&vec![0.0; chain.dof()])
                .into_iter()
                .skip(1)
                .map(|(name, _)| name),
        );
        CollisionModel {
            placed: vec![Pose::IDENTITY; shapes.len()],
            shapes,
            pairs,
            table_shapes,
            table: (table_pose, table_collider.shared_shape().clone()),
            link_names,
            frames: Vec::with_capacity(chain.link_count()),
            constraints: Vec::new(),
        }
    }

    /// Places every shape at posture `q`.
    fn place(&mut self, chain: &Chain, q: &[f64]) {
        chain.link_frames_into(q, &mut self.frames);
        for (placed, shape) in self.placed.iter_mut().zip(&self.shapes) {
            *placed = to_parry(&self.frames[shape.link]) * shape.local;
        }
    }

    /// Whether the bounding spheres of shapes `a` and `b` (placed) may be within `reach`.
    fn spheres_within(&self, a: usize, b: usize, reach: f32) -> bool {
        let (sa, sb) = (&self.shapes[a], &self.shapes[b]);
        let ca = self.placed[a].transform_point(sa.centre);
        let cb = self.placed[b].transform_point(sb.centre);
        ca.distance(cb) - sa.radius - sb.radius <= reach
    }

    /// The constraints of the IK step from posture `q`: every watched pair closer than
    /// `influence` (m), with its closest points in the links' frames.
    pub fn constraints(&mut self, chain: &Chain, q: &[f64], influence: f64) -> &[IkConstraint] {
        self.place(chain, q);
        self.constraints.clear();
        let reach = influence as f32;
        for i in 0..self.pairs.len() {
            let (a, b) = self.pairs[i];
            if !self.spheres_within(a, b, reach) {
                continue;
            }
            if let Some(c) = self.contact(a, Some(b), reach) {
                self.constraints.push(c);
            }
        }
        for i in 0..self.table_shapes.len() {
            let a = self.table_shapes[i];
            if let Some(c) = self.contact(a, None, reach) {
                self.constraints.push(c);
            }
        }
        &self.constraints
    }

    /// The contact of placed shape `a` with shape `b` (or the table) within `reach`, as an IK
    /// constraint on `a`'s link; `None` when farther or when parry cannot tell.
    fn contact(&self, a: usize, b: Option<usize>, reach: f32) -> Option<IkConstraint> {
        let sa = &self.shapes[a];
        let (pose_b, shape_b) = match b {
            Some(b) => (&self.placed[b], self.shapes[b].shape.as_ref()),
            None => (&self.table.0, self.table.1.as_ref()),
        };
        let c = query::contact(&self.placed[a], sa.shape.as_ref(), pose_b, shape_b, reach)
            .ok()
            .flatten()?;
        let normal = to_f64(-c.normal1);
        if !(c.dist.is_finite() && normal.iter().all(|v| v.is_finite())) {
            return None;
        }
        let local =
            |link: usize, point: Vector| self.frames[link].inverse().transform_point(to_f64(point));
        Some(IkConstraint {
            link: sa.link,
            point: local(sa.link, c.point1),
            other: b.map(|b| {
                let link = self.shapes[b].link;
                (link, local(link, c.point2))
            }),
            normal,
            distance: c.dist as f64,
        })
    }

    /// The closest watched pair at posture `q` (all pairs, whatever their distance).
    pub fn clearance(&mut self, chain: &Chain, q: &[f64]) -> Option<Clearance> {
        self.place(chain, q);
        let far = 1.0e3;
        let mut best: Option<Clearance> = None;
        let mut consider = |distance: f64, link: usize, other: String| {
            if best.as_ref().is_none_or(|c| distance < c.distance) {
                best = Some(Clearance {
                    distance,
                    link: self.link_names[link].clone(),
                    other,
                });
            }
        };
        let pairs = self
            .pairs
            .iter()
            .map(|&(a, b)| (a, Some(b)))
            .chain(self.table_shapes.iter().map(|&a| (a, None)));
        for (a, b) in pairs {
            if let Some(c) = self.contact(a, b, far) {
                let other = b.map_or_else(
                    || "table".to_string(),
                    |b| self.link_names[self.shapes[b].link].clone(),
                );
                consider(c.distance, c.link, other);
            }
        }
        best
    }
}
