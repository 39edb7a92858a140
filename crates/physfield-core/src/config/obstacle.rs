//! Obstacles: boxes, circles and polygons, and the geometry every part of the core asks of
//! them (signed distance, nearest point, bounds, rings).

use serde::{Deserialize, Serialize};

use super::Config;

/// An axis-aligned box, a circle, or a simple polygon (its ring of vertices, not closed:
/// the last vertex joins the first), in area coordinates (origin at the lower-left corner).
/// Polygons are what real areas become: the parts of the bounding box outside an outline,
/// and its holes; they carry border generators along their rings (see `field.rs`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Obstacle {
    Box { center: [f64; 2], size: [f64; 2] },
    Circle { center: [f64; 2], radius: f64 },
    Polygon { points: Vec<[f64; 2]> },
}

/// The point of segment `a`–`b` nearest to `p`.
fn nearest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + t * dx, a[1] + t * dy]
}

/// The segments of a ring, the last vertex joined to the first.
pub fn ring_segments(points: &[[f64; 2]]) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
    (0..points.len()).map(move |i| (points[i], points[(i + 1) % points.len()]))
}

/// Even–odd rule: whether `p` lies inside the ring.
fn ring_contains(points: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    for (a, b) in ring_segments(points) {
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// The signed area of a ring: positive when its vertices run counter-clockwise.
pub fn ring_area(points: &[[f64; 2]]) -> f64 {
    ring_segments(points).map(|(a, b)| a[0] * b[1] - b[0] * a[1]).sum::<f64>() / 2.0
}

/// Obstacles as the config writes them, in JSON (an episode's map, for Python).
pub fn obstacles_json(obstacles: &[Obstacle]) -> String {
    serde_json::to_string(obstacles).expect("obstacles always serialize")
}

impl Obstacle {
    /// The point of the obstacle nearest to `p` (`p` itself when inside).
    pub fn nearest_point(&self, p: [f64; 2]) -> [f64; 2] {
        match self {
            Obstacle::Box { center, size } => [
                p[0].clamp(center[0] - size[0] / 2.0, center[0] + size[0] / 2.0),
                p[1].clamp(center[1] - size[1] / 2.0, center[1] + size[1] / 2.0),
            ],
            Obstacle::Circle { center, radius } => {
                let d = [p[0] - center[0], p[1] - center[1]];
                let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
                if r <= *radius {
                    p
                } else {
                    [center[0] + d[0] * radius / r, center[1] + d[1] * radius / r]
                }
            }
            Obstacle::Polygon { points } => {
                if ring_contains(points, p) {
                    p
                } else {
                    nearest_on_ring(points, p)
                }
            }
        }
    }

    /// Distance from `p` to the obstacle's surface; negative inside.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        match self {
            Obstacle::Box { center, size } => {
                let dx = (p[0] - center[0]).abs() - size[0] / 2.0;
                let dy = (p[1] - center[1]).abs() - size[1] / 2.0;
                let outside = libm::hypot(dx.max(0.0), dy.max(0.0));
                outside + dx.max(dy).min(0.0)
            }
            Obstacle::Circle { center, radius } => {
                libm::hypot(p[0] - center[0], p[1] - center[1]) - radius
            }
            Obstacle::Polygon { points } => {
                let q = nearest_on_ring(points, p);
                let d = libm::hypot(p[0] - q[0], p[1] - q[1]);
                if ring_contains(points, p) {
                    -d
                } else {
                    d
                }
            }
        }
    }

    /// The bounding box, `[x0, y0, x1, y1]`.
    pub fn bounds(&self) -> [f64; 4] {
        match self {
            Obstacle::Box { center: c, size: s } => {
                [c[0] - s[0] / 2.0, c[1] - s[1] / 2.0, c[0] + s[0] / 2.0, c[1] + s[1] / 2.0]
            }
            Obstacle::Circle { center: c, radius: r } => [c[0] - r, c[1] - r, c[0] + r, c[1] + r],
            Obstacle::Polygon { points } => points.iter().fold(
                [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY],
                |b, p| [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])],
            ),
        }
    }

    /// The vertices of a box or a polygon, counter-clockwise for a box (none for a circle).
    pub fn ring(&self) -> Vec<[f64; 2]> {
        match self {
            Obstacle::Box { center: c, size: s } => {
                let (hx, hy) = (s[0] / 2.0, s[1] / 2.0);
                vec![
                    [c[0] - hx, c[1] - hy],
                    [c[0] + hx, c[1] - hy],
                    [c[0] + hx, c[1] + hy],
                    [c[0] - hx, c[1] + hy],
                ]
            }
            Obstacle::Circle { .. } => Vec::new(),
            Obstacle::Polygon { points } => points.clone(),
        }
    }
}

/// The point of a ring's boundary nearest to `p`.
fn nearest_on_ring(points: &[[f64; 2]], p: [f64; 2]) -> [f64; 2] {
    let mut best = (f64::INFINITY, p);
    for (a, b) in ring_segments(points) {
        let q = nearest_on_segment(p, a, b);
        let d = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
        if d < best.0 {
            best = (d, q);
        }
    }
    best.1
}

/// Distance from `p` to the nearest wall or obstacle surface (0 inside an obstacle).
pub fn clearance_at(cfg: &Config, obstacles: &[Obstacle], p: [f64; 2]) -> f64 {
    signed_clearance([cfg.area.width, cfg.area.height], obstacles, p).max(0.0)
}

/// Distance from `p` to the nearest wall of a `[width, height]` area or obstacle surface,
/// negative outside the area or inside an obstacle.
pub fn signed_clearance([w, h]: [f64; 2], obstacles: &[Obstacle], p: [f64; 2]) -> f64 {
    let walls = p[0].min(w - p[0]).min(p[1]).min(h - p[1]);
    obstacles.iter().fold(walls, |d, o| d.min(o.distance(p)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn obstacle_distance_is_signed() {
        let b = Obstacle::Box { center: [5.0, 5.0], size: [2.0, 2.0] };
        assert!((b.distance([8.0, 5.0]) - 2.0).abs() < 1e-12);
        assert!((b.distance([5.0, 5.0]) + 1.0).abs() < 1e-12);
        let c = Obstacle::Circle { center: [0.0, 0.0], radius: 1.0 };
        assert!((c.distance([3.0, 4.0]) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn polygon_geometry_is_signed_and_nearest_on_its_ring() {
        // An L: the 4 × 4 square less its top-right 2 × 2 quarter.
        let l = Obstacle::Polygon {
            points: vec![[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [2.0, 2.0], [2.0, 4.0], [0.0, 4.0]],
        };
        assert!((l.distance([1.0, 1.0]) + 1.0).abs() < 1e-12); // inside, 1 from the edges
        assert!((l.distance([3.0, 3.0]) - 1.0).abs() < 1e-12); // in the missing quarter
        assert!((l.distance([5.0, 1.0]) - 1.0).abs() < 1e-12);
        assert_eq!(l.nearest_point([3.0, 3.0]), [3.0, 2.0]);
        assert_eq!(l.nearest_point([1.0, 1.0]), [1.0, 1.0]);
        assert_eq!(l.bounds(), [0.0, 0.0, 4.0, 4.0]);
        assert_eq!(ring_area(&l.ring()), 12.0);
    }

    #[test]
    fn polygons_are_checked_by_name() {
        let mut c = Config::default();
        c.area.obstacles.push(Obstacle::Polygon { points: vec![[1.0, 1.0], [2.0, 2.0]] });
        let err = c.validate().unwrap_err().to_string();
        assert!(err.starts_with("config area.obstacles[0].points: must have 3"), "{err}");
        c.area.obstacles[0] =
            Obstacle::Polygon { points: vec![[1.0, 1.0], [25.0, 1.0], [1.0, 5.0]] };
        let err = c.validate().unwrap_err().to_string();
        assert!(
            err.starts_with("config area.obstacles[0].points[1][0]: must be in [0, 20]"),
            "{err}"
        );
        c.area.obstacles[0] =
            Obstacle::Polygon { points: vec![[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]] };
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains("enclose no area"), "{err}");
    }
}
