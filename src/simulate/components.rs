//! Components of simulated agents and the resources the simulation reads.

use bevy::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::movers::{Following, Path2};
use crate::scene::bev::BevGrid;

/// A person walking from an origin to a destination.
#[derive(Component, Clone, Debug)]
pub struct Pedestrian {
    pub goal: Vec2,
    /// Free walking speed, m/s.
    pub speed: f32,
    /// Height this person is scaled to, metres.
    pub height: f32,
}

/// A car on a lane.
#[derive(Component, Clone, Debug)]
pub struct Car {
    pub lane: usize,
    /// Arc length along the lane, metres.
    pub s: f32,
    pub v_max: f32,
}

/// Ground position (x, z in the ground frame) and velocity of any agent, metres and m/s.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub position: Vec2,
    pub velocity: Vec2,
    /// Facing, radians about +Y; 0 faces +Z (glTF models' front).
    pub heading: f32,
}

impl Motion {
    pub fn speed(&self) -> f32 {
        self.velocity.length()
    }
}

/// Per-agent variety picked at spawn (colours, size), kept for the renderer.
#[derive(Component, Clone, Copy, Debug)]
pub struct Look {
    pub tint: [Color; 2],
    pub scale: f32,
}

/// The ground the simulation runs on (from the scene), in ground-frame (x, z).
#[derive(Resource, Clone, Debug)]
pub struct Ground {
    pub bev: BevGrid,
    pub lanes: Vec<Path2>,
    pub lane_speed: Vec<f32>,
    /// Straight walkable origin/destination pairs.
    pub trips: Vec<(Vec2, Vec2)>,
}

/// What the user asks of the simulation (CLI and egui).
#[derive(Resource, Clone, Debug)]
pub struct SimSettings {
    pub pedestrians: usize,
    pub cars: usize,
    /// Seconds between spawns when below the target count.
    pub spawn_interval: f32,
    pub following: Following,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            pedestrians: 12,
            cars: 3,
            spawn_interval: 0.8,
            following: Following::default(),
        }
    }
}

/// The simulation's only source of randomness: seeded, so a seed gives the same run.
#[derive(Resource)]
pub struct SimRng(pub ChaCha8Rng);

impl SimRng {
    pub fn new(seed: u64) -> Self {
        Self(ChaCha8Rng::seed_from_u64(seed))
    }
}

/// Simulation clock: steps taken and time since the last spawn of each kind.
#[derive(Resource, Default, Debug)]
pub struct SimClock {
    pub steps: u64,
    pub since_pedestrian_spawn: f32,
    pub since_car_spawn: f32,
}
