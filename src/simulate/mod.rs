//! Simulation: pedestrians and cars as entities on the scene's ground, moved on a fixed step.
//!
//! [`movers`] holds the pure logic; [`plugin`] the systems that run it; [`ground`] builds the
//! [`Ground`] resource from a scene.

pub mod components;
pub mod ground;
pub mod movers;
pub mod plugin;
pub mod spawn;

pub use components::{Car, Ground, Look, Motion, Pedestrian, SimClock, SimRng, SimSettings};
pub use plugin::{SimSystems, SimulationPlugin};
