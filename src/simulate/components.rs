//! Components of simulated agents and the resources the simulation reads.

use bevy::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::crowd::CrowdParams;
use super::lights::{LightMode, Timing, TrafficLight, WalkSignal};
use super::traffic::Idm;
use crate::scene::lanes::TrafficSide;

/// A person walking to a goal.
#[derive(Component, Clone, Debug)]
pub struct Pedestrian {
    pub goal: Vec2,
    /// The goal's index in [`Ground::goals`], whose potential field this person walks down;
    /// `None` walks straight at `goal`.
    pub field: Option<usize>,
    /// Free walking speed, m/s.
    pub speed: f32,
    /// Height this person is scaled to, metres.
    pub height: f32,
}

/// A person standing a while at a goal inside the photo (a shop window, a meeting point)
/// before walking on out of it, or on to another stop ([`Stops`]): seconds left, and the goal
/// they walk on to.
#[derive(Component, Clone, Copy, Debug)]
pub struct Dwelling {
    pub left: f32,
    pub next: usize,
}

/// Stops a person still makes on ground with no goal out of view before vanishing at one
/// ([`Ground::linger`](super::ground::Ground::linger)): standing a while at each goal reached
/// and walking on to another, as people do on a square, rather than vanishing in plain view at
/// the first.
#[derive(Component, Clone, Copy, Debug)]
pub struct Stops(pub u8);

/// A car on a lane.
#[derive(Component, Clone, Debug)]
pub struct Car {
    pub lane: usize,
    /// Arc length of the car's centre along the lane, metres.
    pub s: f32,
    /// Speed along the lane and its desired (cruise) value, m/s.
    pub v: f32,
    pub v_max: f32,
    /// Acceleration chosen this step, m/s^2.
    pub accel: f32,
}

/// A stable id for traces and debugging, in order of spawning.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct AgentId(pub u64);

/// When the agent entered the scene, seconds of simulated time.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Born(pub f32);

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

/// [`Motion`] at the start of the current step, for drawing between steps.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct PreviousMotion(pub Motion);

/// Per-agent variety picked at spawn (colours, size), kept for the renderer.
#[derive(Component, Clone, Copy, Debug)]
pub struct Look {
    pub tint: [Color; 2],
    pub scale: f32,
    /// Which of the models of its kind the agent is drawn with (taken modulo their number).
    pub variant: u32,
}

/// What the user asks of the simulation (CLI and egui).
#[derive(Resource, Clone, Debug)]
pub struct SimSettings {
    /// Crowd size the spawner keeps up to (at most the ground's [`Ground::room`]).
    ///
    /// [`Ground::room`]: super::ground::Ground::room
    pub pedestrians: usize,
    /// Walkable ground each person has at least on a photo's or a panorama's ground, square
    /// metres (0: no limit). 8 is a busy sidewalk (about 0.12 people a square metre); packed
    /// tighter, a short sidewalk's crowd stood and walked in a queue (KITTI 50: 16 people on
    /// 38 m2).
    pub space_per_person: f32,
    pub cars: usize,
    /// New pedestrians per second while below the crowd size.
    pub spawn_rate: f32,
    /// New cars per second while below the traffic size.
    pub car_rate: f32,
    pub crowd: CrowdParams,
    /// Steps between re-solves of each goal's potential field (fields take turns, so a field
    /// is at most this many steps old; density, speed and cost are new every step).
    pub field_refresh: u32,
    pub idm: Idm,
    pub timing: Timing,
    /// Manual override of every light.
    pub lights: LightMode,
    /// Seconds into its cycle the first light starts.
    pub light_offset: f32,
    /// Which side traffic keeps to, for lanes found in the drivable region.
    pub traffic_side: TrafficSide,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            pedestrians: 12,
            space_per_person: 8.0,
            cars: 3,
            spawn_rate: 1.25,
            car_rate: 0.4,
            crowd: CrowdParams::default(),
            field_refresh: 2,
            idm: Idm::default(),
            timing: Timing::default(),
            lights: LightMode::Auto,
            // The demo opens as people start to cross and cars wait.
            light_offset: Timing::default().cars_green
                + Timing::default().amber
                + Timing::default().all_red,
            traffic_side: TrafficSide::Right,
        }
    }
}

/// One traffic light controller per crosswalk (index = crosswalk index in [`Ground`]).
#[derive(Resource, Clone, Debug, Default)]
pub struct TrafficLights(pub Vec<TrafficLight>);

impl TrafficLights {
    /// Whether people may step onto crosswalk `c`.
    pub fn walk(&self, c: u16) -> bool {
        self.0
            .get(c as usize)
            .is_none_or(|l| l.pedestrians() == WalkSignal::Walk)
    }
}

/// The crowd's fields this step: density, unit cost and a potential per goal in use.
#[derive(Resource, Clone, Debug, Default)]
pub struct CrowdFields {
    pub density: Vec<f32>,
    pub cost: Vec<f32>,
    /// Indexed by goal; `None` for goals nobody is walking to.
    pub potentials: Vec<Option<Vec<f32>>>,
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
    /// Simulated seconds.
    pub time: f32,
    /// Ids handed out so far.
    pub next_id: u64,
    pub since_pedestrian_spawn: f32,
    pub since_car_spawn: f32,
}
