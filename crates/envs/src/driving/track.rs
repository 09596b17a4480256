//! The geometry of the rounded-rectangle track: centre line, width, projections.

use std::f64::consts::{FRAC_PI_2, PI};

/// A closed track shaped as a rounded rectangle, driven counter-clockwise.
///
/// The centreline is the set of points at distance `corner_radius` outside the core rectangle
/// `[-half_x, half_x] × [-half_y, half_y]`: four straights (two of length `2 half_x`, two of
/// `2 half_y`) joined by quarter circles of radius `corner_radius`. The edges are the same shape
/// with radius `corner_radius ∓ width / 2`. Arc length `s` starts at the middle of the bottom
/// straight `(0, -half_y - corner_radius)` heading +x; the lateral offset is positive to the
/// left of the driving direction (towards the inside), as TORCS's `trackPos`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackGeometry {
    /// Half the length of the bottom and top straights, m. Default 100.
    pub half_x: f64,
    /// Half the length of the left and right straights, m. Default 50.
    pub half_y: f64,
    /// Radius of the centreline in the corners, m. Default 40.
    pub corner_radius: f64,
    /// Track width, m. Default 12.
    pub width: f64,
}

impl Default for TrackGeometry {
    fn default() -> Self {
        TrackGeometry {
            half_x: 100.0,
            half_y: 50.0,
            corner_radius: 40.0,
            width: 12.0,
        }
    }
}

/// Where a point lies relative to the track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Arc length of the nearest centreline point, m, in `[0, length)`.
    pub s: f64,
    /// Signed distance from the centreline, m, positive to the left (inside).
    pub lateral: f64,
    /// Direction of the track axis (driving direction) there, rad.
    pub heading: f64,
}

impl TrackGeometry {
    /// Half the track's width, metres.
    pub fn half_width(&self) -> f64 {
        self.width / 2.0
    }

    /// Centreline length, m.
    pub fn length(&self) -> f64 {
        4.0 * self.half_x + 4.0 * self.half_y + 2.0 * PI * self.corner_radius
    }

    /// Arc lengths where the pieces start: bottom-right half straight, corner, right straight,
    /// corner, top straight, corner, left straight, corner, bottom-left half straight.
    fn piece_starts(&self) -> [f64; 9] {
        let (a, b, quarter) = (self.half_x, self.half_y, FRAC_PI_2 * self.corner_radius);
        let mut starts = [0.0; 9];
        let lengths = [
            a,
            quarter,
            2.0 * b,
            quarter,
            2.0 * a,
            quarter,
            2.0 * b,
            quarter,
            a,
        ];
        for i in 1..9 {
            starts[i] = starts[i - 1] + lengths[i - 1];
        }
        starts
    }

    /// The core-rectangle point and outward normal angle of the centreline at arc length `s`.
    fn core_and_normal(&self, s: f64) -> ([f64; 2], f64) {
        let s = s.rem_euclid(self.length());
        let (a, b, r) = (self.half_x, self.half_y, self.corner_radius);
        let starts = self.piece_starts();
        let piece = starts.iter().rposition(|&start| start <= s).unwrap_or(0);
        let along = s - starts[piece];
        match piece {
            0 => ([along, -b], -FRAC_PI_2),
            1 => ([a, -b], -FRAC_PI_2 + along / r),
            2 => ([a, -b + along], 0.0),
            3 => ([a, b], along / r),
            4 => ([a - along, b], FRAC_PI_2),
            5 => ([-a, b], FRAC_PI_2 + along / r),
            6 => ([-a, b - along], PI),
            7 => ([-a, -b], PI + along / r),
            _ => ([-a + along, -b], -FRAC_PI_2),
        }
    }

    /// The point at arc length `s` and lateral offset `lateral` (positive left), with the
    /// track heading there.
    pub fn point_at(&self, s: f64, lateral: f64) -> ([f64; 2], f64) {
        let (core, normal) = self.core_and_normal(s);
        let radius = self.corner_radius - lateral;
        (
            [
                core[0] + radius * normal.cos(),
                core[1] + radius * normal.sin(),
            ],
            normal + FRAC_PI_2,
        )
    }

    /// Projects a point onto the centreline.
    pub fn project(&self, point: [f64; 2]) -> TrackPoint {
        let (a, b, r) = (self.half_x, self.half_y, self.corner_radius);
        let [x, y] = point;
        let starts = self.piece_starts();
        let length = self.length();
        let inside_x = x.abs() <= a;
        let inside_y = y.abs() <= b;
        // (arc length, distance from the core rectangle (negative inside it), outward normal)
        let (s, distance, normal) = if inside_x && inside_y {
            // Inside the core rectangle: far inside the track; use the nearest straight.
            let candidates = [
                (y + b, if x >= 0.0 { x } else { length + x }, -FRAC_PI_2),
                (a - x, starts[2] + (y + b), 0.0),
                (b - y, starts[4] + (a - x), FRAC_PI_2),
                (x + a, starts[6] + (b - y), PI),
            ];
            let (gap, s, normal) = candidates
                .into_iter()
                .fold(candidates[0], |best, c| if c.0 < best.0 { c } else { best });
            (s, -gap, normal)
        } else if inside_x {
            if y < -b {
                (if x >= 0.0 { x } else { length + x }, -b - y, -FRAC_PI_2)
            } else {
                (starts[4] + (a - x), y - b, FRAC_PI_2)
            }
        } else if inside_y {
            if x > a {
                (starts[2] + (y + b), x - a, 0.0)
            } else {
                (starts[6] + (b - y), -a - x, PI)
            }
        } else {
            let corner = [a.copysign(x), b.copysign(y)];
            let (dx, dy) = (x - corner[0], y - corner[1]);
            let angle = dy.atan2(dx);
            let s = match (x > 0.0, y > 0.0) {
                (true, false) => starts[1] + r * (angle + FRAC_PI_2),
                (true, true) => starts[3] + r * angle,
                (false, true) => starts[5] + r * (angle - FRAC_PI_2),
                (false, false) => starts[7] + r * (angle + PI),
            };
            (s, dx.hypot(dy), angle)
        };
        TrackPoint {
            s: s.rem_euclid(length),
            lateral: r - distance,
            heading: normal + FRAC_PI_2,
        }
    }

    /// Distance from `origin` along direction `angle` (rad) to the nearest track edge, capped at
    /// `max_range`.
    pub fn ray_to_edge(&self, origin: [f64; 2], angle: f64, max_range: f64) -> f64 {
        let direction = [angle.cos(), angle.sin()];
        let half_width = self.half_width();
        let inner =
            self.ray_to_rounded_rectangle(origin, direction, self.corner_radius - half_width);
        let outer =
            self.ray_to_rounded_rectangle(origin, direction, self.corner_radius + half_width);
        inner.min(outer).min(max_range)
    }

    /// Smallest positive ray parameter at which the ray meets the rounded rectangle of corner
    /// radius `radius` around the core rectangle; infinity when it misses.
    fn ray_to_rounded_rectangle(&self, origin: [f64; 2], direction: [f64; 2], radius: f64) -> f64 {
        const EPS: f64 = 1e-9;
        let (a, b) = (self.half_x, self.half_y);
        let [ox, oy] = origin;
        let [dx, dy] = direction;
        let mut nearest = f64::INFINITY;
        // Straights: horizontal lines y = ±(b + radius) for |x| <= a, vertical x = ±(a + radius).
        for line_y in [-(b + radius), b + radius] {
            if dy.abs() > EPS {
                let t = (line_y - oy) / dy;
                if t > EPS && (ox + t * dx).abs() <= a {
                    nearest = nearest.min(t);
                }
            }
        }
        for line_x in [-(a + radius), a + radius] {
            if dx.abs() > EPS {
                let t = (line_x - ox) / dx;
                if t > EPS && (oy + t * dy).abs() <= b {
                    nearest = nearest.min(t);
                }
            }
        }
        // Corners: quarter circles around (±a, ±b), only their outward quadrant counts.
        for (cx, cy) in [(a, -b), (a, b), (-a, b), (-a, -b)] {
            let (px, py) = (ox - cx, oy - cy);
            let half_b = px * dx + py * dy;
            let c = px * px + py * py - radius * radius;
            let discriminant = half_b * half_b - c;
            if discriminant < 0.0 {
                continue;
            }
            let root = discriminant.sqrt();
            for t in [-half_b - root, -half_b + root] {
                if t > EPS {
                    let (hx, hy) = (px + t * dx, py + t * dy);
                    if hx * cx.signum() >= 0.0 && hy * cy.signum() >= 0.0 {
                        nearest = nearest.min(t);
                    }
                }
            }
        }
        nearest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_inverts_point_at_everywhere() {
        let track = TrackGeometry::default();
        let length = track.length();
        assert!((length - (600.0 + 80.0 * PI)).abs() < 1e-9);
        for i in 0..400 {
            let s = length * i as f64 / 400.0;
            for lateral in [-7.0, -3.0, 0.0, 2.5, 5.9] {
                let (point, heading) = track.point_at(s, lateral);
                let projected = track.project(point);
                let ds = (projected.s - s + length / 2.0).rem_euclid(length) - length / 2.0;
                assert!(
                    ds.abs() < 1e-6,
                    "s {s} lateral {lateral}: found s {}",
                    projected.s
                );
                assert!((projected.lateral - lateral).abs() < 1e-6);
                let dh = (projected.heading - heading + PI).rem_euclid(2.0 * PI) - PI;
                assert!(dh.abs() < 1e-9);
            }
        }
    }

    #[test]
    fn rays_measure_the_edges() {
        let track = TrackGeometry::default();
        // On the bottom straight, 2 m left of the axis, heading +x.
        let (origin, heading) = track.point_at(0.0, 2.0);
        assert!(heading.abs() < 1e-12);
        // Right (-90°): 6 + 2 m to the outer edge; left: 6 - 2 m to the inner edge.
        assert!((track.ray_to_edge(origin, heading - FRAC_PI_2, 200.0) - 8.0).abs() < 1e-9);
        assert!((track.ray_to_edge(origin, heading + FRAC_PI_2, 200.0) - 4.0).abs() < 1e-9);
        // Straight ahead: the outer edge after the bottom-right corner, further than the straight.
        let ahead = track.ray_to_edge(origin, heading, 200.0);
        assert!(ahead > 100.0 && ahead < 200.0, "{ahead}");
        // The hit point ahead lies on the outer edge.
        let hit = [origin[0] + ahead, origin[1]];
        assert!((track.project(hit).lateral + 6.0).abs() < 1e-6);
        assert_eq!(track.ray_to_edge(origin, heading, 50.0), 50.0);
    }
}
