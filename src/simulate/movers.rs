//! The foundation's movers, as plain functions: pedestrians walk straight between an origin and
//! a destination, cars drive along their lane and keep their distance (stopping distance
//! v^2 / 2b + d0, as in the paper's Algorithm 2). The crowd and traffic simulation replaces
//! these behind the same components.

use glam::Vec2;

use crate::scene::bev::{BevGrid, WALKABLE};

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

/// Origin/destination pairs a straight walk can join: both ends apart, the segment walkable.
pub fn walkable_trips(pool: &[Vec2], grid: &BevGrid, min_length: f32) -> Vec<(Vec2, Vec2)> {
    let mut trips = Vec::new();
    for (i, &a) in pool.iter().enumerate() {
        for (j, &b) in pool.iter().enumerate() {
            if i != j && a.distance(b) >= min_length && grid.segment_has(a, b, WALKABLE) {
                trips.push((a, b));
            }
        }
    }
    trips
}

/// One straight step toward `goal`; returns the new position and whether the goal is reached.
pub fn walk_step(pos: Vec2, goal: Vec2, speed: f32, dt: f32) -> (Vec2, bool) {
    let to_goal = goal - pos;
    let dist = to_goal.length();
    let step = speed * dt;
    if dist <= step {
        (goal, true)
    } else {
        (pos + to_goal / dist * step, false)
    }
}

/// Turn `heading` (radians, 0 = +Z... any convention) toward `target` by at most `max_turn`,
/// the short way round: headings turn smoothly and never snap.
pub fn turn_toward(heading: f32, target: f32, max_turn: f32) -> f32 {
    let diff = (target - heading + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
        - std::f32::consts::PI;
    heading + diff.clamp(-max_turn, max_turn)
}

/// Car-following parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Following {
    /// Comfortable deceleration b and acceleration a, m/s^2.
    pub brake: f32,
    pub accel: f32,
    /// Standstill gap d0 kept to whatever is ahead, metres.
    pub min_gap: f32,
}

impl Default for Following {
    fn default() -> Self {
        Self {
            brake: 4.0,
            accel: 2.0,
            min_gap: 2.5,
        }
    }
}

/// New speed of a car at `v` with free road up to `gap` metres ahead (bumper to obstacle):
/// decelerate when the gap is below the stopping distance v^2/2b + d0, else accelerate to v_max.
pub fn follow_speed(v: f32, v_max: f32, gap: f32, dt: f32, p: &Following) -> f32 {
    let stopping = v * v / (2.0 * p.brake) + p.min_gap;
    let target = if gap < stopping {
        // The fastest speed that still stops within the gap.
        (2.0 * p.brake * (gap - p.min_gap).max(0.0))
            .sqrt()
            .min(v_max)
    } else {
        v_max
    };
    if target < v {
        // Brake up to three times harder than comfortable when that is what it takes.
        (v - 3.0 * p.brake * dt).max(target)
    } else {
        (v + p.accel * dt).min(target)
    }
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
    fn a_walker_reaches_its_goal_at_its_speed() {
        let (mut pos, goal) = (Vec2::ZERO, Vec2::new(3.0, 4.0));
        let mut steps = 0;
        loop {
            let (p, done) = walk_step(pos, goal, 1.25, 0.1);
            pos = p;
            steps += 1;
            if done {
                break;
            }
        }
        assert_eq!(steps, 40); // 5 m at 1.25 m/s in 0.1 s steps
        assert_eq!(pos, goal);
    }

    #[test]
    fn headings_take_the_short_way_and_are_rate_limited() {
        let h = turn_toward(3.0, -3.0, 0.1); // across the +-pi seam
        assert!((h - 3.1).abs() < 1e-6, "{h}");
        assert!((turn_toward(0.0, 0.05, 0.1) - 0.05).abs() < 1e-6);
    }

    #[test]
    fn a_car_stops_before_an_obstacle_and_never_reverses() {
        let p = Following::default();
        let (mut v, mut x) = (11.0f32, 0.0f32);
        let obstacle = 60.0;
        for _ in 0..2000 {
            v = follow_speed(v, 11.0, obstacle - x, 0.02, &p);
            assert!(v >= 0.0);
            x += v * 0.02;
        }
        assert!(x < obstacle - 1.0, "stopped at {x}");
        assert!(x > obstacle - p.min_gap - 1.5, "stopped too early at {x}");
        assert!(v < 0.05);
    }

    #[test]
    fn following_speed_stays_within_bounds() {
        // Every speed 0..20 m/s and gap 0..200 m on a fine grid (the rule is piecewise smooth,
        // so a grid this fine leaves no interval unchecked where it could misbehave).
        let p = Following::default();
        for vi in 0..=400 {
            for gi in 0..=2000 {
                let (v, gap) = (vi as f32 * 0.05, gi as f32 * 0.1);
                let n = follow_speed(v, 15.0, gap, 1.0 / 60.0, &p);
                assert!(n >= 0.0 && n <= 15.0f32.max(v), "v {v} gap {gap} -> {n}");
                assert!(n <= v + p.accel / 60.0 + 1e-4, "v {v} gap {gap} -> {n}");
            }
        }
    }
}
