//! A small ray tracer for the demo street: axis-aligned boxes, spheres and the ground plane,
//! with hard sun shadows. Enough to render a photo with exact depth, labels and shadows.

use glam::Vec3;

/// A ray hit: distance, point, normal and which primitive.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    pub point: Vec3,
    pub normal: Vec3,
    pub prim: usize,
}

#[derive(Clone, Copy, Debug)]
pub enum Shape {
    /// The plane y = 0, seen from above.
    Ground,
    Cuboid {
        min: Vec3,
        max: Vec3,
    },
    Sphere {
        centre: Vec3,
        radius: f32,
    },
}

impl Shape {
    /// Nearest intersection in (t_min, t_max).
    pub fn intersect(&self, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> Option<(f32, Vec3)> {
        match *self {
            Shape::Ground => {
                if d.y >= -1e-9 {
                    return None;
                }
                let t = -o.y / d.y;
                (t > t_min && t < t_max).then_some((t, Vec3::Y))
            }
            Shape::Cuboid { min, max } => {
                let inv = d.recip();
                let t0 = (min - o) * inv;
                let t1 = (max - o) * inv;
                let near = t0.min(t1);
                let far = t0.max(t1);
                let t_enter = near.max_element();
                let t_exit = far.min_element();
                if t_enter > t_exit || t_exit <= t_min || t_enter >= t_max {
                    return None;
                }
                if t_enter <= t_min {
                    return None; // inside the box: not needed for this scene
                }
                let axis = if near.x >= near.y && near.x >= near.z {
                    0
                } else if near.y >= near.z {
                    1
                } else {
                    2
                };
                let mut n = Vec3::ZERO;
                n[axis] = -d[axis].signum();
                Some((t_enter, n))
            }
            Shape::Sphere { centre, radius } => {
                let oc = o - centre;
                let b = oc.dot(d);
                let c = oc.length_squared() - radius * radius;
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                let s = disc.sqrt();
                let t = if -b - s > t_min { -b - s } else { -b + s };
                (t > t_min && t < t_max).then(|| (t, (o + d * t - centre) / radius))
            }
        }
    }
}

/// Nearest hit of a ray (unit `d`) among `shapes`.
pub fn trace(shapes: &[Shape], o: Vec3, d: Vec3) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    for (i, s) in shapes.iter().enumerate() {
        let t_max = best.map_or(f32::INFINITY, |h| h.t);
        if let Some((t, n)) = s.intersect(o, d, 1e-4, t_max) {
            best = Some(Hit {
                t,
                point: o + d * t,
                normal: n,
                prim: i,
            });
        }
    }
    best
}

/// Whether anything blocks the ray from `o` along `d`.
pub fn occluded(shapes: &[Shape], o: Vec3, d: Vec3) -> bool {
    shapes
        .iter()
        .any(|s| !matches!(s, Shape::Ground) && s.intersect(o, d, 1e-3, f32::INFINITY).is_some())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_sphere_and_ground_hits() {
        let shapes = [
            Shape::Ground,
            Shape::Cuboid {
                min: Vec3::new(-1.0, 0.0, -6.0),
                max: Vec3::new(1.0, 2.0, -4.0),
            },
            Shape::Sphere {
                centre: Vec3::new(0.0, 1.0, 10.0),
                radius: 1.0,
            },
        ];
        let h = trace(&shapes, Vec3::new(0.0, 1.0, 0.0), Vec3::NEG_Z).unwrap();
        assert_eq!(h.prim, 1);
        assert!((h.t - 4.0).abs() < 1e-5 && h.normal == Vec3::Z);
        let h = trace(&shapes, Vec3::new(0.0, 1.0, 0.0), Vec3::Z).unwrap();
        assert_eq!(h.prim, 2);
        assert!((h.t - 9.0).abs() < 1e-4);
        let down = Vec3::new(0.0, -1.0, 1.0).normalize();
        let h = trace(&shapes, Vec3::new(0.0, 1.0, 0.0), down).unwrap();
        assert_eq!(h.prim, 0);
        assert!(occluded(
            &shapes,
            Vec3::new(0.0, 0.0, -8.0),
            Vec3::new(0.0, 1.0, 1.0).normalize()
        ));
        assert!(!occluded(&shapes, Vec3::new(0.0, 0.0, -8.0), Vec3::Y));
    }
}
