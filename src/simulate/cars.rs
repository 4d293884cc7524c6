//! Traffic systems: lights on their timers, cars following their lanes ([`super::traffic`]).

use bevy::prelude::*;

use super::CAR_LENGTH;
use super::components::{Car, Motion, Pedestrian, SimSettings, TrafficLights};
use super::give_way::{CAR_HALF_WIDTH, CLEARANCE};
use super::ground::Ground;
use super::movers::turn_toward;
use super::traffic::{Ahead, advance, idm_acceleration, must_stop_at_crosswalk};
use crate::scene::street::SHARED_CLEARANCE;

/// People this near a lane's centreline are in the way of its cars, metres: the ground the
/// car sweeps and the room people keep from its side (`give_way`), and a little. Farther out a
/// person is passed: on a shared street people keep [`SHARED_CLEARANCE`] from the
/// lane and stand there at their stops, and a wider corridor had a car wait behind them for
/// good (Lund 21 with another label map: 2.5 m driven in a minute).
const IN_LANE: f32 = CAR_HALF_WIDTH + CLEARANCE + 0.1;
// People keeping to a shared street's edges never hold up its car.
const _: () = assert!(IN_LANE < SHARED_CLEARANCE);
/// How far ahead drivers watch for people, metres.
const WATCH: f32 = 40.0;

pub fn tick_lights(time: Res<Time>, settings: Res<SimSettings>, mut lights: ResMut<TrafficLights>) {
    for light in &mut lights.0 {
        light.mode = settings.lights;
        light.step(time.delta_secs());
    }
}

/// Each car's acceleration from what is ahead on its lane: the next car, a person in the way,
/// a crosswalk it must stop before.
pub fn drive_cars(
    ground: Res<Ground>,
    settings: Res<SimSettings>,
    lights: Res<TrafficLights>,
    mut cars: Query<(Entity, &mut Car)>,
    pedestrians: Query<&Motion, With<Pedestrian>>,
) {
    let snapshot: Vec<(Entity, usize, f32, f32)> =
        cars.iter().map(|(e, c)| (e, c.lane, c.s, c.v)).collect();
    let people: Vec<Vec2> = pedestrians.iter().map(|m| m.position).collect();
    let idm = &settings.idm;
    for (e, mut car) in &mut cars {
        let lane = &ground.lanes[car.lane];
        let front = car.s + 0.5 * CAR_LENGTH;
        // The nearest car ahead on the lane (ties broken by entity, so two never both lead).
        let leader = snapshot
            .iter()
            .filter(|&&(o, l, s, _)| {
                o != e && l == car.lane && (s > car.s || (s == car.s && o > e))
            })
            .min_by(|a, b| a.2.total_cmp(&b.2));
        let mut ahead = leader.map_or(Ahead::FREE, |&(_, _, s, v)| Ahead {
            gap: s - car.s - CAR_LENGTH,
            speed: v,
        });
        for &p in &people {
            let (s, lateral) = lane.path.project(p);
            if lateral < IN_LANE && s > front - 0.5 && s - front < WATCH {
                ahead = ahead.min(Ahead::standing(s - front - 0.5));
            }
        }
        for c in lane.crossings.iter().filter(|c| c.end > front) {
            let room_beyond = leader.is_none_or(|&(_, _, s, v)| {
                v > 3.0 || s - 0.5 * CAR_LENGTH - c.end >= CAR_LENGTH + idm.min_gap
            });
            let signal = lights.0.get(c.light).map(|l| l.cars());
            if let Some(signal) = signal
                && must_stop_at_crosswalk(signal, c.start - front, car.v, room_beyond, idm)
            {
                ahead = ahead.min(Ahead::standing(c.start - front));
            }
        }
        car.accel = idm_acceleration(car.v, car.v_max, ahead, idm);
    }
}

/// Integrate each car along its lane.
pub fn move_cars(ground: Res<Ground>, time: Res<Time>, mut cars: Query<(&mut Car, &mut Motion)>) {
    let dt = time.delta_secs();
    for (mut car, mut m) in &mut cars {
        let (v, ds) = advance(car.v, car.accel, dt);
        car.v = v;
        car.s += ds;
        let (pos, dir) = ground.lanes[car.lane].path.at(car.s);
        m.position = pos;
        m.velocity = dir * v;
        m.heading = turn_toward(m.heading, dir.x.atan2(dir.y), 2.0 * dt);
    }
}
