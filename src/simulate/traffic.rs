//! Car following and crosswalks, as plain functions.
//!
//! The Intelligent Driver Model (Treiber, Hennecke and Helbing 2000) keeps the behaviours of
//! the paper's Algorithm 2 (slow down when the gap to the car or red crosswalk ahead is below
//! what stopping needs, else speed up to v_max) with smooth, collision-free accelerations:
//! a = a_max [1 - (v/v0)^4 - (s*/s)^2], s* = s0 + v T + v dv / (2 sqrt(a_max b)).
//! A red (or amber) crosswalk is a standing obstacle at its near edge unless the car can no
//! longer stop comfortably before it (it was committed on green); a crosswalk with no room for
//! the car beyond it is an obstacle on any light, so that no car ever stops on it.

use super::lights::CarSignal;

/// Driver parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Idm {
    /// Maximum acceleration a_max and comfortable deceleration b, m/s^2.
    pub accel: f32,
    pub brake: f32,
    /// The hardest braking physically possible, m/s^2.
    pub max_brake: f32,
    /// Standstill gap s0, metres, and time headway T, seconds.
    pub min_gap: f32,
    pub headway: f32,
}

impl Default for Idm {
    fn default() -> Self {
        Self {
            accel: 1.5,
            brake: 2.5,
            max_brake: 8.0,
            min_gap: 2.0,
            headway: 1.2,
        }
    }
}

/// What is ahead of a car: bumper-to-obstacle gap (metres, infinite for free road) and the
/// obstacle's speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ahead {
    pub gap: f32,
    pub speed: f32,
}

impl Ahead {
    pub const FREE: Ahead = Ahead {
        gap: f32::INFINITY,
        speed: 0.0,
    };

    pub fn standing(gap: f32) -> Self {
        Self { gap, speed: 0.0 }
    }

    /// The nearer of two.
    pub fn min(self, other: Ahead) -> Ahead {
        if other.gap < self.gap { other } else { self }
    }
}

/// IDM acceleration of a car at `v` with desired speed `v0`.
pub fn idm_acceleration(v: f32, v0: f32, ahead: Ahead, p: &Idm) -> f32 {
    let free = 1.0 - (v / v0.max(0.1)).powi(4);
    let interaction = if ahead.gap.is_finite() {
        let dv = v - ahead.speed;
        let s_star =
            p.min_gap + (v * p.headway + v * dv / (2.0 * (p.accel * p.brake).sqrt())).max(0.0);
        (s_star / ahead.gap.max(0.05)).powi(2)
    } else {
        0.0
    };
    (p.accel * (free - interaction)).max(-p.max_brake)
}

/// New speed and distance covered over `dt` at acceleration `a` (never reversing: a car that
/// would stop within the step stops where it stops).
pub fn advance(v: f32, a: f32, dt: f32) -> (f32, f32) {
    let v_new = v + a * dt;
    if v_new >= 0.0 {
        (v_new, 0.5 * (v + v_new) * dt)
    } else {
        (0.0, v * v / (2.0 * -a))
    }
}

/// Whether a car `gap` metres before a crosswalk (front bumper to its near edge) treats it as
/// a standing obstacle. `room_beyond`: whether there is space for the car past the crosswalk.
pub fn must_stop_at_crosswalk(
    signal: CarSignal,
    gap: f32,
    v: f32,
    room_beyond: bool,
    p: &Idm,
) -> bool {
    if gap < 0.0 {
        return false; // already on it: clear it
    }
    if !room_beyond {
        return true;
    }
    match signal {
        CarSignal::Green => false,
        // Stop if it can be done without braking harder than comfortable (a little more
        // than b: the dilemma-zone rule).
        CarSignal::Amber | CarSignal::Red => {
            let room = (gap - 0.5 * p.min_gap).max(0.01);
            v * v / (2.0 * room) <= 1.6 * p.brake
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive(v0: f32, mut x: f32, mut v: f32, obstacle: f32, secs: f32) -> (f32, f32, f32) {
        let p = Idm::default();
        let dt = 1.0 / 60.0;
        let mut min_gap = f32::INFINITY;
        for _ in 0..(secs / dt) as usize {
            let a = idm_acceleration(v, v0, Ahead::standing(obstacle - x), &p);
            let (nv, ds) = advance(v, a, dt);
            v = nv;
            x += ds;
            min_gap = min_gap.min(obstacle - x);
            assert!(v >= 0.0 && v.is_finite());
        }
        (x, v, min_gap)
    }

    #[test]
    fn free_road_reaches_the_desired_speed() {
        let (_, v, _) = drive(12.0, 0.0, 0.0, f32::INFINITY, 40.0);
        assert!((v - 12.0).abs() < 0.3, "{v}");
    }

    #[test]
    fn a_car_stops_before_a_standing_obstacle_at_the_standstill_gap() {
        let (x, v, min_gap) = drive(13.0, 0.0, 13.0, 120.0, 60.0);
        let s0 = Idm::default().min_gap;
        assert!(v < 0.05, "still at {v}");
        assert!(min_gap > 0.5 * s0, "came within {min_gap}");
        assert!((120.0 - x - s0).abs() < 0.6, "stopped {} before", 120.0 - x);
    }

    #[test]
    fn cars_in_the_dilemma_zone_go_on_and_others_stop() {
        let p = Idm::default();
        // 13 m/s, 10 m before the line: stopping needs 8.5 m/s^2, more than comfortable.
        assert!(!must_stop_at_crosswalk(
            CarSignal::Amber,
            10.0,
            13.0,
            true,
            &p
        ));
        assert!(must_stop_at_crosswalk(
            CarSignal::Amber,
            60.0,
            13.0,
            true,
            &p
        ));
        assert!(must_stop_at_crosswalk(CarSignal::Red, 3.0, 0.0, true, &p));
        assert!(!must_stop_at_crosswalk(
            CarSignal::Green,
            3.0,
            10.0,
            true,
            &p
        ));
        // On green, but the queue beyond leaves no room: wait before it.
        assert!(must_stop_at_crosswalk(
            CarSignal::Green,
            3.0,
            1.0,
            false,
            &p
        ));
        // Already on it: go on whatever the light says.
        assert!(!must_stop_at_crosswalk(
            CarSignal::Red,
            -1.0,
            5.0,
            false,
            &p
        ));
    }

    #[test]
    fn acceleration_is_bounded_everywhere() {
        let p = Idm::default();
        for vi in 0..=60 {
            for gi in 0..=400 {
                for si in 0..=6 {
                    let (v, gap, s) = (vi as f32 * 0.5, gi as f32 * 0.25, si as f32 * 2.0);
                    let a = idm_acceleration(v, 13.0, Ahead { gap, speed: s }, &p);
                    assert!(
                        a.is_finite() && a >= -p.max_brake && a <= p.accel,
                        "{v} {gap} {s}: {a}"
                    );
                }
            }
        }
    }
}
