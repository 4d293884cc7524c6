//! [`SimulationPlugin`]: pedestrians and cars move on the reconstructed ground on a fixed step.
//!
//! `Startup`: one traffic light per crosswalk, and the scene filled with agents part-way along
//! their way. Then each step, in `FixedUpdate`, these system sets in order ([`SimSystems`]):
//! 1. `Spawn`: remember last step's motion (for drawing between steps), advance the lights,
//!    keep the crowd and traffic at their targets.
//! 2. `Fields`: crowd density, unit cost, and a potential field per goal in use (fast marching).
//! 3. `Steer`: pedestrians' velocities down their fields; cars' accelerations (IDM) from the
//!    car, person or red crosswalk ahead.
//! 4. `Move`: integrate; keep people apart and on walkable ground; turn headings smoothly.
//! 5. `Despawn`: remove agents that arrived; count the step.
//!
//! The rate is `Time<Fixed>`'s; recording sets it so that every frame is a whole number of
//! steps. The same seed gives the same run bit for bit.

use bevy::prelude::*;

use super::cars::{drive_cars, move_cars, tick_lights};
use super::components::{
    CrowdFields, Motion, PreviousMotion, SimClock, SimRng, SimSettings, TrafficLights,
};
use super::pedestrians::{move_pedestrians, steer_pedestrians, update_fields};
use super::spawn::{despawn_arrived, init_lights, populate, spawn_agents};

#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum SimSystems {
    Spawn,
    Fields,
    Steer,
    Move,
    Despawn,
}

/// Needs the [`super::Ground`] resource (from the scene) and optionally [`SimSettings`].
pub struct SimulationPlugin {
    pub seed: u64,
}

impl Plugin for SimulationPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(SimRng::new(self.seed))
            .init_resource::<SimSettings>()
            .init_resource::<SimClock>()
            .init_resource::<CrowdFields>()
            .init_resource::<TrafficLights>()
            .add_systems(Startup, (init_lights, populate).chain())
            .configure_sets(
                FixedUpdate,
                (
                    SimSystems::Spawn,
                    SimSystems::Fields,
                    SimSystems::Steer,
                    SimSystems::Move,
                    SimSystems::Despawn,
                )
                    .chain(),
            )
            .add_systems(
                FixedUpdate,
                (
                    (remember_motion, tick_lights, spawn_agents)
                        .chain()
                        .in_set(SimSystems::Spawn),
                    update_fields.in_set(SimSystems::Fields),
                    (steer_pedestrians, drive_cars).in_set(SimSystems::Steer),
                    (move_pedestrians, move_cars).in_set(SimSystems::Move),
                    (despawn_arrived, tick_clock).in_set(SimSystems::Despawn),
                ),
            );
    }
}

fn remember_motion(mut q: Query<(&Motion, &mut PreviousMotion)>) {
    for (m, mut prev) in &mut q {
        prev.0 = *m;
    }
}

fn tick_clock(time: Res<Time>, mut clock: ResMut<SimClock>) {
    clock.steps += 1;
    clock.time += time.delta_secs();
}
