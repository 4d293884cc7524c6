//! [`CompositePlugin`]: renders the animated scene into the photo.
//!
//! Steps:
//! 1. Build: register the WGSL and the agents' glTF files in the embedded asset source.
//! 2. `Startup`: spawn the photo camera (projection from the intrinsics, pose from the ground
//!    plane, no tonemapping so the photo's pixels come through unchanged), the backdrop, the sun
//!    and the ambient light, the shadow occluder ([`occluder`], also a resource); load the agent
//!    models ([`agents::load_models`]).
//! 3. `Update`, in [`CompositeSystems::Attach`]: give new agents their models.
//! 4. `PostUpdate` before transform propagation, in [`CompositeSystems::Sync`]: agents' transforms
//!    and clip rates from their motion; the backdrop's mapping from the camera's output size.
//!
//! The render passes are Bevy's: shadow maps (agents and the occluder), then the main opaque
//! pass where the backdrop writes the photo's depth and agents are depth-tested against it.

use std::sync::Arc;

use bevy::asset::io::embedded::EmbeddedAssetRegistry;
use bevy::camera::{Exposure, RenderTarget};
use bevy::core_pipeline::tonemapping::{DebandDither, Tonemapping};
use bevy::pbr::MaterialPlugin;
use bevy::prelude::*;
use bevy::render::view::Msaa;
use bevy::transform::TransformSystems;

use super::agents::{self, AgentAssets};
use super::backdrop::{self, BackdropMaterial};
use super::lighting;
use super::occluder;
use super::projection::PhotoProjection;
use crate::scene::Scene;
use crate::scene::occluder::{Occluder, OccluderParams};

/// The scene being animated.
#[derive(Resource, Clone)]
pub struct SceneData(pub Arc<Scene>);

/// Where the photo camera renders.
#[derive(Resource, Clone)]
pub enum OutputTarget {
    PrimaryWindow,
    Image(Handle<Image>, UVec2),
}

/// Marker of the photo camera.
#[derive(Component)]
pub struct PhotoCamera;

#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum CompositeSystems {
    Attach,
    Sync,
}

/// Needs [`SceneData`], [`OutputTarget`] and [`AgentAssets`] resources.
pub struct CompositePlugin;

impl Plugin for CompositePlugin {
    fn build(&self, app: &mut App) {
        {
            let registry = app.world_mut().resource_mut::<EmbeddedAssetRegistry>();
            let path = std::path::Path::new("streetlife/backdrop.wgsl");
            registry.insert_asset(
                path.to_path_buf(),
                path,
                include_bytes!("../../shaders/backdrop.wgsl").as_slice(),
            );
        }
        app.add_plugins(MaterialPlugin::<BackdropMaterial>::default())
            .add_systems(Startup, (setup, agents::load_models))
            .add_systems(
                Update,
                agents::attach_models.in_set(CompositeSystems::Attach),
            )
            .add_systems(
                PostUpdate,
                (agents::sync_agents, sync_backdrop_mapping)
                    .in_set(CompositeSystems::Sync)
                    .before(TransformSystems::Propagate),
            );
    }
}

fn setup(
    mut commands: Commands,
    scene: Res<SceneData>,
    target: Res<OutputTarget>,
    mut images: ResMut<Assets<Image>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<BackdropMaterial>>,
    mut standard: ResMut<Assets<StandardMaterial>>,
) {
    let s = &scene.0;
    let frame = s.frame();
    let photo_size = UVec2::new(s.width(), s.height());
    let mut projection = PhotoProjection::new(s.meta.intrinsics, photo_size);
    let mut camera = commands.spawn((
        PhotoCamera,
        Camera3d::default(),
        Transform::from_translation(frame.camera_position())
            .with_rotation(frame.bevy_camera_rotation()),
        Tonemapping::None,
        DebandDither::Disabled,
        Msaa::Off,
        Exposure {
            ev100: lighting::EV100,
        },
    ));
    if let OutputTarget::Image(handle, size) = &*target {
        projection.output_size = size.as_vec2();
        camera.insert(RenderTarget::Image(handle.clone().into()));
    }
    let mapping = projection.mapping();
    camera.insert(Projection::custom(projection));

    let imgs = backdrop::scene_images(s, &mut images);
    let material = materials.add(backdrop::backdrop_material(s, imgs, mapping));
    commands.spawn(backdrop::backdrop_bundle(
        meshes.add(backdrop::fullscreen_triangle()),
        material,
    ));
    commands.spawn((
        lighting::sun_bundle(&s.meta.sun, &frame),
        occluder::sun_layers(),
    ));
    let sheet = Occluder::from_scene(s, &OccluderParams::default());
    occluder::spawn(&mut commands, &sheet, &mut meshes, &mut standard);
    commands.insert_resource(occluder::ShadowOccluder(sheet));
    commands.insert_resource(lighting::ambient(&s.meta.sun));
    if s.meta.sun.kind != crate::scene::LightKind::Directional {
        // No sharp shadows under an overcast sky.
        for (_, m) in materials.iter_mut() {
            m.set_flag(backdrop::FLAG_SHADOWS, false);
        }
    }
}

/// Keep the backdrop's photo-to-output mapping equal to the camera's (windows resize).
fn sync_backdrop_mapping(
    cameras: Query<&Projection, (With<PhotoCamera>, Changed<Projection>)>,
    backdrops: Query<&MeshMaterial3d<BackdropMaterial>>,
    mut materials: ResMut<Assets<BackdropMaterial>>,
) {
    for projection in &cameras {
        let Projection::Custom(custom) = projection else {
            continue;
        };
        let Some(p) = custom.get::<PhotoProjection>() else {
            continue;
        };
        for handle in &backdrops {
            if let Some(mut m) = materials.get_mut(&handle.0)
                && m.params.mapping.x != p.mapping().scale
            {
                m.set_mapping(p.mapping());
            }
        }
    }
}

pub use agents::AgentModels;

/// Default agent assets: the generated pedestrian and car.
pub fn builtin_assets() -> AgentAssets {
    AgentAssets {
        pedestrian: crate::agents::builtin_pedestrian(),
        car: crate::agents::builtin_car(),
    }
}
