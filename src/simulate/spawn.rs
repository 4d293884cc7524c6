//! Spawning and removing agents: keep the crowd and the traffic at their target sizes.

use bevy::prelude::*;
use rand::Rng;

use super::CAR_LENGTH;
use super::components::{
    AgentId, Born, Car, Dwelling, Look, Motion, Pedestrian, PreviousMotion, SimClock, SimRng,
    SimSettings, Stops, TrafficLights,
};
use super::eikonal::descent_direction;
use super::give_way::Footprint;
use super::ground::Ground;
use super::lights::TrafficLight;

/// The stops a person makes on ground with no goal out of view ([`Stops`]), at least and at
/// most: with 2-8 s at each, they stay 15-60 s on a sidewalk's few metres.
const STOPS: (u8, u8) = (2, 5);
/// Seconds a person stands at a stop, at least and at most.
const DWELL: (f32, f32) = (2.0, 8.0);
/// The most people standing at one goal at once (two meet there); one more who arrives walks
/// on at once. Without it the few goals of a short sidewalk held packed groups of five and six
/// (Havana's, KITTI's), which read as a queue rather than a street.
pub const STANDING_AT_A_GOAL: usize = 2;

/// Least distance between cars spawned on the same lane, metres.
pub(crate) const CAR_SPACING: f32 = 14.0;

/// One traffic light per crosswalk, each later one 9 s further into its cycle.
pub fn init_lights(mut commands: Commands, ground: Res<Ground>, settings: Res<SimSettings>) {
    let lights = (0..ground.crosswalks.len())
        .map(|i| {
            let mut light =
                TrafficLight::new(settings.timing, settings.light_offset + 9.0 * i as f32);
            light.mode = settings.lights;
            light
        })
        .collect();
    commands.insert_resource(TrafficLights(lights));
}

/// Fill the scene at start-up: people part-way along their way, cars spread along their lanes,
/// so that the first frame is already alive.
pub fn populate(
    mut commands: Commands,
    ground: Res<Ground>,
    settings: Res<SimSettings>,
    lights: Res<TrafficLights>,
    mut rng: ResMut<SimRng>,
    mut clock: ResMut<SimClock>,
) {
    let rng = &mut rng.0;
    let mut placed: Vec<Vec2> = Vec::new();
    if !ground.trips.is_empty() {
        let crowd = settings.pedestrians.min(ground.room);
        let attempts = crowd * 30;
        for attempt in 0..attempts {
            if placed.len() >= crowd {
                break;
            }
            // Room for one and a half people around each at first; a crowded scene (many
            // people on little ground, or trips that share their ways) takes them closer.
            let spacing = if attempt < attempts / 3 { 1.5 } else { 1.0 };
            let trip = ground.trips[rng.random_range(0..ground.trips.len())];
            // Not in the last quarter of the way: on a short trip that is the goal's doorstep,
            // and a person placed there arrives (and leaves) at the first step.
            let on_way = along_the_way(&ground, trip, rng.random_range(0.0..0.75));
            // Spread about the way, as people are (a crowd is not a single file); nearer the
            // way where the ground beside it is narrow.
            let off = Vec2::new(rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5));
            let at = [1.0, 0.5, 0.2, 0.0]
                .into_iter()
                .map(|f| on_way + off * f)
                .find(|&p| ground.crowd.is_walkable(p))
                .unwrap_or(on_way);
            // Not on a crosswalk people may not use now, and not on anyone.
            let red = ground
                .crowd
                .crossing_at(at)
                .is_some_and(|c| !lights.walk(c));
            let free = placed
                .iter()
                .all(|p| p.distance(at) >= spacing * settings.crowd.min_distance);
            if free && !red {
                commands.spawn(pedestrian_bundle(rng, &mut clock, &ground, at, trip.1));
                placed.push(at);
            }
        }
    }
    let mut cars: Vec<(usize, f32)> = Vec::new();
    let traffic = settings.cars.min(ground.traffic);
    for _ in 0..traffic * 20 {
        if cars.len() >= traffic || ground.lanes.is_empty() {
            break;
        }
        let lane = rng.random_range(0..ground.lanes.len());
        // Past the lane's entry (before it a car would stand big in plain view by the camera,
        // in the camera's own lane, even on its car's bonnet), within 80% of the rest.
        let Some(entry) = ground.lanes[lane].entry else {
            continue;
        };
        let rest = (ground.lanes[lane].path.length() - entry).max(0.0);
        let s = entry + rng.random_range(0.0..0.8) * rest;
        let on_crossing = ground.lanes[lane]
            .crossings
            .iter()
            .any(|c| s + CAR_SPACING > c.start && s - CAR_SPACING < c.end);
        if !on_crossing
            && clear_of_people(&ground, lane, s, &placed)
            && cars
                .iter()
                .all(|&(l, other)| l != lane || (other - s).abs() >= CAR_SPACING)
        {
            commands.spawn(car_bundle(rng, &mut clock, &ground, lane, s));
            cars.push((lane, s));
        }
    }
}

/// Whether a car placed at `s` along `lane` stands on nobody (its footprint and the room people
/// keep from it, as `give_way` measures it): on a shared street people walk its lane too, and
/// one placed under a car at the start had to step out of its body.
fn clear_of_people(ground: &Ground, lane: usize, s: f32, people: &[Vec2]) -> bool {
    let (centre, dir) = ground.lanes[lane].path.at(s);
    let car = Footprint::new(centre, dir.x.atan2(dir.y), 0.5 * CAR_LENGTH, 0.0);
    people.iter().all(|&p| car.intrusion(p).is_none())
}

/// A point on the way from `trip.0` to `trip.1`, a `fraction` of the way down the goal's field.
fn along_the_way(ground: &Ground, trip: (usize, usize), fraction: f32) -> Vec2 {
    let phi = &ground.static_potentials[trip.1];
    let grid = &ground.crowd.grid;
    let mut p = ground.goals[trip.0];
    let value = |p: Vec2| grid.index_of(p).map_or(f32::INFINITY, |k| phi[k]);
    let target = value(p) * (1.0 - fraction);
    for _ in 0..1000 {
        if value(p) <= target {
            break;
        }
        let d = descent_direction(grid, phi, p);
        let next = p + d * 0.2;
        if d == Vec2::ZERO || !ground.crowd.is_walkable(next) {
            break;
        }
        p = next;
    }
    p
}

/// Spawn one agent of a kind whenever it is below its target and its spawn interval has passed,
/// at an origin that is free: no one in its cell or the cells around it.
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
    let due = pedestrians.iter().count() < settings.pedestrians.min(ground.room)
        && clock.since_pedestrian_spawn * settings.spawn_rate >= 1.0;
    // People come into the photo from out of view, where their ground leaves it (the trips
    // sorted out only when someone is due, and each goal once).
    let arrivals: Vec<(usize, usize)> = if due {
        let comes: Vec<bool> = (0..ground.goals.len())
            .map(|g| ground.comes_and_goes(g))
            .collect();
        (ground.trips.iter())
            .filter(|t| comes[t.0])
            .copied()
            .collect()
    } else {
        Vec::new()
    };
    if !arrivals.is_empty() {
        let trip = arrivals[rng.random_range(0..arrivals.len())];
        let origin = ground.goals[trip.0];
        let reach = 1.5 * ground.crowd.grid.cell;
        let free = pedestrians.iter().all(|m| {
            let d = (m.position - origin).abs();
            d.x >= reach || d.y >= reach
        });
        // An occupied origin waits for the next step.
        if free {
            commands.spawn(pedestrian_bundle(rng, &mut clock, &ground, origin, trip.1));
            clock.since_pedestrian_spawn = 0.0;
        }
    }
    let entries: Vec<(usize, f32)> = (ground.lanes.iter().enumerate())
        .filter_map(|(i, l)| l.inflow.map(|s| (i, s)))
        .collect();
    if !entries.is_empty()
        && cars.iter().count() < settings.cars.min(ground.traffic)
        && clock.since_car_spawn * settings.car_rate >= 1.0
    {
        let (lane, at) = entries[rng.random_range(0..entries.len())];
        let people: Vec<Vec2> = pedestrians.iter().map(|m| m.position).collect();
        if clear_of_people(&ground, lane, at, &people)
            && cars
                .iter()
                .all(|c| c.lane != lane || (c.s - at).abs() >= CAR_SPACING)
        {
            commands.spawn(car_bundle(rng, &mut clock, &ground, lane, at));
            clock.since_car_spawn = 0.0;
        }
    }
}

fn pedestrian_bundle(
    rng: &mut impl Rng,
    clock: &mut SimClock,
    ground: &Ground,
    start: Vec2,
    goal: usize,
) -> impl Bundle {
    let speed = rng.random_range(1.1..1.55);
    // Albedos of real fabrics: lit by the photo's own light (which now matches it), a white
    // shirt reflects about two thirds of it, not all. Drawn as a street's clothes are: mostly
    // black, greys, navy, white and denim, now and then a muted colour (saturated ones made
    // every agent stand out from the photo's own people).
    let shirts = [
        Color::srgb(0.06, 0.06, 0.07),
        Color::srgb(0.06, 0.06, 0.07),
        Color::srgb(0.06, 0.06, 0.07),
        Color::srgb(0.2, 0.2, 0.22),
        Color::srgb(0.2, 0.2, 0.22),
        Color::srgb(0.72, 0.71, 0.68),
        Color::srgb(0.72, 0.71, 0.68),
        Color::srgb(0.48, 0.48, 0.48),
        Color::srgb(0.09, 0.12, 0.24),
        Color::srgb(0.09, 0.12, 0.24),
        Color::srgb(0.6, 0.53, 0.42),
        Color::srgb(0.27, 0.36, 0.5),
        Color::srgb(0.3, 0.32, 0.2),
        Color::srgb(0.4, 0.11, 0.13),
        Color::srgb(0.6, 0.2, 0.16),
        Color::srgb(0.62, 0.5, 0.2),
        Color::srgb(0.45, 0.55, 0.68),
    ];
    let pants = [
        Color::srgb(0.06, 0.06, 0.07),
        Color::srgb(0.06, 0.06, 0.07),
        Color::srgb(0.06, 0.06, 0.07),
        Color::srgb(0.12, 0.15, 0.26),
        Color::srgb(0.12, 0.15, 0.26),
        Color::srgb(0.25, 0.32, 0.45),
        Color::srgb(0.25, 0.32, 0.45),
        Color::srgb(0.35, 0.35, 0.36),
        Color::srgb(0.45, 0.4, 0.3),
        Color::srgb(0.25, 0.18, 0.12),
    ];
    let shirt = shirts[rng.random_range(0..shirts.len())];
    let pant = pants[rng.random_range(0..pants.len())];
    let scale = rng.random_range(0.92..1.08);
    let stops = Stops(rng.random_range(STOPS.0..=STOPS.1));
    (
        walker(ground, start, goal, speed, scale),
        stops,
        Look {
            tint: [shirt, pant],
            scale,
            variant: variant_of(clock.next_id),
        },
        ids(clock),
    )
}

/// A person at `start` walking to goal `goal` of the ground at free `speed`, scaled by `scale`
/// from the standard height; without a look or an id (for scripted scenes and tests).
pub fn walker(ground: &Ground, start: Vec2, goal: usize, speed: f32, scale: f32) -> impl Bundle {
    let goal_point = ground.goals[goal];
    let dir = (goal_point - start).normalize_or_zero();
    let motion = Motion {
        position: start,
        velocity: dir * speed,
        heading: dir.x.atan2(dir.y),
    };
    (
        Pedestrian {
            goal: goal_point,
            field: Some(goal),
            speed,
            height: crate::simulate::PEDESTRIAN_HEIGHT * scale,
        },
        motion,
        PreviousMotion(motion),
        Transform::default(),
        Visibility::default(),
    )
}

/// Which model an agent is drawn with, from its id: a hash, so that neighbours differ and the
/// simulation's random stream is not touched by how agents look.
fn variant_of(id: u64) -> u32 {
    let mut x = id.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    (x ^ (x >> 31)) as u32
}

fn ids(clock: &mut SimClock) -> (AgentId, Born) {
    clock.next_id += 1;
    (AgentId(clock.next_id - 1), Born(clock.time))
}

fn car_bundle(
    rng: &mut impl Rng,
    clock: &mut SimClock,
    ground: &Ground,
    lane: usize,
    s: f32,
) -> impl Bundle {
    let l = &ground.lanes[lane];
    let (pos, dir) = l.path.at(s);
    let v_max = l.speed_limit * rng.random_range(0.85..1.0);
    // As streets' cars are painted: mostly white, black, silver and grey.
    let paints = [
        Color::srgb(0.8, 0.8, 0.8),
        Color::srgb(0.8, 0.8, 0.8),
        Color::srgb(0.08, 0.08, 0.08),
        Color::srgb(0.08, 0.08, 0.08),
        Color::srgb(0.58, 0.6, 0.62),
        Color::srgb(0.58, 0.6, 0.62),
        Color::srgb(0.3, 0.31, 0.33),
        Color::srgb(0.05, 0.15, 0.4),
        Color::srgb(0.6, 0.06, 0.05),
        Color::srgb(0.1, 0.35, 0.2),
    ];
    let paint = paints[rng.random_range(0..paints.len())];
    let motion = Motion {
        position: pos,
        velocity: dir * v_max,
        heading: dir.x.atan2(dir.y),
    };
    (
        Car {
            lane,
            s,
            v: v_max,
            v_max,
            accel: 0.0,
        },
        motion,
        PreviousMotion(motion),
        Look {
            tint: [paint, paint],
            scale: 1.0,
            variant: variant_of(clock.next_id),
        },
        ids(clock),
        Transform::default(),
        Visibility::default(),
    )
}

/// People at their goal: gone where people come and go ([`Ground::comes_and_goes`]), else
/// standing there a while ([`Dwelling`], 2-8 s) and then walking on out of view. On ground
/// with no goal out of view, where the ground lingers ([`Ground::linger`]), a person with
/// [`Stops`] left stands and walks on to another of its goals instead of vanishing. Cars past
/// the end of their lane: gone.
pub fn despawn_arrived(
    mut commands: Commands,
    ground: Res<Ground>,
    settings: Res<SimSettings>,
    time: Res<Time>,
    mut rng: ResMut<SimRng>,
    mut pedestrians: Query<(
        Entity,
        &mut Pedestrian,
        &Motion,
        Option<&mut Dwelling>,
        Option<&mut Stops>,
    )>,
    cars: Query<(Entity, &Car)>,
) {
    let dt = time.delta_secs();
    let mut standing = vec![0usize; ground.goals.len()];
    for (_, p, _, dwelling, _) in &pedestrians {
        if let (Some(g), Some(_)) = (p.field, dwelling) {
            standing[g] += 1;
        }
    }
    for (e, mut p, m, dwelling, stops) in &mut pedestrians {
        if let Some(mut d) = dwelling {
            d.left -= dt;
            if d.left <= 0.0 {
                p.goal = ground.goals[d.next];
                p.field = Some(d.next);
                commands.entity(e).remove::<Dwelling>();
            }
            continue;
        }
        if m.position.distance(p.goal) >= settings.crowd.goal_radius {
            continue;
        }
        let next: Vec<usize> = match (p.field, stops) {
            (Some(g), _) if !ground.comes_and_goes(g) => ground.exits_from(g).collect(),
            (Some(g), Some(mut stops)) if ground.linger && !ground.hidden[g] && stops.0 > 0 => {
                stops.0 -= 1;
                ground.stops_from(g).collect()
            }
            _ => Vec::new(),
        };
        if next.is_empty() {
            commands.entity(e).despawn();
            continue;
        }
        let next = next[rng.0.random_range(0..next.len())];
        match p.field {
            Some(g) if standing[g] < STANDING_AT_A_GOAL => {
                standing[g] += 1;
                let left = rng.0.random_range(DWELL.0..DWELL.1);
                commands.entity(e).insert(Dwelling { left, next });
            }
            _ => {
                p.goal = ground.goals[next];
                p.field = Some(next);
            }
        }
    }
    for (e, c) in &cars {
        if c.s >= ground.lanes[c.lane].path.length() {
            commands.entity(e).despawn();
        }
    }
}
