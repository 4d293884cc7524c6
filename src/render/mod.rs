//! Rendering: the photo camera, the backdrop with the photo's depth and shadow catching, the
//! photo's light, the shadow occluder, and the agents' models.

pub mod agents;
pub mod backdrop;
pub mod lighting;
pub mod look;
pub mod occluder;
pub mod plugin;
pub mod projection;

pub use plugin::{
    CompositePlugin, CompositeSystems, OutputTarget, PhotoCamera, SceneRig, ViewIndex,
    backdrop_layer,
};
