//! Paths and turning, shared by pedestrians and cars.

use glam::Vec2;

/// A polyline with cumulative arc lengths.
#[derive(Clone, Debug, PartialEq)]
pub struct Path2 {
    pub points: Vec<Vec2>,
    pub cumulative: Vec<f32>,
}

impl Path2 {
    pub fn new(points: Vec<Vec2>) -> Self {
        let mut cumulative = vec![0.0];
        for w in points.windows(2) {
            cumulative.push(cumulative.last().copied().unwrap_or(0.0) + w[0].distance(w[1]));
        }
        Self { points, cumulative }
    }

    pub fn length(&self) -> f32 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// Position and unit tangent at arc length `s` (clamped to the path).
    pub fn at(&self, s: f32) -> (Vec2, Vec2) {
        let s = s.clamp(0.0, self.length());
        let i = self
            .cumulative
            .partition_point(|&c| c <= s)
            .clamp(1, self.points.len() - 1);
        let (a, b) = (self.points[i - 1], self.points[i]);
        let seg = self.cumulative[i] - self.cumulative[i - 1];
        let t = if seg > 0.0 {
            (s - self.cumulative[i - 1]) / seg
        } else {
            0.0
        };
        (a.lerp(b, t), (b - a).normalize_or_zero())
    }

    /// Arc length of the closest point to `p` and the distance to it.
    pub fn project(&self, p: Vec2) -> (f32, f32) {
        let mut best = (0.0, f32::INFINITY);
        for (i, w) in self.points.windows(2).enumerate() {
            let d = w[1] - w[0];
            let len2 = d.length_squared();
            let t = if len2 > 0.0 {
                ((p - w[0]).dot(d) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let dist = p.distance(w[0] + d * t);
            if dist < best.1 {
                best = (self.cumulative[i] + t * len2.sqrt(), dist);
            }
        }
        best
    }
}

/// Turn `heading` (radians) toward `target` by at most `max_turn`,
/// the short way round: headings turn smoothly and never snap.
pub fn turn_toward(heading: f32, target: f32, max_turn: f32) -> f32 {
    let diff = (target - heading + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
        - std::f32::consts::PI;
    heading + diff.clamp(-max_turn, max_turn)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_arc_length_and_projection() {
        let p = Path2::new(vec![
            Vec2::ZERO,
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
        ]);
        assert_eq!(p.length(), 20.0);
        let (pos, dir) = p.at(15.0);
        assert!(pos.distance(Vec2::new(10.0, 5.0)) < 1e-5 && dir.distance(Vec2::Y) < 1e-5);
        let (s, d) = p.project(Vec2::new(12.0, 4.0));
        assert!((s - 14.0).abs() < 1e-5 && (d - 2.0).abs() < 1e-5);
    }

    #[test]
    fn headings_take_the_short_way_and_are_rate_limited() {
        let h = turn_toward(3.0, -3.0, 0.1); // across the +-pi seam
        assert!((h - 3.1).abs() < 1e-6, "{h}");
        assert!((turn_toward(0.0, 0.05, 0.1) - 0.05).abs() < 1e-6);
    }
}
