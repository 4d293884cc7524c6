//! People step out of a car's way. Cars stop for people ahead of them in their lane
//! (`cars::drive_cars`); where people and cars share the paving (a shared street) a person can
//! still come alongside a car, beside its body rather than ahead of it, or step into its path
//! just ahead. Each step, a person inside a car's footprint and [`CLEARANCE`] round it, or in
//! the ground it covers in the next [`LOOK_AHEAD`] seconds, moves out across the car's axis, to
//! the side they are on, at most [`STEP_ASIDE_SPEED`]: a step aside, not a jump. And a person
//! clear of every car does not walk into one's ground: [`keep_clear`] slides their step along
//! it.

use glam::Vec2;

/// Room a person keeps from a car's side or end, metres (a shoulder and a little).
pub const CLEARANCE: f32 = 0.35;
/// How fast a person steps aside, m/s.
pub const STEP_ASIDE_SPEED: f32 = 2.0;
/// A car's half width, metres.
pub const CAR_HALF_WIDTH: f32 = 0.9;
/// People keep out of the ground a car will cover in this long, seconds.
pub const LOOK_AHEAD: f32 = 1.0;

/// A car on the ground: its centre, the unit direction it faces, its half length and how
/// far ahead of its front it will be in [`LOOK_AHEAD`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub centre: Vec2,
    pub along: Vec2,
    pub half_length: f32,
    pub ahead: f32,
}

impl Footprint {
    /// Facing `heading` (radians about +Y, 0 along +Z, as `Motion` keeps it), at `speed`.
    pub fn new(centre: Vec2, heading: f32, half_length: f32, speed: f32) -> Self {
        Self {
            centre,
            along: Vec2::new(heading.sin(), heading.cos()),
            half_length,
            ahead: speed.max(0.0) * LOOK_AHEAD,
        }
    }

    /// How far `p` must move across the car's axis to be clear of it (signed: positive to
    /// the car's left, `along.perp()`), or `None` where it is clear already.
    pub fn intrusion(&self, p: Vec2) -> Option<f32> {
        let d = p - self.centre;
        let (a, b) = (d.dot(self.along), d.dot(self.along.perp()));
        let half_width = CAR_HALF_WIDTH + CLEARANCE;
        let (back, front) = (
            -self.half_length - CLEARANCE,
            self.half_length + CLEARANCE + self.ahead,
        );
        if a <= back || a >= front || b.abs() >= half_width {
            return None;
        }
        Some(if b >= 0.0 {
            half_width - b
        } else {
            -half_width - b
        })
    }
}

/// A step from `from` to `to` that would take a person, clear of every car, into one's ground
/// (its body and the room kept round it) slides along it instead: only the part of the step
/// along the car's axis, or only across it, whichever stays clear and `ok` lets them stand on;
/// else they wait. Stepping aside moves people across a car's axis only, so one walking
/// straight at a car's end went on into it (on a piazza, at a standing car's back).
pub fn keep_clear(from: Vec2, to: Vec2, cars: &[Footprint], ok: impl Fn(Vec2) -> bool) -> Vec2 {
    let clear = |p: Vec2| cars.iter().all(|c| c.intrusion(p).is_none());
    if clear(to) || !clear(from) {
        return to;
    }
    let step = to - from;
    cars.iter()
        .find(|c| c.intrusion(to).is_some())
        .and_then(|c| {
            let along = c.along * step.dot(c.along);
            [from + along, from + (step - along)]
                .into_iter()
                .find(|&p| clear(p) && ok(p))
        })
        .unwrap_or(from)
}

/// `p` moved out of the cars' way by at most `max_step` (along the first car it is inside),
/// where `ok` says the new place may be stood on; `p` itself otherwise.
pub fn step_aside(p: Vec2, cars: &[Footprint], max_step: f32, ok: impl Fn(Vec2) -> bool) -> Vec2 {
    for car in cars {
        if let Some(out) = car.intrusion(p) {
            let step = out.clamp(-max_step, max_step);
            let to = p + car.along.perp() * step;
            if ok(to) {
                return to;
            }
            // The other side, if that one is not ground.
            let back = p - car.along.perp() * step;
            if ok(back) {
                return back;
            }
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_person_beside_a_car_steps_out_to_their_side_and_one_clear_stays() {
        // A car at the origin facing +z, 4.3 m long.
        let car = Footprint::new(Vec2::ZERO, 0.0, 2.15, 0.0);
        let cars = [car];
        // 1 m to the car's right (-x is its left: along (0, 1), perp (-1, 0)).
        let p = Vec2::new(1.0, 0.5);
        let q = step_aside(p, &cars, 0.2, |_| true);
        assert!((q - Vec2::new(1.2, 0.5)).length() < 1e-5, "{q}");
        // Step by step, clear of it and no farther.
        let mut r = p;
        for _ in 0..10 {
            r = step_aside(r, &cars, 0.2, |_| true);
        }
        assert!((r.x - (CAR_HALF_WIDTH + CLEARANCE)).abs() < 1e-5, "{r}");
        // Clear already: stays.
        let far = Vec2::new(2.0, 0.0);
        assert_eq!(step_aside(far, &cars, 0.2, |_| true), far);
        let ahead = Vec2::new(0.0, 3.0);
        assert_eq!(step_aside(ahead, &cars, 0.2, |_| true), ahead);
        // Walking straight at its back end: the step that would go in waits; a slanting one
        // slides along the car's end.
        let behind = Vec2::new(0.3, -2.6);
        let anywhere = |_: Vec2| true;
        let straight = behind + Vec2::new(0.0, 0.2);
        assert_eq!(keep_clear(behind, straight, &cars, anywhere), behind);
        let slanting = behind + Vec2::new(0.2, 0.2);
        let slid = keep_clear(behind, slanting, &cars, anywhere);
        assert!((slid - Vec2::new(0.5, -2.6)).length() < 1e-5, "{slid}");
        // Not onto ground they may not stand on: then they wait.
        assert_eq!(keep_clear(behind, slanting, &cars, |v| v.x < 0.4), behind);
        // Clear steps and people already inside (a car came at them) are left alone.
        let free = Vec2::new(3.0, 0.0);
        let on = free + Vec2::X * 0.1;
        assert_eq!(keep_clear(free, on, &cars, anywhere), on);
        let deeper = p + Vec2::Y * 0.1;
        assert_eq!(keep_clear(p, deeper, &cars, anywhere), deeper);
        // A wall on that side: the other way.
        let q = step_aside(p, &cars, 0.2, |v| v.x < 1.0);
        assert!(q.x < p.x, "{q}");
        // A moving car's path ahead is kept clear too: 2 m/s, a metre past its bumper.
        let moving = [Footprint::new(Vec2::ZERO, 0.0, 2.15, 2.0)];
        let in_path = Vec2::new(0.3, 3.5);
        assert_ne!(step_aside(in_path, &moving, 0.2, |_| true), in_path);
        assert_eq!(step_aside(in_path, &cars, 0.2, |_| true), in_path);
    }
}
