//! Spawning and removing agents: keep the crowd and the traffic at their target sizes.

use bevy::prelude::*;
use rand::Rng;

use super::components::{Car, Ground, Look, Motion, Pedestrian, SimClock, SimRng, SimSettings};
use super::movers::Path2;

/// Fill the scene at start-up: agents part-way along their trips, so the first frame is already
/// alive.
pub fn populate(
    mut commands: Commands,
    ground: Res<Ground>,
    settings: Res<SimSettings>,
    mut rng: ResMut<SimRng>,
) {
    let rng = &mut rng.0;
    if !ground.trips.is_empty() {
        for _ in 0..settings.pedestrians {
            let (a, b) = ground.trips[rng.random_range(0..ground.trips.len())];
            let start = a.lerp(b, rng.random_range(0.0..0.9));
            commands.spawn(pedestrian_bundle(rng, start, b));
        }
    }
    let mut placed: Vec<(usize, f32)> = Vec::new();
    for _ in 0..settings.cars * 20 {
        if placed.len() >= settings.cars || ground.lanes.is_empty() {
            break;
        }
        let lane = rng.random_range(0..ground.lanes.len());
        let s = rng.random_range(0.0..0.8) * ground.lanes[lane].length();
        if placed
            .iter()
            .all(|&(l, other)| l != lane || (other - s).abs() >= CAR_SPACING)
        {
            commands.spawn(car_bundle(
                rng,
                lane,
                &ground.lanes[lane],
                s,
                ground.lane_speed[lane],
            ));
            placed.push((lane, s));
        }
    }
}

/// Least distance between cars spawned on the same lane, metres.
const CAR_SPACING: f32 = 14.0;

/// Spawn one agent of a kind whenever it is below its target and its spawn interval has
/// passed, at an origin that is free.
pub fn spawn_agents(
    mut commands: Commands,
    ground: Res<Ground>,
    settings: Res<SimSettings>,
    mut rng: ResMut<SimRng>,
    mut clock: ResMut<SimClock>,
    time: Res<Time>,
    pedestrians: Query<&Motion, With<Pedestrian>>,
    cars: Query<&Car>,
) {
    let dt = time.delta_secs();
    clock.since_pedestrian_spawn += dt;
    clock.since_car_spawn += dt;
    let rng = &mut rng.0;
    if !ground.trips.is_empty()
        && pedestrians.iter().count() < settings.pedestrians
        && clock.since_pedestrian_spawn >= settings.spawn_interval
    {
        let (a, b) = ground.trips[rng.random_range(0..ground.trips.len())];
        // An occupied origin waits for the next step.
        if pedestrians.iter().all(|m| m.position.distance(a) >= 0.8) {
            commands.spawn(pedestrian_bundle(rng, a, b));
            clock.since_pedestrian_spawn = 0.0;
        }
    }
    if !ground.lanes.is_empty()
        && cars.iter().count() < settings.cars
        && clock.since_car_spawn >= 3.0 * settings.spawn_interval
    {
        let lane = rng.random_range(0..ground.lanes.len());
        if cars.iter().all(|c| c.lane != lane || c.s >= CAR_SPACING) {
            commands.spawn(car_bundle(
                rng,
                lane,
                &ground.lanes[lane],
                0.0,
                ground.lane_speed[lane],
            ));
            clock.since_car_spawn = 0.0;
        }
    }
}

fn pedestrian_bundle(rng: &mut impl Rng, start: Vec2, goal: Vec2) -> impl Bundle {
    let dir = (goal - start).normalize_or_zero();
    let speed = rng.random_range(1.1..1.55);
    let shirts = [
        Color::srgb(0.7, 0.15, 0.12),
        Color::srgb(0.15, 0.3, 0.6),
        Color::srgb(0.85, 0.8, 0.7),
        Color::srgb(0.2, 0.45, 0.25),
        Color::srgb(0.9, 0.6, 0.1),
        Color::srgb(0.3, 0.3, 0.32),
        Color::srgb(0.55, 0.3, 0.55),
        Color::srgb(0.95, 0.95, 0.95),
    ];
    let pants = [
        Color::srgb(0.1, 0.1, 0.12),
        Color::srgb(0.2, 0.25, 0.4),
        Color::srgb(0.35, 0.3, 0.25),
        Color::srgb(0.5, 0.5, 0.52),
    ];
    let shirt = shirts[rng.random_range(0..shirts.len())];
    let pant = pants[rng.random_range(0..pants.len())];
    let scale = rng.random_range(0.92..1.08);
    (
        Pedestrian {
            goal,
            speed,
            height: crate::agents::PEDESTRIAN_HEIGHT * scale,
        },
        Motion {
            position: start,
            velocity: dir * speed,
            heading: dir.x.atan2(dir.y),
        },
        Look {
            tint: [shirt, pant],
            scale,
        },
        Transform::default(),
        Visibility::default(),
    )
}

fn car_bundle(
    rng: &mut impl Rng,
    lane: usize,
    path: &Path2,
    s: f32,
    speed_limit: f32,
) -> impl Bundle {
    let (pos, dir) = path.at(s);
    let v_max = speed_limit * rng.random_range(0.8..1.0);
    let paints = [
        Color::srgb(0.6, 0.06, 0.05),
        Color::srgb(0.05, 0.15, 0.4),
        Color::srgb(0.85, 0.85, 0.85),
        Color::srgb(0.08, 0.08, 0.08),
        Color::srgb(0.45, 0.47, 0.5),
        Color::srgb(0.1, 0.35, 0.2),
    ];
    let paint = paints[rng.random_range(0..paints.len())];
    (
        Car { lane, s, v_max },
        Motion {
            position: pos,
            velocity: dir * v_max,
            heading: dir.x.atan2(dir.y),
        },
        Look {
            tint: [paint, paint],
            scale: 1.0,
        },
        Transform::default(),
        Visibility::default(),
    )
}

/// Remove pedestrians at their goal and cars at the end of their lane.
pub fn despawn_arrived(
    mut commands: Commands,
    ground: Res<Ground>,
    pedestrians: Query<(Entity, &Pedestrian, &Motion)>,
    cars: Query<(Entity, &Car)>,
) {
    for (e, p, m) in &pedestrians {
        if m.position.distance(p.goal) < 0.05 {
            commands.entity(e).despawn();
        }
    }
    for (e, c) in &cars {
        if c.s >= ground.lanes[c.lane].length() {
            commands.entity(e).despawn();
        }
    }
}
