//! The crowd's systems: thin wrappers that move data between the ECS and [`super::crowd`].

use bevy::prelude::*;

use super::CAR_LENGTH;
use super::components::{
    Car, CrowdFields, Dwelling, Motion, Pedestrian, SimClock, SimSettings, TrafficLights,
};
use super::crowd::{
    Buckets, Neighbour, potentials, separate, splat_density, steer, step_within, unit_cost,
};
use super::give_way::{Footprint, STEP_ASIDE_SPEED, keep_clear, step_aside};
use super::ground::Ground;
use super::movers::turn_toward;

/// A goal whose potential field is solved over the whole ground every step, whether anyone
/// walks to it or not (for the debug overlay, which draws it).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct ShowField(pub Option<usize>);

/// How fast people turn, radians per second.
const TURN_RATE: f32 = 5.0;

/// Density, unit cost and a potential for every goal someone walks to.
pub fn update_fields(
    ground: Res<Ground>,
    settings: Res<SimSettings>,
    pedestrians: Query<(&Pedestrian, &Motion)>,
    mut fields: ResMut<CrowdFields>,
    clock: Res<SimClock>,
    show: Option<Res<ShowField>>,
) {
    let shown = show.and_then(|s| s.0).filter(|&g| g < ground.goals.len());
    let map = &ground.crowd;
    let positions: Vec<Vec2> = pedestrians.iter().map(|(_, m)| m.position).collect();
    fields.density = splat_density(&map.grid, &positions, settings.crowd.kernel);
    fields.cost = unit_cost(map, &fields.density, &settings.crowd);
    let mut in_use: Vec<usize> = pedestrians
        .iter()
        .filter_map(|(p, _)| p.field)
        .filter(|&g| g < ground.goals.len())
        .chain(shown)
        .collect();
    in_use.sort_unstable();
    in_use.dedup();
    let mut walkers: Vec<Vec<Vec2>> = vec![Vec::new(); in_use.len()];
    for (p, m) in &pedestrians {
        if let Some(i) = p.field.and_then(|g| in_use.binary_search(&g).ok()) {
            walkers[i].push(m.position);
        }
    }
    // Fields are re-solved in turn, each every `field_refresh` steps, and at once where one is
    // missing or does not reach one of its walkers (a newcomer); the shown one every step.
    let refresh = settings.field_refresh.max(1) as u64;
    let mut old = std::mem::take(&mut fields.potentials);
    let due: Vec<bool> = in_use
        .iter()
        .zip(&walkers)
        .map(|(&g, w)| {
            let Some(Some(phi)) = old.get(g) else {
                return true;
            };
            shown == Some(g)
                || (clock.steps + g as u64).is_multiple_of(refresh)
                || w.iter().any(|&p| {
                    map.grid
                        .bilinear(p)
                        .any(|(k, _)| map.walkable[k] && !phi[k].is_finite())
                })
        })
        .collect();
    let (mut points, mut near) = (Vec::new(), Vec::new());
    for (i, &g) in in_use.iter().enumerate() {
        if due[i] {
            points.push(ground.goals[g]);
            // The shown field is solved everywhere (no walkers to stop at).
            near.push(if shown == Some(g) {
                Vec::new()
            } else {
                std::mem::take(&mut walkers[i])
            });
        }
    }
    let mut solved = potentials(&map.grid, &fields.cost, &points, &near).into_iter();
    fields.potentials = vec![None; ground.goals.len()];
    for (i, &g) in in_use.iter().enumerate() {
        fields.potentials[g] = if due[i] {
            solved.next()
        } else {
            old.get_mut(g).and_then(Option::take)
        };
    }
}

/// Each person's velocity: down their goal's field at the local crowd speed.
pub fn steer_pedestrians(
    ground: Res<Ground>,
    settings: Res<SimSettings>,
    fields: Res<CrowdFields>,
    lights: Res<TrafficLights>,
    time: Res<Time>,
    mut pedestrians: Query<(&Pedestrian, &mut Motion, Has<Dwelling>)>,
) {
    let dt = time.delta_secs();
    let others: Vec<Neighbour> = pedestrians
        .iter()
        .map(|(_, m, _)| Neighbour {
            position: m.position,
            velocity: m.velocity,
        })
        .collect();
    let points: Vec<Vec2> = others.iter().map(|n| n.position).collect();
    let buckets = Buckets::new(&points, settings.crowd.avoid_distance);
    let walk = |c: u16| lights.walk(c);
    for (i, (p, mut m, dwelling)) in pedestrians.iter_mut().enumerate() {
        if dwelling {
            m.velocity = Vec2::ZERO;
            continue;
        }
        let phi = p.field.and_then(|g| fields.potentials.get(g)?.as_ref());
        m.velocity = match phi {
            Some(phi) if fields.density.len() == ground.crowd.grid.len() => steer(
                &ground.crowd,
                &fields.density,
                phi,
                m.position,
                p.goal,
                p.speed,
                buckets
                    .near(m.position)
                    .filter(|&j| j != i)
                    .map(|j| others[j]),
                &walk,
                dt,
                &settings.crowd,
            ),
            _ => (p.goal - m.position).normalize_or_zero() * p.speed,
        };
    }
}

/// Step everyone, keep them apart, out of cars' way and on walkable ground, and turn them
/// toward where they go.
pub fn move_pedestrians(
    ground: Res<Ground>,
    settings: Res<SimSettings>,
    lights: Res<TrafficLights>,
    time: Res<Time>,
    mut pedestrians: Query<(&Pedestrian, &mut Motion)>,
    cars: Query<&Motion, (With<Car>, Without<Pedestrian>)>,
) {
    let dt = time.delta_secs();
    if dt <= 0.0 {
        return;
    }
    let map = &ground.crowd;
    let walk = |c: u16| lights.walk(c);
    // People placed by hand off the crowd's map (no field) move freely.
    let on_map: Vec<bool> = pedestrians
        .iter()
        .map(|(p, m)| p.field.is_some() && map.is_walkable(m.position))
        .collect();
    let before: Vec<Vec2> = pedestrians.iter().map(|(_, m)| m.position).collect();
    let mut after: Vec<Vec2> = pedestrians
        .iter()
        .zip(&on_map)
        .map(|((_, m), &on)| {
            let step = m.velocity * dt;
            if on {
                step_within(map, m.position, step, &walk)
            } else {
                m.position + step
            }
        })
        .collect();
    let mut mapped: Vec<Vec2> = after
        .iter()
        .zip(&on_map)
        .filter(|(_, on)| **on)
        .map(|(p, _)| *p)
        .collect();
    separate(map, &mut mapped, settings.crowd.min_distance, &walk);
    let footprints: Vec<Footprint> = cars
        .iter()
        .map(|m| Footprint::new(m.position, m.heading, 0.5 * CAR_LENGTH, m.speed()))
        .collect();
    if !footprints.is_empty() {
        let max_step = STEP_ASIDE_SPEED * dt;
        let from: Vec<Vec2> = before
            .iter()
            .zip(&on_map)
            .filter(|(_, on)| **on)
            .map(|(p, _)| *p)
            .collect();
        for (p, &from) in mapped.iter_mut().zip(&from) {
            *p = keep_clear(from, *p, &footprints, |q| map.is_walkable(q));
            *p = step_aside(*p, &footprints, max_step, |q| map.is_walkable(q));
        }
    }
    let mut it = mapped.into_iter();
    for (p, on) in after.iter_mut().zip(&on_map) {
        if *on {
            *p = it.next().unwrap_or(*p);
        }
    }
    for (i, (_, mut m)) in pedestrians.iter_mut().enumerate() {
        let wanted = m.velocity;
        m.position = after[i];
        m.velocity = (after[i] - before[i]) / dt;
        // Face where they mean to go (a push does not turn anyone round).
        if wanted.length_squared() > 0.01 {
            let target = wanted.x.atan2(wanted.y);
            m.heading = turn_toward(m.heading, target, TURN_RATE * dt);
        }
    }
}
