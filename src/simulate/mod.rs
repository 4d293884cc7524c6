//! Simulation: pedestrians and cars as entities on the scene's ground, moved on a fixed step.
//!
//! Pure logic lives in plain modules: [`eikonal`] (fast marching), [`crowd`] (continuum
//! crowds), [`traffic`] (car following, crosswalk rule), [`lights`] (signal controller),
//! [`movers`] (paths, turning), [`walk_in`] (ground carried on out of the photo's frame),
//! [`plaza`] (a square paved like a road, a shared street's paving), [`give_way`] (people step
//! out of a car's way). [`plugin`] wires the systems of [`spawn`],
//! [`pedestrians`] and [`cars`] into `FixedUpdate`; [`ground`] builds the [`Ground`] resource
//! from a scene; [`runner`] steps the simulation alone (no rendering) and writes traces.

pub mod cars;
pub mod components;
pub mod crowd;
pub mod eikonal;
pub mod give_way;
pub mod ground;
pub mod lights;
pub mod movers;
pub mod pedestrians;
pub mod plaza;
pub mod plugin;
pub mod runner;
pub mod spawn;
pub mod traffic;
pub mod walk_in;

pub use components::{
    AgentId, Born, Car, CrowdFields, Dwelling, Look, Motion, Pedestrian, PreviousMotion, SimClock,
    SimRng, SimSettings, Stops, TrafficLights,
};
pub use ground::Ground;

/// A typical pedestrian's height, metres (agents are scaled to it, +-8%).
pub const PEDESTRIAN_HEIGHT: f32 = 1.72;
/// A typical car's length, metres: the gap rules of [`traffic`] keep cars this long apart.
pub const CAR_LENGTH: f32 = 4.3;
pub use plugin::{SimSystems, SimulationPlugin};
