//! Rendering: the photo camera, the backdrop with the photo's depth and shadow catching, the
//! photo's light, and the agents' models.

pub mod agents;
pub mod backdrop;
pub mod lighting;
pub mod plugin;
pub mod projection;

pub use plugin::{CompositePlugin, CompositeSystems, OutputTarget, PhotoCamera, SceneData};
