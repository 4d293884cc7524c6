//! [`SimulationPlugin`]: agents move on the reconstructed ground on a fixed step.
//!
//! Steps, each a system set in `FixedUpdate`, in this order ([`SimSystems`]):
//! 0. `Startup`: fill the scene with agents part-way along their trips.
//! 1. `Spawn`: keep the crowd and traffic at their targets.
//! 2. `Steer`: choose each agent's velocity (pedestrians: straight to the goal; cars: lane
//!    following with stopping distance to the car or person ahead).
//! 3. `Move`: integrate positions and turn headings smoothly.
//! 4. `Despawn`: remove agents that arrived.
//!
//! The rate is `Time<Fixed>`'s; recording sets it so that every frame is a whole number of steps.

use bevy::prelude::*;

use super::components::{Car, Ground, Motion, Pedestrian, SimClock, SimRng, SimSettings};
use super::movers::{follow_speed, turn_toward, walk_step};
use super::spawn::{despawn_arrived, populate, spawn_agents};

#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum SimSystems {
    Spawn,
    Steer,
    Move,
    Despawn,
}

/// Needs the [`Ground`] resource (from the scene) and optionally [`SimSettings`] and a seed.
pub struct SimulationPlugin {
    pub seed: u64,
}

impl Plugin for SimulationPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(SimRng::new(self.seed))
            .init_resource::<SimSettings>()
            .init_resource::<SimClock>()
            .add_systems(Startup, populate)
            .configure_sets(
                FixedUpdate,
                (
                    SimSystems::Spawn,
                    SimSystems::Steer,
                    SimSystems::Move,
                    SimSystems::Despawn,
                )
                    .chain(),
            )
            .add_systems(
                FixedUpdate,
                (
                    spawn_agents.in_set(SimSystems::Spawn),
                    (steer_pedestrians, drive_cars).in_set(SimSystems::Steer),
                    integrate.in_set(SimSystems::Move),
                    (despawn_arrived, tick_clock).in_set(SimSystems::Despawn),
                ),
            );
    }
}

fn steer_pedestrians(mut q: Query<(&Pedestrian, &mut Motion)>) {
    for (p, mut m) in &mut q {
        let to_goal = p.goal - m.position;
        m.velocity = to_goal.normalize_or_zero() * p.speed;
    }
}

/// Lane following: the gap ahead is to the next car on the lane or to a person on it.
fn drive_cars(
    ground: Res<Ground>,
    settings: Res<SimSettings>,
    time: Res<Time>,
    mut cars: Query<(Entity, &mut Car, &mut Motion), Without<Pedestrian>>,
    pedestrians: Query<&Motion, With<Pedestrian>>,
) {
    let dt = time.delta_secs();
    let snapshot: Vec<(Entity, usize, f32)> =
        cars.iter().map(|(e, c, _)| (e, c.lane, c.s)).collect();
    let people: Vec<Vec2> = pedestrians.iter().map(|m| m.position).collect();
    const CAR_LENGTH: f32 = crate::agents::CAR_LENGTH;
    for (e, car, mut m) in &mut cars {
        let lane = &ground.lanes[car.lane];
        let mut gap = f32::INFINITY;
        for &(other, l, s) in &snapshot {
            if other != e && l == car.lane && s > car.s {
                gap = gap.min(s - car.s - CAR_LENGTH);
            }
        }
        for &p in &people {
            let (s, lateral) = lane.project(p);
            if lateral < 1.7 && s > car.s && s - car.s < 40.0 {
                gap = gap.min(s - car.s - 0.5 * CAR_LENGTH - 0.5);
            }
        }
        let v = follow_speed(m.speed(), car.v_max, gap, dt, &settings.following);
        let (_, dir) = lane.at(car.s);
        m.velocity = dir * v;
    }
}

/// Move every agent by its velocity; headings follow the velocity, rate-limited.
fn integrate(
    time: Res<Time>,
    ground: Res<Ground>,
    mut q: Query<(&mut Motion, Option<&Pedestrian>, Option<&mut Car>)>,
) {
    let dt = time.delta_secs();
    for (mut m, ped, car) in &mut q {
        let v = m.velocity;
        if let Some(p) = ped {
            m.position = walk_step(m.position, p.goal, v.length(), dt).0;
        } else if let Some(mut c) = car {
            c.s += v.length() * dt;
            m.position = ground.lanes[c.lane].at(c.s).0;
        }
        if v.length_squared() > 1e-6 {
            let target = v.x.atan2(v.y);
            m.heading = turn_toward(m.heading, target, 4.0 * dt);
        }
    }
}

fn tick_clock(mut clock: ResMut<SimClock>) {
    clock.steps += 1;
}
