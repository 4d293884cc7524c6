//! The photo's light in Bevy units: the sun as a shadow-casting directional light and the sky
//! as ambient light, scaled so that an agent's lit albedo comes out as `albedo * (I cos + A)`,
//! the model the scene's [`Sun`] is measured in.

use bevy::light::CascadeShadowConfigBuilder;
use bevy::prelude::*;

use crate::scene::{GroundFrame, LightKind, Sun};

/// Camera exposure used for every streetlife camera (EV100 0: exposure 1 / 1.2).
pub const EV100: f32 = 0.0;

fn exposure() -> f32 {
    2f32.powf(-EV100) / 1.2
}

/// Light of a linear photo value 1 in Bevy's units: what undoes the camera's exposure (an
/// emissive or reflected radiance of `v * photo_units()` renders as the photo's value `v`).
pub fn photo_units() -> f32 {
    1.0 / exposure()
}

/// Bevy's diffuse term carries 1/pi: illuminance that gives a white surface facing the light
/// a value of `intensity`.
pub fn illuminance(intensity: f32) -> f32 {
    intensity * std::f32::consts::PI / exposure()
}

/// What Bevy's ambient light gives a diffuse surface per unit of its brightness: the diffuse
/// ambient term is `EnvBRDFApprox(diffuse, F_AB(1, NdotV))`, whose scale at roughness 1 is
/// 0.452 (bevy_pbr `pbr_lighting.wgsl`, whatever the view angle). Measured on lavapipe: 0.457
/// (`a_grey_slab_is_as_bright_as_the_ground_in_sun_and_in_shadow`).
pub const BEVY_DIFFUSE_AMBIENT: f32 = 0.452;

/// Ambient brightness that lights a diffuse surface of albedo `a` as `a * ambient`.
pub fn ambient_brightness(ambient: f32) -> f32 {
    ambient / exposure() / BEVY_DIFFUSE_AMBIENT
}

/// Sun direction (toward the sun) in the ground frame; a diffuse sky lights from straight up.
pub fn sun_direction_world(sun: &Sun, frame: &GroundFrame) -> Vec3 {
    match sun.kind {
        LightKind::Directional => frame.dir_to_world(sun.direction).normalize(),
        LightKind::Diffuse => Vec3::Y,
    }
}

/// The sun entity's pose: looking along the light.
pub fn sun_transform(sun: &Sun, frame: &GroundFrame) -> Transform {
    let to_sun = sun_direction_world(sun, frame);
    let up = if to_sun.y.abs() > 0.99 {
        Vec3::Z
    } else {
        Vec3::Y
    };
    Transform::from_translation(Vec3::ZERO).looking_to(-to_sun, up)
}

/// The sun entity's components.
pub fn sun_bundle(sun: &Sun, frame: &GroundFrame) -> impl Bundle {
    (
        DirectionalLight {
            color: Color::linear_rgb(sun.colour.sun.x, sun.colour.sun.y, sun.colour.sun.z),
            illuminance: illuminance(sun.intensity),
            shadow_maps_enabled: sun.kind == LightKind::Directional,
            ..default()
        },
        sun_transform(sun, frame),
        CascadeShadowConfigBuilder {
            num_cascades: 2,
            minimum_distance: 0.1,
            first_cascade_far_bound: 25.0,
            maximum_distance: 90.0,
            overlap_proportion: 0.2,
        }
        .build(),
    )
}

pub fn ambient(sun: &Sun) -> GlobalAmbientLight {
    let c = sun.colour.ambient;
    GlobalAmbientLight {
        color: Color::linear_rgb(c.x, c.y, c.z),
        brightness: ambient_brightness(sun.ambient),
        affects_lightmapped_meshes: true,
    }
}
