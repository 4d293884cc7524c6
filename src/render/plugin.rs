//! [`CompositePlugin`]: renders the animated scene into the photo.
//!
//! Steps:
//! 1. Build: register the WGSL and the agents' glTF files in the embedded asset source.
//! 2. `Startup`: for each view of the [`SceneRig`] (one for a photo, six for a panorama), a photo
//!    camera (projection from the view's intrinsics, pose from its ground plane turned into the
//!    rig's world, no tonemapping so the photo's pixels come through unchanged) and its backdrop
//!    on a render layer of its own ([`backdrop_layer`]), and the photo as what agents reflect
//!    ([`super::environment`]); the sun and the ambient light; each
//!    view's shadow occluder ([`occluder`], also a resource); load the agent models
//!    ([`agents::load_models`]).
//! 3. `Update`, in [`CompositeSystems::Attach`]: give new agents their models.
//! 4. `PostUpdate` before transform propagation, in [`CompositeSystems::Sync`]: agents' transforms
//!    and clip rates from their motion; each backdrop's mapping from its camera's output size;
//!    the screen tiles the agents' shadows can reach, which split each backdrop into its full
//!    part and its plate-only part ([`super::tiles`]).
//!
//! The render passes are Bevy's: shadow maps (agents and the occluder), then the main opaque
//! pass where the backdrop writes the photo's depth and agents are depth-tested against it.

use std::sync::Arc;

use bevy::camera::visibility::RenderLayers;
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
use crate::scene::Rig;
use crate::scene::occluder::{Occluder, OccluderParams};

/// The scene being animated: its rig of one photo or a panorama's six faces.
#[derive(Resource, Clone)]
pub struct SceneRig(pub Arc<Rig>);

/// Where the cameras render.
#[derive(Resource, Clone)]
pub enum OutputTarget {
    /// The window shows the rig's first view.
    PrimaryWindow,
    /// One image (and its size) per view of the rig.
    Images(Vec<(Handle<Image>, UVec2)>),
}

/// Marker of the photo cameras (one per view of the rig).
#[derive(Component)]
pub struct PhotoCamera;

/// How the agents' edges are anti-aliased.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum AntiAliasing {
    /// Smoothed after the main pass, on the tiles round the agents ([`super::edge_aa`]): the
    /// photo's own pixels are never touched, and on the CPU renderer it costs a fraction of
    /// MSAA.
    #[default]
    Edges,
    /// Four samples per pixel (what every device offers; the backdrop writes every sample of
    /// a pixel alike, so only the agents' edges are smoothed). Finer on a GPU, dear on the CPU.
    Msaa,
    /// None.
    Off,
}

/// How the compositor renders: anti-aliasing and the refinements one can switch off (to see
/// what each does, or to save time).
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderOptions {
    pub aa: AntiAliasing,
    /// Contact shadows under agents.
    pub contact_shadows: bool,
    /// The light's colour from the photo (else white light and grey shadows).
    pub light_colour: bool,
    /// Glossy agents reflect the photo ([`super::environment`]; else a uniform grey).
    pub reflections: bool,
    /// Shade the backdrop in full only where the agents can reach ([`super::tiles`]); off, the
    /// whole screen is shaded in full every frame (the same picture, slower: to check the tiles).
    pub agent_tiles: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            aa: AntiAliasing::default(),
            contact_shadows: true,
            light_colour: true,
            reflections: true,
            agent_tiles: true,
        }
    }
}

impl RenderOptions {
    pub fn msaa(self) -> Msaa {
        match self.aa {
            AntiAliasing::Msaa => Msaa::Sample4,
            _ => Msaa::Off,
        }
    }
}

/// Which view of the rig a camera or backdrop belongs to.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ViewIndex(pub usize);

/// The render layer of view `i`'s backdrop: only that view's camera draws it. Layer 0 holds
/// the agents (every camera and the sun see them), layer 1 the shadow occluder (only the sun).
pub fn backdrop_layer(i: usize) -> usize {
    2 + i
}

#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum CompositeSystems {
    Attach,
    Sync,
}

/// Needs [`SceneRig`], [`OutputTarget`] and [`AgentAssets`] resources.
pub struct CompositePlugin;

impl Plugin for CompositePlugin {
    fn build(&self, app: &mut App) {
        super::embed_shader(
            app,
            "backdrop.wgsl",
            include_bytes!("../../shaders/backdrop.wgsl"),
        );
        app.add_plugins((
            MaterialPlugin::<BackdropMaterial>::default(),
            super::edge_aa::EdgeAaPlugin,
        ))
        .init_resource::<agents::TintedMaterials>()
        .add_systems(Startup, (setup, agents::load_models))
        .add_systems(
            Update,
            agents::attach_models.in_set(CompositeSystems::Attach),
        )
        .add_systems(
            PostUpdate,
            (
                agents::sync_agents,
                agents::sync_contact_shadows.after(agents::sync_agents),
                super::tiles::sync_agent_tiles
                    .after(agents::sync_agents)
                    .after(sync_backdrop_mapping),
                sync_backdrop_mapping,
            )
                .in_set(CompositeSystems::Sync)
                .before(TransformSystems::Propagate)
                // Material edits must reach this frame's asset events, or the frame is
                // drawn with the last one's now and then (recordings would differ).
                .before(bevy::asset::AssetEventSystems),
        );
    }
}

fn setup(
    mut commands: Commands,
    rig: Res<SceneRig>,
    target: Res<OutputTarget>,
    mut images: ResMut<Assets<Image>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<BackdropMaterial>>,
    mut standard: ResMut<Assets<StandardMaterial>>,
    options: Option<Res<RenderOptions>>,
) {
    let options = options.map_or(RenderOptions::default(), |o| *o);
    let msaa = options.msaa();
    let rig = &rig.0;
    // The light as the compositor uses it (white when the light's colour is switched off).
    let mut sun = rig.primary().meta.sun;
    if !options.light_colour {
        sun.colour = crate::scene::LightColour::default();
    }
    let targets: Vec<Option<(Handle<Image>, UVec2)>> = match &*target {
        OutputTarget::PrimaryWindow => vec![None],
        OutputTarget::Images(t) => t.iter().cloned().map(Some).collect(),
    };
    let primary = rig.primary();
    // One map for every view: it is the rig's world seen from the camera.
    let environment = options
        .reflections
        .then(|| super::environment::Surroundings::from_rig(rig))
        .flatten()
        .map(|p| super::environment::environment_light(&p, &sun, &mut images));
    let directional = primary.meta.sun.kind == crate::scene::LightKind::Directional;
    for (i, (view, target)) in rig.views.iter().zip(targets).enumerate() {
        let s = &view.scene;
        let photo_size = UVec2::new(s.width(), s.height());
        let mut projection = PhotoProjection::new(s.meta.intrinsics, photo_size);
        projection.interest = super::projection::Interest::from_scene(s);
        let mut camera = commands.spawn((
            PhotoCamera,
            ViewIndex(i),
            Camera3d::default(),
            Camera {
                order: i as isize,
                ..default()
            },
            Transform::from_translation(Vec3::Y * rig.camera_height())
                .with_rotation(view.bevy_camera_rotation()),
            Tonemapping::None,
            DebandDither::Disabled,
            msaa,
            Exposure {
                ev100: lighting::EV100,
            },
            RenderLayers::from_layers(&[0, backdrop_layer(i)]),
        ));
        if let Some((env, _)) = &environment {
            camera.insert(env.clone());
        }
        if let Some((handle, size)) = target {
            projection.output_size = size.as_vec2();
            camera.insert(RenderTarget::Image(handle.into()));
        }
        let mapping = projection.mapping();
        let output_size = projection.output_size.as_uvec2();
        camera.insert(Projection::custom(projection));
        if options.aa == AntiAliasing::Edges {
            let none = super::tiles::TileMask::new(output_size);
            camera.insert(super::edge_aa::AgentEdges {
                agents: none.clone(),
                full: none,
            });
        }

        let imgs = backdrop::scene_images(s, &mut images);
        let mut material = backdrop::backdrop_material(s, imgs, mapping);
        // No sharp shadows under an overcast sky.
        material.set_flag(backdrop::FLAG_SHADOWS, directional);
        material.set_flag(backdrop::FLAG_CONTACT, options.contact_shadows);
        let edges = options.aa == AntiAliasing::Edges;
        material.set_flag(backdrop::FLAG_AGENT_MASK, edges);
        if !options.light_colour {
            material.params.shadow_rgb = Vec4::splat(s.meta.sun.shadow_ratio);
        }
        // Two parts tiling the screen: at first no agent reaches any tile, so the plate part
        // is the whole screen and the full part a triangle of no area (see `tiles`).
        let tiles = super::tiles::TileMask::new(output_size);
        commands.spawn((
            backdrop::backdrop_bundle(
                meshes.add(super::tiles::tile_mesh(&tiles, false)),
                &backdrop::BackdropMaterial {
                    plate_only: true,
                    ..material.clone()
                },
                &mut materials,
            ),
            ViewIndex(i),
            RenderLayers::layer(backdrop_layer(i)),
        ));
        commands.spawn((
            backdrop::backdrop_bundle(
                meshes.add(super::tiles::tile_mesh(&tiles, true)),
                &material,
                &mut materials,
            ),
            super::tiles::AgentTiles::new(tiles, &s.depth),
            ViewIndex(i),
            RenderLayers::layer(backdrop_layer(i)),
        ));
    }
    commands.spawn((
        lighting::sun_bundle(&sun, &primary.frame()),
        occluder::sun_layers(),
    ));
    let sheets: Vec<Occluder> = rig
        .views
        .iter()
        .map(|v| {
            if v.has_ground {
                Occluder::from_scene(&v.scene, &OccluderParams::default())
            } else {
                Occluder::default()
            }
        })
        .collect();
    for (view, sheet) in rig.views.iter().zip(&sheets) {
        let turn = Quat::from_mat3(&view.world_from_view).normalize();
        occluder::spawn(&mut commands, sheet, turn, &mut meshes, &mut standard);
    }
    commands.insert_resource(occluder::ShadowOccluder(sheets));
    match environment {
        Some((_, reflections)) => {
            commands.insert_resource(super::environment::no_ambient());
            commands.insert_resource(reflections);
        }
        None => commands.insert_resource(lighting::ambient(&sun)),
    }
}

/// Keep each backdrop's photo-to-output mapping equal to its camera's (windows resize).
fn sync_backdrop_mapping(
    cameras: Query<(&Projection, &ViewIndex), (With<PhotoCamera>, Changed<Projection>)>,
    backdrops: Query<(&MeshMaterial3d<BackdropMaterial>, &ViewIndex)>,
    mut materials: ResMut<Assets<BackdropMaterial>>,
) {
    for (projection, view) in &cameras {
        let Some(p) = PhotoProjection::of(projection) else {
            continue;
        };
        for (handle, _) in backdrops.iter().filter(|(_, v)| *v == view) {
            if let Some(mut m) = materials.get_mut(&handle.0)
                && m.params.mapping.x != p.mapping().scale
            {
                m.set_mapping(p.mapping());
            }
        }
    }
}

pub use agents::AgentModels;

/// Default agent assets: the built-in people and cars.
pub fn builtin_assets() -> AgentAssets {
    AgentAssets {
        pedestrians: crate::agents::builtin_people(),
        natural_height: true,
        cars: crate::agents::builtin_cars(),
        natural_length: true,
    }
}
